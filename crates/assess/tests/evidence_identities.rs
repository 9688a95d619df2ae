//! Identities of the matched Ivar on random loops (random stable plants and models of
//! order 1–4, random two-degree-of-freedom linear controllers, random set-point steps):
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
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_SAMPLES: usize = 1500;

fn config(seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A plant (equal to the model when `perfect`), a model and a controller whose loops are
/// stable with margin, and both models' poles inside radius `radius`, and the record.
fn draw(seed: u64, perfect: bool, radius: f64) -> (DiscreteTf, Controller, LoopRecord) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    loop {
        let model = random_plant(&mut rng);
        let plant = if perfect {
            model.clone()
        } else {
            random_plant(&mut rng)
        };
        let inside = |g: &DiscreteTf| g.spectral_radius().is_ok_and(|rho| rho < radius);
        if !(inside(&model) && inside(&plant)) {
            continue;
        }
        for _attempt in 0..20 {
            let scale = 10f64.powf(rng.random_range(-1.5..0.0));
            let controller = random_controller(&mut rng, model.dc_gain(), scale, false);
            if closed_loop_radius(&plant, &controller) < 0.95
                && closed_loop_radius(&model, &controller) < 0.95
            {
                let set_point = random_steps(&mut rng, N_SAMPLES, 12, 2.0);
                let record = simulate_loop(&plant, &controller, &set_point, &vec![0.0; N_SAMPLES]);
                return (model, controller, record);
            }
        }
    }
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
    fn a_perfect_model_without_disturbances_gives_one(seed in any::<u64>()) {
        let (model, controller, record) = draw(seed, true, 1.0);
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
    /// ridge of 1e-12 (of the mean diagonal) on the normal equations of the instruments,
    /// y0's own lags, which are nearly collinear: it costs up to about 2e-5 here, hence
    /// the tolerance of 1e-4.
    #[test]
    fn without_disturbances_the_matched_ivar_is_eq_14(seed in any::<u64>()) {
        let (model, controller, record) = draw(seed, false, 0.6);
        let (ivar, e) = evidence(&model, &controller, &record);
        prop_assert!(
            (e.raw_index() - ivar).abs() <= 1e-4 * ivar,
            "matched {} vs eq. 14 {ivar}", e.raw_index()
        );
    }
}
