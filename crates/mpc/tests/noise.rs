//! Seeded measurement noise: reproducible, and removed exactly by the S0 correction.

mod common;

use common::{
    FAST_MOVE_SUPPRESSION, max_abs_diff, model1, model3, paper_config, reduction_bound,
    setpoint_steps,
};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, WeightConvention, gaussian_noise,
    simulate_closed_loop,
};

#[test]
fn noise_is_reproducible_from_its_seed() {
    let a = gaussian_noise(1000, 0.1, 7).unwrap();
    let b = gaussian_noise(1000, 0.1, 7).unwrap();
    let c = gaussian_noise(1000, 0.1, 8).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    // The sample standard deviation of 1000 draws is within 10 % of 0.1 (about 4.5 σ of its
    // own sampling spread of 0.1/√2000).
    let var = a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64;
    assert!((var.sqrt() - 0.1).abs() < 0.01, "{}", var.sqrt());
}

/// docs/method.md §2: with measurement noise (and mismatch), y − S0·(y − ŷ) is the noise-free
/// nominal output T0·r, for the one- and the two-degree-of-freedom law: to rounding (1e-12)
/// plus what the low-order S0's stated distance from the law's allows.
#[test]
fn s0_correction_removes_noise_and_mismatch() {
    let setpoint = setpoint_steps(800, 150);
    let noise = gaussian_noise(800, 0.05, 42).unwrap();
    let base = paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear);
    let filtered = DmcConfig {
        estimator: Estimator::FilteredBias { gain: 0.5 },
        preview: true,
        ..base.clone()
    };
    for config in [base, filtered] {
        let dmc = MimoDmc::siso(config, &model1()).unwrap();
        let signals = ExternalSignals {
            measurement_noise: Some(&noise),
            ..ExternalSignals::setpoint_only(&setpoint)
        };
        let run = simulate_closed_loop(&dmc, &model3(), &signals).unwrap();
        let nominal_run =
            simulate_closed_loop(&dmc, &model1(), &ExternalSignals::setpoint_only(&setpoint))
                .unwrap();
        let nominal = dmc.nominal_loop().unwrap();
        let s0 = nominal.output_sensitivity().clone();
        let residual: Vec<f64> = run
            .output
            .iter()
            .zip(&run.model_output)
            .map(|(y, yh)| y - yh)
            .collect();
        let correction = s0.simulate(&residual, &vec![0.0; s0.n_states()]).unwrap();
        let y0: Vec<f64> = run
            .output
            .iter()
            .zip(&correction)
            .map(|(y, c)| y - c)
            .collect();
        // S0 is the low-order one: the bound its reduction states, on top of rounding.
        let max_residual = residual.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tolerance = 1e-12 + reduction_bound(&nominal, max_residual, 0.0);
        let error = max_abs_diff(&y0, &nominal_run.output);
        assert!(error <= tolerance, "{error:e} above {tolerance:e}");
    }
}
