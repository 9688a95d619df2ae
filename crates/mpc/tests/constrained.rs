//! Constrained DMC (clarabel QP): bounds hold where active, the law is the unconstrained
//! one where no constraint is active, and failures are typed.
#![allow(clippy::print_stderr)]

mod common;

use common::{
    FAST_MOVE_SUPPRESSION, max_abs_diff, model1, model2, model3, paper_config, setpoint_steps,
};
use nalgebra::{DMatrix, DVector};
use nomsens_mpc::{
    Bounds, Constraints, DmcConfig, Error, ExternalSignals, MimoDmc, Replay, SolverStatus,
    WeightConvention, simulate_closed_loop,
};

fn constrained_config(constraints: Constraints) -> DmcConfig {
    DmcConfig {
        constraints: Some(constraints),
        ..paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
    }
}

fn loose() -> Constraints {
    Constraints {
        input: Bounds::new(-100.0, 100.0),
        rate: Bounds::symmetric(50.0),
        output: Bounds::new(-100.0, 100.0),
        output_slack_weight: 1e4,
    }
}

fn tight() -> Constraints {
    Constraints {
        input: Bounds::new(-0.2, 0.55),
        rate: Bounds::symmetric(0.08),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    }
}

/// With bounds that never bind, the QP law equals the closed form to 1e-8 over 600 samples
/// (clarabel's default tolerances are 1e-8 on gap and feasibility).
#[test]
fn inactive_constraints_reproduce_the_unconstrained_law() {
    let setpoint = setpoint_steps(600, 100);
    let signals = ExternalSignals::setpoint_only(&setpoint);
    for plant in [model1(), model3()] {
        let free = MimoDmc::siso(
            paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear),
            &model1(),
        )
        .unwrap();
        let boxed = MimoDmc::siso(constrained_config(loose()), &model1()).unwrap();
        let a = simulate_closed_loop(&free, &plant, &signals).unwrap();
        let b = simulate_closed_loop(&boxed, &plant, &signals).unwrap();
        let err = max_abs_diff(&a.input, &b.input);
        assert!(err < 1e-8, "u differs by {err:e}");
    }
}

/// The test's own unconstrained plan: all M moves (q AᵀA + λI)⁻¹ q Aᵀ (r − f) from the
/// recorded history, and whether it satisfies every bound with a margin.
struct PlanCheck {
    full_gain: DMatrix<f64>,
}

impl PlanCheck {
    fn new(dmc: &MimoDmc) -> Self {
        let a = dmc.dynamic_matrix();
        let q = dmc.cv_weights_effective()[0];
        let m = a.ncols();
        let h = a.transpose() * a * q + DMatrix::identity(m, m) * dmc.move_weights_effective()[0];
        let full_gain = h.cholesky().unwrap().solve(&(a.transpose() * q));
        Self { full_gain }
    }

    /// The plan's moves and predicted outputs at step k, for the plain bias without preview.
    fn plan(&self, dmc: &MimoDmc, moves: &[f64], y: f64, r: f64) -> (DVector<f64>, DVector<f64>) {
        let s = dmc.step_coefficients(0, 0);
        let n = s.len();
        let step = |idx: usize| if idx == 0 { 0.0 } else { s[idx.min(n) - 1] };
        let p = dmc.config().prediction_horizon;
        let k = moves.len();
        let free = DVector::from_fn(p, |row, _| {
            let i = row + 1;
            y + (1..n.min(k + 1))
                .map(|lag| (step(lag + i) - step(lag)) * moves[k - lag])
                .sum::<f64>()
        });
        let error = DVector::from_element(p, r) - &free;
        let plan = &self.full_gain * error;
        let predicted = free + dmc.dynamic_matrix() * &plan;
        (plan, predicted)
    }
}

/// Active input and rate bounds hold at every step (to 1e-7, the solver's feasibility
/// tolerance with margin), they do bind, and wherever the test's own unconstrained plan
/// is strictly feasible the QP's move equals it to 1e-8.
#[test]
fn active_bounds_hold_and_the_law_is_unconstrained_elsewhere() {
    let setpoint = setpoint_steps(700, 100);
    let constraints = tight();
    let dmc = MimoDmc::siso(constrained_config(constraints), &model1()).unwrap();
    let run =
        simulate_closed_loop(&dmc, &model3(), &ExternalSignals::setpoint_only(&setpoint)).unwrap();
    let slack = 1e-7;
    let (mut n_input_active, mut n_rate_active) = (0, 0);
    for (u, du) in run.input.iter().zip(&run.input_move) {
        assert!(
            *u >= constraints.input.min - slack && *u <= constraints.input.max + slack,
            "u = {u}"
        );
        assert!(du.abs() <= constraints.rate.max + slack, "Δu = {du}");
        if (u - constraints.input.max).abs() < 1e-6 || (u - constraints.input.min).abs() < 1e-6 {
            n_input_active += 1;
        }
        if (du.abs() - constraints.rate.max).abs() < 1e-6 {
            n_rate_active += 1;
        }
    }
    assert!(
        n_input_active > 20 && n_rate_active > 5,
        "{n_input_active} {n_rate_active}"
    );

    let check = PlanCheck::new(&dmc);
    let margin = 1e-4;
    let mut n_free = 0;
    for k in 0..run.n_samples() {
        let moves = &run.input_move[..k];
        let (plan, _) = check.plan(&dmc, moves, run.output[k], setpoint[k]);
        let previous = if k == 0 { 0.0 } else { run.input[k - 1] };
        let mut u = previous;
        let feasible = plan.iter().all(|&du| {
            u += du;
            du.abs() < constraints.rate.max - margin
                && u < constraints.input.max - margin
                && u > constraints.input.min + margin
        });
        if feasible {
            n_free += 1;
            let err = (run.input_move[k] - plan[0]).abs();
            assert!(
                err < 1e-8,
                "step {k}: QP move differs from the unconstrained plan by {err:e}"
            );
        }
    }
    assert!(n_free > 300, "only {n_free} unconstrained steps");
}

/// Runs `dmc` with clarabel at every step on the plant y(k+1) = a·y(k) + b·u(k), and
/// returns the largest difference between its inputs and those the unconstrained closed
/// form makes from the same memory (its replay of the record).
fn forced_qp_against_the_closed_form(dmc: &MimoDmc, setpoint: &[f64], (a, b): (f64, f64)) -> f64 {
    let closed_form = MimoDmc::siso(
        paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear),
        &model1(),
    )
    .unwrap();
    let mut state = dmc.new_state().unwrap();
    let (mut y, mut outputs, mut inputs) = (0.0, Vec::new(), Vec::new());
    for k in 0..setpoint.len() {
        let u = dmc
            .step_solving_qp(&mut state, &[y], &setpoint[k..])
            .unwrap()[0];
        assert!(state.qp_iterations().unwrap() > 0);
        outputs.push(y);
        inputs.push(u);
        y = a * y + b * u;
    }
    let column = |v: &[f64]| DMatrix::from_column_slice(v.len(), 1, v);
    let replayed = closed_form
        .replay(&column(setpoint), &column(&outputs), &column(&inputs))
        .unwrap();
    replayed
        .iter()
        .zip(&inputs)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
}

/// The closed form, replayed on the record of a constrained controller whose bounds never
/// bind and which solves its QP with clarabel at every step, makes at every sample the move
/// that controller made (the replay's memory is the constrained controller's).
#[test]
fn inactive_bounds_give_the_closed_form_move() {
    let dmc = MimoDmc::siso(constrained_config(loose()), &model1()).unwrap();
    let worst = forced_qp_against_the_closed_form(&dmc, &setpoint_steps(300, 100), (0.8, 0.3));
    // clarabel's default tolerances are 1e-8; the measured agreement is about 2e-9.
    assert!(
        worst < 1e-8,
        "QP move differs from the closed form by {worst:e}"
    );
}

/// Soft output bounds: with a large slack weight the output stays under its upper bound
/// (a set-point above the bound is tracked only up to it, within 1e-3).
#[test]
fn soft_output_bound_caps_the_output() {
    let setpoint = vec![2.0; 400];
    let constraints = Constraints {
        input: Bounds::UNBOUNDED,
        rate: Bounds::UNBOUNDED,
        output: Bounds::new(-1.0, 1.5),
        output_slack_weight: 1e7,
    };
    let dmc = MimoDmc::siso(constrained_config(constraints), &model1()).unwrap();
    let run =
        simulate_closed_loop(&dmc, &model1(), &ExternalSignals::setpoint_only(&setpoint)).unwrap();
    let peak = run.output.iter().copied().fold(f64::MIN, f64::max);
    assert!(peak < 1.5 + 1e-3, "peak {peak}");
    assert!(
        (run.output[399] - 1.5).abs() < 1e-3,
        "final {}",
        run.output[399]
    );
}

/// u(−1) = 0 lies below the input box and the rate bound cannot reach it in one move: the
/// first QP is infeasible and the error names step 0 and the solver status.
#[test]
fn infeasible_qp_is_a_typed_error() {
    let constraints = Constraints {
        input: Bounds::new(1.0, 2.0),
        rate: Bounds::symmetric(0.1),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let dmc = MimoDmc::siso(constrained_config(constraints), &model1()).unwrap();
    let mut state = dmc.new_state().unwrap();
    match dmc.step(&mut state, &[0.0], &[1.0]) {
        Err(Error::QpFailed { step_idx, status }) => {
            assert_eq!(step_idx, 0);
            assert!(
                matches!(
                    status,
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                ),
                "{status:?}"
            );
        }
        other => panic!("expected QpFailed, got {other:?}"),
    }
}

/// A constrained loop whose unconstrained law is unstable (M2F) with bounds that never
/// bind grows until the divergence test fires, reporting the unconstrained spectral radius.
#[test]
fn diverging_constrained_loop_is_reported() {
    let setpoint = setpoint_steps(3000, 400);
    let constraints = Constraints {
        input: Bounds::UNBOUNDED,
        rate: Bounds::symmetric(1e12),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let dmc = MimoDmc::siso(constrained_config(constraints), &model1()).unwrap();
    match simulate_closed_loop(&dmc, &model2(), &ExternalSignals::setpoint_only(&setpoint)) {
        Err(Error::Diverged {
            unconstrained_spectral_radius,
            ..
        }) => assert!(unconstrained_spectral_radius > 1.0),
        Err(Error::QpFailed { step_idx, status }) => {
            panic!("solver failed at step {step_idx} ({status:?}) before divergence was detected")
        }
        other => panic!("expected Diverged, got {other:?}"),
    }
}

/// The QP itself (solved at every step, no shortcut) agrees with the closed form where its
/// bounds do not bind: to 1e-8 over 400 steps, clarabel's default gap and feasibility
/// tolerances (we measured 1.0e-9). The bounds are wide (the largest move here is about 2.5) because
/// an interior-point solution loses accuracy as a bound comes near: with a rate bound of 2 a
/// move of 1.986 was off by 2e-7.
#[test]
fn forced_qp_matches_the_closed_form_when_inactive() {
    let constraints = Constraints {
        input: Bounds::new(-20.0, 20.0),
        rate: Bounds::symmetric(10.0),
        output: Bounds::new(-10.0, 10.0),
        output_slack_weight: 1e4,
    };
    let dmc = MimoDmc::siso(constrained_config(constraints), &model1()).unwrap();
    // Model 3 after ZOH: y(k+1) = a y(k) + b u(k).
    let a = (-common::SAMPLE_TIME / 80.0).exp();
    let worst =
        forced_qp_against_the_closed_form(&dmc, &setpoint_steps(400, 100), (a, 4.0 * (1.0 - a)));
    eprintln!("forced QP vs closed form: {worst:.2e}");
    assert!(worst < 1e-8, "QP and closed form differ by {worst:e}");
}

/// A prediction horizon beyond the model horizon (P > N + 1, a fast model): the free
/// response past N holds the settled value (the slice of the step response it would read
/// starts past its end).
#[test]
fn prediction_horizon_beyond_the_model_horizon() {
    let model = nomsens_lti::DiscreteTf::new(vec![0.0, 0.5], vec![1.0, -0.5], 1.0).unwrap();
    let constraints = Constraints {
        input: Bounds::new(-0.5, 0.5),
        rate: Bounds::symmetric(0.2),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let config = DmcConfig {
        settling_tolerance: 1e-3,
        constraints: Some(constraints),
        ..paper_config(1.0, WeightConvention::Linear)
    };
    let dmc = MimoDmc::siso(config, &model).unwrap();
    assert!(dmc.model_horizon() + 1 < dmc.config().prediction_horizon);
    let mut state = dmc.new_state().unwrap();
    let mut y = 0.0;
    for _ in 0..40 {
        let u = dmc.step(&mut state, &[y], &[1.0]).unwrap()[0];
        assert!((-0.5 - 1e-9..=0.5 + 1e-9).contains(&u), "{u}");
        y = 0.5 * y + 0.5 * u;
    }
    // The box caps the input at 0.5, so the output settles at 0.5, not at the set-point.
    assert!((y - 0.5).abs() < 1e-6, "{y}");
}
