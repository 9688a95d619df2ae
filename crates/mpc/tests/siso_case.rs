//! The SISO DMC is the 1 × 1 case of the one DMC: `MimoDmc::siso` against the SISO `Dmc`
//! on every variant (plain and filtered bias, with and without preview, unconstrained,
//! with input and rate bounds that bind, with a soft output bound that binds), in
//! closed loop on a mismatched plant with an output disturbance and measurement noise,
//! and in replays of those loops.
//!
//! # Tolerance
//! The two compute the same law in a different order of operations (the gain's Hessian
//! as (AᵀQ)·A against AᵀA·q, the feedback as K·(r − y) against K·r − K·y, the
//! filtered bias's model output in another summation order), so they agree to rounding:
//! 1e-12 of the largest input over 700 samples (a wrong term, a sample of delay or a
//! missed bound is 1e-3 or more), on the same measurements and in two closed-loop
//! simulations alike. That holds for the constrained steps too because each step's moves
//! are the QP's exact minimiser on its active set (certified, or clarabel's solution
//! polished); clarabel's own iterate, 1e-8 from the optimum, would pass the simulators'
//! last-bit differences in y on amplified (2e-16 in y became 6e-8 in u within two solves).

mod common;

use common::{FAST_MOVE_SUPPRESSION, model1, model3, paper_config, setpoint_steps};
use nalgebra::DMatrix;
use nomsens_mpc::{
    Bounds, Constraints, Dmc, DmcConfig, Estimator, ExternalSignals, MimoDmc, Replay,
    WeightConvention, gaussian_noise, simulate_closed_loop, simulate_mimo_closed_loop,
};

const N_SAMPLES: usize = 700;
const TOLERANCE: f64 = 1e-12;

fn variants() -> Vec<(String, DmcConfig)> {
    let tight = Constraints {
        input: Bounds::new(-0.2, 0.55),
        rate: Bounds::symmetric(0.08),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let output_bound = Constraints {
        input: Bounds::UNBOUNDED,
        rate: Bounds::UNBOUNDED,
        output: Bounds::new(-0.6, 1.2),
        output_slack_weight: 1e3,
    };
    let mut variants = Vec::new();
    for estimator in [Estimator::Bias, Estimator::FilteredBias { gain: 0.4 }] {
        for preview in [false, true] {
            for (bounds, constraints) in [
                ("none", None),
                ("tight", Some(tight)),
                ("output", Some(output_bound)),
            ] {
                variants.push((
                    format!("{estimator:?}, preview {preview}, bounds {bounds}"),
                    DmcConfig {
                        estimator,
                        preview,
                        constraints,
                        ..paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
                    },
                ));
            }
        }
    }
    variants
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |acc, x| acc.max(x.abs()))
}

/// The mismatched loop's external signals: r, the output disturbance and the noise.
fn signals() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let setpoint = setpoint_steps(N_SAMPLES, 100);
    let disturbance: Vec<f64> = (0..N_SAMPLES).map(|k| 0.3 * f64::from(k >= 520)).collect();
    let noise = gaussian_noise(N_SAMPLES, 0.01, 7).unwrap();
    (setpoint, disturbance, noise)
}

/// The loop of model 3 under the SISO DMC, run here; at every sample the 1 × 1 DMC steps
/// on the same measurement and set-point, and its input is compared with the SISO one.
#[test]
fn the_one_by_one_dmc_steps_as_the_siso_dmc() {
    let (setpoint, disturbance, noise) = signals();
    let plant = model3().to_ss().unwrap();
    for (name, config) in variants() {
        let siso = Dmc::new(config.clone(), &model1()).unwrap();
        let general = MimoDmc::siso(config, &model1()).unwrap();
        assert_eq!(general.model_horizon(), siso.model_horizon(), "{name}");
        let gain_error = max_abs(general.gain().iter().zip(siso.gain()).map(|(a, b)| a - b))
            / max_abs(siso.gain().iter().copied());
        assert!(
            gain_error < 1e-12,
            "{name}: gain relative error {gain_error:e}"
        );
        let (mut old, mut new) = (siso.new_state().unwrap(), general.new_state().unwrap());
        let mut x = nalgebra::DVector::zeros(plant.n_states());
        let (mut inputs, mut errors, mut at_bound) = (Vec::new(), Vec::new(), false);
        for k in 0..N_SAMPLES {
            let y = (plant.c() * &x)[0] + disturbance[k] + noise[k];
            let u = siso.step(&mut old, y, &setpoint[k..]).unwrap();
            let v = general.step(&mut new, &[y], &setpoint[k..]).unwrap()[0];
            inputs.push(u);
            errors.push(u - v);
            at_bound |= (u - 0.55).abs() < 1e-9 || y > 1.2;
            x = plant.a() * &x + plant.b() * u;
        }
        let scale = max_abs(inputs.iter().copied());
        let error = max_abs(errors);
        assert!(
            error <= TOLERANCE * scale,
            "{name}: |Δu| {error:e} of {scale}"
        );
        if name.contains("tight") || name.contains("output") {
            assert!(at_bound, "{name}: no bound binds, so nothing is checked");
        }
    }
}

/// Each controller in its own closed-loop simulation; and the replays of one record.
#[test]
fn the_one_by_one_dmc_simulates_and_replays_as_the_siso_dmc() {
    let (setpoint, disturbance, noise) = signals();
    let measured: Vec<f64> = disturbance.iter().zip(&noise).map(|(d, v)| d + v).collect();
    let column = |v: &[f64]| DMatrix::from_column_slice(N_SAMPLES, 1, v);
    for (name, config) in variants() {
        let siso = Dmc::new(config.clone(), &model1()).unwrap();
        let general = MimoDmc::siso(config.clone(), &model1()).unwrap();
        let signals = ExternalSignals {
            setpoint: &setpoint,
            output_disturbance: Some(&disturbance),
            measurement_noise: Some(&noise),
        };
        let old = simulate_closed_loop(&siso, &model3(), &signals).unwrap();
        let new = simulate_mimo_closed_loop(
            &general,
            &model3().to_ss().unwrap(),
            &column(&setpoint),
            Some(&column(&measured)),
        )
        .unwrap();
        let scale = max_abs(old.input.iter().copied());
        let error = max_abs(new.input.iter().zip(&old.input).map(|(a, b)| a - b));
        assert!(
            error <= TOLERANCE * scale,
            "{name}: |Δu| {error:e} of {scale}"
        );
        let old_replay = siso.replay(&old.setpoint, &old.output, &old.input).unwrap();
        let new_replay = general
            .replay(
                &column(&old.setpoint),
                &column(&old.output),
                &column(&old.input),
            )
            .unwrap();
        let error = max_abs(new_replay.iter().zip(&old_replay).map(|(a, b)| a - b));
        assert!(error <= TOLERANCE * scale, "{name}: replay |Δû| {error:e}");
    }
}
