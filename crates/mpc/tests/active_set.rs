//! The constrained step's active-set certificate: where `MimoDmc::step` skips clarabel (the
//! last step's active set, shifted and corrected, satisfies the KKT conditions), its move
//! is the QP's minimiser. Checked against clarabel's solve of the same QP at every step
//! (`step_solving_qp` on a second controller fed the same measurements), over random
//! bounds on input, rate and output (soft, with the slack), weights and set-points.

mod common;

use common::{model1, model2, paper_config};
use nomsens_mpc::{Bounds, Constraints, DmcConfig, MimoDmc, WeightConvention};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Clarabel stops at gap and feasibility 1e-8 relative to the problem's scale, which on
/// these problems (cost weights up to 550·s² ≈ 5e3) leaves its moves up to a few 1e-5 of
/// the input range from the exact minimiser, and the two controllers' states then drift
/// apart by as much: the routes are compared to 1e-3 of the input range, far below what a
/// wrong active set or multiplier would give (the bound itself, or a move of the wrong
/// sign). The certified inputs' feasibility is checked to rounding.
const AGREEMENT: f64 = 1e-3;

fn config(move_suppression: f64, constraints: Constraints) -> DmcConfig {
    DmcConfig {
        constraints: Some(constraints),
        ..paper_config(move_suppression, WeightConvention::Linear)
    }
}

/// Runs the loop on `plant` = y(k+1) = a·y(k) + b·u(k) with `step`, and at each step a
/// second controller solves the same step with clarabel; returns the largest difference
/// of the moves, the largest bound violation of the inputs that skipped clarabel (those it
/// solved keep its tolerance), and the number of steps that needed clarabel (up to the first step clarabel does not solve).
fn compare(dmc: &MimoDmc, setpoint: &[f64], constraints: &Constraints) -> (f64, f64, usize) {
    let (a, b) = (0.8, 0.6);
    let mut certified = dmc.new_state().unwrap();
    let mut solved = dmc.new_state().unwrap();
    let (mut y, mut previous) = (0.0, 0.0);
    let (mut difference, mut violation, mut solves) = (0.0f64, 0.0f64, 0);
    for &r in setpoint {
        let u = dmc.step(&mut certified, &[y], &[r]).unwrap()[0];
        // Clarabel may stop at AlmostSolved (reduced tolerances) on a hard step, which the
        // controller reports as a failure; the comparison ends there.
        let Ok(&[u_qp]) = dmc.step_solving_qp(&mut solved, &[y], &[r]) else {
            break;
        };
        difference = difference.max((u - u_qp).abs());
        if certified.qp_iterations() == Some(0) {
            let du = u - previous;
            for excess in [
                u - constraints.input.max,
                constraints.input.min - u,
                du - constraints.rate.max,
                constraints.rate.min - du,
            ] {
                violation = violation.max(excess);
            }
        } else {
            solves += 1;
        }
        previous = u;
        y = a * y + b * u;
    }
    (difference, violation, solves)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(0xac7_5e7),
        ..ProptestConfig::default()
    })]

    #[test]
    fn certified_moves_are_the_qp_minimiser(
        log_lambda in 1.0f64..5.0,
        input_max in 0.2f64..1.5,
        input_span in 0.3f64..2.0,
        rate in 0.02f64..0.5,
        output_bound in prop::option::of(0.5f64..2.0),
        levels in prop::collection::vec(-2.5f64..2.5, 3..6),
        second_model in any::<bool>(),
    ) {
        let constraints = Constraints {
            input: Bounds::new(input_max - input_span, input_max),
            rate: Bounds::symmetric(rate),
            output: output_bound.map_or(Bounds::UNBOUNDED, |v| Bounds::new(-v, v)),
            output_slack_weight: 1e4,
        };
        let model = if second_model { model2() } else { model1() };
        let dmc = MimoDmc::siso(config(10f64.powf(log_lambda), constraints), &model).unwrap();
        let setpoint: Vec<f64> = levels.iter().flat_map(|&l| std::iter::repeat_n(l, 60)).collect();
        // The plant starts at u = 0, which the box must contain for the first QP to be
        // feasible.
        prop_assume!(constraints.input.min < 0.0);
        let (difference, violation, _) = compare(&dmc, &setpoint, &constraints);
        prop_assert!(difference <= AGREEMENT * input_span, "moves differ by {difference:e}");
        // Certified inputs satisfy the bounds to the certificate's 1e-10 (1 + |b|).
        prop_assert!(violation <= 1e-9, "bound violated by {violation:e}");
    }
}

/// On the bench's square wave (box and rate bounds binding on every transient), the
/// certificate replaces clarabel on all but a handful of the 2000 steps.
#[test]
fn certificate_replaces_most_solves() {
    let constraints = Constraints {
        input: Bounds::new(-0.2, 0.6),
        rate: Bounds::symmetric(0.1),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let dmc = MimoDmc::siso(config(100.0, constraints), &model1()).unwrap();
    let setpoint: Vec<f64> = (0..2000)
        .map(|k| if (k / 50) % 2 == 0 { 2.0 } else { 0.0 })
        .collect();
    let (difference, violation, solves) = compare(&dmc, &setpoint, &constraints);
    assert!(difference <= AGREEMENT * 0.8, "{difference:e}");
    assert!(violation <= 1e-9, "{violation:e}");
    assert!(solves <= 20, "{solves} clarabel solves");
}
