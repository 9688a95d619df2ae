//! Property tests of the nominal loop's identities over random tunings (fixed case count,
//! deterministic seed): S0 = 1 − T0 for the plain bias without preview, and the simulated
//! nominal loop equals its set-point response T_r within the bound the loop states.

mod common;

use common::{max_abs_diff, model1, reduction_bound, setpoint_steps};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

fn runner() -> TestRunner {
    let config = Config {
        cases: 24,
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
}

fn config(p: usize, m: usize, log_ratio: f64, estimator: Estimator, preview: bool) -> DmcConfig {
    DmcConfig {
        prediction_horizon: p,
        control_horizon: m.min(p),
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-8,
        cv_weight: 1.0,
        move_suppression: 10f64.powf(log_ratio),
        weight_convention: WeightConvention::Linear,
        estimator,
        preview,
        constraints: None,
    }
}

/// A second-order model with a dead time of `delay` samples.
fn model(time_constant: f64, damping: f64, delay: usize) -> DiscreteTf {
    ContinuousTf::new(
        vec![2.0],
        vec![
            time_constant * time_constant,
            2.0 * damping * time_constant,
            1.0,
        ],
    )
    .unwrap()
    .zoh(common::SAMPLE_TIME)
    .unwrap()
    .with_delay(delay)
}

/// S0 = 1 − T0 to 1e-10 on a pulse-and-step response, for random P, M, λ/q and models.
#[test]
fn plain_bias_is_one_degree_of_freedom() {
    let strategy = (
        2usize..40,
        1usize..10,
        -3.0f64..3.0,
        20.0f64..200.0,
        0.4f64..1.5,
        0usize..4,
    );
    runner()
        .run(&strategy, |(p, m, log_ratio, tau, zeta, delay)| {
            let g = model(tau, zeta, delay);
            let Ok(dmc) =
                MimoDmc::siso(config(p + delay, m, log_ratio, Estimator::Bias, false), &g)
            else {
                return Ok(());
            };
            let nominal = dmc.nominal_loop().unwrap();
            let input: Vec<f64> = (0..300)
                .map(|k| if k == 0 || k >= 100 { 1.0 } else { 0.0 })
                .collect();
            let s0 = nominal.output_sensitivity();
            let complement = nominal.setpoint_response().one_minus().unwrap();
            let a = s0.simulate(&input, &vec![0.0; s0.n_states()]).unwrap();
            let b = complement
                .simulate(&input, &vec![0.0; complement.n_states()])
                .unwrap();
            prop_assert!(max_abs_diff(&a, &b) < 1e-10);
            Ok(())
        })
        .unwrap();
}

/// Plant = model: the closed-loop simulation equals the nominal loop's T_r response, for
/// every estimator and preview setting: to 1e-9 (rounding; random tunings include
/// near-deadbeat ones with inputs of order 10³) plus the bound the low-order T_r's stated
/// distance from the truncated law allows.
#[test]
fn simulation_equals_the_setpoint_response() {
    let strategy = (
        2usize..36,
        1usize..10,
        -2.0f64..3.0,
        0.05f64..1.0,
        any::<bool>(),
    );
    let setpoint = setpoint_steps(400, 90);
    runner()
        .run(&strategy, |(p, m, log_ratio, gain, preview)| {
            let estimator = if gain > 0.9 {
                Estimator::Bias
            } else {
                Estimator::FilteredBias { gain }
            };
            let g = model1();
            let dmc = MimoDmc::siso(config(p, m, log_ratio, estimator, preview), &g).unwrap();
            let Ok(nominal) = dmc.nominal_loop() else {
                return Ok(());
            };
            let run =
                simulate_closed_loop(&dmc, &g, &ExternalSignals::setpoint_only(&setpoint)).unwrap();
            let lead = if preview { p } else { 0 };
            let n = setpoint.len();
            let w: Vec<f64> = (0..n).map(|k| setpoint[(k + lead).min(n - 1)]).collect();
            let t0 = nominal.setpoint_response();
            let y = t0.simulate(&w, &vec![0.0; t0.n_states()]).unwrap();
            let max_w = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let tolerance = 1e-9 + reduction_bound(&nominal, 0.0, max_w);
            prop_assert!(max_abs_diff(&run.output, &y) <= tolerance);
            Ok(())
        })
        .unwrap();
}
