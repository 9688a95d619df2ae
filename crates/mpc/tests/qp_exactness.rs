//! A constrained step's moves are its QP's exact minimiser, not an interior-point iterate:
//! where clarabel solves a step, the active set of its solution is certified and its exact
//! minimiser replaces clarabel's (polishing). Checked at every step that needed clarabel,
//! on the paper's DMC with preview and binding input and rate bounds on a mismatched,
//! noisy loop, against the test's own QP in move coordinates solved exactly by a primal
//! active-set method (another algorithm than the controller's certificate).
//!
//! # Tolerance
//! The test solves its final working set's KKT system by LU; the controller its Cholesky
//! and Schur-complement solves: both are exact to
//! rounding on a QP whose Hessian's condition number is about 1e6 here, so the moves
//! agree to 1e-10 of the input range.
//! Clarabel's own iterate stops within 1e-8 of optimality (its moves a few 1e-6 of the
//! range away here), which the comparison would reject.

mod common;

use common::{FAST_MOVE_SUPPRESSION, model1, model3, paper_config, setpoint_steps};
use nalgebra::{DMatrix, DVector};
use nomsens_mpc::{Bounds, Constraints, DmcConfig, MimoDmc, WeightConvention, gaussian_noise};

const U_MIN: f64 = -0.2;
const U_MAX: f64 = 0.55;
const RATE: f64 = 0.08;

/// The exact minimiser of q‖e − A·Δu‖² + λ‖Δu‖² subject to the input bounds on
/// u(k−1) + Σ_{i≤l} Δu_i and the rate bounds on Δu_l: a primal active-set method
/// (Nocedal and Wright, Algorithm 16.3) from Δu = 0 (feasible: u(k−1) is within its
/// bounds), its final working set's KKT system then solved afresh by LU.
fn exact_moves(
    a: &DMatrix<f64>,
    q: f64,
    lambda: f64,
    error: &DVector<f64>,
    previous: f64,
) -> DVector<f64> {
    let m = a.ncols();
    let h = a.transpose() * a * q + DMatrix::identity(m, m) * lambda;
    let c = -(a.transpose() * error * q);
    // Rows g·Δu ≤ b.
    let mut rows: Vec<(DVector<f64>, f64)> = Vec::new();
    for l in 0..m {
        let cumulative = DVector::from_fn(m, |i, _| if i <= l { 1.0 } else { 0.0 });
        rows.push((cumulative.clone(), U_MAX - previous));
        rows.push((-cumulative, previous - U_MIN));
        let unit = DVector::from_fn(m, |i, _| if i == l { 1.0 } else { 0.0 });
        rows.push((unit.clone(), RATE));
        rows.push((-unit, RATE));
    }
    let mut z = DVector::zeros(m);
    let mut working: Vec<usize> = Vec::new();
    for _ in 0..200 {
        // The step p to the minimiser on the working set, and its multipliers.
        let gradient = &h * &z + &c;
        let (p, multipliers) = kkt(&h, &gradient, &rows, &working, |_| 0.0);
        if p.norm() <= 1e-13 * (1.0 + z.norm()) {
            match multipliers
                .iter()
                .enumerate()
                .min_by(|x, y| x.1.total_cmp(y.1))
                .filter(|(_, l)| **l < 0.0)
            {
                Some((i, _)) => {
                    working.remove(i);
                    continue;
                }
                None => {
                    let (z, _) = kkt(&h, &c, &rows, &working, |row| rows[row].1);
                    return z;
                }
            }
        }
        let mut alpha = 1.0;
        let mut blocking = None;
        for (i, (g, b)) in rows.iter().enumerate() {
            let gp = g.dot(&p);
            if !working.contains(&i) && gp > 0.0 {
                let ratio = (b - g.dot(&z)) / gp;
                if ratio < alpha {
                    alpha = ratio.max(0.0);
                    blocking = Some(i);
                }
            }
        }
        z += p * alpha;
        if let Some(i) = blocking {
            working.push(i);
        }
    }
    panic!("the active-set method did not converge");
}

/// The solution (z, λ) of [H Gᵀ; G 0]·[z; λ] = [−c; b] on the working-set rows, with
/// b_i = `rhs(row)`.
fn kkt(
    h: &DMatrix<f64>,
    c: &DVector<f64>,
    rows: &[(DVector<f64>, f64)],
    working: &[usize],
    rhs: impl Fn(usize) -> f64,
) -> (DVector<f64>, DVector<f64>) {
    let (m, k) = (h.nrows(), working.len());
    let mut system = DMatrix::zeros(m + k, m + k);
    system.view_mut((0, 0), (m, m)).copy_from(h);
    let mut right = DVector::zeros(m + k);
    right.rows_mut(0, m).copy_from(&(-c));
    for (a, &row) in working.iter().enumerate() {
        for i in 0..m {
            system[(m + a, i)] = rows[row].0[i];
            system[(i, m + a)] = rows[row].0[i];
        }
        right[m + a] = rhs(row);
    }
    let solution = system
        .lu()
        .solve(&right)
        .expect("independent working-set rows");
    (
        solution.rows(0, m).into_owned(),
        solution.rows(m, k).into_owned(),
    )
}

#[test]
fn constrained_moves_are_the_qp_minimiser() {
    let config = DmcConfig {
        preview: true,
        constraints: Some(Constraints {
            input: Bounds::new(U_MIN, U_MAX),
            rate: Bounds::symmetric(RATE),
            output: Bounds::UNBOUNDED,
            output_slack_weight: 1.0,
        }),
        ..paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear)
    };
    let dmc = MimoDmc::siso(config, &model1()).unwrap();
    let s: Vec<f64> = std::iter::once(0.0)
        .chain(dmc.step_coefficients(0, 0).iter().copied())
        .collect();
    let step = |idx: usize| s[idx.min(s.len() - 1)];
    let a = dmc.dynamic_matrix();
    let (q, lambda) = (
        dmc.cv_weights_effective()[0],
        dmc.move_weights_effective()[0],
    );
    let p = a.nrows();
    let n_samples = 700;
    let setpoint = setpoint_steps(n_samples, 100);
    let noise = gaussian_noise(n_samples, 0.01, 7).unwrap();
    let plant = model3().to_ss().unwrap();
    let mut state = dmc.new_state().unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let (mut moves, mut previous) = (Vec::new(), 0.0);
    let (mut worst, mut checked) = (0.0f64, 0);
    for k in 0..n_samples {
        let y = (plant.c() * &x)[0] + 0.3 * f64::from(k >= 520) + noise[k];
        let u = dmc.step(&mut state, &[y], &setpoint[k..]).unwrap()[0];
        if state.qp_iterations().is_some_and(|i| i > 0) {
            // The free response from the plain bias and the past moves, against the
            // previewed set-points r(k+t) (the last one held).
            let error = DVector::from_fn(p, |row, _| {
                let t = row + 1;
                let r = setpoint[(k + t).min(n_samples - 1)];
                let free = y
                    + (1..s.len() - 1)
                        .take(k)
                        .map(|lag| (step(lag + t) - step(lag)) * moves[k - lag])
                        .sum::<f64>();
                r - free
            });
            let exact = exact_moves(a, q, lambda, &error, previous);
            worst = worst.max((u - previous - exact[0]).abs());
            checked += 1;
        }
        moves.push(u - previous);
        previous = u;
        x = plant.a() * &x + plant.b() * u;
    }
    assert!(checked >= 3, "only {checked} steps needed clarabel");
    assert!(
        worst <= 1e-10 * (U_MAX - U_MIN),
        "largest move error {worst:e}"
    );
}
