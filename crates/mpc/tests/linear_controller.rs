//! The general linear controller's nominal loop: S0 and T_r against a sample-by-sample
//! closed-loop experiment (1e-10), and the theorem y − S0·(y − ŷ) = T_r·r on mismatched
//! plants with output disturbances (proptest, 64 cases, fixed seed, 1e-9 of the signals'
//! scale). Controllers are observer-based state feedback on the model in current-estimator
//! form (so d_y ≠ 0): LQR and Kalman gains from random weights, hence random stable poles.

use nalgebra::DMatrix;
use nomsens_lti::{Discrete, DiscreteSs, StateSpace};
use nomsens_mpc::{Error, LinearController, kalman_predictor_gain, lqr_gain};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn ss(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>) -> DiscreteSs {
    let (p, m) = (c.nrows(), b.ncols());
    StateSpace::new(a, b, c, DMatrix::zeros(p, m), Discrete::new(1.0).unwrap()).unwrap()
}

/// A stable A with spectral radius `radius`, from raw entries.
fn stable(n: usize, raw: &[f64], radius: f64) -> DMatrix<f64> {
    let a = DMatrix::from_row_slice(n, n, &raw[..n * n]);
    let rho = a
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if rho < 1e-9 { a } else { a * (radius / rho) }
}

/// Weight matrix F·Fᵀ + εI from raw entries.
fn weight(n: usize, raw: &[f64], eps: f64) -> DMatrix<f64> {
    let f = DMatrix::from_row_slice(n, n, &raw[..n * n]);
    &f * f.transpose() + DMatrix::identity(n, n) * eps
}

/// Current-estimator LQG on the model: x̂(k|k) = xc + M·(y − C·xc),
/// u = −K·x̂(k|k) + N·r, xc(k+1) = A·x̂(k|k) + B·u.
fn observer_controller(model: &DiscreteSs, raw: &[f64], n_r: &DMatrix<f64>) -> LinearController {
    let (a, b, c) = (model.a(), model.b(), model.c());
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let q = weight(n, raw, 0.1);
    let r = weight(m, &raw[16..], 0.1);
    let qw = weight(n, &raw[32..], 0.1);
    let rv = weight(p, &raw[48..], 0.1);
    let k = lqr_gain(a, b, &q, &r).unwrap();
    let l = kalman_predictor_gain(a, c, &qw, &rv).unwrap();
    // L = A·M for the filter gain M; A may be singular, so M comes from P directly.
    let at = a.transpose();
    let pp = nomsens_mpc::solve_discrete_are(&at, &c.transpose(), &qw, &rv).unwrap();
    let s = c * &pp * c.transpose() + &rv;
    let mg = &pp * c.transpose() * s.try_inverse().unwrap();
    assert!(((a * &mg) - &l).norm() <= 1e-9 * (1.0 + l.norm()));
    let i_mc = DMatrix::identity(n, n) - &mg * c;
    let a_bk = a - b * &k;
    LinearController::new(
        &a_bk * &i_mc,
        b * n_r,
        &a_bk * &mg,
        -(&k * &i_mc),
        n_r.clone(),
        -(&k * &mg),
    )
    .unwrap()
}

/// Runs plant and controller sample by sample: y(k) = C·x(k) + v(k) measured, then u(k).
/// Returns (u, y), sample-major.
fn experiment(
    plant: &DiscreteSs,
    ctl: &LinearController,
    r: &[f64],
    v: &[f64],
    n_samples: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (p, m, nr) = (plant.n_outputs(), plant.n_inputs(), ctl.n_setpoints());
    let mut x = nalgebra::DVector::zeros(plant.n_states());
    let mut xc = nalgebra::DVector::zeros(ctl.n_states());
    let (mut us, mut ys) = (Vec::new(), Vec::new());
    for k in 0..n_samples {
        let rk = nalgebra::DVector::from_column_slice(&r[k * nr..(k + 1) * nr]);
        let y = plant.c() * &x + nalgebra::DVector::from_column_slice(&v[k * p..(k + 1) * p]);
        let u = ctl.c() * &xc + ctl.d_r() * &rk + ctl.d_y() * &y;
        xc = ctl.a() * &xc + ctl.b_r() * &rk + ctl.b_y() * &y;
        x = plant.a() * &x + plant.b() * &u;
        us.extend(u.iter());
        ys.extend(y.iter());
        assert_eq!(u.len(), m);
    }
    (us, ys)
}

fn simulate(sys: &DiscreteSs, u: &[f64]) -> Vec<f64> {
    let n_samples = u.len() / sys.n_inputs();
    let mut y = vec![0.0; n_samples * sys.n_outputs()];
    let mut x = vec![0.0; sys.n_states()];
    sys.simulate_mimo_into(u, &mut y, &mut x).unwrap();
    y
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

fn raw_signal(n: usize, seed: u64) -> Vec<f64> {
    // A deterministic, rich signal: steps and a sum of sines.
    (0..n)
        .map(|k| {
            let t = k as f64;
            ((k / 17 + seed as usize) % 3) as f64 - 1.0 + 0.3 * (0.37 * t + seed as f64).sin()
        })
        .collect()
}

#[test]
fn s0_and_t_r_match_a_sample_by_sample_experiment() {
    let raw: Vec<f64> = (0..96)
        .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
        .collect();
    for (n, p, m) in [(3, 2, 2), (4, 3, 2), (2, 2, 2)] {
        let a = stable(n, &raw, 0.9);
        let b = DMatrix::from_row_slice(n, m, &raw[20..20 + n * m]);
        let c = DMatrix::from_row_slice(p, n, &raw[40..40 + p * n]);
        let model = ss(a, b, c);
        let n_r = DMatrix::from_row_slice(m, p, &raw[60..60 + m * p]);
        let ctl = observer_controller(&model, &raw[3..], &n_r);
        let nominal = ctl.nominal_loop(&model).unwrap();
        assert!(nominal.spectral_radius() < 1.0);
        assert_eq!(nominal.output_sensitivity().n_inputs(), p);
        assert_eq!(nominal.output_sensitivity().n_outputs(), p);
        let n_samples = 300;
        let v = raw_signal(n_samples * p, 1);
        let r = raw_signal(n_samples * p, 2);
        // S0 alone: r = 0; T_r alone: v = 0.
        let (_, y_v) = experiment(&model, &ctl, &vec![0.0; r.len()], &v, n_samples);
        let s0_v = simulate(nominal.output_sensitivity(), &v);
        let err = max_diff(&y_v, &s0_v);
        assert!(
            err <= 1e-10 * max_abs(&y_v).max(1.0),
            "S0 ({n}, {p}, {m}): {err:e}"
        );
        let (_, y_r) = experiment(&model, &ctl, &r, &vec![0.0; v.len()], n_samples);
        let t_r = simulate(nominal.setpoint_response(), &r);
        let err = max_diff(&y_r, &t_r);
        assert!(
            err <= 1e-10 * max_abs(&y_r).max(1.0),
            "T_r ({n}, {p}, {m}): {err:e}"
        );
    }
}

#[test]
fn shapes_and_unstable_loops_are_typed_errors() {
    let z = |r, c| DMatrix::<f64>::zeros(r, c);
    match LinearController::new(z(2, 2), z(2, 2), z(3, 2), z(2, 2), z(2, 2), z(2, 2)) {
        Err(Error::ShapeMismatch {
            field: "b_y",
            expected: (2, 2),
            found: (3, 2),
        }) => {}
        other => panic!("{other:?}"),
    }
    match LinearController::new(z(2, 2), z(2, 2), z(2, 2), z(2, 2), z(2, 3), z(2, 2)) {
        Err(Error::ShapeMismatch {
            field: "d_r",
            expected: (2, 2),
            found: (2, 3),
        }) => {}
        other => panic!("{other:?}"),
    }
    let mut bad = z(2, 2);
    bad[(1, 0)] = f64::NAN;
    assert!(matches!(
        LinearController::new(bad, z(2, 2), z(2, 2), z(2, 2), z(2, 2), z(2, 2)),
        Err(Error::NonFiniteEntry {
            field: "a",
            row: 1,
            col: 0,
            ..
        })
    ));
    let ctl = LinearController::new(z(1, 1), z(1, 2), z(1, 2), z(2, 1), z(2, 2), z(2, 2)).unwrap();
    assert!(matches!(
        ctl.clone().with_offsets(vec![0.0; 3], vec![0.0; 2]),
        Err(Error::ShapeMismatch {
            field: "u_offset",
            ..
        })
    ));
    // A model with three inputs does not fit a controller with two.
    let model3 = ss(DMatrix::identity(1, 1) * 0.5, z(1, 3), z(2, 1));
    assert!(matches!(
        ctl.nominal_loop(&model3),
        Err(Error::ShapeMismatch { field: "c", .. })
    ));
    // Positive feedback d_y = +2·I around a gain-one model drives the loop unstable.
    let model = ss(
        DMatrix::identity(2, 2) * 0.5,
        DMatrix::identity(2, 2) * 0.5,
        DMatrix::identity(2, 2),
    );
    let positive = LinearController::new(
        z(1, 1),
        z(1, 2),
        z(1, 2),
        z(2, 1),
        z(2, 2),
        DMatrix::identity(2, 2) * 2.0,
    )
    .unwrap();
    let rho = positive.nominal_spectral_radius(&model).unwrap();
    assert!((rho - 1.5).abs() < 1e-12, "{rho}");
    assert!(matches!(
        positive.nominal_loop(&model),
        Err(Error::UnstableLoop { spectral_radius }) if (spectral_radius - 1.5).abs() < 1e-12
    ));
    // Direct feedthrough in the model is refused.
    let proper = StateSpace::new(
        DMatrix::identity(2, 2) * 0.5,
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2),
        Discrete::new(1.0).unwrap(),
    )
    .unwrap();
    assert!(matches!(
        positive.nominal_loop(&proper),
        Err(Error::ModelNotStrictlyProper)
    ));
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(0x5e02_2026),
        ..ProptestConfig::default()
    })]

    #[test]
    fn nominal_output_equals_setpoint_response_on_mismatched_plants(
        n_model in 1usize..=4,
        n_plant in 1usize..=5,
        three_outputs in any::<bool>(),
        model_radius in 0.2f64..0.95,
        plant_radius in 0.2f64..0.95,
        model_raw in prop::collection::vec(-1.0f64..1.0, 64),
        plant_raw in prop::collection::vec(-1.0f64..1.0, 64),
        weights_raw in prop::collection::vec(-1.0f64..1.0, 64),
        disturbance_raw in prop::collection::vec(-1.0f64..1.0, 6),
    ) {
        let (p, m) = if three_outputs { (3, 2) } else { (2, 2) };
        let model = ss(
            stable(n_model, &model_raw, model_radius),
            DMatrix::from_row_slice(n_model, m, &model_raw[16..16 + n_model * m]),
            DMatrix::from_row_slice(p, n_model, &model_raw[32..32 + p * n_model]),
        );
        let plant = ss(
            stable(n_plant, &plant_raw, plant_radius),
            DMatrix::from_row_slice(n_plant, m, &plant_raw[25..25 + n_plant * m]),
            DMatrix::from_row_slice(p, n_plant, &plant_raw[40..40 + p * n_plant]),
        );
        let n_r = DMatrix::from_row_slice(m, p, &weights_raw[..m * p]);
        let ctl = observer_controller(&model, &weights_raw, &n_r);
        let nominal = ctl.nominal_loop(&model).unwrap();
        let n_samples = 200;
        let r = raw_signal(n_samples * p, 3);
        let v: Vec<f64> = (0..n_samples * p)
            .map(|i| disturbance_raw[i % p] * if i / p > 60 { 1.0 } else { 0.0 }
                + 0.1 * disturbance_raw[3 + i % 3] * (0.9 * i as f64).cos())
            .collect();
        let (u, y) = experiment(&plant, &ctl, &r, &v, n_samples);
        let y_hat = simulate(&model, &u);
        let residual: Vec<f64> = y.iter().zip(&y_hat).map(|(a, b)| a - b).collect();
        let s0_e = simulate(nominal.output_sensitivity(), &residual);
        let y0: Vec<f64> = y.iter().zip(&s0_e).map(|(a, b)| a - b).collect();
        let t_r = simulate(nominal.setpoint_response(), &r);
        let scale = max_abs(&y).max(max_abs(&t_r)).max(max_abs(&residual)).max(1.0);
        let err = max_diff(&y0, &t_r);
        prop_assert!(err <= 1e-9 * scale, "error {err:e}, scale {scale:e}");
    }
}
