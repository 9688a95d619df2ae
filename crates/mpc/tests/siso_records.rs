//! The 1 × 1 DMC reproduces the closed-loop records of the SISO `Dmc` it replaced
//! (`data/siso_dmc_records.json`, written by `data/gen_siso_dmc_records.rs` with that
//! controller before it was removed): the paper's model 1 under its fast tuning on the
//! mismatched plant model 3, an output disturbance step and seeded measurement noise, for
//! every variant (plain or filtered bias, with or without preview, no bounds, binding
//! input and rate bounds, a binding soft output bound). Checked two ways: the replay of
//! each record by `MimoDmc::siso`, and its own closed-loop simulation of the same loop.
//!
//! # Tolerance
//! The two implementations compute the same law in a different order of operations (the
//! gain's Hessian as (AᵀQ)·A against AᵀA·q, the feedback as K·(r − y) against
//! K·r − K·y, the filtered bias's model output in another summation order), and the
//! simulations round the plant's output differently, so they agree to rounding: 1e-12 of
//! the largest input over 400 samples (a wrong term, a sample of delay or a missed bound
//! is 1e-3 or more). The constrained steps are the QP's exact minimiser on their active
//! set (certified, or clarabel's solution polished), so they agree to the same rounding.

mod common;

use common::{FAST_MOVE_SUPPRESSION, model1, model3, paper_config, setpoint_steps};
use nalgebra::DMatrix;
use nomsens_mpc::{
    Bounds, Constraints, DmcConfig, Estimator, ExternalSignals, MimoDmc, Replay, WeightConvention,
    gaussian_noise, simulate_closed_loop,
};
use serde::Deserialize;

const TOLERANCE: f64 = 1e-12;

#[derive(Deserialize)]
struct Records {
    n_samples: usize,
    variants: Vec<Variant>,
}

#[derive(Deserialize)]
struct Variant {
    filter_gain: Option<f64>,
    preview: bool,
    bounds: String,
    output: Vec<f64>,
    input: Vec<f64>,
}

impl Variant {
    fn name(&self) -> String {
        format!(
            "filter gain {:?}, preview {}, bounds {}",
            self.filter_gain, self.preview, self.bounds
        )
    }

    fn config(&self) -> DmcConfig {
        let constraints = match self.bounds.as_str() {
            "none" => None,
            "tight" => Some(Constraints {
                input: Bounds::new(-0.2, 0.55),
                rate: Bounds::symmetric(0.08),
                output: Bounds::UNBOUNDED,
                output_slack_weight: 1.0,
            }),
            "output" => Some(Constraints {
                input: Bounds::UNBOUNDED,
                rate: Bounds::UNBOUNDED,
                output: Bounds::new(-0.6, 1.2),
                output_slack_weight: 1e3,
            }),
            other => panic!("unknown bounds {other:?} in the records"),
        };
        DmcConfig {
            estimator: self
                .filter_gain
                .map_or(Estimator::Bias, |gain| Estimator::FilteredBias { gain }),
            preview: self.preview,
            constraints,
            ..paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
        }
    }

    /// Whether the variant's bound binds somewhere in the record.
    fn binds(&self) -> bool {
        match self.bounds.as_str() {
            "tight" => self.input.iter().any(|&u| (u - 0.55).abs() < 1e-9),
            "output" => self.output.iter().any(|&y| y > 1.2),
            _ => true,
        }
    }
}

fn records() -> Records {
    serde_json::from_str(include_str!("data/siso_dmc_records.json")).unwrap()
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |acc, x| acc.max(x.abs()))
}

#[test]
fn the_one_by_one_dmc_replays_the_siso_records() {
    let records = records();
    let n = records.n_samples;
    assert_eq!(records.variants.len(), 12);
    let setpoint = setpoint_steps(n, 100);
    let column = |v: &[f64]| DMatrix::from_column_slice(n, 1, v);
    for variant in &records.variants {
        let name = variant.name();
        assert!(
            variant.binds(),
            "{name}: no bound binds, so nothing is checked"
        );
        let dmc = MimoDmc::siso(variant.config(), &model1()).unwrap();
        let replayed = dmc
            .replay(
                &column(&setpoint),
                &column(&variant.output),
                &column(&variant.input),
            )
            .unwrap();
        let scale = max_abs(variant.input.iter().copied());
        let error = max_abs(replayed.iter().zip(&variant.input).map(|(a, b)| a - b));
        assert!(
            error <= TOLERANCE * scale,
            "{name}: replay |Δu| {error:e} of {scale}"
        );
    }
}
#[test]
fn the_one_by_one_dmc_simulates_the_siso_records() {
    let records = records();
    let n = records.n_samples;
    let setpoint = setpoint_steps(n, 100);
    let disturbance: Vec<f64> = (0..n).map(|k| 0.3 * f64::from(k >= 320)).collect();
    let noise = gaussian_noise(n, 0.01, 7).unwrap();
    for variant in &records.variants {
        let name = variant.name();
        let dmc = MimoDmc::siso(variant.config(), &model1()).unwrap();
        let signals = ExternalSignals {
            setpoint: &setpoint,
            output_disturbance: Some(&disturbance),
            measurement_noise: Some(&noise),
        };
        let run = simulate_closed_loop(&dmc, &model3(), &signals).unwrap();
        let scale = max_abs(variant.input.iter().copied());
        let error = max_abs(run.input.iter().zip(&variant.input).map(|(a, b)| a - b));
        assert!(
            error <= TOLERANCE * scale,
            "{name}: |Δu| {error:e} of {scale}"
        );
    }
}
