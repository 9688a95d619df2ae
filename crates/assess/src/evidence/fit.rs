//! One CV's row of ΔG by instrumental variables and its refinements (the module
//! documentation's stages 2 and 3), and what the interval needs of it.

use nalgebra::{DMatrix, DVector};

use super::design::{Design, Layout, SegmentRows, apply_within, cross, gram};
use super::instruments::inverse;
use super::noise::noise_model;
use super::settings::EvidenceSettings;
use super::stream::{Run, RunFilter, Runs, Source};
use crate::error::{Error, Result};

/// One CV's estimate: the parameters (the constant as a level), the map from the sums of
/// its scores to their change, and the filtered problem its scores come from.
pub(super) struct CvFit {
    /// ĝ in the record's scaled units, the constant as the level c.
    pub(super) theta: Vec<f64>,
    /// K: ĝ − g ≈ K·Σ z̃(t)·ε(t), the constant's row as the level's.
    pub(super) gain: DMatrix<f64>,
    /// The noise model A that filtered the equation the estimate solves (`[1]`: the
    /// unfiltered one, its equation error white); the instruments z̃ are A applied to the
    /// MVs' set-point-driven parts, and their forms.
    pub(super) prefilter: Vec<f64>,
    /// The filtered residual ε̂ over the rows (zero elsewhere), and the rows.
    pub(super) residual: Vec<f64>,
    pub(super) rows: Vec<SegmentRows>,
}

/// Each of `signals` (the MVs, or their set-point-driven parts) filtered by `poly` and
/// followed by its `k_tail` forms, as streamed sources.
pub(super) fn filtered_sources<'a>(
    signals: &'a [Vec<f64>],
    poly: &[f64],
    k_tail: usize,
) -> impl Iterator<Item = Source<'a>> + 'a {
    let filter = if poly.len() == 1 {
        RunFilter::Identity
    } else {
        RunFilter::polynomial(poly)
    };
    signals.iter().map(move |s| Source {
        signal: Some(s),
        filter: filter.clone(),
        forms: k_tail,
    })
}

/// The MVs, their set-point-driven parts when the instruments are asked for, and the
/// residual: the signals of the filtered equation.
type FilteredSignals<'a> = (&'a [Vec<f64>], Option<&'a [Vec<f64>]>, &'a [f64]);

/// The filtered equation streamed over `rows`: the MVs `u` filtered by `poly` with their
/// forms, then (when given) their set-point-driven parts `u0` the same way, then `e`
/// filtered.
fn filtered_equation<'a>(
    (u, u0, e): FilteredSignals<'a>,
    poly: &[f64],
    rows: &'a [SegmentRows],
    (pole, k_tail): (f64, usize),
    history: usize,
) -> Runs<'a> {
    let mut sources: Vec<Source<'a>> = filtered_sources(u, poly, k_tail)
        .chain(
            u0.into_iter()
                .flat_map(|u0| filtered_sources(u0, poly, k_tail)),
        )
        .collect();
    sources.push(Source {
        signal: Some(e),
        filter: RunFilter::polynomial(poly),
        forms: 0,
    });
    Runs {
        sources,
        segments: rows,
        pole,
        history,
    }
}

/// The design of `layout` (a constant column of ones) over the run's signals from
/// `first` on.
pub(super) fn design_in<'b>(layout: Layout, run: &Run<'b>, first: usize) -> Design<'b> {
    let width = layout.sources * (1 + layout.tail);
    Design::with_ones(layout, &run.signals[first..first + width])
}

/// `target − X·θ` at the rows of every segment into `out` (the other samples untouched),
/// with X the design of `layout` over the first streamed sources, and the target
/// `target`, or when `None` the source streamed after them.
fn residual_into(
    runs: &mut Runs<'_>,
    layout: Layout,
    theta: &[f64],
    target: Option<&[f64]>,
    out: &mut [f64],
) -> Result<()> {
    let width = layout.sources * (1 + layout.tail);
    let mut fitted = Vec::new();
    runs.for_each_run(|run, rows| {
        let x = design_in(layout, run, 0);
        fitted.resize(rows.end, 0.0);
        apply_within(&x, theta, &[(0, rows.clone())], &mut fitted);
        let at = run.origin;
        let target = match target {
            Some(e) => &e[at..at + rows.end],
            None => run.signals[width],
        };
        for t in rows {
            out[at + t] = target[t] - fitted[t];
        }
    })
}

/// The instrumental-variable estimate of CV `i`'s row of ΔG with its refinements (module
/// documentation, stages 2 and 3), from the unfiltered equation's estimate `theta` and
/// the inverse of its normal equations `gain`. The regressors are the MVs `u` and the
/// instruments their set-point-driven parts `u0`, each with its forms, streamed.
pub(super) fn fit_cv(
    e: &[f64],
    (layout, u, u0): (Layout, &[Vec<f64>], &[Vec<f64>]),
    (mut gain, mut theta): (DMatrix<f64>, Vec<f64>),
    segments: &[SegmentRows],
    settings: &EvidenceSettings,
    quantity: &'static str,
) -> Result<CvFit> {
    let n = e.len();
    let (pole, k_tail) = (settings.tail_pole, layout.tail);
    let history = layout.first_lag + layout.fir;
    let width = layout.sources * (1 + k_tail);
    // The residual e − X·θ, later the scores' residual ε̂.
    let mut work = vec![0.0; n];
    // The noise model and the rows of the filtered equation the estimate solves; `None`
    // for the unfiltered one.
    let mut filtered: Option<(Vec<f64>, Vec<SegmentRows>)> = None;
    let mut equation_theta = theta.clone();
    let c = layout.constant();
    // e − X·θ at every sample, the regressors (the MVs and their forms) streamed.
    let unfiltered_residual = |theta: &[f64], out: &mut [f64]| {
        let mut runs = Runs {
            sources: filtered_sources(u, &[1.0], k_tail).collect(),
            segments,
            pole,
            history,
        };
        residual_into(&mut runs, layout, theta, Some(e), out)
    };
    for _ in 0..settings.refinements {
        unfiltered_residual(&theta, &mut work)?;
        let poly = noise_model(&work, segments, settings.noise_order);
        if poly.len() == 1 {
            // White: the unfiltered equation is the filtered one.
            filtered = None;
            break;
        }
        let order = poly.len() - 1;
        let rows: Vec<SegmentRows> = segments
            .iter()
            .filter_map(|(start, r)| {
                let first = (start + order).max(r.start);
                (first < r.end).then_some((*start, first..r.end))
            })
            .collect();
        // A commutes with the Laguerre forms (both LTI, each segment from rest): each
        // source is filtered, and the forms are those of the filtered source.
        let mut runs = filtered_equation((u, Some(u0), e), &poly, &rows, (pole, k_tail), history);
        let columns = layout.columns();
        let mut normal = DMatrix::zeros(columns, columns);
        let mut right = DVector::zeros(columns);
        runs.for_each_run(|run, piece| {
            let (xd, zd) = (design_in(layout, run, 0), design_in(layout, run, width));
            let piece = [(0, piece)];
            normal += gram(&zd, &xd, &piece);
            right += cross(&zd, run.signals[2 * width], &piece);
        })?;
        let no_factor = || Error::NonFiniteIndex {
            quantity,
            value: f64::NAN,
        };
        gain = inverse(&normal).ok_or_else(no_factor)?;
        equation_theta = (&gain * right).iter().copied().collect();
        // The filtered equation's constant is A(1)·c.
        let dc: f64 = poly.iter().sum();
        let to_level = if dc.abs() >= 0.1 { 1.0 / dc } else { 0.0 };
        theta = equation_theta.clone();
        theta[c] *= to_level;
        gain.row_mut(c).scale_mut(to_level);
        filtered = Some((poly, rows));
    }
    // The scores' residual ε̂ over the rows of the equation the estimate solves.
    let (prefilter, rows) = match filtered {
        Some((poly, rows)) => {
            let mut runs = filtered_equation((u, None, e), &poly, &rows, (pole, k_tail), history);
            work.fill(0.0);
            residual_into(&mut runs, layout, &equation_theta, None, &mut work)?;
            (poly, rows)
        }
        None => {
            unfiltered_residual(&theta, &mut work)?;
            (vec![1.0], segments.to_vec())
        }
    };
    Ok(CvFit {
        theta,
        gain,
        prefilter,
        residual: work,
        rows,
    })
}
