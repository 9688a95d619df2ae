//! The matched Ivar as a quadratic form in the model error: S0's rows applied to the
//! regressors, and the variance of the nominal control error they give.

use nalgebra::{DMatrix, DVector};

use super::basis::FormStream;
use super::design::SegmentRows;
use crate::error::Result;
use crate::systems::ColumnFilter;

/// The samples of the index design streamed at a time (at least the design's history).
const STREAM_CHUNK: usize = 8192;

/// CV i's index design streamed over the record a run of samples at a time: per input
/// channel k of S0, each MV's S0_ik-filtered signal (scaled to CV i's units) and its K
/// Laguerre forms, and the filtered 1, with no vector of the record's length. S0's column
/// filters and the forms run from rest at each segment's start and continue from run to
/// run; each run holds the `history` samples before it that the design's lags read.
pub(super) struct IndexStream<'a> {
    pub(super) filters: &'a [ColumnFilter],
    pub(super) cv: usize,
    pub(super) inputs: &'a [Vec<f64>],
    pub(super) sy: &'a [f64],
    pub(super) segments: &'a [SegmentRows],
    pub(super) pole: f64,
    pub(super) k_tail: usize,
    /// The design's longest lag.
    pub(super) history: usize,
}

/// One run of the index design: per input channel k, its signals (each MV's filtered
/// signal, then its forms) and its constant's signal, over the record's samples
/// `origin..origin + len`, indexed from `origin`.
pub(super) struct IndexRun<'b> {
    pub(super) signals: &'b [Vec<&'b [f64]>],
    pub(super) constants: &'b [&'b [f64]],
    /// Ones, as many as the run's samples.
    pub(super) ones: &'b [f64],
    pub(super) origin: usize,
}

impl IndexStream<'_> {
    /// Calls `visit(run, rows)` for each run, `rows` being the run's rows (those of the
    /// segments' rows it holds) in the run's indexing. A segment's first run starts at its
    /// start, a later one [`IndexStream::history`] samples before its rows.
    pub(super) fn for_each_run(
        &self,
        mut visit: impl FnMut(&IndexRun<'_>, std::ops::Range<usize>),
    ) -> Result<()> {
        let p = self.filters.len();
        let group = 1 + self.k_tail;
        let per_channel = self.inputs.len() * group;
        let chunk = STREAM_CHUNK.max(self.history);
        let width = self.history + chunk;
        // One filter per channel and source (each MV, then the 1), each with its state.
        let sources = self.inputs.len() + 1;
        let mut filters: Vec<ColumnFilter> = self
            .filters
            .iter()
            .flat_map(|f| std::iter::repeat_n(f, sources).cloned())
            .collect();
        let mut buffers: Vec<Vec<Vec<f64>>> = (0..p)
            .map(|_| (0..per_channel).map(|_| vec![0.0; width]).collect())
            .collect();
        let mut constants: Vec<Vec<f64>> = (0..p).map(|_| vec![0.0; width]).collect();
        let mut streams: Vec<FormStream> = (0..p * self.inputs.len())
            .map(|_| FormStream::new(self.pole, self.k_tail))
            .collect();
        let mut scratch = vec![0.0; chunk * p];
        let ones = vec![1.0; width];
        let i = self.cv;
        for (start, rows) in self.segments {
            filters.iter_mut().for_each(ColumnFilter::reset);
            streams.iter_mut().for_each(FormStream::reset);
            let (mut first, mut history) = (*start, 0);
            while first < rows.end {
                let last = (first + chunk).min(rows.end);
                let len = last - first;
                let span = history..history + len;
                for (k, channel) in filters.chunks_mut(sources).enumerate() {
                    let scale = self.sy[i] / self.sy[k];
                    let scratch = &mut scratch[..len * p];
                    let mut run = |filter: &mut ColumnFilter, input: &[f64], out: &mut [f64]| {
                        filter.run(input, scratch)?;
                        for (o, sample) in out.iter_mut().zip(scratch.chunks_exact(p)) {
                            *o = sample[i] * scale;
                        }
                        Ok::<_, crate::error::Error>(())
                    };
                    let (unit, per_input) = channel.split_last_mut().expect("the 1's filter");
                    for (j, (u, filter)) in self.inputs.iter().zip(per_input).enumerate() {
                        let block = &mut buffers[k][j * group..(j + 1) * group];
                        let (head, forms) = block.split_at_mut(1);
                        run(filter, &u[first..last], &mut head[0][span.clone()])?;
                        streams[k * self.inputs.len() + j].extend(
                            &head[0][span.clone()],
                            forms,
                            history,
                        );
                    }
                    run(unit, &ones[..len], &mut constants[k][span.clone()])?;
                }
                let origin = first - history;
                let filled = history + len;
                let signals: Vec<Vec<&[f64]>> = buffers
                    .iter()
                    .map(|b| b.iter().map(|s| &s[..filled]).collect())
                    .collect();
                let constant_refs: Vec<&[f64]> = constants.iter().map(|c| &c[..filled]).collect();
                let from = rows.start.max(first);
                if from < last {
                    visit(
                        &IndexRun {
                            signals: &signals,
                            constants: &constant_refs,
                            ones: &ones[..filled],
                            origin,
                        },
                        from - origin..last - origin,
                    );
                }
                drop((signals, constant_refs));
                // The next run's history: this run's last samples.
                if last < rows.end {
                    for signal in buffers.iter_mut().flatten().chain(constants.iter_mut()) {
                        signal.copy_within(filled - self.history..filled, 0);
                    }
                }
                history = self.history;
                first = last;
            }
        }
        Ok(())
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
            let stream = IndexStream {
                filters: &filters,
                cv,
                inputs: &inputs,
                sy: &sy,
                segments: &segments,
                pole,
                k_tail,
                history,
            };
            let mut covered = vec![0usize; n];
            let mut worst = 0.0f64;
            stream
                .for_each_run(|run, rows| {
                    for t in rows.clone() {
                        covered[run.origin + t] += 1;
                    }
                    // Its history: the samples before its rows, within the segment.
                    let span = rows.start.saturating_sub(history)..rows.end;
                    for k in 0..2 {
                        for (got, want) in run.signals[k].iter().zip(&want[k]) {
                            for t in span.clone() {
                                worst = worst.max((got[t] - want[run.origin + t]).abs());
                            }
                        }
                        for t in span.clone() {
                            let diff = run.constants[k][t] - want_constants[k][run.origin + t];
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
