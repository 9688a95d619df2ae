//! The Laguerre tail of the model error (`EvidenceSettings::tail_functions`): a ΔG that
//! lies in the estimator's class, an FIR of L_g lags followed by the first Laguerre
//! function of the tail's pole, ΔG(q) = c·q^(−L_g)·√(1 − a²)/(q − a), is recovered from a
//! closed loop without disturbances to the accuracy of the instruments' ridge, and its
//! matched Ivar is eq. 14's; the FIR alone cannot hold it. Out-of-range tail settings are
//! typed errors.

mod common;

use common::*;
use nomsens_assess::{
    Error, EvidenceSettings, NominalModel, NominalSensitivity, RecordedLoop,
    mismatch_evidence_channels, variance_index,
};
use nomsens_lti::DiscreteTf;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const N_SAMPLES: usize = 2000;
const FIR_LENGTH: usize = 20;
const POLE: f64 = 0.9;
const TAIL_GAIN: f64 = 0.5;

/// G0 = 0.3·q⁻¹/(1 − 0.7·q⁻¹).
fn model() -> DiscreteTf {
    DiscreteTf::new(vec![0.3], vec![1.0, -0.7], TS)
        .unwrap()
        .with_delay(1)
}

/// G0 + c·√(1 − a²)·q^(−L_g − 1)/(1 − a·q⁻¹) over the common denominator.
fn plant() -> DiscreteTf {
    let scale = TAIL_GAIN * (1.0 - POLE * POLE).sqrt();
    // Numerator after the common delay of one sample: 0.3·(1 − a·q⁻¹) + scale·q^(−L_g)·
    // (1 − 0.7·q⁻¹).
    let mut num = vec![0.0; FIR_LENGTH + 2];
    num[0] += 0.3;
    num[1] += -0.3 * POLE;
    num[FIR_LENGTH] += scale;
    num[FIR_LENGTH + 1] += -0.7 * scale;
    let den = poly_mul(&[1.0, -0.7], &[1.0, -POLE]);
    DiscreteTf::new(num, den, TS).unwrap().with_delay(1)
}

/// ΔG's impulse response at lags 1..=`window`.
fn true_impulse(window: usize) -> Vec<f64> {
    let scale = TAIL_GAIN * (1.0 - POLE * POLE).sqrt();
    (1..=window)
        .map(|lag| {
            if lag > FIR_LENGTH {
                scale * POLE.powi((lag - FIR_LENGTH - 1) as i32)
            } else {
                0.0
            }
        })
        .collect()
}

/// A stabilising controller and the loop's record under random set-point steps, no
/// disturbance.
fn record() -> (Controller, LoopRecord) {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7a11_0001);
    let (model, plant) = (model(), plant());
    loop {
        let controller = random_controller(&mut rng, model.dc_gain(), 0.3, false);
        if closed_loop_radius(&plant, &controller) < 0.95
            && closed_loop_radius(&model, &controller) < 0.95
        {
            let set_point = random_steps(&mut rng, N_SAMPLES, 16, 2.0);
            let record = simulate_loop(&plant, &controller, &set_point, &vec![0.0; N_SAMPLES]);
            return (controller, record);
        }
    }
}

fn settings(tail_functions: usize) -> EvidenceSettings {
    EvidenceSettings {
        model_error_length: FIR_LENGTH,
        tail_functions,
        tail_pole: POLE,
        ..EvidenceSettings::default()
    }
}

fn l2(values: impl Iterator<Item = f64>) -> f64 {
    values.map(|v| v * v).sum::<f64>().sqrt()
}

/// With the tail, the estimate is ΔG over the whole window, to 1e-7 of its norm, and the
/// matched Ivar is eq. 14's to 1e-8 relative: what remains is the ridge of 1e-12 on the
/// instruments' normal equations (it costs 7e-10 and 3e-12 here; up to 2e-5 on the
/// nearly collinear lags of `evidence_identities.rs`). Without the tail, the FIR misses
/// the tail's energy beyond L_g.
#[test]
fn one_laguerre_function_holds_a_tail_the_fir_cannot() {
    let (controller, data) = record();
    let g0 = NominalModel::from_tf(&model()).unwrap();
    let s0 = NominalSensitivity::from_loop_tf(&g0, &controller.feedback_tf()).unwrap();
    let loop_ = RecordedLoop::with_model(&data.set_point, &data.input, &data.output, &g0).unwrap();
    let y0 = loop_.nominal_output(&s0).unwrap();
    let ivar = variance_index(&data.set_point, &data.output, &y0).unwrap();

    let with_tail =
        mismatch_evidence_channels(&loop_, &[&y0], &[N_SAMPLES], &s0, &settings(1)).unwrap();
    let estimate = with_tail.model_error();
    assert_eq!(
        (estimate.fir_length(), estimate.tail_functions()),
        (FIR_LENGTH, 1)
    );
    let window = estimate.length();
    // The tail holds all but 1e-4 of its energy: a^(2k) ≤ 1e-4 after 44 samples.
    assert_eq!(window, FIR_LENGTH + 44);
    let truth = true_impulse(window);
    let error = l2(estimate
        .impulse(0, 0)
        .iter()
        .zip(&truth)
        .map(|(g, h)| g - h));
    let size = l2(truth.iter().copied());
    assert!(error <= 1e-7 * size, "error {error:e} of {size:e}");
    let matched = with_tail.evidence()[0].unwrap().raw_index();
    assert!(
        (matched - ivar).abs() <= 1e-8 * ivar,
        "matched {matched} vs eq. 14 {ivar}"
    );

    let fir_only =
        mismatch_evidence_channels(&loop_, &[&y0], &[N_SAMPLES], &s0, &settings(0)).unwrap();
    let fir = fir_only.model_error().impulse(0, 0);
    assert_eq!(fir.len(), FIR_LENGTH);
    let missed = l2(truth
        .iter()
        .enumerate()
        .map(|(i, h)| h - fir.get(i).copied().unwrap_or(0.0)));
    assert!(
        missed >= 0.5 * size,
        "the FIR alone missed {missed:e} of {size:e}"
    );
}

#[test]
fn tail_settings_out_of_range_are_typed_errors() {
    for (tail_functions, tail_pole, name) in [
        (13, 0.5, "tail_functions"),
        (1, 1.0, "tail_pole"),
        (1, -0.1, "tail_pole"),
        (1, f64::NAN, "tail_pole"),
    ] {
        let settings = EvidenceSettings {
            tail_functions,
            tail_pole,
            ..EvidenceSettings::default()
        };
        match settings.validate() {
            Err(Error::InvalidSetting { setting, .. }) => assert_eq!(setting, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}
