//! The multivariable DMC on the Shell heavy-oil fractionator (top 3 × 3 of the Shell
//! Control Problem, sampled every 4 min, P = 30, M = 5, N = 120), unconstrained and with
//! the bounds |u| ≤ 0.5 and |Δu| ≤ 0.05 binding on 146 of the 300 steps, against the
//! independent Python reference `benches/mimo_dmc_step_reference.py` (numpy law from the
//! continuous step responses, the plant by the modified z-transform, the constrained QP
//! solved by clarabel at 1e-12 tolerances), stored in `data/shell_dmc_reference.json`.

use nalgebra::DMatrix;
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use nomsens_mpc::{
    Bounds, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
    simulate_mimo_closed_loop,
};
use serde::Deserialize;

#[derive(Deserialize)]
struct Run {
    u: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Reference {
    sample_time: f64,
    prediction_horizon: usize,
    control_horizon: usize,
    model_horizon: usize,
    model: Vec<Vec<(f64, f64, f64)>>,
    cv_weights: Vec<f64>,
    move_suppressions: Vec<f64>,
    u_max: f64,
    du_max: f64,
    setpoint: Vec<Vec<f64>>,
    unconstrained: Run,
    constrained: Run,
}

fn reference() -> Reference {
    serde_json::from_str(include_str!("data/shell_dmc_reference.json")).unwrap()
}

fn model(reference: &Reference) -> DiscreteTfm {
    let rows = reference
        .model
        .iter()
        .map(|row| {
            row.iter()
                .map(|&(k, tau, dead)| {
                    ContinuousTf::new(vec![k], vec![tau, 1.0])
                        .unwrap()
                        .with_dead_time(dead)
                        .unwrap()
                })
                .collect()
        })
        .collect();
    ContinuousTfm::new(rows)
        .unwrap()
        .zoh(reference.sample_time)
        .unwrap()
}

fn controller(reference: &Reference, constrained: bool) -> MimoDmc {
    let constraints = constrained.then(|| MimoConstraints {
        input: vec![Bounds::symmetric(reference.u_max); 3],
        rate: vec![Bounds::symmetric(reference.du_max); 3],
        output: vec![Bounds::UNBOUNDED; 3],
        output_slack_weight: 1.0,
    });
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: reference.prediction_horizon,
            control_horizon: reference.control_horizon,
            model_horizon: ModelHorizon::Fixed(reference.model_horizon),
            settling_tolerance: 1e-3,
            cv_weights: reference.cv_weights.clone(),
            move_suppressions: reference.move_suppressions.clone(),
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints,
        },
        &model(reference),
    )
    .unwrap()
}

fn to_matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

/// (max |u − u_ref|, max |y − y_ref|) of the closed loop on the model's own realisation.
fn run(reference: &Reference, constrained: bool) -> (f64, f64) {
    let dmc = controller(reference, constrained);
    let plant = dmc.model().to_ss().unwrap();
    let setpoint = to_matrix(&reference.setpoint);
    let record = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, None).unwrap();
    let expected = if constrained {
        &reference.constrained
    } else {
        &reference.unconstrained
    };
    (
        (&record.input - to_matrix(&expected.u)).amax(),
        (&record.output - to_matrix(&expected.y)).amax(),
    )
}

/// The closed form against numpy's: the same law and plant to rounding (9e-14 on u and
/// 6e-14 on y seen, inputs and outputs of order one), checked at 1e-11.
#[test]
fn unconstrained_matches_the_python_reference() {
    let (u_error, y_error) = run(&reference(), false);
    assert!(
        u_error <= 1e-11 && y_error <= 1e-11,
        "{u_error:e}, {y_error:e}"
    );
}

/// The constrained loop against the tight clarabel solve: the certificate's steps are exact
/// to rounding and the few clarabel solves in Rust stop at its default 1e-8 tolerances
/// (8e-10 on u and 1.3e-9 on y seen; the Python solvers at their own tolerances differ
/// from the reference by 5e-6 to 2e-5), checked at 1e-7 and 1e-6; a wrong Hessian, bound
/// row or sign moves the inputs by 1e-2 or more.
#[test]
fn constrained_matches_the_python_reference() {
    let reference = reference();
    let (u_error, y_error) = run(&reference, true);
    assert!(
        u_error <= 1e-7 && y_error <= 1e-6,
        "{u_error:e}, {y_error:e}"
    );
    // The bounds bind: some input sits at ±u_max.
    let at_bound = reference
        .constrained
        .u
        .iter()
        .flatten()
        .filter(|u| (u.abs() - reference.u_max).abs() < 1e-7)
        .count();
    assert!(at_bound > 50, "{at_bound}");
}
