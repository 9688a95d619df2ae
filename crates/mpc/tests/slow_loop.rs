//! A slow process, G0 = 3.04/(2000 s + 1) at 15 s: a model horizon of about 1850 samples
//! (settling tolerance 1e-6), and 5000. The nominal loop is formed without anything of
//! the truncated realisation's order (about N): its S0 is of order two and reproduces a
//! sample-by-sample simulation of the DMC loop against G0 with an output disturbance,
//! within the distance the loop states.

mod common;

use common::{max_abs_diff, reduction_bound};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};

fn slow_model() -> DiscreteTf {
    ContinuousTf::new(vec![3.04], vec![2000.0, 1.0])
        .unwrap()
        .zoh(15.0)
        .unwrap()
}

fn slow_config(model_horizon: ModelHorizon) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 100.0,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    }
}

/// An output disturbance: a step, a slow sine and a pulse.
fn disturbance(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let step = if k >= 50 { 1.0 } else { 0.0 };
            let pulse = if k == 300 { -0.5 } else { 0.0 };
            step + pulse + 0.2 * (0.03 * k as f64).sin()
        })
        .collect()
}

/// y = S0·v for the nominal loop with zero set-point, checked against the DMC loop run
/// sample by sample against G0, to 1e-9 of the disturbance's scale (max |v| + 1, rounding)
/// plus the bound the stated distance of the low-order S0 allows; the same for its
/// transfer function, filtered in direct form.
fn check_s0_against_simulation(dmc: &MimoDmc, n_samples: usize) {
    let v = disturbance(n_samples);
    let zero = vec![0.0; n_samples];
    let signals = ExternalSignals {
        setpoint: &zero,
        output_disturbance: Some(&v),
        measurement_noise: None,
    };
    let run = simulate_closed_loop(dmc, &slow_model(), &signals).unwrap();
    let nominal = dmc.nominal_loop().unwrap();
    let s0 = nominal.output_sensitivity();
    let y = s0.simulate(&v, &vec![0.0; s0.n_states()]).unwrap();
    let max_v = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tolerance = 1e-9 * (1.0 + max_v) + reduction_bound(&nominal, max_v, 0.0);
    let err = max_abs_diff(&run.output, &y);
    assert!(
        err <= tolerance,
        "N = {}: S0 misses the simulation by {err:e}",
        dmc.model_horizon()
    );
    let tf = s0.to_tf().unwrap();
    let err = max_abs_diff(&run.output, &tf.filter(&v));
    assert!(
        err <= tolerance,
        "N = {}: S0 as a transfer function misses the simulation by {err:e}",
        dmc.model_horizon()
    );
}

/// The settled horizon (tolerance 1e-6) is about 1850 samples; the truncated law's loop is
/// stable with a spectral radius between 0.9 and 1 (set by modes of the truncated step
/// model close to the model's pole e^(−15/2000) ≈ 0.9925, nearly cancelled in every
/// channel), and the nominal loop's S0 is of order two and matches the simulation.
#[test]
fn settled_slow_loop_s0_matches_the_simulation() {
    let dmc = MimoDmc::siso(slow_config(ModelHorizon::Settled), &slow_model()).unwrap();
    assert!(
        (1800..1900).contains(&dmc.model_horizon()),
        "N = {}",
        dmc.model_horizon()
    );
    let nominal = dmc.nominal_loop().unwrap();
    assert!(nominal.spectral_radius() < 1.0);
    assert_eq!(nominal.output_sensitivity().n_states(), 2);
    check_s0_against_simulation(&dmc, 3000);
}

/// N = 5000 (fixed, beyond the settled horizon): the truncation is far below rounding, S0
/// and T0 are of order two, and S0 matches the simulation over 3000 samples.
#[test]
fn long_model_horizon_matches_the_simulation() {
    let dmc = MimoDmc::siso(slow_config(ModelHorizon::Fixed(5000)), &slow_model()).unwrap();
    let nominal = dmc.nominal_loop().unwrap();
    assert!(nominal.spectral_radius() < 1.0);
    assert_eq!(nominal.output_sensitivity().n_states(), 2);
    assert_eq!(nominal.setpoint_response().n_states(), 2);
    assert!(nominal.output_sensitivity().spectral_radius().unwrap() < 1.0);
    check_s0_against_simulation(&dmc, 3000);
}
