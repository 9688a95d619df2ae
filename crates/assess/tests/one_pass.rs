//! The one-pass filter (fixed-size and blocked kernels) equals the three-pass eq. 4
//! through `nomsens-lti`, for every order and for lengths that cut chunks and blocks.

mod common;

use common::*;
use nomsens_assess::{NominalModel, NominalOutputFilter, NominalSensitivity, RecordedLoop};
use nomsens_lti::DiscreteTf;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The routes do the same arithmetic in different groupings. Rounding injected into a
/// direct-form state is amplified by up to κ = ‖1/den‖₁ (the ℓ1 norm of the impulse
/// response of 1/den, huge for high orders with slow poles: that is a property of the
/// direct forms, not of the kernels), so the tolerance is 1e-12 × κ_S0 × κ_G0 of the
/// signal scale.
const TOLERANCE: f64 = 1e-12;

/// ‖1/den‖₁ over 20 000 samples.
fn amplification(den: &[f64]) -> f64 {
    let inverse = DiscreteTf::new(vec![1.0], den.to_vec(), TS).unwrap();
    inverse.impulse(20_000).iter().map(|v| v.abs()).sum()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 96,
        rng_seed: RngSeed::Fixed(0x5eed_0006),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn one_pass_equals_three_pass(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model_tf = random_plant(&mut rng);
        let order = rng.random_range(0..=30);
        let den = random_stable_den(&mut rng, order);
        let mut num: Vec<f64> = (0..=order).map(|_| rng.random_range(-0.5..0.5)).collect();
        num[0] = 1.0;
        let sensitivity_tf = DiscreteTf::new(num, den, TS).unwrap();
        let sensitivity = NominalSensitivity::from_tf(&sensitivity_tf).unwrap();
        let model = NominalModel::from_tf(&model_tf).unwrap();
        let filter = NominalOutputFilter::new(&sensitivity, &model).unwrap();
        let n = [1, 2, 7, 100, 2047, 2049, 5000][rng.random_range(0..7)];
        let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let y: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let r = vec![0.0; n];
        let one_pass = filter.nominal_output(&u, &y).unwrap();
        if n >= 2 {
            let data = RecordedLoop::with_model(&r, &u, &y, &model).unwrap();
            let three_pass = data.nominal_output(&sensitivity);
            // Direct form II transposed on the transfer functions, the textbook pipeline.
            let y_hat = model_tf.filter(&u);
            let e: Vec<f64> = y.iter().zip(&y_hat).map(|(a, b)| a - b).collect();
            let reference: Vec<f64> =
                y.iter().zip(sensitivity_tf.filter(&e)).map(|(a, b)| a - b).collect();
            let kappa = amplification(sensitivity_tf.den()) * amplification(model_tf.den());
            let scale = signal_scale(&[&reference, &y]) * kappa;
            let err = max_abs_diff(&one_pass, &reference);
            let err3 = max_abs_diff(&three_pass, &reference);
            prop_assert!(err <= TOLERANCE * scale && err3 <= TOLERANCE * scale, "order {order}, n {n}: one-pass {err:e}, three-pass {err3:e}");
        } else {
            // One sample: y0(0) = y(0) − S0(∞)·(y(0) − G0(∞)·u(0)).
            let d_s = sensitivity.state_space().d()[(0, 0)];
            let d_g = model.state_space().d()[(0, 0)];
            let expected = y[0] - d_s * (y[0] - d_g * u[0]);
            prop_assert!((one_pass[0] - expected).abs() <= 4.0 * f64::EPSILON);
        }
    }
}

/// A DMC-like S0 of order 61 with its FIR model (121 states): the split kernel (two
/// lifted stages) runs and agrees with the three-pass route.
#[test]
fn dmc_like_loop_uses_the_split_kernel() {
    let (fir, sensitivity_ss) = dmc_like_loop(60);
    let model = NominalModel::from_ss(fir).unwrap();
    let sensitivity = NominalSensitivity::from_ss(sensitivity_ss).unwrap();
    let filter = NominalOutputFilter::new(&sensitivity, &model).unwrap();
    assert_eq!(filter.n_states(), 121);
    assert!(filter.is_split());
    let mut rng = ChaCha8Rng::seed_from_u64(60);
    let n = 20_011;
    let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let one_pass = filter.nominal_output(&u, &y).unwrap();
    let r = vec![0.0; n];
    let data = RecordedLoop::with_model(&r, &u, &y, &model).unwrap();
    let three_pass = data.nominal_output(&sensitivity);
    let scale = signal_scale(&[&three_pass, &y]);
    // The realisation is well conditioned (‖A^i‖∞ ≤ 1 + ‖Q‖): rounding stays near ε.
    let err = max_abs_diff(&one_pass, &three_pass);
    assert!(err <= 1e-12 * scale, "{err:e}");
}

/// Stages with different block lengths (an FIR model of 30 coefficients against the
/// 61-state S0, and a one-state model against it) share chunks correctly.
#[test]
fn split_kernel_with_mixed_stages() {
    let (_, sensitivity_ss) = dmc_like_loop(60);
    let sensitivity = NominalSensitivity::from_ss(sensitivity_ss).unwrap();
    let (short_fir, _) = dmc_like_loop(30);
    let models = [
        NominalModel::from_ss(short_fir).unwrap(),
        NominalModel::from_tf(&paper_model()).unwrap(),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(30);
    for model in &models {
        let filter = NominalOutputFilter::new(&sensitivity, model).unwrap();
        assert!(filter.is_split());
        for n in [5, 64, 3001, 40_000] {
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let y: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let one_pass = filter.nominal_output(&u, &y).unwrap();
            let r = vec![0.0; n];
            let data = RecordedLoop::with_model(&r, &u, &y, model).unwrap();
            let three_pass = data.nominal_output(&sensitivity);
            let scale = signal_scale(&[&three_pass, &y]);
            let err = max_abs_diff(&one_pass, &three_pass);
            assert!(err <= 1e-12 * scale, "n {n}: {err:e}");
        }
    }
}
