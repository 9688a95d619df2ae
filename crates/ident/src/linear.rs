//! FIR and ARX estimation by linear least squares.

use nomsens_lti::DiscreteTf;

use crate::lstsq::{self, LaggedColumn, LaggedRegression};
use crate::model::{
    ArxOrders, DiagnosticsInput, FirOrders, Fit, LstsqSolver, ModelStructure, StopReason,
};
use crate::signal::{fit_percent, simulate_fir};
use crate::{Error, IdData, Result};

pub(crate) fn arx_regression<'s>(
    u: &'s [f64],
    y: &'s [f64],
    orders: ArxOrders,
) -> LaggedRegression<'s> {
    let mut columns = Vec::with_capacity(orders.na + orders.nb);
    for lag in 1..=orders.na {
        columns.push(LaggedColumn {
            signal: y,
            lag,
            sign: -1.0,
        });
    }
    for i in 0..orders.nb {
        columns.push(LaggedColumn {
            signal: u,
            lag: orders.nk + i,
            sign: 1.0,
        });
    }
    LaggedRegression {
        columns,
        target: y,
        first_row: orders.na.max(orders.nk + orders.nb - 1),
    }
}

/// The most parameters a model may have. The streaming QR holds a (9p)×p block and the
/// structured path a p×p Gram matrix, so this bounds memory (about 300 MB at the limit);
/// an order beyond it is an input error, not a problem to allocate for.
pub const MAX_PARAMETERS: usize = 2000;

fn too_large(field: &'static str, value: usize) -> Error {
    Error::InvalidOrders {
        field,
        value,
        reason: "the orders exceed MAX_PARAMETERS (2000) parameters or overflow",
    }
}

/// Checks lag orders before anything is allocated: `n_lagged` output (or F) lags, `nb`
/// numerator coefficients from delay `nk`. Returns (parameters, first full regression row);
/// fails with [`Error::InvalidOrders`] on overflow or more than [`MAX_PARAMETERS`]
/// parameters, and [`Error::TooFewSamples`] when no more rows than parameters remain.
pub(crate) fn check_lagged_orders(
    n_samples: usize,
    (lag_field, n_lagged): (&'static str, usize),
    nb: usize,
    nk: usize,
) -> Result<(usize, usize)> {
    if nb == 0 {
        return Err(Error::InvalidOrders {
            field: "nb",
            value: 0,
            reason: "the numerator needs at least one coefficient",
        });
    }
    let p = n_lagged
        .checked_add(nb)
        .ok_or_else(|| too_large(lag_field, n_lagged))?;
    if p > MAX_PARAMETERS {
        return Err(too_large(
            if n_lagged >= nb { lag_field } else { "nb" },
            n_lagged.max(nb),
        ));
    }
    let last_input_lag = nk.checked_add(nb - 1).ok_or_else(|| too_large("nk", nk))?;
    let first_row = n_lagged.max(last_input_lag);
    let n_rows = n_samples.saturating_sub(first_row);
    if n_rows <= p {
        return Err(Error::TooFewSamples {
            n_samples,
            n_rows,
            n_parameters: p,
        });
    }
    Ok((p, first_row))
}

fn check_arx_orders(orders: ArxOrders, n_samples: usize) -> Result<()> {
    check_lagged_orders(n_samples, ("na", orders.na), orders.nb, orders.nk).map(|_| ())
}

/// Estimates an FIR model y(t) = b1 u(t−nk) + … + b_L u(t−nk−L+1) + e(t) by QR least
/// squares over the samples with a full regressor (t ≥ nk + L − 1).
pub fn fir(data: &IdData<'_>, orders: FirOrders) -> Result<Fit> {
    fir_with_solver(data, orders, LstsqSolver::Auto)
}

/// [`fir`] with a choice of least-squares algorithm.
pub fn fir_with_solver(data: &IdData<'_>, orders: FirOrders, solver: LstsqSolver) -> Result<Fit> {
    if orders.length == 0 {
        return Err(Error::InvalidOrders {
            field: "length",
            value: 0,
            reason: "an FIR model needs at least one coefficient",
        });
    }
    let arx_orders = ArxOrders {
        na: 0,
        nb: orders.length,
        nk: orders.nk,
    };
    let mut fit = arx_with_solver(data, arx_orders, solver)?;
    fit.structure = ModelStructure::Fir(orders);
    Ok(fit)
}

/// Estimates an ARX model A(q) y(t) = B(q) u(t−nk) + e(t) by QR least squares over the
/// samples with a full regressor (t ≥ max(na, nk + nb − 1)).
///
/// The regressor φ(t) = [−y(t−1), …, −y(t−na), u(t−nk), …, u(t−nk−nb+1)] is reduced by a
/// streaming Householder QR, and the solution comes from a column-pivoted QR of its
/// triangular factor; a numerical rank below na + nb is [`Error::RankDeficient`].
pub fn arx(data: &IdData<'_>, orders: ArxOrders) -> Result<Fit> {
    arx_with_solver(data, orders, LstsqSolver::Auto)
}

/// [`arx`] with a choice of least-squares algorithm.
pub fn arx_with_solver(data: &IdData<'_>, orders: ArxOrders, solver: LstsqSolver) -> Result<Fit> {
    check_arx_orders(orders, data.n_samples())?;
    data.check_input_varies()?;
    let regression = arx_regression(data.u(), data.y(), orders);
    let solution = lstsq::solve(&regression, solver)?;
    let a = &solution.theta[..orders.na];
    let b = &solution.theta[orders.na..];
    let den: Vec<f64> = std::iter::once(1.0).chain(a.iter().copied()).collect();
    let model = DiscreteTf::new(b.to_vec(), den, data.sample_time())?.with_delay(orders.nk);
    let simulated = if orders.na == 0 {
        let mut out = vec![0.0; data.n_samples()];
        simulate_fir(b, orders.nk, data.u(), &mut out);
        out
    } else {
        model.filter(data.u())
    };
    let fit_percent = fit_percent(data.y(), &simulated);
    let diagnostics = DiagnosticsInput {
        residual_sum_of_squares: solution.residual_norm.powi(2),
        rank: solution.rank,
        n_parameters: orders.na + orders.nb,
        n_rows: solution.n_rows,
        condition_estimate: solution.condition,
        fit_percent,
        iterations: 0,
        converged: true,
        stop_reason: StopReason::Direct,
        method: solution.method,
        parameters: solution.theta,
    }
    .finish();
    Ok(Fit {
        model,
        structure: ModelStructure::Arx(orders),
        diagnostics,
    })
}
