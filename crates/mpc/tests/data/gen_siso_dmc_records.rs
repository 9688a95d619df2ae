//! Writes `tests/data/siso_dmc_records.json`: closed-loop records of the SISO `Dmc` that
//! nomsens-mpc had until commit 70e5788 (it ran there as
//! `cargo run -p nomsens-mpc --example gen_siso_dmc_records > crates/mpc/tests/data/siso_dmc_records.json`;
//! the SISO `Dmc` was then removed, the 1 × 1 `MimoDmc` being the one DMC). Model 1 of the
//! paper under its fast tuning, on the mismatched plant model 3 with an output disturbance
//! step and seeded measurement noise, for every variant: plain or filtered bias (L = 0.4),
//! with or without preview, no bounds, binding input and rate bounds, or a binding soft
//! output bound. Each record holds the measured output y and the input u, 17 digits.
#![allow(clippy::print_stdout)]

use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    Bounds, Constraints, Dmc, DmcConfig, Estimator, ExternalSignals, ModelHorizon,
    WeightConvention, gaussian_noise, simulate_closed_loop,
};

const N_SAMPLES: usize = 400;

fn zoh(num: f64, den: &[f64]) -> DiscreteTf {
    ContinuousTf::new(vec![num], den.to_vec()).unwrap().zoh(15.0).unwrap()
}

fn setpoint_steps(n_samples: usize, period: usize) -> Vec<f64> {
    let levels = [1.0, -0.5, 2.0, 0.0, 1.5, -1.0, 0.5];
    (0..n_samples)
        .map(|k| if k < 40 { 0.0 } else { levels[(k - 40) / period % levels.len()] })
        .collect()
}

fn main() {
    let model = zoh(3.04, &[63.1, 1.0]);
    let plant = zoh(4.0, &[80.0, 1.0]);
    let setpoint = setpoint_steps(N_SAMPLES, 100);
    let disturbance: Vec<f64> = (0..N_SAMPLES).map(|k| 0.3 * f64::from(k >= 320)).collect();
    let noise = gaussian_noise(N_SAMPLES, 0.01, 7).unwrap();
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
    for gain in [None, Some(0.4)] {
        for preview in [false, true] {
            for (bounds, constraints) in [("none", None), ("tight", Some(tight)), ("output", Some(output_bound))] {
                let config = DmcConfig {
                    prediction_horizon: 32,
                    control_horizon: 8,
                    model_horizon: ModelHorizon::Settled,
                    settling_tolerance: 1e-9,
                    cv_weight: 550.0,
                    move_suppression: 100.0,
                    weight_convention: WeightConvention::Linear,
                    estimator: gain.map_or(Estimator::Bias, |gain| Estimator::FilteredBias { gain }),
                    preview,
                    constraints,
                };
                let dmc = Dmc::new(config, &model).unwrap();
                let signals = ExternalSignals {
                    setpoint: &setpoint,
                    output_disturbance: Some(&disturbance),
                    measurement_noise: Some(&noise),
                };
                let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
                let list = |v: &[f64]| v.iter().map(|x| format!("{x:.17e}")).collect::<Vec<_>>().join(", ");
                let gain = gain.map_or("null".to_string(), |g| format!("{g}"));
                variants.push(format!(
                    "    {{\"filter_gain\": {gain}, \"preview\": {preview}, \"bounds\": \"{bounds}\",\n     \"output\": [{}],\n     \"input\": [{}]}}",
                    list(&run.output),
                    list(&run.input)
                ));
            }
        }
    }
    println!("{{\"n_samples\": {N_SAMPLES}, \"variants\": [\n{}\n]}}", variants.join(",\n"));
}
