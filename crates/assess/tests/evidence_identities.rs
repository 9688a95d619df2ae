//! Identities of the matched Ivar on random loops, every parameter drawn by proptest so
//! that a failure shrinks to a small case (stable plants and models of one or two poles
//! with a zero and a delay, two-degree-of-freedom PI controllers with a filter pole, twelve
//! set-point steps):
//! - a perfect model without disturbances has e = y − ŷ = 0, so ĝ = 0 and every replicate
//!   is the record itself: the index and both ends of its interval are 1 to rounding;
//! - without disturbances e = ΔG·u exactly, so when ΔG has decayed within L_g samples the
//!   matched Ivar is eq. 14's Ivar (both compare y with the nominal loop's output).

mod common;

use common::*;
use nomsens_assess::{
    EvidenceSettings, NominalModel, NominalSensitivity, RecordedLoop, mismatch_evidence,
    variance_index,
};
use nomsens_lti::DiscreteTf;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

const N_SAMPLES: usize = 1500;

fn config(seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A stable, strictly proper plant of the drawn parameters: DC gain `gain`, real poles
/// `poles`, a zero whose weight `zero` moves part of the gain one sample later, and an
/// input delay of `delay` samples (one from the hold).
fn plant_of(gain: f64, poles: &[f64], zero: f64, delay: usize) -> DiscreteTf {
    let den = poles
        .iter()
        .fold(vec![1.0], |den, &pole| poly_mul(&den, &[1.0, -pole]));
    let dc: f64 = den.iter().sum();
    let num = vec![gain * dc * (1.0 - zero), gain * dc * zero];
    DiscreteTf::new(num, den, TS).unwrap().with_delay(delay)
}

/// A plant or model: gain in [0.5, 3], one or two poles in [0, `radius`), a zero weight
/// in [0, 0.5], a delay of 1–3 samples.
fn plant(radius: f64) -> impl Strategy<Value = DiscreteTf> {
    (
        0.5..3.0f64,
        prop::collection::vec(0.0..radius, 1..=2),
        0.0..0.5f64,
        1usize..=3,
    )
        .prop_map(|(gain, poles, zero, delay)| plant_of(gain, &poles, zero, delay))
}

/// A two-degree-of-freedom PI controller with a filter pole, scaled to the model's gain:
/// u = (N_r·r − N_y·y)/((1 − z⁻¹)(1 − f·z⁻¹)), N_y = k·(1 − c·z⁻¹), and N_r = k·(1 − c)·w
/// + k·(1 − c)·(1 − w)·z⁻¹, which has N_y's DC gain (so the set-point is met).
fn controller(dc_gain: f64, scale: f64, zero: f64, filter: f64, weight: f64) -> Controller {
    let k = scale / dc_gain.abs();
    let dc = k * (1.0 - zero);
    Controller {
        num_r: vec![dc * weight, dc * (1.0 - weight)],
        num_y: vec![k, -k * zero],
        den: poly_mul(&[1.0, -1.0], &[1.0, -filter]),
    }
}

/// The controller's parameters: scale 10^[−1.5, 0], zero in [0, 0.95), filter pole in
/// [0, 0.8), set-point weight in [0, 1].
fn controller_parameters() -> impl Strategy<Value = (f64, f64, f64, f64)> {
    (-1.5..0.0f64, 0.0..0.95f64, 0.0..0.8f64, 0.0..1.0f64)
        .prop_map(|(log_scale, zero, filter, weight)| (10f64.powf(log_scale), zero, filter, weight))
}

/// Twelve set-point steps at the drawn fractions of the record, of the drawn sizes.
fn set_point() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec((0.0..1.0f64, -2.0..2.0f64), 12).prop_map(|steps| {
        let mut signal = vec![0.0; N_SAMPLES];
        for (at, size) in steps {
            let start = ((at * N_SAMPLES as f64) as usize).min(N_SAMPLES - 1);
            signal[start..].iter_mut().for_each(|v| *v += size);
        }
        signal
    })
}

/// (eq. 14's Ivar, the evidence) for a record.
fn evidence(
    model: &DiscreteTf,
    controller: &Controller,
    m: &LoopRecord,
) -> (f64, nomsens_assess::Evidence) {
    let g0 = NominalModel::from_tf(model).unwrap();
    let s0 = NominalSensitivity::from_loop_tf(&g0, &controller.feedback_tf()).unwrap();
    let data = RecordedLoop::with_model(&m.set_point, &m.input, &m.output, &g0).unwrap();
    let y0 = data.nominal_output(&s0).unwrap();
    let ivar = variance_index(&m.set_point, &m.output, &y0).unwrap();
    let settings = EvidenceSettings {
        model_error_length: 60,
        ..EvidenceSettings::default()
    };
    let e = mismatch_evidence(&data, &y0, &[N_SAMPLES], &s0, &settings).unwrap();
    (ivar, e)
}

proptest! {
    #![proptest_config(config(0xe71d_0001))]

    #[test]
    fn a_perfect_model_without_disturbances_gives_one(
        model in plant(0.95),
        (scale, zero, filter, weight) in controller_parameters(),
        r in set_point(),
    ) {
        let controller = controller(model.dc_gain(), scale, zero, filter, weight);
        prop_assume!(closed_loop_radius(&model, &controller) < 0.95);
        prop_assume!(r.iter().any(|&v| v != r[0]));
        let record = simulate_loop(&model, &controller, &r, &vec![0.0; N_SAMPLES]);
        let (ivar, e) = evidence(&model, &controller, &record);
        prop_assert!((ivar - 1.0).abs() <= 1e-9, "Ivar {ivar}");
        for v in [e.lower(), e.index(), e.upper()] {
            prop_assert!((v - 1.0).abs() <= 1e-9, "{e:?}");
        }
    }
}

proptest! {
    #![proptest_config(config(0xe71d_0002))]

    /// Poles within 0.6 of the origin: ΔG's impulse response is below 0.6⁶⁰ ≈ 5e-14 of
    /// its size after the 60 lags, so the FIR is exact to rounding; what remains is the
    /// ridge of 1e-12 (of the mean diagonal) on the first stage's normal equations, whose
    /// columns (the set-points' lags and forms) are nearly collinear: it costs up to about
    /// 2e-5 here, hence the tolerance of 1e-4.
    #[test]
    fn without_disturbances_the_matched_ivar_is_eq_14(
        model in plant(0.6),
        real in plant(0.6),
        (scale, zero, filter, weight) in controller_parameters(),
        r in set_point(),
    ) {
        let controller = controller(model.dc_gain(), scale, zero, filter, weight);
        prop_assume!(closed_loop_radius(&model, &controller) < 0.95);
        prop_assume!(closed_loop_radius(&real, &controller) < 0.95);
        prop_assume!(r.iter().any(|&v| v != r[0]));
        let record = simulate_loop(&real, &controller, &r, &vec![0.0; N_SAMPLES]);
        let (ivar, e) = evidence(&model, &controller, &record);
        prop_assert!(
            (e.raw_index() - ivar).abs() <= 1e-4 * ivar,
            "matched {} vs eq. 14 {ivar}", e.raw_index()
        );
    }
}
