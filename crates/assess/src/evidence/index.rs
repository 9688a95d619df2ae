//! The matched Ivar as a quadratic form in the model error: S0's rows applied to the
//! regressors, and the variance of the nominal control error they give.

use nalgebra::{DMatrix, DVector};

use super::design::{Design, Layout};
use super::stream::{Run, RunFilter, Source};
use crate::systems::ColumnFilter;

/// CV i's index design as streamed sources ([`Runs`]): per input channel k of S0, each
/// MV's S0_ik-filtered signal (scaled to CV i's units) and its K Laguerre forms, then the
/// filtered 1.
pub(super) fn index_sources<'a>(
    filters: &[ColumnFilter],
    cv: usize,
    (inputs, sy): (&'a [Vec<f64>], &[f64]),
    k_tail: usize,
) -> Vec<Source<'a>> {
    let mut sources = Vec::with_capacity(filters.len() * (inputs.len() + 1));
    for (k, filter) in filters.iter().enumerate() {
        let scale = sy[cv] / sy[k];
        for u in inputs {
            sources.push(Source {
                signal: Some(u),
                filter: RunFilter::row(filter, cv, scale),
                forms: k_tail,
            });
        }
        sources.push(Source {
            signal: None,
            filter: RunFilter::row(filter, cv, scale),
            forms: 0,
        });
    }
    sources
}

/// Input channel k's signals (each MV's and its forms) and constant within a run of
/// [`index_sources`] of `m` MVs.
pub(super) fn channel<'b>(
    run: &Run<'b>,
    k: usize,
    (m, k_tail): (usize, usize),
) -> (&'b [&'b [f64]], &'b [f64]) {
    let width = m * (1 + k_tail);
    let first = k * (width + 1);
    (
        &run.signals[first..first + width],
        run.signals[first + width],
    )
}

/// Input channel k's design in `layout` within a run of [`index_sources`], its constant
/// column the filtered 1.
pub(super) fn channel_design<'b>(layout: Layout, run: &Run<'b>, k: usize) -> Design<'b> {
    let (signals, constant) = channel(run, k, (layout.sources, layout.tail));
    Design {
        layout,
        signals,
        constant: Some(constant),
    }
}

/// CV i's index as a quadratic form in the stacked parameters G of every CV:
/// V(G) = (Σa² − 2Gᵀb + GᵀHG)/n − ((Σa − sᵀG)/n)², with H = ΦᵀΦ, b = Φᵀa, s = Φᵀ1.
pub(super) struct IndexForm {
    pub(super) h: DMatrix<f64>,
    pub(super) b: DVector<f64>,
    pub(super) s: DVector<f64>,
    pub(super) a_sum: f64,
    pub(super) a_squares: f64,
    pub(super) n: f64,
}

impl IndexForm {
    pub(super) fn variance(&self, g: &DVector<f64>) -> f64 {
        let sum = self.a_sum - self.s.dot(g);
        let squares = self.a_squares - 2.0 * self.b.dot(g) + g.dot(&(&self.h * g));
        (squares - sum * sum / self.n) / self.n
    }
    /// The centred Gram H_c = (H − s·sᵀ/n)/n.
    pub(super) fn centred(&self) -> DMatrix<f64> {
        (&self.h - &self.s * self.s.transpose() / self.n) / self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evidence::basis::laguerre_forms;
    use crate::evidence::stream::{Runs, STREAM_CHUNK};
    use crate::evidence::test_signal;
    use crate::systems::NominalSensitivity;
    use nomsens_lti::{Discrete, StateSpace};

    /// A stable 2 × 2 S0 with a direct term and coupled states.
    fn sensitivity() -> NominalSensitivity {
        let a = DMatrix::from_row_slice(3, 3, &[0.9, 0.05, 0.0, -0.1, 0.7, 0.2, 0.0, 0.1, 0.5]);
        let b = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.3, -0.5, 0.0, 1.0]);
        let c = DMatrix::from_row_slice(2, 3, &[-0.4, 0.1, 0.0, 0.0, -0.2, -0.3]);
        let d = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
        let ss = StateSpace::new(a, b, c, d, Discrete::new(1.0).unwrap()).unwrap();
        NominalSensitivity::from_ss(ss).unwrap()
    }

    /// Every run holds the samples of the whole record's signals (S0's column applied to
    /// each MV, its forms, the filtered 1, each segment from rest) over its span, its
    /// history included, and the runs' rows tile the segments' rows.
    #[test]
    fn streamed_runs_equal_the_whole_records_signals() {
        let s0 = sensitivity();
        let lengths = [3 * STREAM_CHUNK + 17, 700, STREAM_CHUNK];
        let n: usize = lengths.iter().sum();
        let inputs = vec![test_signal(n, 0.013), test_signal(n, 0.0071)];
        let sy = [0.5, 2.0];
        let mut segments = Vec::new();
        let mut start = 0;
        for &length in &lengths {
            // The second segment's rows start after its start.
            let skip = if segments.len() == 1 { 40 } else { 0 };
            segments.push((start, start + skip..start + length));
            start += length;
        }
        let (pole, k_tail, history) = (0.6, 2, 13);
        let filters = s0.column_filters().unwrap();
        for cv in 0..2 {
            // The whole record's signals, per input channel k.
            let mut want: Vec<Vec<Vec<f64>>> = Vec::new();
            let mut want_constants = Vec::new();
            for k in 0..2 {
                let column = |x: &[f64]| -> Vec<f64> {
                    let mut out = vec![0.0; n];
                    let mut offset = 0;
                    for &length in &lengths {
                        let zeros = vec![0.0; length];
                        let part = &x[offset..offset + length];
                        let channels: Vec<&[f64]> = (0..2)
                            .map(|c| if c == k { part } else { &zeros[..] })
                            .collect();
                        let y = s0.filter_channels(&channels).unwrap();
                        for (o, v) in out[offset..offset + length].iter_mut().zip(&y[cv]) {
                            *o = v * sy[cv] / sy[k];
                        }
                        offset += length;
                    }
                    out
                };
                let mut signals = Vec::new();
                for u in &inputs {
                    let filtered = column(u);
                    let forms = laguerre_forms(&filtered, &lengths, pole, k_tail);
                    signals.push(filtered);
                    signals.extend(forms);
                }
                want.push(signals);
                want_constants.push(column(&vec![1.0; n]));
            }
            let mut runs = Runs {
                sources: index_sources(&filters, cv, (&inputs, &sy), k_tail),
                segments: &segments,
                pole,
                history,
            };
            let mut covered = vec![0usize; n];
            let mut worst = 0.0f64;
            runs.for_each_run(|run, rows| {
                for t in rows.clone() {
                    covered[run.origin + t] += 1;
                }
                // Its history: the samples before its rows, within the segment.
                let span = rows.start.saturating_sub(history)..rows.end;
                for k in 0..2 {
                    let (signals, constant) = channel(run, k, (2, k_tail));
                    for (got, want) in signals.iter().zip(&want[k]) {
                        for t in span.clone() {
                            worst = worst.max((got[t] - want[run.origin + t]).abs());
                        }
                    }
                    for t in span.clone() {
                        let diff = constant[t] - want_constants[k][run.origin + t];
                        worst = worst.max(diff.abs());
                    }
                }
                assert!(run.ones[..rows.end].iter().all(|&v| v == 1.0));
            })
            .unwrap();
            assert!(worst <= 1e-12, "CV {cv}: off by {worst}");
            for (start, rows) in &segments {
                for t in *start..rows.end {
                    assert_eq!(covered[t], usize::from(rows.contains(&t)), "sample {t}");
                }
            }
        }
    }
}
