//! Zero steady-state offset under model-plant mismatch: the bias gives integral action.

mod common;

use common::{FAST_MOVE_SUPPRESSION, SLOW_MOVE_SUPPRESSION, model1, model2, model3, paper_config};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, WeightConvention, simulate_closed_loop,
};

/// A plant with twice the model's gain and a dead time of two samples.
fn delayed_plant() -> DiscreteTf {
    ContinuousTf::new(vec![6.0], vec![50.0, 1.0])
        .unwrap()
        .with_dead_time(30.0)
        .unwrap()
        .zoh(common::SAMPLE_TIME)
        .unwrap()
}

/// After each set-point step has settled (the last sample before the next step, or before
/// the preview window reaches it), and after a step output disturbance, y equals r to 1e-6 for every stable mismatched loop, every
/// estimator and preview setting (the error decays like ρᵏ, ρ the spectral radius, so the
/// steps are long enough for ρ^(period − P) < 1e-8).
#[test]
fn no_offset_after_setpoint_steps_under_mismatch() {
    let levels = [1.0, -0.5, 2.0, 0.7];
    let estimators = [Estimator::Bias, Estimator::FilteredBias { gain: 0.4 }];
    for plant in [model2(), model3(), delayed_plant()] {
        for move_suppression in [FAST_MOVE_SUPPRESSION, SLOW_MOVE_SUPPRESSION] {
            for convention in [WeightConvention::Linear, WeightConvention::Squared] {
                for estimator in estimators {
                    for preview in [false, true] {
                        let config = DmcConfig {
                            estimator,
                            preview,
                            ..paper_config(move_suppression, convention)
                        };
                        let dmc = MimoDmc::siso(config, &model1()).unwrap();
                        let rho = dmc.loop_spectral_radius(&plant.to_ss().unwrap()).unwrap();
                        if rho >= 1.0 {
                            continue;
                        }
                        let period = ((1e-8f64).ln() / rho.ln()).ceil() as usize + 60;
                        let n = period * levels.len();
                        let setpoint: Vec<f64> = (0..n).map(|k| levels[k / period]).collect();
                        let disturbance: Vec<f64> = (0..n)
                            .map(|k| if k >= 2 * period { 0.4 } else { 0.0 })
                            .collect();
                        let signals = ExternalSignals {
                            setpoint: &setpoint,
                            output_disturbance: Some(&disturbance),
                            measurement_noise: None,
                        };
                        let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
                        for (step_idx, level) in levels.iter().enumerate() {
                            // With preview the next step starts to show P samples early.
                            let lead = if preview {
                                dmc.config().prediction_horizon
                            } else {
                                0
                            };
                            let k = (step_idx + 1) * period - 1 - lead;
                            let offset = (run.output[k] - level).abs();
                            assert!(
                                offset < 1e-6,
                                "{move_suppression} {convention:?} {estimator:?} preview {preview}: \
                                 offset {offset:e} at sample {k} (ρ = {rho})"
                            );
                        }
                    }
                }
            }
        }
    }
}
