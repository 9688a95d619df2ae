//! Controller replay: on a loop the configured DMC made, the replay reproduces the recorded
//! inputs; on data made with other weights it does not; its memory is fed with the
//! recorded inputs; bad signals are typed errors.

mod common;

use common::{FAST_MOVE_SUPPRESSION, model1, model3, paper_config, setpoint_steps};
use nomsens_mpc::{
    Bounds, ClosedLoopRecord, Constraints, Dmc, DmcConfig, Error, Estimator, ExternalSignals,
    WeightConvention, gaussian_noise, simulate_closed_loop,
};

const N_SAMPLES: usize = 700;

/// Tight enough that the input and rate bounds bind after most set-point steps.
const TIGHT: Constraints = Constraints {
    input: Bounds {
        min: -0.2,
        max: 0.55,
    },
    rate: Bounds {
        min: -0.08,
        max: 0.08,
    },
    output: Bounds::UNBOUNDED,
    output_slack_weight: 1.0,
};

/// Bounds that bind only on the fast tuning's largest transients.
const LOOSE: Constraints = Constraints {
    input: Bounds {
        min: -1.5,
        max: 2.5,
    },
    rate: Bounds {
        min: -1.0,
        max: 1.0,
    },
    output: Bounds::UNBOUNDED,
    output_slack_weight: 1.0,
};

fn config(estimator: Estimator, preview: bool, constrained: bool) -> DmcConfig {
    config_with(estimator, preview, constrained.then_some(TIGHT))
}

fn config_with(estimator: Estimator, preview: bool, constraints: Option<Constraints>) -> DmcConfig {
    DmcConfig {
        estimator,
        preview,
        constraints,
        ..paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
    }
}

/// The mismatched plant (model 3 under model 1's controller) with measurement noise.
fn record(dmc: &Dmc) -> ClosedLoopRecord {
    let setpoint = setpoint_steps(N_SAMPLES, 100);
    let noise = gaussian_noise(N_SAMPLES, 0.01, 7).unwrap();
    let signals = ExternalSignals {
        setpoint: &setpoint,
        output_disturbance: None,
        measurement_noise: Some(&noise),
    };
    simulate_closed_loop(dmc, &model3(), &signals).unwrap()
}

/// ‖a − b‖₂/‖b‖₂.
fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let norm: f64 = b.iter().map(|y| y * y).sum();
    (diff / norm).sqrt()
}

/// ‖û − u‖₂/‖u − mean(u)‖₂.
fn spread_error(replayed: &[f64], input: &[f64]) -> f64 {
    let mean = input.iter().sum::<f64>() / input.len() as f64;
    let centred: Vec<f64> = input.iter().map(|u| u - mean).collect();
    let shifted: Vec<f64> = replayed.iter().map(|u| u - mean).collect();
    relative_error(&shifted, &centred)
}

fn variants() -> Vec<(String, DmcConfig)> {
    variants_with(TIGHT)
}

fn variants_with(bounds: Constraints) -> Vec<(String, DmcConfig)> {
    let mut variants = Vec::new();
    for estimator in [Estimator::Bias, Estimator::FilteredBias { gain: 0.4 }] {
        for preview in [false, true] {
            for constrained in [false, true] {
                variants.push((
                    format!("{estimator:?}, preview {preview}, constrained {constrained}"),
                    config_with(estimator, preview, constrained.then_some(bounds)),
                ));
            }
        }
    }
    variants
}

/// The replay performs, at every sample, the very operations the simulation performed on
/// the very same state (the overwrite with the recorded u(k) leaves a state whose input is
/// already u(k) untouched), so it reproduces u bit for bit; 1e-12 relative is the stated
/// requirement, checked here, with equality checked too.
#[test]
fn replay_reproduces_the_controllers_own_inputs() {
    for (name, config) in variants() {
        let dmc = Dmc::new(config.clone(), &model1()).unwrap();
        let run = record(&dmc);
        if config.constraints.is_some() {
            // At a bound to the certificate's and clarabel's tolerance (the bound's value
            // itself only where the solve happens to round to it).
            let at_bound = |u: &f64| (u - 0.55).abs() <= 1e-9 || (u + 0.2).abs() <= 1e-9;
            let n_bound = run.input.iter().filter(|u| at_bound(u)).count();
            assert!(
                n_bound > 10,
                "{name}: the input bounds bind ({n_bound} samples)"
            );
        }
        let replayed = dmc.replay(&run.setpoint, &run.output, &run.input).unwrap();
        let error = relative_error(&replayed, &run.input);
        assert!(error <= 1e-12, "{name}: relative error {error:e}");
        assert_eq!(replayed, run.input, "{name}: bit for bit");
    }
}

/// Data made with a move suppression ten times larger (the same law otherwise) is not
/// what the configured controller would have done.
///
/// The constrained variants here have bounds that bind only on the largest transients:
/// under the tight bounds both tunings ride the same rate limit and input bounds after
/// every step, and their inputs differ by only 3 % of the spread of u (the two laws
/// really act alike there, and no replay can tell them apart on such a record).
#[test]
fn replay_differs_on_data_made_with_other_weights() {
    for (name, config) in variants_with(LOOSE) {
        let configured = Dmc::new(config.clone(), &model1()).unwrap();
        let other = Dmc::new(
            DmcConfig {
                move_suppression: 10.0 * config.move_suppression,
                ..config
            },
            &model1(),
        )
        .unwrap();
        let run = record(&other);
        if config.constraints.is_some() {
            let own = record(&configured);
            let at_rate_bound = own.input_move.iter().filter(|m| m.abs() >= 1.0 - 1e-9);
            assert!(at_rate_bound.count() > 0, "{name}: the rate bound binds");
        }
        let replayed = configured
            .replay(&run.setpoint, &run.output, &run.input)
            .unwrap();
        // Against the spread of u (1 − fit/100 of MATLAB's compare): a constrained input
        // sits at the same bounds under either tuning much of the time, so the norm of u
        // itself would hide the difference.
        let error = spread_error(&replayed, &run.input);
        assert!(
            error > 0.1,
            "{name}: error only {error:e} of the spread of u"
        );
    }
}

/// The memory holds the recorded inputs: for the plain bias without preview the law is
/// Δû(k) = (Σ K)·(r(k) − y(k)) − Σ_n g_n Δu(k−n) with the *recorded* moves, computed
/// here from the public gains on inputs that no controller made.
#[test]
fn replay_memory_holds_the_recorded_inputs() {
    let dmc = Dmc::new(config(Estimator::Bias, false, false), &model1()).unwrap();
    let n = 300;
    let setpoint = setpoint_steps(n, 60);
    let output = gaussian_noise(n, 1.0, 3).unwrap();
    let input = gaussian_noise(n, 1.0, 4).unwrap();
    let replayed = dmc.replay(&setpoint, &output, &input).unwrap();
    let gain_sum: f64 = dmc.gain().iter().sum();
    let past_move_gain = dmc.past_move_gain();
    for k in 0..n {
        let recorded_move = |lag: usize| {
            let at = |j: usize| if j < k { input[j] } else { 0.0 };
            if lag > k {
                0.0
            } else {
                at(k - lag) - if lag < k { at(k - lag - 1) } else { 0.0 }
            }
        };
        let past: f64 = past_move_gain
            .iter()
            .enumerate()
            .map(|(idx, g)| g * recorded_move(idx + 1))
            .sum();
        let previous = if k > 0 { input[k - 1] } else { 0.0 };
        let expected = previous + gain_sum * (setpoint[k] - output[k]) - past;
        let scale = 1.0 + expected.abs();
        assert!(
            (replayed[k] - expected).abs() < 1e-10 * scale,
            "sample {k}: {} vs {expected}",
            replayed[k]
        );
    }
}

#[test]
fn replay_refuses_bad_signals() {
    let dmc = Dmc::new(config(Estimator::Bias, false, false), &model1()).unwrap();
    let good = vec![0.0; 10];
    let mut nan = good.clone();
    nan[4] = f64::NAN;
    let check = |r: &[f64], y: &[f64], u: &[f64], expected: Error| {
        assert_eq!(dmc.replay(r, y, u).unwrap_err(), expected);
    };
    check(
        &good,
        &good[..9],
        &good,
        Error::LengthMismatch {
            field: "output",
            expected: 10,
            found: 9,
        },
    );
    check(
        &good,
        &good,
        &[0.0; 11],
        Error::LengthMismatch {
            field: "input",
            expected: 10,
            found: 11,
        },
    );
    let nan_at = |field| match dmc.replay(
        if field == "setpoint" { &nan } else { &good },
        if field == "output" { &nan } else { &good },
        if field == "input" { &nan } else { &good },
    ) {
        Err(Error::NonFiniteSample {
            field: found,
            sample_idx: 4,
            value,
        }) => found == field && value.is_nan(),
        _ => false,
    };
    for field in ["setpoint", "output", "input"] {
        assert!(nan_at(field), "{field}");
    }
    let mut short = vec![0.0; 9];
    assert_eq!(
        dmc.replay_into(&good, &good, &good, &mut short)
            .unwrap_err(),
        Error::LengthMismatch {
            field: "replayed",
            expected: 10,
            found: 9,
        }
    );
    assert_eq!(dmc.replay(&[], &[], &[]).unwrap(), Vec::<f64>::new());
}
