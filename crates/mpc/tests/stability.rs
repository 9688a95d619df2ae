//! The truncated law's loop spectral radius (`MimoDmc::loop_spectral_radius`: the
//! eigenvalues of the loop of its exact realisation) against the Schur–Cohn radius of the
//! loop's characteristic polynomial, formed here from the controller's transfer function
//! (its step coefficients and past-move gains) and the plant's polynomials, over random
//! tunings, estimators, preview settings, models and mismatched plants (fixed case count,
//! deterministic seed).

mod common;

use nomsens_lti::poly::{add_ascending, mul, schur_spectral_radius};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{DmcConfig, Estimator, MimoDmc, ModelHorizon, WeightConvention};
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

/// A second-order lag 'gain/(τ² s² + 2ζτ s + 1)' at 15 s with a dead time of `delay` samples.
fn second_order(gain: f64, time_constant: f64, damping: f64, delay: usize) -> DiscreteTf {
    ContinuousTf::new(
        vec![gain],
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

/// The loop's characteristic polynomial A·D_c + B·N_c (ascending in q = z⁻¹), A and B the
/// plant's denominator and delayed numerator, D_c and N_c the controller's: with
/// G(q) = 1 + Σ_{n<N} g_n qⁿ (the past-move gains), F(q) = Σ_{n≤N} (s_n − s_{n−1}) qⁿ (the
/// truncated model) and ΣK the gains' sum, the plain bias gives (1 − q)·G·u = … − ΣK·y, the
/// filtered bias with gain α, E(q) = 1 − (1 − α)·q, gives
/// (1 − q)·(E·G + ΣK·(1 − α)·F)·u = … − ΣK·α·y. Preview only adds poles at zero.
fn characteristic_polynomial(dmc: &MimoDmc, plant: &DiscreteTf, estimator: Estimator) -> Vec<f64> {
    let n = dmc.model_horizon();
    let gain_sum = dmc.error_gain()[0];
    let mut past = vec![1.0];
    past.extend((1..n).map(|lag| dmc.past_move_gain(0, 0, lag)));
    let s = dmc.step_coefficients(0, 0);
    let step = |idx: usize| if idx == 0 { 0.0 } else { s[idx - 1] };
    let (inner, numerator) = match estimator {
        Estimator::Bias => (past, gain_sum),
        Estimator::FilteredBias { gain: alpha } => {
            let mut inner = mul(&past, &[1.0, -(1.0 - alpha)]);
            inner.resize(inner.len().max(n + 1), 0.0);
            for idx in 1..=n {
                inner[idx] += gain_sum * (1.0 - alpha) * (step(idx) - step(idx - 1));
            }
            (inner, gain_sum * alpha)
        }
    };
    let controller_den = mul(&inner, &[1.0, -1.0]);
    add_ascending(
        &mul(plant.den(), &controller_den),
        &mul(&plant.delayed_num().unwrap(), &[numerator]),
    )
}

/// The dense eigenvalues' spectral radius equals the Schur–Cohn one to 1e-6 (eigenvalues
/// in clusters, as the truncated step model makes them, are only about √ε accurate).
#[test]
fn spectral_radius_matches_the_characteristic_polynomial() {
    let strategy = (
        (2usize..30, 1usize..6, -2.0f64..4.0),
        (0usize..3, 0.2f64..1.0, any::<bool>()),
        (20.0f64..120.0, 0.5f64..1.5, 0usize..4),
        (0.5f64..2.5, 0.6f64..1.6),
    );
    runner()
        .run(
            &strategy,
            |(
                (p, m, log_ratio),
                (estimator_kind, gain, preview),
                (tau, zeta, delay),
                (plant_gain, plant_tau),
            )| {
                let estimator = match estimator_kind {
                    0 => Estimator::Bias,
                    _ => Estimator::FilteredBias { gain },
                };
                let config = DmcConfig {
                    prediction_horizon: p + delay,
                    control_horizon: m.min(p),
                    model_horizon: ModelHorizon::Settled,
                    settling_tolerance: 1e-6,
                    cv_weight: 1.0,
                    move_suppression: 10f64.powf(log_ratio),
                    weight_convention: WeightConvention::Squared,
                    estimator,
                    preview,
                    constraints: None,
                };
                let model = second_order(2.0, tau, zeta, delay);
                let dmc = MimoDmc::siso(config, &model).unwrap();
                let plant = second_order(2.0 * plant_gain, tau * plant_tau, zeta, delay);
                for plant in [&model, &plant] {
                    let radius = dmc.loop_spectral_radius(&plant.to_ss().unwrap()).unwrap();
                    let reference =
                        schur_spectral_radius(&characteristic_polynomial(&dmc, plant, estimator));
                    prop_assert!(
                        (radius - reference).abs() <= 1e-6 * reference.max(1.0),
                        "eigenvalues {radius} vs Schur–Cohn {reference}"
                    );
                }
                Ok(())
            },
        )
        .unwrap();
}
