//! The constrained multivariable DMC (bounds per MV on the inputs and their moves): where
//! `MimoDmc::step` skips clarabel (the unconstrained plan is feasible, or the last step's
//! active set, shifted and corrected, satisfies the KKT conditions) its moves are the QP's
//! minimiser, checked against clarabel's solve of the same QP at every step
//! (`step_solving_qp` on a second controller fed the same measurements) over random 2 × 2
//! and 3 × 2 models with dead times, weights, bounds and set-points; bounds that never bind
//! give the unconstrained closed form; an infeasible QP and bad bounds are typed errors.

mod common;

use common::wood_berry;
use nalgebra::DMatrix;
use nomsens_lti::{DiscreteTf, DiscreteTfm};
use nomsens_mpc::{
    Bounds, Error, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon,
    SolverStatus, WeightConvention, simulate_mimo_closed_loop,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Clarabel stops at gap and feasibility 1e-8 relative to the problem's scale, which leaves
/// its moves up to about 1e-5 of the input range from the exact minimiser, and the two
/// controllers' states then drift apart by as much: the routes are compared to 1e-3 of the
/// input range, far below what a wrong active set or multiplier would give (the bound
/// itself, or a move of the wrong sign). The certified inputs' feasibility is checked to
/// 1e-9 (the certificate accepts 1e-10·(1 + |b|)).
const AGREEMENT: f64 = 1e-3;
const FEASIBILITY: f64 = 1e-9;

/// b·z^(−1−d)/(1 − a·z⁻¹), DC gain `gain`.
#[derive(Debug, Clone)]
struct Element {
    pole: f64,
    gain: f64,
    delay: usize,
}

prop_compose! {
    fn element()(
        pole in 0.5f64..0.9,
        gain in prop_oneof![-2.0f64..-0.5, 0.5f64..2.0],
        delay in 0usize..=3,
    ) -> Element {
        Element { pole, gain, delay }
    }
}

fn model(elements: &[Element], n_outputs: usize) -> DiscreteTfm {
    let rows = (0..n_outputs)
        .map(|i| {
            (0..2)
                .map(|j| {
                    let e = &elements[i * 2 + j];
                    DiscreteTf::new(vec![0.0, e.gain * (1.0 - e.pole)], vec![1.0, -e.pole], 1.0)
                        .unwrap()
                        .with_delay(e.delay)
                })
                .collect()
        })
        .collect();
    DiscreteTfm::new(rows).unwrap()
}

fn config(
    n_outputs: usize,
    move_suppressions: Vec<f64>,
    constraints: Option<MimoConstraints>,
) -> MimoDmcConfig {
    MimoDmcConfig {
        prediction_horizon: 25,
        control_horizon: 4,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-4,
        cv_weights: vec![1.0; n_outputs],
        move_suppressions,
        weight_convention: WeightConvention::Linear,
        estimator: MimoEstimator::Bias,
        preview: false,
        constraints,
    }
}

/// What a comparison run found.
#[derive(Debug, Default)]
struct Comparison {
    /// The largest difference of the two routes' inputs.
    difference: f64,
    /// The largest bound violation of the inputs that skipped clarabel.
    violation: f64,
    /// The largest bound violation of the inputs clarabel gave (its own tolerance).
    solved_violation: f64,
    /// Steps where the certified route needed clarabel.
    solves: usize,
    /// Steps with an input at one of its bounds (to 1e-9), that is, where a bound binds.
    binding: usize,
    /// Steps compared.
    steps: usize,
}

/// The largest excess of `u` over its bounds and of `u − previous` over the rate bounds.
fn excess(constraints: &MimoConstraints, u: &[f64], previous: &[f64]) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    for j in 0..u.len() {
        let du = u[j] - previous[j];
        let (input, rate) = (constraints.input[j], constraints.rate[j]);
        for e in [
            u[j] - input.max,
            input.min - u[j],
            du - rate.max,
            rate.min - du,
        ] {
            worst = worst.max(e);
        }
    }
    worst
}

/// Runs the loop on the model's own realisation with `step`, and at each step a second
/// controller solves the same step with clarabel (up to the first step clarabel does not
/// solve: it may stop at AlmostSolved on a hard step, which the controller reports as a
/// failure).
fn compare(dmc: &MimoDmc, setpoint: &DMatrix<f64>) -> Comparison {
    let plant = dmc.model().to_ss().unwrap();
    let constraints = dmc.config().constraints.clone().unwrap();
    let nu = dmc.n_inputs();
    let mut certified = dmc.new_state().unwrap();
    let mut solved = dmc.new_state().unwrap();
    let mut x = nalgebra::DVector::zeros(plant.n_states());
    let (mut previous, mut previous_qp) = (vec![0.0; nu], vec![0.0; nu]);
    let mut found = Comparison::default();
    for k in 0..setpoint.nrows() {
        let y: Vec<f64> = (plant.c() * &x).iter().copied().collect();
        let r: Vec<f64> = setpoint.row(k).iter().copied().collect();
        let u = dmc.step(&mut certified, &y, &r).unwrap().to_vec();
        let Ok(u_qp) = dmc.step_solving_qp(&mut solved, &y, &r) else {
            break;
        };
        found.steps += 1;
        for j in 0..nu {
            found.difference = found.difference.max((u[j] - u_qp[j]).abs());
        }
        found.solved_violation =
            found
                .solved_violation
                .max(excess(&constraints, u_qp, &previous_qp));
        previous_qp.copy_from_slice(u_qp);
        let violation = excess(&constraints, &u, &previous);
        if certified.qp_iterations() == Some(0) {
            found.violation = found.violation.max(violation);
        } else {
            found.solves += 1;
        }
        if violation > -FEASIBILITY {
            found.binding += 1;
        }
        previous.copy_from_slice(&u);
        x = plant.a() * &x + plant.b() * nalgebra::DVector::from_column_slice(&u);
    }
    found
}

/// Set-point levels held `hold` samples each, one column per output.
fn levels_to_setpoint(levels: &[Vec<f64>], hold: usize) -> DMatrix<f64> {
    let ny = levels[0].len();
    DMatrix::from_fn(levels.len() * hold, ny, |k, i| levels[k / hold][i])
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(0x313_c0de),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn certified_moves_are_the_qp_minimiser(
        three_outputs in any::<bool>(),
        elements in prop::collection::vec(element(), 6),
        log_lambda in prop::collection::vec(-1.0f64..1.0, 2),
        // The plant starts at u = 0, which the box contains so that the first QP is
        // feasible.
        input_min in prop::collection::vec(-1.5f64..-0.05, 2),
        input_max in prop::collection::vec(0.05f64..1.5, 2),
        rate in prop::collection::vec(0.02f64..0.5, 2),
        levels in prop::collection::vec(prop::collection::vec(-2.0f64..2.0, 3), 3..5),
    ) {
        let ny = if three_outputs { 3 } else { 2 };
        let model = model(&elements, ny);
        let constraints = MimoConstraints {
            input: (0..2).map(|j| Bounds::new(input_min[j], input_max[j])).collect(),
            rate: rate.iter().map(|&r| Bounds::symmetric(r)).collect(),
            output: vec![Bounds::UNBOUNDED; ny],
            output_slack_weight: 1.0,
        };
        let lambda = log_lambda.iter().map(|l| 10f64.powf(*l)).collect();
        let dmc = MimoDmc::new(config(ny, lambda, Some(constraints)), &model).unwrap();
        let levels: Vec<Vec<f64>> = levels.iter().map(|l| l[..ny].to_vec()).collect();
        let found = compare(&dmc, &levels_to_setpoint(&levels, 40));
        let span = (0..2).map(|j| input_max[j] - input_min[j]).fold(f64::INFINITY, f64::min);
        prop_assert!(found.steps > 0);
        prop_assert!(found.difference <= AGREEMENT * span, "{found:?}");
        prop_assert!(found.violation <= FEASIBILITY, "{found:?}");
        // Clarabel's own inputs keep its 1e-8 feasibility tolerance.
        prop_assert!(found.solved_violation <= 1e-6, "{found:?}");
    }
}

fn wood_berry_config(constraints: Option<MimoConstraints>) -> MimoDmcConfig {
    MimoDmcConfig {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-3,
        cv_weights: vec![1.0, 1.0],
        move_suppressions: vec![0.5, 0.5],
        weight_convention: WeightConvention::Linear,
        estimator: MimoEstimator::Bias,
        preview: false,
        constraints,
    }
}

/// On a square wave of the first set-point (box and rate bounds binding on every
/// transient), the certificate replaces clarabel on all but a few of the 1000 steps, and
/// its inputs are clarabel's.
#[test]
fn certificate_replaces_most_solves() {
    let constraints = MimoConstraints {
        input: vec![Bounds::new(-0.15, 0.15), Bounds::new(-0.1, 0.12)],
        rate: vec![Bounds::symmetric(0.02), Bounds::symmetric(0.03)],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1.0,
    };
    let dmc = MimoDmc::new(wood_berry_config(Some(constraints)), &wood_berry()).unwrap();
    let setpoint = DMatrix::from_fn(1000, 2, |k, c| {
        if c == 0 && (k / 100) % 2 == 0 {
            1.0
        } else {
            0.0
        }
    });
    let found = compare(&dmc, &setpoint);
    assert_eq!(found.steps, 1000, "{found:?}");
    assert!(found.difference <= AGREEMENT * 0.22, "{found:?}");
    assert!(found.violation <= FEASIBILITY, "{found:?}");
    assert!(found.binding >= 300, "bounds bind too rarely: {found:?}");
    assert!(found.solves <= 20, "{found:?}");
}

/// Bounds that never bind (and bounds that are all infinite) leave the law the
/// unconstrained closed form: the same inputs to rounding, with the plain and the filtered
/// bias (under an output disturbance, which the two follow differently).
#[test]
fn inactive_bounds_give_the_unconstrained_law() {
    for estimator in [
        MimoEstimator::Bias,
        MimoEstimator::FilteredBias {
            gains: vec![0.4, 0.7],
        },
    ] {
        check_inactive_bounds(estimator);
    }
}

fn check_inactive_bounds(estimator: MimoEstimator) {
    let config = |constraints| MimoDmcConfig {
        estimator: estimator.clone(),
        ..wood_berry_config(constraints)
    };
    let disturbance = DMatrix::from_fn(300, 2, |k, c| if c == 1 && k >= 200 { 0.2 } else { 0.0 });
    let model = wood_berry();
    let setpoint = DMatrix::from_fn(300, 2, |k, c| match c {
        0 => f64::from(k >= 5),
        _ => -0.5 * f64::from(k >= 120),
    });
    let plant = model.to_ss().unwrap();
    let unconstrained = MimoDmc::new(config(None), &model).unwrap();
    let reference =
        simulate_mimo_closed_loop(&unconstrained, &plant, &setpoint, Some(&disturbance)).unwrap();
    let loose = MimoConstraints {
        input: vec![Bounds::symmetric(100.0); 2],
        rate: vec![Bounds::symmetric(10.0); 2],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1.0,
    };
    let unbounded = MimoConstraints {
        input: vec![Bounds::UNBOUNDED; 2],
        rate: vec![Bounds::new(f64::NEG_INFINITY, 10.0), Bounds::UNBOUNDED],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1.0,
    };
    // No finite bound at all: a QP without rows.
    let none = MimoConstraints {
        input: vec![Bounds::UNBOUNDED; 2],
        rate: vec![Bounds::UNBOUNDED; 2],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1.0,
    };
    let scale = reference.input.amax();
    for constraints in [loose, unbounded, none] {
        let dmc = MimoDmc::new(config(Some(constraints)), &model).unwrap();
        assert!(dmc.is_constrained());
        let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, Some(&disturbance)).unwrap();
        let error = (&run.input - &reference.input).amax();
        assert!(error <= 1e-12 * scale, "{error:e}");
    }
}

/// The held inputs outside the box by more than one move can reach: clarabel's
/// infeasibility as a typed error, not a panic.
#[test]
fn infeasible_qp_is_a_typed_error() {
    let constraints = MimoConstraints {
        input: vec![Bounds::new(1.0, 2.0), Bounds::symmetric(1.0)],
        rate: vec![Bounds::symmetric(0.1), Bounds::symmetric(0.1)],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1.0,
    };
    let dmc = MimoDmc::new(wood_berry_config(Some(constraints)), &wood_berry()).unwrap();
    let mut state = dmc.new_state().unwrap();
    assert!(matches!(
        dmc.step(&mut state, &[0.0, 0.0], &[1.0, 0.0]),
        Err(Error::QpFailed {
            step_idx: 0,
            status: SolverStatus::PrimalInfeasible
        })
    ));
}

#[test]
fn bad_bounds_are_typed_errors() {
    let model = wood_berry();
    let check = |constraints: MimoConstraints, expected: &dyn Fn(&Error) -> bool| match MimoDmc::new(
        wood_berry_config(Some(constraints)),
        &model,
    ) {
        Err(e) => assert!(expected(&e), "unexpected error {e:?}"),
        Ok(_) => panic!("accepted bad bounds"),
    };
    let good = || MimoConstraints {
        input: vec![Bounds::symmetric(1.0); 2],
        rate: vec![Bounds::symmetric(0.1); 2],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1.0,
    };
    check(
        MimoConstraints {
            input: vec![Bounds::symmetric(1.0)],
            ..good()
        },
        &|e| {
            matches!(
                e,
                Error::ShapeMismatch {
                    field: "constraints.input",
                    expected: (2, 1),
                    found: (1, 1)
                }
            )
        },
    );
    for bad in [
        Bounds::new(1.0, -1.0),
        Bounds::new(f64::NAN, 1.0),
        Bounds::new(f64::INFINITY, f64::INFINITY),
    ] {
        check(
            MimoConstraints {
                rate: vec![Bounds::symmetric(0.1), bad],
                ..good()
            },
            &|e| {
                matches!(
                    e,
                    Error::InvalidChannelBounds {
                        field: "constraints.rate",
                        index: 1,
                        ..
                    }
                )
            },
        );
    }
    // A state of the unconstrained controller is foreign to the constrained one.
    let constrained = MimoDmc::new(wood_berry_config(Some(good())), &model).unwrap();
    let plain = MimoDmc::new(wood_berry_config(None), &model).unwrap();
    let mut state = plain.new_state().unwrap();
    assert!(matches!(
        constrained.step(&mut state, &[0.0, 0.0], &[0.0, 0.0]),
        Err(Error::ForeignState { .. })
    ));
}
