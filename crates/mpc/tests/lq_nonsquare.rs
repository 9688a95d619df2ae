//! The LQ MPC on non-square models: with more outputs than inputs its steady state puts
//! the outputs nearest the set-points in the output weight (weighted least squares), with
//! more inputs than outputs it reaches the set-points with the smallest inputs in the input
//! weight (weighted minimum norm). Each is checked by the optimality condition that
//! characterises it, on the steady state of the nominal set-point response T_r and of the
//! controller run through `step`/`update` on its own model.

use nalgebra::{DMatrix, DVector};
use nomsens_mpc::{KalmanGain, LqMpc, LqMpcConfig};

/// A stable model with `n_outputs` outputs and `n_inputs` inputs (4 states), weights Qs
/// and Rs diagonal and unequal, no offsets or limits.
fn config(n_outputs: usize, n_inputs: usize) -> LqMpcConfig {
    let n = 4;
    let a = DMatrix::from_fn(n, n, |i, j| match (i, j) {
        _ if i == j => 0.6 + 0.08 * i as f64,
        _ if j == i + 1 => 0.1,
        _ => 0.0,
    });
    let b = DMatrix::from_fn(n, n_inputs, |i, j| 0.3 + 0.2 * ((i * 3 + j * 5) % 4) as f64);
    let c = DMatrix::from_fn(n_outputs, n, |i, j| {
        if (i + j) % 3 == 0 {
            1.0
        } else {
            0.4 * j as f64
        }
    });
    LqMpcConfig {
        a,
        b,
        c,
        bd: DMatrix::zeros(n, n_outputs),
        cd: DMatrix::identity(n_outputs, n_outputs),
        kalman_gain: KalmanGain::FromCovariances {
            process: DMatrix::identity(n + n_outputs, n + n_outputs) * 0.1,
            measurement: DMatrix::identity(n_outputs, n_outputs),
        },
        output_weight: DMatrix::from_diagonal(&DVector::from_fn(n_outputs, |i, _| 1.0 + i as f64)),
        input_weight: DMatrix::from_diagonal(&DVector::from_fn(n_inputs, |i, _| {
            0.5 + 2.0 * i as f64
        })),
        u_offset: vec![0.0; n_inputs],
        y_offset: vec![0.0; n_outputs],
        u_min: vec![f64::NEG_INFINITY; n_inputs],
        u_max: vec![f64::INFINITY; n_inputs],
        sample_time: 1.0,
    }
}

/// The steady-state gain C(I − A)⁻¹B.
fn dc_gain(config: &LqMpcConfig) -> DMatrix<f64> {
    let n = config.a.nrows();
    let inv = (DMatrix::identity(n, n) - &config.a).try_inverse().unwrap();
    &config.c * inv * &config.b
}

/// The controller run on its own model for a constant set-point `r` and a constant output
/// disturbance `v`, through `step`/`update`: the final (u, y).
fn settle(mpc: &LqMpc, config: &LqMpcConfig, r: &[f64], v: &[f64]) -> (DVector<f64>, DVector<f64>) {
    let (p, m) = (config.c.nrows(), config.b.ncols());
    let mut state = mpc.new_state();
    let mut x = DVector::zeros(config.a.nrows());
    let mut u = vec![0.0; m];
    let mut y = DVector::zeros(p);
    for _ in 0..2000 {
        y = &config.c * &x + DVector::from_column_slice(v);
        mpc.step(&state, r, &mut u).unwrap();
        mpc.update(&mut state, &u, y.as_slice()).unwrap();
        x = &config.a * &x + &config.b * DVector::from_column_slice(&u);
    }
    (DVector::from_column_slice(&u), y)
}

/// More outputs (3) than inputs (2): at steady state Gᵀ·Qs·(y − r) = 0 (the weighted
/// least-squares normal equations), while y ≠ r; the same through T_r(1).
#[test]
fn more_outputs_than_inputs_gives_the_least_squares_target() {
    let config = config(3, 2);
    let mpc = LqMpc::new(config.clone()).unwrap();
    let g = dc_gain(&config);
    let r = [1.0, -0.5, 0.8];
    let v = [0.2, 0.1, -0.3];
    let (u, y) = settle(&mpc, &config, &r, &v);
    let error = &y - DVector::from_column_slice(&r);
    let normal = g.transpose() * &config.output_weight * &error;
    assert!(normal.amax() <= 1e-9 * error.amax(), "{normal}");
    assert!(
        error.amax() > 1e-2,
        "the set-points are reachable: not a least-squares case"
    );
    // The same steady state from the unconstrained law's set-point response.
    let nominal = mpc.nominal_loop().unwrap();
    let t_r = nominal.setpoint_response();
    let mut state = vec![0.0; t_r.n_states()];
    let n_samples = 2000;
    let input: Vec<f64> = (0..n_samples).flat_map(|_| r).collect();
    let mut out = vec![0.0; n_samples * 3];
    t_r.simulate_mimo_into(&input, &mut out, &mut state)
        .unwrap();
    let y_tr = DVector::from_column_slice(&out[(n_samples - 1) * 3..]);
    let normal_tr =
        g.transpose() * &config.output_weight * (&y_tr - DVector::from_column_slice(&r));
    assert!(normal_tr.amax() <= 1e-9, "{normal_tr}");
    assert!(u.iter().all(|v| v.is_finite()));
}

/// More inputs (3) than outputs (2): at steady state y = r, and Rs·u lies in the range of
/// Gᵀ (the weighted minimum-norm condition: Rs·u = Gᵀ·μ), with and without a disturbance
/// (here Bd = 0, so the disturbance moves the target's outputs, not its states).
#[test]
fn more_inputs_than_outputs_gives_the_minimum_norm_target() {
    let config = config(2, 3);
    let mpc = LqMpc::new(config.clone()).unwrap();
    let g = dc_gain(&config);
    // The projection onto the orthogonal complement of range(Gᵀ).
    let gt = g.transpose();
    let projection = DMatrix::identity(3, 3) - &gt * (&g * &gt).try_inverse().unwrap() * &g;
    for v in [[0.0, 0.0], [0.3, -0.2]] {
        let r = [1.0, -0.5];
        let (u, y) = settle(&mpc, &config, &r, &v);
        let offset = (&y - DVector::from_column_slice(&r)).amax();
        assert!(offset <= 1e-9, "offset {offset:e}");
        let residual = &projection * (&config.input_weight * &u);
        assert!(residual.amax() <= 1e-9 * u.amax(), "{residual}");
        // Not the plain minimum norm (Rs ≠ I moves it): the check can fail.
        assert!((&projection * &u).amax() > 1e-3 * u.amax());
    }
}

/// A gain beyond f64's range (an input column of 1e193 on a four-state model): G·Rs⁻¹·Gᵀ
/// overflows. The target is refused with the matrix named, not an SVD of infinities (which
/// panicked in nalgebra's sort: "Singular value was NaN").
#[test]
fn a_steady_state_gain_beyond_the_range_of_f64_is_refused_by_name() {
    for (n_outputs, n_inputs, matrix) in [(2, 3, "G·Rs⁻¹·Gᵀ"), (3, 2, "Gᵀ·Qs·G")] {
        let mut config = config(n_outputs, n_inputs);
        config.b[(0, n_inputs - 1)] = 9.342170844539196e192;
        match LqMpc::new(config) {
            Err(nomsens_mpc::Error::TargetNotFinite { matrix: found }) => {
                assert_eq!(found, matrix)
            }
            other => panic!("{n_outputs} × {n_inputs}: {other:?}"),
        }
    }
}
