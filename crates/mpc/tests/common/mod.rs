//! Shared fixtures: the paper's models (Table 1) and tunings (Table 2).
#![allow(dead_code)]

use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
};

/// Table 2: sample time in seconds.
pub const SAMPLE_TIME: f64 = 15.0;
/// Table 2: fast tuning's move suppression.
pub const FAST_MOVE_SUPPRESSION: f64 = 100.0;
/// Table 2: slow tuning's move suppression.
pub const SLOW_MOVE_SUPPRESSION: f64 = 50_000.0;

/// Table 1, model 1: 3.04/(63.1 s + 1), the controller's model in every scenario.
pub fn model1() -> DiscreteTf {
    ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(SAMPLE_TIME)
        .unwrap()
}

/// Table 1, model 2: 3.04/(960 s² + 33 s + 1).
pub fn model2() -> DiscreteTf {
    ContinuousTf::new(vec![3.04], vec![960.0, 33.0, 1.0])
        .unwrap()
        .zoh(SAMPLE_TIME)
        .unwrap()
}

/// Table 1, model 3: 4/(80 s + 1).
pub fn model3() -> DiscreteTf {
    ContinuousTf::new(vec![4.0], vec![80.0, 1.0])
        .unwrap()
        .zoh(SAMPLE_TIME)
        .unwrap()
}

/// Table 2 with the given move suppression, plain bias, no preview, no constraints.
pub fn paper_config(move_suppression: f64, weight_convention: WeightConvention) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-9,
        cv_weight: 550.0,
        move_suppression,
        weight_convention,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    }
}

/// A set-point sequence of steps that each settle: zero for the first 40 samples (longer
/// than P, so a previewing realisation from zero state sees the same past), then a step
/// every `period` samples.
pub fn setpoint_steps(n_samples: usize, period: usize) -> Vec<f64> {
    let levels = [1.0, -0.5, 2.0, 0.0, 1.5, -1.0, 0.5];
    (0..n_samples)
        .map(|k| {
            if k < 40 {
                0.0
            } else {
                levels[(k - 40) / period % levels.len()]
            }
        })
        .collect()
}

/// The largest absolute difference between two equally long signals.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Σ_k Σ_ij |h_k| over the impulse response of a stable system (h_0 = D), run until
/// ‖C‖·‖A^k·B‖ is below 1e-17 of the sum.
pub fn impulse_l1(sys: &nomsens_lti::DiscreteSs) -> f64 {
    let mut total: f64 = sys.d().iter().map(|v| v.abs()).sum();
    let mut x = sys.b().clone();
    let c_norm = sys.c().norm();
    for _ in 0..1_000_000 {
        total += (sys.c() * &x).iter().map(|v| v.abs()).sum::<f64>();
        x = sys.a() * &x;
        if c_norm * x.norm() <= 1e-17 * total {
            break;
        }
    }
    total
}

/// The bound on |y0 − T_r·r| that the reduction of a nominal loop allows: a filter whose
/// impulse response moves by e·‖h‖₁ moves its output by at most e·‖h‖₁·max|input|
/// (`NominalLoop::output_sensitivity_error` and `setpoint_response_error`).
pub fn reduction_bound(
    nominal: &nomsens_mpc::NominalLoop,
    max_residual: f64,
    max_setpoint: f64,
) -> f64 {
    nominal.output_sensitivity_error() * impulse_l1(nominal.output_sensitivity()) * max_residual
        + nominal.setpoint_response_error() * impulse_l1(nominal.setpoint_response()) * max_setpoint
}

/// k·e^(−dead·s)/(tau·s + 1).
pub fn fopdt(k: f64, tau: f64, dead: f64) -> ContinuousTf {
    ContinuousTf::new(vec![k], vec![tau, 1.0])
        .unwrap()
        .with_dead_time(dead)
        .unwrap()
}

/// The Wood–Berry column (minutes, sampled every minute).
pub fn wood_berry() -> nomsens_lti::DiscreteTfm {
    nomsens_lti::ContinuousTfm::new(vec![
        vec![fopdt(12.8, 16.7, 1.0), fopdt(-18.9, 21.0, 3.0)],
        vec![fopdt(6.6, 10.9, 7.0), fopdt(-19.4, 14.4, 3.0)],
    ])
    .unwrap()
    .zoh(1.0)
    .unwrap()
}

/// A 2 × 2 offset-free LQ MPC's data: state-space model, output disturbances, the Kalman
/// gain from covariances, absolute units around (50, 50) and (20, 20), limits 0 to 100.
pub fn lq_config() -> nomsens_mpc::LqMpcConfig {
    use nalgebra::DMatrix;
    nomsens_mpc::LqMpcConfig {
        a: DMatrix::from_row_slice(2, 2, &[0.95, 0.01, 0.02, 0.9]),
        b: DMatrix::from_row_slice(2, 2, &[0.05, 0.0, 0.01, 0.08]),
        c: DMatrix::identity(2, 2),
        bd: DMatrix::zeros(2, 2),
        cd: DMatrix::identity(2, 2),
        kalman_gain: nomsens_mpc::KalmanGain::FromCovariances {
            process: DMatrix::identity(4, 4) * 0.01,
            measurement: DMatrix::identity(2, 2),
        },
        output_weight: DMatrix::identity(2, 2),
        input_weight: DMatrix::identity(2, 2) * 0.1,
        u_offset: vec![50.0, 50.0],
        y_offset: vec![20.0, 20.0],
        u_min: vec![0.0, 0.0],
        u_max: vec![100.0, 100.0],
        sample_time: 1.0,
    }
}

/// b·z^(−1−delay)/(1 − a·z⁻¹) of DC gain `gain`.
pub fn first_order(gain: f64, pole: f64, delay: usize) -> DiscreteTf {
    DiscreteTf::new(vec![0.0, gain * (1.0 - pole)], vec![1.0, -pole], 1.0)
        .unwrap()
        .with_delay(delay)
}

/// A p × m DMC of P = 20, M = 4, unit CV weights and move suppression `lambda` (linear
/// weights), N until the steps settle to 1e-9, no preview, no limits.
pub fn small_mimo_config(
    p: usize,
    m: usize,
    estimator: MimoEstimator,
    lambda: f64,
) -> MimoDmcConfig {
    MimoDmcConfig {
        prediction_horizon: 20,
        control_horizon: 4,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-9,
        cv_weights: vec![1.0; p],
        move_suppressions: vec![lambda; m],
        weight_convention: WeightConvention::Linear,
        estimator,
        preview: false,
        constraints: None,
    }
}
