//! Controller replay (the `Replay` trait), for every controller: on a loop the
//! controller made, the replay reproduces the recorded inputs bit for bit (the SISO and
//! the 2 × 2 DMC in every variant, constrained included; the offset-free LQ MPC with its
//! clipping active; a given linear controller); on data made with other weights it does
//! not; its memory is fed with the recorded inputs (checked against the laws written
//! out from the controllers' public matrices); bad signals are typed errors.

mod common;

use common::{FAST_MOVE_SUPPRESSION, model1, model3, paper_config, setpoint_steps};
use nalgebra::{DMatrix, DVector};
use nomsens_lti::DiscreteSs;
use nomsens_mpc::{
    Bounds, ClosedLoopRecord, Constraints, DmcConfig, Error, Estimator, ExternalSignals,
    LinearController, LqMpc, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon,
    Replay, WeightConvention, gaussian_noise, simulate_closed_loop, simulate_mimo_closed_loop,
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
fn record(dmc: &MimoDmc) -> ClosedLoopRecord {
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

/// One column of `n` samples.
fn column(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_column_slice(values.len(), 1, values)
}

/// The SISO replay of a record.
fn replay(dmc: &MimoDmc, setpoint: &[f64], output: &[f64], input: &[f64]) -> Vec<f64> {
    dmc.replay(&column(setpoint), &column(output), &column(input))
        .unwrap()
        .as_slice()
        .to_vec()
}

/// The replay performs, at every sample, the very operations the simulation performed on
/// the very same state (the overwrite with the recorded u(k) leaves a state whose input is
/// already u(k) untouched), so it reproduces u bit for bit; 1e-12 relative is the stated
/// requirement, checked here, with equality checked too.
#[test]
fn replay_reproduces_the_controllers_own_inputs() {
    for (name, config) in variants() {
        let dmc = MimoDmc::siso(config.clone(), &model1()).unwrap();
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
        let replayed = replay(&dmc, &run.setpoint, &run.output, &run.input);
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
        let configured = MimoDmc::siso(config.clone(), &model1()).unwrap();
        let other = MimoDmc::siso(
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
        let replayed = replay(&configured, &run.setpoint, &run.output, &run.input);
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
    let dmc = MimoDmc::siso(config(Estimator::Bias, false, false), &model1()).unwrap();
    let n = 300;
    let setpoint = setpoint_steps(n, 60);
    let output = gaussian_noise(n, 1.0, 3).unwrap();
    let input = gaussian_noise(n, 1.0, 4).unwrap();
    let replayed = replay(&dmc, &setpoint, &output, &input);
    let gain_sum: f64 = dmc.gain().iter().sum();
    let past_move_gain: Vec<f64> = (1..dmc.model_horizon())
        .map(|lag| dmc.past_move_gain(0, 0, lag))
        .collect();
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
    let dmc = MimoDmc::siso(config(Estimator::Bias, false, false), &model1()).unwrap();
    let good = DMatrix::zeros(10, 1);
    let mut nan = good.clone();
    nan[(4, 0)] = f64::NAN;
    let check = |r: &DMatrix<f64>, y: &DMatrix<f64>, u: &DMatrix<f64>, expected: Error| {
        assert_eq!(dmc.replay(r, y, u).unwrap_err(), expected);
    };
    check(
        &good,
        &DMatrix::zeros(9, 1),
        &good,
        Error::ShapeMismatch {
            field: "output",
            expected: (10, 1),
            found: (9, 1),
        },
    );
    check(
        &good,
        &good,
        &DMatrix::zeros(10, 2),
        Error::ShapeMismatch {
            field: "input",
            expected: (10, 1),
            found: (10, 2),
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
    let empty = DMatrix::zeros(0, 1);
    assert_eq!(dmc.replay(&empty, &empty, &empty).unwrap().shape(), (0, 1));
}

/// The Wood–Berry column, the 2 × 2 DMC in a variant.
fn wood_berry_dmc(
    estimator: MimoEstimator,
    preview: bool,
    constrained: bool,
) -> (MimoDmc, DiscreteSs) {
    let model = common::wood_berry();
    let constraints = constrained.then(|| MimoConstraints {
        input: vec![Bounds::symmetric(0.15), Bounds::new(-0.12, 0.1)],
        rate: vec![Bounds::symmetric(0.02); 2],
        output: vec![Bounds::new(-0.5, 1.05), Bounds::UNBOUNDED],
        output_slack_weight: 1e2,
    });
    let dmc = MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-3,
            cv_weights: vec![1.0, 1.0],
            move_suppressions: vec![0.5, 0.5],
            weight_convention: WeightConvention::Linear,
            estimator,
            preview,
            constraints,
        },
        &model,
    )
    .unwrap();
    (dmc, model.to_ss().unwrap())
}

/// The 2 × 2 DMC replays its own closed loop (a set-point step on each CV, an output
/// disturbance) bit for bit, in every variant; the constrained ones with bounds that bind.
#[test]
fn replay_reproduces_the_multivariable_dmcs_own_inputs() {
    let n = 400;
    let setpoint = DMatrix::from_fn(n, 2, |k, c| match c {
        0 => f64::from(k >= 30) - 0.5 * f64::from(k >= 250),
        _ => 0.5 * f64::from(k >= 120),
    });
    let noise = gaussian_noise(2 * n, 0.01, 11).unwrap();
    let disturbance = DMatrix::from_fn(n, 2, |k, c| noise[2 * k + c] + 0.2 * f64::from(k >= 320));
    for estimator in [
        MimoEstimator::Bias,
        MimoEstimator::FilteredBias {
            gains: vec![0.3, 0.6],
        },
    ] {
        for preview in [false, true] {
            for constrained in [false, true] {
                let name = format!("{estimator:?}, preview {preview}, constrained {constrained}");
                let (dmc, plant) = wood_berry_dmc(estimator.clone(), preview, constrained);
                let run =
                    simulate_mimo_closed_loop(&dmc, &plant, &setpoint, Some(&disturbance)).unwrap();
                if constrained {
                    let at_bound = run.input.iter().filter(|u| (u.abs() - 0.15).abs() < 1e-9);
                    assert!(at_bound.count() > 10, "{name}: the input bounds bind");
                }
                let replayed = dmc.replay(&setpoint, &run.output, &run.input).unwrap();
                assert_eq!(replayed, run.input, "{name}: bit for bit");
            }
        }
    }
}

/// The 2 × 2 offset-free LQ MPC of the tests' common data, its limits clipping.
fn lq_mpc() -> LqMpc {
    LqMpc::new(common::lq_config()).unwrap()
}

/// Runs `plant` (deviation variables, x(k+1) = A·x + B·(u − u_offset), y = C·x + y_offset
/// + noise) under the LQ MPC through `step` and `update`: (r, y, u), absolute.
fn lq_record(
    mpc: &LqMpc,
    plant: &DiscreteSs,
    n: usize,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let lin = mpc.linear_controller();
    let (u_off, y_off) = (lin.u_offset().to_vec(), lin.y_offset().to_vec());
    let noise = gaussian_noise(2 * n, 0.05, 5).unwrap();
    let setpoint = DMatrix::from_fn(n, 2, |k, c| {
        y_off[c]
            + if c == 0 {
                60.0 * f64::from(k >= 20)
            } else {
                -50.0 * f64::from(k >= 90)
            }
    });
    let (mut output, mut input) = (DMatrix::zeros(n, 2), DMatrix::zeros(n, 2));
    let mut state = mpc.new_state();
    let mut x = DVector::zeros(plant.n_states());
    let mut u = [0.0; 2];
    for k in 0..n {
        let y_dev = plant.c() * &x;
        let y = [
            y_dev[0] + y_off[0] + noise[2 * k],
            y_dev[1] + y_off[1] + noise[2 * k + 1],
        ];
        let r = [setpoint[(k, 0)], setpoint[(k, 1)]];
        mpc.step(&state, &r, &mut u).unwrap();
        mpc.update(&mut state, &u, &y).unwrap();
        for j in 0..2 {
            output[(k, j)] = y[j];
            input[(k, j)] = u[j];
        }
        let u_dev = DVector::from_fn(2, |j, _| u[j] - u_off[j]);
        x = plant.a() * &x + plant.b() * u_dev;
    }
    (setpoint, output, input)
}

/// The LQ MPC replays its own closed loop bit for bit, its limits clipping the input.
#[test]
fn replay_reproduces_the_lq_mpcs_own_inputs() {
    let mpc = lq_mpc();
    let (setpoint, output, input) = lq_record(&mpc, mpc.model(), 200);
    let clipped = input.iter().filter(|&&u| u == 0.0 || u == 100.0).count();
    assert!(clipped > 5, "the limits clip ({clipped} samples)");
    assert_eq!(mpc.replay(&setpoint, &output, &input).unwrap(), input);
}

/// The LQ MPC's memory is its predictor fed with the recorded inputs: û(k) is the clipped
/// c·x̂a(k) + d_r·(r(k) − y_offset) + u_offset, x̂a(k+1) = (Aa − K·Ca)·x̂a(k) +
/// Ba·(u(k) − u_offset) + K·(y(k) − y_offset) with the recorded u, written out here from
/// the innovations filter's matrices (A = Aa − K·Ca, B = [Ba, K]) and the law's c and d_r,
/// on inputs no controller made (1e-12 of the inputs' size).
#[test]
fn replay_memory_of_the_lq_mpc_holds_the_recorded_inputs() {
    let mpc = lq_mpc();
    let n = 150;
    let (setpoint, output, _) = lq_record(&mpc, mpc.model(), n);
    let noise = gaussian_noise(2 * n, 10.0, 9).unwrap();
    let input = DMatrix::from_fn(n, 2, |k, j| 50.0 + noise[2 * k + j]);
    let replayed = mpc.replay(&setpoint, &output, &input).unwrap();
    let filter = mpc.innovation_filter().unwrap();
    let law = mpc.linear_controller();
    let (u_off, y_off) = (law.u_offset(), law.y_offset());
    let mut x = DVector::zeros(filter.n_states());
    for k in 0..n {
        let r = DVector::from_fn(2, |i, _| setpoint[(k, i)] - y_off[i]);
        let expected = law.c() * &x + law.d_r() * r;
        for j in 0..2 {
            let u = (expected[j] + u_off[j]).clamp(0.0, 100.0);
            assert!(
                (replayed[(k, j)] - u).abs() < 1e-12 * 100.0,
                "sample {k}, MV {j}"
            );
        }
        let drive = DVector::from_fn(4, |i, _| {
            if i < 2 {
                input[(k, i)] - u_off[i]
            } else {
                output[(k, i - 2)] - y_off[i - 2]
            }
        });
        x = filter.a() * &x + filter.b() * drive;
    }
}

/// A given linear controller (the LQ MPC's unclipped law, as one would be given) replays
/// its own closed loop, run through `LinearController::step` and `update`, bit for bit;
/// and since its states follow r and y only, its replay of any record is its run on the
/// record's r and y (the inputs do not enter).
#[test]
fn replay_of_a_linear_controller_is_its_run_on_r_and_y() {
    let mpc = lq_mpc();
    let law: &LinearController = mpc.linear_controller();
    let plant = mpc.model();
    let n = 200;
    let (setpoint, _, _) = lq_record(&mpc, plant, n);
    let (mut output, mut input) = (DMatrix::zeros(n, 2), DMatrix::zeros(n, 2));
    let mut state = law.new_state();
    let mut x = DVector::zeros(plant.n_states());
    let mut u = [0.0; 2];
    for k in 0..n {
        let y_dev = plant.c() * &x;
        let y = [y_dev[0] + 20.0, y_dev[1] + 20.0 + 0.3 * f64::from(k >= 150)];
        let r = [setpoint[(k, 0)], setpoint[(k, 1)]];
        law.step(&state, &r, &y, &mut u).unwrap();
        law.update(&mut state, &r, &y).unwrap();
        for j in 0..2 {
            output[(k, j)] = y[j];
            input[(k, j)] = u[j];
        }
        x = plant.a() * &x + plant.b() * DVector::from_fn(2, |j, _| u[j] - 50.0);
    }
    assert_eq!(law.replay(&setpoint, &output, &input).unwrap(), input);
    let other_inputs = input.map(|u| 2.0 * u + 1.0);
    assert_eq!(
        law.replay(&setpoint, &output, &other_inputs).unwrap(),
        input
    );
}
