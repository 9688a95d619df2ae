//! Order selection for FIR length and ARX orders.

use crate::linear::{arx, fir};
use crate::model::{ArxOrders, FirOrders, Fit};
use crate::signal::equation_error;
use crate::{Error, IdData, Result};

/// How candidate orders are scored; the lowest score wins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OrderCriterion {
    /// Akaike: N·ln(loss) + 2p on the whole data.
    Aic,
    /// Schwarz/Bayes: N·ln(loss) + p·ln N on the whole data (penalises orders more than AIC
    /// for N > 7, so it is consistent).
    Bic,
    /// Estimate on the first `estimation_fraction` of the samples, score by the mean
    /// squared one-step prediction error on the rest.
    Validation {
        /// Fraction of the samples used for estimation, in (0, 1).
        estimation_fraction: f64,
    },
}

/// The winning orders, their fit on the whole data, and every candidate's score.
#[derive(Debug, Clone)]
pub struct OrderSelection<O> {
    /// The orders with the lowest score.
    pub best: O,
    /// The best orders estimated on the whole data.
    pub fit: Fit,
    /// Every candidate with its score, in the order given.
    pub scores: Vec<(O, f64)>,
}

/// Selects the FIR length among `lengths` (delay `nk`) by `criterion`.
pub fn select_fir_length(
    data: &IdData<'_>,
    nk: usize,
    lengths: &[usize],
    criterion: OrderCriterion,
) -> Result<OrderSelection<FirOrders>> {
    let candidates: Vec<ArxOrders> = lengths
        .iter()
        .map(|&length| ArxOrders {
            na: 0,
            nb: length,
            nk,
        })
        .collect();
    let chosen = select_arx_orders(data, &candidates, criterion)?;
    let to_fir = |o: ArxOrders| FirOrders {
        length: o.nb,
        nk: o.nk,
    };
    let best = to_fir(chosen.best);
    Ok(OrderSelection {
        best,
        fit: fir(data, best)?,
        scores: chosen
            .scores
            .into_iter()
            .map(|(o, s)| (to_fir(o), s))
            .collect(),
    })
}

/// Selects ARX orders among `candidates` by `criterion`.
///
/// Every candidate is scored on the same rows: those from the largest lag of all
/// candidates on, so that criteria compare like with like.
pub fn select_arx_orders(
    data: &IdData<'_>,
    candidates: &[ArxOrders],
    criterion: OrderCriterion,
) -> Result<OrderSelection<ArxOrders>> {
    if candidates.is_empty() {
        return Err(Error::NoCandidates);
    }
    // Every candidate is checked before any is fitted: orders too large for the data are an
    // error naming them, not an index out of range.
    let mut first_row = 0;
    for orders in candidates {
        let (_, row) = crate::linear::check_lagged_orders(
            data.n_samples(),
            ("na", orders.na),
            orders.nb,
            orders.nk,
        )?;
        first_row = first_row.max(row);
    }
    let n = data.n_samples();
    let (u, y) = (data.u(), data.y());
    let mut scores = Vec::with_capacity(candidates.len());
    for &orders in candidates {
        let score = match criterion {
            OrderCriterion::Aic | OrderCriterion::Bic => {
                let trimmed = IdData::new(
                    &u[first_row - first_row_of(orders)..],
                    &y[first_row - first_row_of(orders)..],
                    data.sample_time(),
                )?;
                let fit = arx(&trimmed, orders)?;
                let d = fit.diagnostics();
                if criterion == OrderCriterion::Aic {
                    d.aic
                } else {
                    d.bic
                }
            }
            OrderCriterion::Validation {
                estimation_fraction,
            } => {
                if !(estimation_fraction > 0.0 && estimation_fraction < 1.0) {
                    return Err(Error::InvalidOption {
                        field: "estimation_fraction",
                        value: estimation_fraction,
                        reason: "must lie in (0, 1)",
                    });
                }
                let split = ((n as f64) * estimation_fraction).round() as usize;
                let estimation = IdData::new(&u[..split], &y[..split], data.sample_time())?;
                let fit = arx(&estimation, orders)?;
                let theta = &fit.diagnostics().parameters;
                let e = equation_error(&theta[..orders.na], &theta[orders.na..], orders.nk, u, y);
                let start = split.max(first_row);
                let n_validation = n.saturating_sub(start);
                let n_parameters = orders.na + orders.nb;
                if n_validation <= n_parameters {
                    return Err(Error::TooFewSamples {
                        n_samples: n,
                        n_rows: n_validation,
                        n_parameters,
                    });
                }
                e[start..].iter().map(|v| v * v).sum::<f64>() / n_validation as f64
            }
        };
        scores.push((orders, score));
    }
    let best = scores
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|&(o, _)| o)
        .ok_or(Error::NoCandidates)?;
    Ok(OrderSelection {
        best,
        fit: arx(data, best)?,
        scores,
    })
}

fn first_row_of(orders: ArxOrders) -> usize {
    orders.na.max(orders.nk + orders.nb.max(1) - 1)
}
