//! The DMC's nominal loop (`MimoDmc::nominal_loop`): S0 and T_r of low order (the law's
//! prediction in the model's own state space), within the stated distance of the law that
//! runs (its truncated step-response model): order two for the paper's DMC, the model's
//! order for the Wood–Berry column, the truncated realisation's loop when the settling
//! tolerance is too coarse for the low-order one, and the unconstrained law's loop for a
//! constrained DMC.
//!
//! # Tolerance
//! The reference impulse responses are simulated here (the controller run on its own
//! model, a unit output-disturbance pulse in each CV, or a set-point pulse), so they are
//! the truncated law's to rounding (1e-15 of their size). The nominal loop states its
//! distance e from them (relative ℓ1 over the impulse response) and accepts at most
//! 1e-3, whatever the settling tolerance; the distance measured here must equal the
//! stated one to 1e-12 and lie within that acceptance.

mod common;

use common::{FAST_MOVE_SUPPRESSION, SLOW_MOVE_SUPPRESSION, model1, paper_config};
use nalgebra::{DMatrix, DVector};
use nomsens_lti::DiscreteSs;
use nomsens_mpc::{
    Bounds, Constraints, DmcConfig, Estimator, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon,
    NOMINAL_LOOP_TOLERANCE, REDUCED_LAW_MAX_ERROR, WeightConvention,
};

const N_SAMPLES: usize = 4000;

/// The impulse responses (k, output, input) of S0 (`disturbance`) or T_r of the law that
/// runs, by stepping the controller on its own model: a unit pulse in each CV's output
/// disturbance at k = 0, or in its set-point at k = P with preview (the realisations take
/// w(k) = r(k+P), so that is w(0) = 1) and at k = 0 without.
fn simulated_impulse(dmc: &MimoDmc, disturbance: bool) -> Vec<DMatrix<f64>> {
    let ny = dmc.n_outputs();
    let model = dmc.model().to_ss().unwrap();
    let at = if dmc.config().preview && !disturbance {
        dmc.config().prediction_horizon
    } else {
        0
    };
    let mut h = vec![DMatrix::zeros(ny, ny); N_SAMPLES];
    for channel in 0..ny {
        // Sample-major set-points r(0), r(1), … for the step's preview.
        let mut r = vec![0.0; (N_SAMPLES + at + 1) * ny];
        if !disturbance {
            r[at * ny + channel] = 1.0;
        }
        let mut state = dmc.new_state().unwrap();
        let mut x = DVector::zeros(model.n_states());
        for (k, hk) in h.iter_mut().enumerate() {
            let mut y = model.c() * &x;
            if disturbance && k == 0 {
                y[channel] += 1.0;
            }
            for i in 0..ny {
                hk[(i, channel)] = y[i];
            }
            let u = dmc.step(&mut state, y.as_slice(), &r[k * ny..]).unwrap();
            x = model.a() * &x + model.b() * DVector::from_column_slice(u);
        }
    }
    h
}

/// Σ_k Σ_ij |h − ĥ| / Σ_k Σ_ij |h| between the simulated responses and `system`'s.
fn relative_l1(system: &DiscreteSs, h: &[DMatrix<f64>]) -> f64 {
    let (mut diff, mut scale) = (0.0, 0.0);
    let mut x = system.b().clone();
    for (k, hk) in h.iter().enumerate() {
        let reduced = if k == 0 {
            system.d().clone()
        } else {
            let out = system.c() * &x;
            x = system.a() * &x;
            out
        };
        diff += (&reduced - hk).abs().sum();
        scale += hk.abs().sum();
    }
    diff / scale
}

/// The stated distances, checked against the simulation and the acceptance.
fn check_distances(label: &str, dmc: &MimoDmc) -> nomsens_mpc::NominalLoop {
    let nominal = dmc.nominal_loop().unwrap();
    let tolerance = REDUCED_LAW_MAX_ERROR;
    for (name, system, stated, disturbance) in [
        (
            "S0",
            nominal.output_sensitivity(),
            nominal.output_sensitivity_error(),
            true,
        ),
        (
            "T_r",
            nominal.setpoint_response(),
            nominal.setpoint_response_error(),
            false,
        ),
    ] {
        let measured = relative_l1(system, &simulated_impulse(dmc, disturbance));
        assert!(
            (measured - stated).abs() <= 1e-12 + 1e-6 * stated,
            "{label} {name}: measured {measured:e}, stated {stated:e}"
        );
        assert!(
            stated <= tolerance,
            "{label} {name}: {stated:e} above {tolerance:e}"
        );
    }
    nominal
}

fn paper_tunings(settling_tolerance: f64) -> Vec<DmcConfig> {
    let mut configs = Vec::new();
    for convention in [WeightConvention::Linear, WeightConvention::Squared] {
        for move_suppression in [
            FAST_MOVE_SUPPRESSION,
            15_778.794_187_655_858,
            SLOW_MOVE_SUPPRESSION,
        ] {
            configs.push(DmcConfig {
                settling_tolerance,
                ..paper_config(move_suppression, convention)
            });
        }
    }
    configs
}

/// The paper's DMC (3.04/(63.1 s + 1) at 15 s, P = 32, M = 8, q = 550, λ = 100, the
/// reproduction's calibrated 15779 and 50000, both conventions, plain bias), with the
/// step model settled to 1e-6 (N = 59, the reproduction's and the CLI's default) or 1e-12:
/// S0 and T_r are of order two, stable, within the stated distance of the law.
#[test]
fn paper_loops_are_of_order_two() {
    for settling_tolerance in [1e-6, 1e-12] {
        for config in paper_tunings(settling_tolerance) {
            let label = format!(
                "{:?} {} at {settling_tolerance:e}",
                config.weight_convention, config.move_suppression
            );
            let dmc = MimoDmc::siso(config, &model1()).unwrap();
            let nominal = check_distances(&label, &dmc);
            assert_eq!(nominal.output_sensitivity().n_states(), 2, "{label}");
            assert_eq!(nominal.setpoint_response().n_states(), 2, "{label}");
            assert!(nominal.output_sensitivity().spectral_radius().unwrap() < 1.0);
        }
    }
}

/// Filtered bias and preview: the filtered bias adds its estimator's pole to S0 (order
/// three); preview leaves S0 at order two and adds to T_r the P-sample FIR through which
/// the set-point reaches the law (order 32 of the 33 that the loop's two and the P − 1
/// preview states make).
#[test]
fn two_degree_of_freedom_loops() {
    let base = paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear);
    let configs = [
        DmcConfig {
            estimator: Estimator::FilteredBias { gain: 0.3 },
            ..base.clone()
        },
        DmcConfig {
            preview: true,
            ..base.clone()
        },
    ];
    for (config, orders) in configs.into_iter().zip([(3, 2), (2, 32)]) {
        let label = format!("{:?} preview {}", config.estimator, config.preview);
        let dmc = MimoDmc::siso(config, &model1()).unwrap();
        let nominal = check_distances(&label, &dmc);
        let found = (
            nominal.output_sensitivity().n_states(),
            nominal.setpoint_response().n_states(),
        );
        assert_eq!(found, orders, "{label}");
    }
}

/// The Wood–Berry column (minutes, sampled every minute; P = 30, M = 5), N from a settling
/// tolerance of 1e-3 (N = 149) and 1e-6 (N = 294), plain and filtered bias: S0 of the
/// model's order (14 states for its realisation with the dead times) or below, within the
/// stated distance; the truncated realisation's loop would have about 2·N + 14 states.
#[test]
fn wood_berry_loops_are_of_the_models_order() {
    let model = common::wood_berry();
    let model_order = model.to_ss().unwrap().n_states();
    for (settling_tolerance, horizon) in [(1e-3, 149), (1e-6, 294)] {
        for estimator in [
            MimoEstimator::Bias,
            MimoEstimator::FilteredBias {
                gains: vec![0.5, 0.5],
            },
        ] {
            let label = format!("{settling_tolerance:e} {estimator:?}");
            let dmc = MimoDmc::new(
                MimoDmcConfig {
                    prediction_horizon: 30,
                    control_horizon: 5,
                    model_horizon: ModelHorizon::Settled,
                    settling_tolerance,
                    cv_weights: vec![1.0, 1.0],
                    move_suppressions: vec![0.5, 0.5],
                    weight_convention: WeightConvention::Linear,
                    estimator: estimator.clone(),
                    preview: false,
                    constraints: None,
                },
                &model,
            )
            .unwrap();
            assert_eq!(dmc.model_horizon(), horizon);
            let nominal = check_distances(&label, &dmc);
            let extra = if matches!(estimator, MimoEstimator::Bias) {
                0
            } else {
                2
            };
            assert!(
                nominal.output_sensitivity().n_states() <= model_order + extra,
                "{label}: S0 of order {}",
                nominal.output_sensitivity().n_states()
            );
        }
    }
}

/// A settling tolerance of 5e-2 (N = 13 for the paper's model) leaves the low-order law
/// too far from the truncated one (about 3e-2, above the acceptance of 1e-3): the loop is
/// the truncated realisation's, reduced by `minreal`, exact to its tolerance.
#[test]
fn a_coarse_truncation_gets_the_truncated_realisations_loop() {
    let config = DmcConfig {
        settling_tolerance: 5e-2,
        ..paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
    };
    let dmc = MimoDmc::siso(config, &model1()).unwrap();
    let nominal = dmc.nominal_loop().unwrap();
    assert_eq!(nominal.output_sensitivity_error(), NOMINAL_LOOP_TOLERANCE);
    assert!(nominal.full_order() > dmc.model_horizon());
    let measured = relative_l1(nominal.output_sensitivity(), &simulated_impulse(&dmc, true));
    assert!(measured <= NOMINAL_LOOP_TOLERANCE, "{measured:e}");
}

/// A constrained DMC's nominal loop is its unconstrained law's: the same S0.
#[test]
fn a_constrained_dmcs_nominal_loop_is_the_unconstrained_laws() {
    let base = paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear);
    let constrained = DmcConfig {
        constraints: Some(Constraints {
            input: Bounds::new(-0.2, 0.55),
            rate: Bounds::symmetric(0.08),
            output: Bounds::new(-1.0, 1.2),
            output_slack_weight: 1e3,
        }),
        ..base.clone()
    };
    let a = MimoDmc::siso(base, &model1())
        .unwrap()
        .nominal_loop()
        .unwrap();
    let b = MimoDmc::siso(constrained, &model1())
        .unwrap()
        .nominal_loop()
        .unwrap();
    let (sa, sb) = (a.output_sensitivity(), b.output_sensitivity());
    assert_eq!(sa.impulse(200).unwrap(), sb.impulse(200).unwrap());
}
