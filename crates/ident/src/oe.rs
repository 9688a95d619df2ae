//! Output-error estimation: y(t) = B(q)/F(q) u(t−nk) + e(t).
//!
//! The cost V(θ) = Σ e(t)², e = y − B/F·u simulated from zero state, is minimised by
//! Levenberg–Marquardt. The Jacobian of ŷ has the columns
//! ∂ŷ/∂b_i = q^(−nk−i+1)·u/F and ∂ŷ/∂f_j = −q^(−j)·ŷ/F (the gradient filtered through
//! 1/F), and each step solves min ‖J δ − e‖² + λ‖D δ‖² by QR (D the Jacobian column norms,
//! Marquardt's scaling). Steps that would make F unstable are refused and the damping is
//! raised (a step back along a shorter, more gradient-like direction); the start is an ARX
//! fit or an instrumental-variable refinement of it, whichever simulates better, with any
//! unstable root of F reflected into the unit circle.

use faer::Mat;
use faer::prelude::{Solve, SolveLstsq};
use nomsens_lti::{Complex, DiscreteTf, poly};

use crate::linear::arx;
use crate::lstsq::{self, LaggedColumn, LaggedRegression};
use crate::model::{
    ArxOrders, DiagnosticsInput, Fit, ModelStructure, OeOptions, OeOrders, SolveMethod, StopReason,
};
use crate::signal::{filter_inverse, fit_percent, is_stable_monic, simulate_rational};
use crate::{Error, IdData, Result};

fn check_oe_orders(orders: OeOrders, n_samples: usize) -> Result<()> {
    crate::linear::check_lagged_orders(n_samples, ("nf", orders.nf), orders.nb, orders.nk)
        .map(|_| ())
}

/// Estimates an output-error model by Levenberg–Marquardt from an ARX/IV start.
///
/// The diagnostics report the iterations, whether a stopping rule other than the
/// iteration limit ended it ([`Diagnostics::converged`](crate::Diagnostics::converged)) and
/// which ([`StopReason`]).
pub fn oe(data: &IdData<'_>, orders: OeOrders, options: &OeOptions) -> Result<Fit> {
    options.validate()?;
    check_oe_orders(orders, data.n_samples())?;
    data.check_input_varies()?;
    let (b, f) = oe_start(data, orders)?;
    minimise(data, orders, options, b, f)
}

/// Estimates an output-error model by Levenberg–Marquardt from a given start.
///
/// `initial` must have `nb` numerator and `nf + 1` denominator coefficients and delay `nk`
/// (otherwise [`Error::InvalidOrders`]); an unstable F is reflected into the unit circle.
pub fn oe_from(
    data: &IdData<'_>,
    orders: OeOrders,
    options: &OeOptions,
    initial: &DiscreteTf,
) -> Result<Fit> {
    options.validate()?;
    check_oe_orders(orders, data.n_samples())?;
    data.check_input_varies()?;
    if initial.num().len() != orders.nb {
        return Err(Error::InvalidOrders {
            field: "initial.num",
            value: initial.num().len(),
            reason: "the initial numerator must have nb coefficients",
        });
    }
    if initial.den().len() != orders.nf + 1 {
        return Err(Error::InvalidOrders {
            field: "initial.den",
            value: initial.den().len(),
            reason: "the initial denominator must have nf + 1 coefficients",
        });
    }
    if initial.delay() != orders.nk {
        return Err(Error::InvalidOrders {
            field: "initial.delay",
            value: initial.delay(),
            reason: "the initial delay must equal nk",
        });
    }
    let f = stabilised(&initial.den()[1..])?;
    minimise(data, orders, options, initial.num().to_vec(), f)
}

/// Reflects roots of 1 + f1 z⁻¹ + … outside the unit circle to 1/z̄ (and pulls roots on it
/// slightly inside), returning [f1, …].
fn stabilised(f: &[f64]) -> Result<Vec<f64>> {
    if is_stable_monic(f) {
        return Ok(f.to_vec());
    }
    let poly_desc: Vec<f64> = std::iter::once(1.0).chain(f.iter().copied()).collect();
    let roots = poly::roots(&poly_desc, "den")?;
    let reflected: Vec<Complex<f64>> = roots
        .iter()
        .map(|&r| {
            let m = r.norm();
            if m > 1.0 {
                r / (m * m)
            } else if m == 1.0 {
                r * 0.99
            } else {
                r
            }
        })
        .collect();
    let mut out = poly::from_roots(&reflected);
    out.resize(f.len() + 1, 0.0);
    Ok(out[1..].to_vec())
}

fn simulation_cost(b: &[f64], f: &[f64], nk: usize, data: &IdData<'_>, buffer: &mut [f64]) -> f64 {
    simulate_rational(b, f, nk, data.u(), buffer);
    data.y()
        .iter()
        .zip(buffer.iter())
        .map(|(y, s)| (y - s).powi(2))
        .sum()
}

/// The start: ARX(nf, nb, nk), then one instrumental-variable step with the ARX model's
/// simulated output as instruments; the better simulating of the two (after stabilising F).
fn oe_start(data: &IdData<'_>, orders: OeOrders) -> Result<(Vec<f64>, Vec<f64>)> {
    let (b_arx, f_arx) = arx_start(data, orders)?;
    let mut buffer = vec![0.0; data.n_samples()];
    let cost_arx = simulation_cost(&b_arx, &f_arx, orders.nk, data, &mut buffer);
    // `buffer` now holds the ARX model's simulated output: the instruments.
    let instruments = buffer.clone();
    let Some((b_iv, f_iv)) = instrumental_variable(data, orders, &instruments) else {
        return Ok((b_arx, f_arx));
    };
    let f_iv = stabilised(&f_iv)?;
    let cost_iv = simulation_cost(&b_iv, &f_iv, orders.nk, data, &mut buffer);
    if cost_iv.is_finite() && cost_iv < cost_arx {
        Ok((b_iv, f_iv))
    } else {
        Ok((b_arx, f_arx))
    }
}

/// ARX(nf, nb, nk), or, when that regressor is rank deficient (an over-parameterised model
/// on noise-free data, where B and F would share roots), the largest lower-order ARX that
/// is not, padded with zero coefficients: Levenberg–Marquardt then moves from there.
fn arx_start(data: &IdData<'_>, orders: OeOrders) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut last_error = None;
    for reduction in 0..=orders.nf.max(orders.nb - 1) {
        let na = orders.nf.saturating_sub(reduction);
        let nb = orders.nb.saturating_sub(reduction).max(1);
        match arx(
            data,
            ArxOrders {
                na,
                nb,
                nk: orders.nk,
            },
        ) {
            Ok(fit) => {
                let theta = &fit.diagnostics().parameters;
                let mut f = stabilised(&theta[..na])?;
                f.resize(orders.nf, 0.0);
                let mut b = theta[na..].to_vec();
                b.resize(orders.nb, 0.0);
                return Ok((b, f));
            }
            Err(error @ Error::RankDeficient { .. }) => last_error = Some(error),
            Err(error) => return Err(error),
        }
    }
    Err(last_error.unwrap_or(Error::NoCandidates))
}

/// Solves Σ ζ(t) φ(t)ᵀ θ = Σ ζ(t) y(t) with φ(t) = [u(t−nk), …, −y(t−1), …] and the
/// instruments ζ(t) = [u(t−nk), …, −x(t−1), …]; `None` when the system is singular.
fn instrumental_variable(
    data: &IdData<'_>,
    orders: OeOrders,
    x: &[f64],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (u, y) = (data.u(), data.y());
    let p = orders.nb + orders.nf;
    let first_row = orders.nf.max(orders.nk + orders.nb - 1);
    let mut m = Mat::<f64>::zeros(p, p);
    let mut v = Mat::<f64>::zeros(p, 1);
    let mut phi = vec![0.0; p];
    let mut zeta = vec![0.0; p];
    for t in first_row..y.len() {
        for i in 0..orders.nb {
            phi[i] = u[t - orders.nk - i];
            zeta[i] = phi[i];
        }
        for j in 0..orders.nf {
            phi[orders.nb + j] = -y[t - 1 - j];
            zeta[orders.nb + j] = -x[t - 1 - j];
        }
        for r in 0..p {
            for c in 0..p {
                m[(r, c)] += zeta[r] * phi[c];
            }
            v[(r, 0)] += zeta[r] * y[t];
        }
    }
    let theta = m.col_piv_qr().solve(&v);
    let theta: Vec<f64> = (0..p).map(|i| theta[(i, 0)]).collect();
    if theta.iter().all(|c| c.is_finite()) {
        Some((theta[..orders.nb].to_vec(), theta[orders.nb..].to_vec()))
    } else {
        None
    }
}

/// Levenberg–Marquardt on the simulation error from the stable start (b, f).
fn minimise(
    data: &IdData<'_>,
    orders: OeOrders,
    options: &OeOptions,
    mut b: Vec<f64>,
    mut f: Vec<f64>,
) -> Result<Fit> {
    let (u, y) = (data.u(), data.y());
    let n = data.n_samples();
    let (nb, nf, nk) = (orders.nb, orders.nf, orders.nk);
    let p = nb + nf;
    let tol = options.tolerance;
    let y_norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
    // A residual this small is rounding noise in the simulation: nothing is left to fit.
    let rounding_level = 1e3 * f64::EPSILON * y_norm.max(f64::MIN_POSITIVE);

    // Buffers allocated once: the iteration itself does not allocate per sample.
    let mut y_sim = vec![0.0; n];
    let mut y_trial = vec![0.0; n];
    let mut error = vec![0.0; n];
    let mut u_filtered = vec![0.0; n];
    let mut y_filtered = vec![0.0; n];
    let mut b_trial = vec![0.0; nb];
    let mut f_trial = vec![0.0; nf];

    let mut cost = simulation_cost(&b, &f, nk, data, &mut y_sim);
    if !cost.is_finite() {
        return Err(Error::OeFailed {
            iteration: 0,
            reason: "the start model's simulation is not finite",
        });
    }
    let mut lambda = options.initial_damping;
    let mut iterations = 0;
    let mut stop_reason = StopReason::MaxIterations;

    while iterations < options.max_iterations {
        if cost.sqrt() <= rounding_level {
            stop_reason = StopReason::ResidualAtRoundingLevel;
            break;
        }
        iterations += 1;
        let jacobian_factor = jacobian_factor_at(
            &f,
            orders,
            u,
            y,
            &y_sim,
            &mut error,
            &mut u_filtered,
            &mut y_filtered,
        );
        let r = jacobian_factor.as_ref().submatrix(0, 0, p, p);
        let z = jacobian_factor.as_ref().submatrix(0, p, p, 1);
        // Column norms of J equal those of R, since J = Q R.
        let scale: Vec<f64> = (0..p)
            .map(|j| (0..=j).map(|i| r[(i, j)].powi(2)).sum::<f64>().sqrt())
            .collect();
        if scale.iter().any(|&s| s <= 0.0 || !s.is_finite()) {
            return Err(Error::OeFailed {
                iteration: iterations,
                reason: "a Jacobian column vanished or is not finite: the input does not excite the model",
            });
        }
        // First-order optimality: the cosine between e and each Jacobian column,
        // gᵢ/(‖Jᵢ‖‖e‖) with g = Jᵀe = Rᵀz.
        let e_norm = cost.sqrt();
        let gradient_cosine = (0..p)
            .map(|j| {
                ((0..=j).map(|i| r[(i, j)] * z[(i, 0)]).sum::<f64>() / (scale[j] * e_norm)).abs()
            })
            .fold(0.0, f64::max);
        if gradient_cosine <= tol {
            stop_reason = StopReason::GradientTolerance;
            break;
        }

        let mut accepted = None;
        while lambda <= 1e16 {
            let sqrt_lambda = lambda.sqrt();
            let mut stacked = Mat::<f64>::zeros(2 * p, p);
            let mut rhs = Mat::<f64>::zeros(2 * p, 1);
            for j in 0..p {
                for i in 0..=j {
                    stacked[(i, j)] = r[(i, j)];
                }
                stacked[(p + j, j)] = sqrt_lambda * scale[j];
                rhs[(j, 0)] = z[(j, 0)];
            }
            let step = stacked.qr().solve_lstsq(&rhs);
            for i in 0..nb {
                b_trial[i] = b[i] + step[(i, 0)];
            }
            for j in 0..nf {
                f_trial[j] = f[j] + step[(nb + j, 0)];
            }
            if !is_stable_monic(&f_trial) {
                lambda *= 10.0;
                continue;
            }
            let trial_cost = simulation_cost(&b_trial, &f_trial, nk, data, &mut y_trial);
            if trial_cost.is_finite() && trial_cost < cost {
                let step_norm = (0..p).map(|i| step[(i, 0)].powi(2)).sum::<f64>().sqrt();
                accepted = Some((trial_cost, step_norm, lambda));
                break;
            }
            lambda *= 10.0;
        }
        let Some((trial_cost, step_norm, used_lambda)) = accepted else {
            stop_reason = StopReason::DampingLimit;
            break;
        };
        let relative_decrease = (cost - trial_cost) / cost;
        let theta_norm = b.iter().chain(f.iter()).map(|v| v * v).sum::<f64>().sqrt();
        std::mem::swap(&mut b, &mut b_trial);
        std::mem::swap(&mut f, &mut f_trial);
        std::mem::swap(&mut y_sim, &mut y_trial);
        cost = trial_cost;
        lambda = (used_lambda / 10.0).max(1e-12);
        if step_norm <= tol * (theta_norm + tol) {
            stop_reason = StopReason::StepTolerance;
            break;
        }
        if relative_decrease <= tol && used_lambda <= 1.0 {
            stop_reason = StopReason::CostTolerance;
            break;
        }
    }
    let converged = stop_reason != StopReason::MaxIterations;

    let model = DiscreteTf::new(
        b.clone(),
        std::iter::once(1.0).chain(f.iter().copied()).collect(),
        data.sample_time(),
    )?
    .with_delay(nk);
    // The diagnostics describe the Jacobian at the final parameters.
    let jacobian_factor = jacobian_factor_at(
        &f,
        orders,
        u,
        y,
        &y_sim,
        &mut error,
        &mut u_filtered,
        &mut y_filtered,
    );
    let condition = lstsq::condition_number(jacobian_factor.as_ref().submatrix(0, 0, p, p));
    let rank = jacobian_rank(&jacobian_factor, n, p);
    let diagnostics = DiagnosticsInput {
        residual_sum_of_squares: cost,
        rank,
        n_parameters: p,
        n_rows: n,
        condition_estimate: condition,
        fit_percent: fit_percent(y, &y_sim),
        iterations,
        converged,
        stop_reason,
        method: SolveMethod::LevenbergMarquardt,
        parameters: b.iter().chain(f.iter()).copied().collect(),
    }
    .finish();
    Ok(Fit {
        model,
        structure: ModelStructure::Oe(orders),
        diagnostics,
    })
}

fn jacobian_rank(factor: &Mat<f64>, n_rows: usize, p: usize) -> usize {
    let r = factor.as_ref().submatrix(0, 0, p, p);
    let pivoted = r.col_piv_qr();
    let diag = pivoted.R();
    let largest = diag[(0, 0)].abs();
    let tolerance = lstsq::rank_tolerance(n_rows, p);
    (0..p)
        .take_while(|&i| diag[(i, i)].abs() > tolerance * largest)
        .count()
}

/// The triangular factor of [J | e] at the parameters whose simulation is `y_sim`, with
/// J = ∂ŷ/∂θ: columns q^(−nk−i)·u/F for B and −q^(−j)·ŷ/F for F.
#[allow(clippy::too_many_arguments)]
fn jacobian_factor_at(
    f: &[f64],
    orders: OeOrders,
    u: &[f64],
    y: &[f64],
    y_sim: &[f64],
    error: &mut [f64],
    u_filtered: &mut [f64],
    y_filtered: &mut [f64],
) -> Mat<f64> {
    for t in 0..y.len() {
        error[t] = y[t] - y_sim[t];
    }
    filter_inverse(f, u, u_filtered);
    filter_inverse(f, y_sim, y_filtered);
    let mut columns = Vec::with_capacity(orders.nb + orders.nf);
    for i in 0..orders.nb {
        columns.push(LaggedColumn {
            signal: u_filtered,
            lag: orders.nk + i,
            sign: 1.0,
        });
    }
    for j in 1..=orders.nf {
        columns.push(LaggedColumn {
            signal: y_filtered,
            lag: j,
            sign: -1.0,
        });
    }
    let regression = LaggedRegression {
        columns,
        target: error,
        first_row: 0,
    };
    lstsq::triangular_factor(&regression)
}
