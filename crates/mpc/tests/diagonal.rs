//! A DMC on a diagonal 2 × 2 model (no interaction, a weight and a move suppression per
//! channel) is two SISO DMCs: the stacked QP separates channel by channel, so every
//! variant of the law (plain or filtered bias, with or without preview, input and rate
//! bounds) must give, on a diagonal plant, the inputs the 1 × 1 DMCs give on their own
//! channels. An independent check of the multivariable preview, estimator and constraint
//! indexing against the 1 × 1 case (itself checked against the SISO DMC's records and
//! numpy). And the 2 × 2 previewing law's two realisations: the truncated one runs the law
//! to rounding.
//!
//! # Tolerance
//! The two compute the same moves in a different order of operations (sums over both
//! channels, one of whose terms is exactly zero), and the constrained steps are their QP's
//! exact minimisers (certified or polished): 1e-12 of the largest input over 600 samples.
//! The truncated realisation against the simulation: 1e-10 (signals of order one,
//! about 10⁶ ε over the run).

mod common;

use common::setpoint_steps;
use nalgebra::{DMatrix, DVector};
use nomsens_lti::{ContinuousTf, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{
    Bounds, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
    simulate_mimo_closed_loop,
};

const N_SAMPLES: usize = 600;

fn lag(gain: f64, time_constant: f64, dead_time: f64) -> DiscreteTf {
    ContinuousTf::new(vec![gain], vec![time_constant, 1.0])
        .unwrap()
        .with_dead_time(dead_time)
        .unwrap()
        .zoh(1.0)
        .unwrap()
}

fn zero() -> DiscreteTf {
    DiscreteTf::new(vec![0.0], vec![1.0], 1.0).unwrap()
}

fn diagonal(a: DiscreteTf, b: DiscreteTf) -> DiscreteTfm {
    DiscreteTfm::new(vec![vec![a, zero()], vec![zero(), b]]).unwrap()
}

/// The 2 × 2 configuration and the 1 × 1 one of `channel`.
fn configs(
    estimator: &[f64],
    preview: bool,
    constrained: bool,
) -> (MimoDmcConfig, [MimoDmcConfig; 2]) {
    let input = [Bounds::new(-0.3, 0.8), Bounds::symmetric(0.6)];
    let rate = [Bounds::symmetric(0.1), Bounds::symmetric(0.05)];
    let general = MimoDmcConfig {
        prediction_horizon: 25,
        control_horizon: 4,
        model_horizon: ModelHorizon::Fixed(150),
        settling_tolerance: 1e-3,
        cv_weights: vec![1.0, 3.0],
        move_suppressions: vec![0.5, 2.0],
        weight_convention: WeightConvention::Linear,
        estimator: if estimator.is_empty() {
            MimoEstimator::Bias
        } else {
            MimoEstimator::FilteredBias {
                gains: estimator.to_vec(),
            }
        },
        preview,
        constraints: constrained
            .then(|| MimoConstraints::inputs_only(input.to_vec(), rate.to_vec(), 2)),
    };
    let single = |j: usize| MimoDmcConfig {
        cv_weights: vec![general.cv_weights[j]],
        move_suppressions: vec![general.move_suppressions[j]],
        estimator: match &general.estimator {
            MimoEstimator::Bias => MimoEstimator::Bias,
            MimoEstimator::FilteredBias { gains } => MimoEstimator::FilteredBias {
                gains: vec![gains[j]],
            },
        },
        constraints: constrained
            .then(|| MimoConstraints::inputs_only(vec![input[j]], vec![rate[j]], 1)),
        ..general.clone()
    };
    let singles = [single(0), single(1)];
    (general, singles)
}

#[test]
fn a_diagonal_dmc_is_two_siso_dmcs() {
    let (g1, g2) = (lag(2.0, 8.0, 1.0), lag(-1.5, 12.0, 3.0));
    let (p1, p2) = (lag(2.6, 10.0, 2.0), lag(-1.2, 9.0, 3.0));
    let model = diagonal(g1.clone(), g2.clone());
    let plant = diagonal(p1.clone(), p2.clone()).to_ss().unwrap();
    let r1 = setpoint_steps(N_SAMPLES, 90);
    let r2: Vec<f64> = setpoint_steps(N_SAMPLES, 130)
        .iter()
        .map(|r| -0.6 * r)
        .collect();
    let setpoint = DMatrix::from_fn(N_SAMPLES, 2, |k, c| if c == 0 { r1[k] } else { r2[k] });
    let v = DMatrix::from_fn(N_SAMPLES, 2, |k, c| 0.2 * f64::from(k >= 450 + 30 * c));
    for estimator in [&[][..], &[0.4, 0.7][..]] {
        for preview in [false, true] {
            for constrained in [false, true] {
                let name =
                    format!("filter {estimator:?}, preview {preview}, constrained {constrained}");
                let (general, singles) = configs(estimator, preview, constrained);
                let dmc = MimoDmc::new(general, &model).unwrap();
                let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, Some(&v)).unwrap();
                let scale = run.input.amax();
                let mut at_bound = 0;
                for (j, (config, (g, p))) in singles
                    .into_iter()
                    .zip([(&g1, &p1), (&g2, &p2)])
                    .enumerate()
                {
                    let single = MimoDmc::new(config, &DiscreteTfm::from(g.clone())).unwrap();
                    let own = simulate_mimo_closed_loop(
                        &single,
                        &p.to_ss().unwrap(),
                        &setpoint.columns(j, 1).into_owned(),
                        Some(&v.columns(j, 1).into_owned()),
                    )
                    .unwrap();
                    let error = (&own.input - run.input.columns(j, 1)).amax();
                    assert!(
                        error <= 1e-12 * scale,
                        "{name}, MV {j}: |Δu| {error:e} of {scale}"
                    );
                    at_bound += own
                        .input
                        .iter()
                        .filter(|u| (u.abs() - 0.6).abs() < 1e-9 || (*u - 0.8).abs() < 1e-9)
                        .count();
                }
                if constrained {
                    assert!(
                        at_bound > 10,
                        "{name}: the bounds bind ({at_bound} samples)"
                    );
                }
            }
        }
    }
}

/// The 2 × 2 law with preview and the filtered bias, realised with its past moves
/// (`truncated_linear_controller`, set-point input w(k) = r(k + P)), run sample by sample
/// on a mismatched diagonal plant with an output disturbance: its inputs are the law's.
#[test]
fn the_truncated_realisation_of_a_previewing_two_by_two_law_is_the_law() {
    let model = diagonal(lag(2.0, 8.0, 1.0), lag(-1.5, 12.0, 3.0));
    let plant = diagonal(lag(2.6, 10.0, 2.0), lag(-1.2, 9.0, 3.0))
        .to_ss()
        .unwrap();
    let (general, _) = configs(&[0.4, 0.7], true, false);
    let dmc = MimoDmc::new(general, &model).unwrap();
    let r1 = setpoint_steps(N_SAMPLES, 90);
    let setpoint = DMatrix::from_fn(N_SAMPLES, 2, |k, c| r1[k] * if c == 0 { 1.0 } else { -0.4 });
    let v = DMatrix::from_fn(N_SAMPLES, 2, |k, c| 0.2 * f64::from(k >= 450 + 30 * c));
    let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, Some(&v)).unwrap();
    let controller = dmc.truncated_linear_controller().unwrap();
    let w = dmc.realisation_setpoint(&setpoint);
    let mut state = controller.new_state();
    let mut x = DVector::zeros(plant.n_states());
    let mut u = [0.0; 2];
    let mut worst = 0.0f64;
    for k in 0..N_SAMPLES {
        let y_plant = plant.c() * &x;
        let y = [y_plant[0] + v[(k, 0)], y_plant[1] + v[(k, 1)]];
        let wk = [w[(k, 0)], w[(k, 1)]];
        controller.step(&state, &wk, &y, &mut u).unwrap();
        controller.update(&mut state, &wk, &y).unwrap();
        for j in 0..2 {
            worst = worst.max((u[j] - run.input[(k, j)]).abs());
        }
        x = plant.a() * &x + plant.b() * DVector::from_column_slice(&u);
    }
    assert!(worst < 1e-10, "|Δu| {worst:e}");
}
