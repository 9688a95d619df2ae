//! One CV's row of ΔG by instrumental variables and its refinements (the module
//! documentation's stages 2 and 3), and what the interval needs of it.

use nalgebra::DMatrix;

use super::basis::laguerre_forms_into;
use super::design::{Design, Layout, SegmentRows, apply, cross, gram, prefilter_into};
use super::instruments::inverse;
use super::noise::noise_model;
use super::refs;
use super::settings::EvidenceSettings;
use crate::error::{Error, Result};

/// One CV's estimate: the parameters (the constant as a level), the map from the sums of
/// its scores to their change, and the filtered problem its scores come from.
pub(super) struct CvFit {
    /// ĝ in the record's scaled units, the constant as the level c.
    pub(super) theta: Vec<f64>,
    /// K: ĝ − g ≈ K·Σ z̃(t)·ε(t), the constant's row as the level's.
    pub(super) gain: DMatrix<f64>,
    /// The filtered instruments (each MV's and its forms; `None` when the equation error
    /// is white and the unfiltered instruments serve), the filtered residual ε̂ over the
    /// rows, and the rows.
    pub(super) instruments: Option<Vec<Vec<f64>>>,
    pub(super) residual: Vec<f64>,
    pub(super) rows: Vec<SegmentRows>,
}

/// The prefiltered equation's signals: regressors, instruments and target, each one
/// vector over the record, written again by every refinement.
struct FilteredSignals {
    regressors: Vec<Vec<f64>>,
    instruments: Vec<Vec<f64>>,
    target: Vec<f64>,
}

/// The instrumental-variable estimate of CV `i`'s row of ΔG with its refinements (module
/// documentation, stages 2 and 3).
pub(super) fn fit_cv(
    e: &[f64],
    (layout, u_signals, z_signals): (Layout, &[Vec<f64>], &[Vec<f64>]),
    initial_gain: &DMatrix<f64>,
    segments: &[SegmentRows],
    settings: &EvidenceSettings,
    quantity: &'static str,
) -> Result<CvFit> {
    let n = e.len();
    let (u_refs, z_refs) = (refs(u_signals), refs(z_signals));
    let (x, z) = (
        Design::with_ones(layout, &u_refs),
        Design::with_ones(layout, &z_refs),
    );
    let mut gain = initial_gain.clone();
    let mut theta: Vec<f64> = (&gain * cross(&z, e, segments)).iter().copied().collect();
    // The fitted values, then in place the residual e − fitted.
    let mut work = vec![0.0; n];
    let mut buffers: Option<FilteredSignals> = None;
    // The rows of the filtered equation the estimate solves; `None` for the unfiltered one.
    let mut filtered_rows: Option<Vec<SegmentRows>> = None;
    let mut equation_theta = theta.clone();
    let c = layout.constant();
    for _ in 0..settings.refinements {
        apply(&x, &theta, segments, &mut work);
        work.iter_mut().zip(e).for_each(|(f, e)| *f = e - *f);
        let poly = noise_model(&work, segments, settings.noise_order);
        if poly.len() == 1 {
            // White: the unfiltered equation is the filtered one.
            filtered_rows = None;
            break;
        }
        let order = poly.len() - 1;
        let f = buffers.get_or_insert_with(|| FilteredSignals {
            regressors: u_signals.iter().map(|_| vec![0.0; n]).collect(),
            instruments: z_signals.iter().map(|_| vec![0.0; n]).collect(),
            target: vec![0.0; n],
        });
        // A commutes with the Laguerre forms (both LTI, each segment from rest): each
        // source is filtered, and the forms are those of the filtered source.
        for (signals, out) in [
            (u_signals, &mut f.regressors),
            (z_signals, &mut f.instruments),
        ] {
            let group = 1 + layout.tail;
            for (source, filtered) in signals.chunks(group).zip(out.chunks_mut(group)) {
                let (head, forms) = filtered.split_at_mut(1);
                prefilter_into(&source[0], &poly, segments, &mut head[0]);
                for (start, rows) in segments {
                    laguerre_forms_into(&head[0], *start..rows.end, settings.tail_pole, forms);
                }
            }
        }
        prefilter_into(e, &poly, segments, &mut f.target);
        let rows: Vec<SegmentRows> = segments
            .iter()
            .filter_map(|(start, r)| {
                let first = (start + order).max(r.start);
                (first < r.end).then_some((*start, first..r.end))
            })
            .collect();
        let (xf_refs, zf_refs) = (refs(&f.regressors), refs(&f.instruments));
        let xd = Design {
            layout,
            signals: &xf_refs,
            constant: None,
        };
        let zd = Design {
            layout,
            signals: &zf_refs,
            constant: None,
        };
        let no_factor = || Error::NonFiniteIndex {
            quantity,
            value: f64::NAN,
        };
        gain = inverse(&gram(&zd, &xd, &rows)).ok_or_else(no_factor)?;
        equation_theta = (&gain * cross(&zd, &f.target, &rows))
            .iter()
            .copied()
            .collect();
        // The filtered equation's constant is A(1)·c.
        let dc: f64 = poly.iter().sum();
        let to_level = if dc.abs() >= 0.1 { 1.0 / dc } else { 0.0 };
        theta = equation_theta.clone();
        theta[c] *= to_level;
        gain.row_mut(c).scale_mut(to_level);
        filtered_rows = Some(rows);
    }
    // The scores' residual ε̂ over the rows of the equation the estimate solves.
    let (instruments, residual, rows) = match (filtered_rows, buffers) {
        (Some(rows), Some(f)) => {
            let xf_refs = refs(&f.regressors);
            let xd = Design {
                layout,
                signals: &xf_refs,
                constant: None,
            };
            apply(&xd, &equation_theta, &rows, &mut work);
            let mut residual = vec![0.0; n];
            for (_, r) in &rows {
                for t in r.clone() {
                    residual[t] = f.target[t] - work[t];
                }
            }
            drop(xf_refs);
            (Some(f.instruments), residual, rows)
        }
        _ => {
            apply(&x, &theta, segments, &mut work);
            work.iter_mut().zip(e).for_each(|(f, e)| *f = e - *f);
            (None, work, segments.to_vec())
        }
    };
    Ok(CvFit {
        theta,
        gain,
        instruments,
        residual,
        rows,
    })
}
