//! A design's signals streamed over the record a run of samples at a time: each source
//! filtered (S0's row, the noise model's prefilter, or as it is) and its Laguerre forms,
//! with no vector of the record's length. Filters and forms start from rest at each
//! segment's start and continue from run to run, so that the runs hold the whole record's
//! signals; each run holds the samples before it that the design's lags read.

use std::ops::Range;

use super::basis::FormStream;
use super::design::SegmentRows;
use crate::error::Result;
use crate::systems::ColumnFilter;

/// The samples streamed at a time (at least the design's history).
pub(super) const STREAM_CHUNK: usize = 8192;

/// How a source is filtered before its forms are taken, a run at a time from the state
/// the run before left.
#[derive(Debug, Clone)]
pub(super) enum RunFilter {
    /// The source as it is.
    Identity,
    /// The polynomial `poly` in q⁻¹ (poly[0] = 1), as `design.rs`'s `prefilter_into`
    /// applies it, bit for bit: `window` holds the last `poly.len() − 1` inputs, then the
    /// run's.
    Polynomial { poly: Vec<f64>, window: Vec<f64> },
    /// Output `row` of one of S0's column filters, times `scale`; `outputs` holds the
    /// run's p outputs per sample.
    Row {
        filter: ColumnFilter,
        row: usize,
        scale: f64,
        outputs: Vec<f64>,
    },
}

impl RunFilter {
    /// The polynomial `poly` (poly[0] = 1), at rest.
    pub(super) fn polynomial(poly: &[f64]) -> Self {
        Self::Polynomial {
            poly: poly.to_vec(),
            window: vec![0.0; poly.len() - 1],
        }
    }

    /// Output `row` of `filter` times `scale`, at rest.
    pub(super) fn row(filter: &ColumnFilter, row: usize, scale: f64) -> Self {
        let mut filter = filter.clone();
        filter.reset();
        Self::Row {
            filter,
            row,
            scale,
            outputs: Vec::new(),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Identity => {}
            Self::Polynomial { window, poly } => {
                window.truncate(poly.len() - 1);
                window.fill(0.0);
            }
            Self::Row { filter, .. } => filter.reset(),
        }
    }

    /// The segment's next samples `input` filtered into `out` (as long).
    fn run(&mut self, input: &[f64], out: &mut [f64]) -> Result<()> {
        match self {
            Self::Identity => out.copy_from_slice(input),
            Self::Polynomial { poly, window } => {
                let order = poly.len() - 1;
                window.truncate(order);
                window.extend_from_slice(input);
                out.copy_from_slice(input);
                // Term by term over the run, as `prefilter_into` adds them.
                for (k, &a) in poly.iter().enumerate().skip(1) {
                    for (y, x) in out.iter_mut().zip(&window[order - k..]) {
                        *y += a * x;
                    }
                }
                let len = input.len();
                window.copy_within(len..len + order, 0);
            }
            Self::Row {
                filter,
                row,
                scale,
                outputs,
            } => {
                let p = filter.n_outputs();
                outputs.resize(input.len() * p, 0.0);
                filter.run(input, outputs)?;
                for (o, sample) in out.iter_mut().zip(outputs.chunks_exact(p)) {
                    *o = sample[*row] * *scale;
                }
            }
        }
        Ok(())
    }
}

/// One source of a streamed design: its signal over the record (`None` for ones), its
/// filter and how many Laguerre forms of the filtered signal follow it.
pub(super) struct Source<'a> {
    pub(super) signal: Option<&'a [f64]>,
    pub(super) filter: RunFilter,
    pub(super) forms: usize,
}

/// One run: each source's filtered signal and then its forms, over the record's samples
/// `origin..origin + len`, indexed from `origin`, and as many ones.
pub(super) struct Run<'b> {
    pub(super) signals: &'b [&'b [f64]],
    pub(super) ones: &'b [f64],
    pub(super) origin: usize,
}

/// Sources streamed over the rows of `segments`, with `history` samples before each run
/// but a segment's first, and the forms' pole.
pub(super) struct Runs<'a> {
    pub(super) sources: Vec<Source<'a>>,
    pub(super) segments: &'a [SegmentRows],
    pub(super) pole: f64,
    pub(super) history: usize,
}

/// The rows below which a design's runs are formed and visited on one thread.
const PIPELINE_ROWS: usize = 4 * STREAM_CHUNK;

/// How [`Runs::for_each_run_in`] forms and visits the runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Pipeline {
    /// Each run formed, then visited, on the caller's thread.
    Sequential,
    /// The runs formed on a thread of their own while the caller visits the run before:
    /// the same runs in the same order, so the visits see the same samples.
    Overlapped,
}

/// One run's buffers as the forming thread hands them to the visiting one: the buffers,
/// the run's origin, its rows and how many samples it holds.
type Formed = (Vec<Vec<f64>>, usize, Range<usize>, usize);

impl Runs<'_> {
    /// Calls `visit(run, rows)` for each run, `rows` being the run's rows (those of the
    /// segments' rows it holds) in the run's indexing. The filters run from each segment's
    /// start; a segment's first run starts there, a later one `history` samples before
    /// its rows. On a long record with more than one thread in rayon's pool, the runs are
    /// formed on a thread of their own while `visit` takes the one before
    /// ([`Pipeline::Overlapped`]); the runs are the same either way.
    pub(super) fn for_each_run(&mut self, visit: impl FnMut(&Run<'_>, Range<usize>)) -> Result<()> {
        let rows: usize = self.segments.iter().map(|(_, r)| r.len()).sum();
        let mode = if rows >= PIPELINE_ROWS && rayon::current_num_threads() > 1 {
            Pipeline::Overlapped
        } else {
            Pipeline::Sequential
        };
        self.for_each_run_in(mode, visit)
    }

    /// [`Runs::for_each_run`] in the given `mode`.
    pub(super) fn for_each_run_in(
        &mut self,
        mode: Pipeline,
        mut visit: impl FnMut(&Run<'_>, Range<usize>),
    ) -> Result<()> {
        let chunk = STREAM_CHUNK.max(self.history);
        let width = self.history + chunk;
        let total: usize = self.sources.iter().map(|s| 1 + s.forms).sum();
        let ones = vec![1.0; width];
        let fresh = || -> Vec<Vec<f64>> { (0..total).map(|_| vec![0.0; width]).collect() };
        let mut visit_formed = |(buffers, origin, rows, filled): &Formed| {
            let signals: Vec<&[f64]> = buffers.iter().map(|b| &b[..*filled]).collect();
            visit(
                &Run {
                    signals: &signals,
                    ones: &ones[..*filled],
                    origin: *origin,
                },
                rows.clone(),
            );
        };
        match mode {
            Pipeline::Sequential => self.form_runs(|formed| {
                visit_formed(&formed);
                Some(formed.0)
            }),
            Pipeline::Overlapped => std::thread::scope(|scope| {
                // Two sets of buffers: one formed while the other is visited. The channels
                // live in this closure, so that a visit that panics drops them and the
                // forming thread stops rather than waits.
                let (formed_tx, formed_rx) = std::sync::mpsc::sync_channel::<Formed>(1);
                let (spare_tx, spare_rx) = std::sync::mpsc::sync_channel::<Vec<Vec<f64>>>(1);
                let former = scope.spawn(move || {
                    self.form_runs(|formed| {
                        formed_tx.send(formed).ok()?;
                        spare_rx.recv().ok()
                    })
                });
                let mut spare = Some(fresh());
                while let Ok(formed) = formed_rx.recv() {
                    // The forming thread takes the spare set while this one is visited.
                    if let Some(set) = spare.take() {
                        let _ = spare_tx.send(set);
                    }
                    visit_formed(&formed);
                    spare = Some(formed.0);
                }
                drop(spare_tx);
                former
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            }),
        }
    }

    /// Forms each run into buffers of `history + chunk` samples per signal and hands them
    /// to `hand`, which returns the buffers for the next run (`None`: stop).
    fn form_runs(&mut self, mut hand: impl FnMut(Formed) -> Option<Vec<Vec<f64>>>) -> Result<()> {
        let chunk = STREAM_CHUNK.max(self.history);
        let width = self.history + chunk;
        let total: usize = self.sources.iter().map(|s| 1 + s.forms).sum();
        let mut buffers: Vec<Vec<f64>> = (0..total).map(|_| vec![0.0; width]).collect();
        // The last `history` samples of the run before, per signal.
        let mut kept: Vec<Vec<f64>> = (0..total).map(|_| vec![0.0; self.history]).collect();
        let mut streams: Vec<FormStream> = self
            .sources
            .iter()
            .map(|s| FormStream::new(self.pole, s.forms))
            .collect();
        let ones = vec![1.0; chunk];
        for (start, rows) in self.segments {
            for (source, stream) in self.sources.iter_mut().zip(&mut streams) {
                source.filter.reset();
                stream.reset();
            }
            let (mut first, mut history) = (*start, 0);
            while first < rows.end {
                let last = (first + chunk).min(rows.end);
                let span = history..history + (last - first);
                for (signal, before) in buffers.iter_mut().zip(&kept) {
                    signal[..history].copy_from_slice(&before[..history]);
                }
                let mut at = 0;
                for (source, stream) in self.sources.iter_mut().zip(&mut streams) {
                    let group = &mut buffers[at..at + 1 + source.forms];
                    let (head, forms) = group.split_at_mut(1);
                    let input = source
                        .signal
                        .map_or(&ones[..last - first], |x| &x[first..last]);
                    source.filter.run(input, &mut head[0][span.clone()])?;
                    stream.extend(&head[0][span.clone()], forms, history);
                    at += 1 + source.forms;
                }
                let origin = first - history;
                let filled = span.end;
                // The next run's history: this run's last samples.
                if last < rows.end {
                    for (before, signal) in kept.iter_mut().zip(&buffers) {
                        before.copy_from_slice(&signal[filled - self.history..filled]);
                    }
                }
                let from = rows.start.max(first);
                if from < last {
                    let rows = from - origin..last - origin;
                    match hand((buffers, origin, rows, filled)) {
                        Some(next) => buffers = next,
                        None => return Ok(()),
                    }
                }
                history = self.history;
                first = last;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evidence::basis::laguerre_forms;
    use crate::evidence::{direct_prefilter, test_signal};

    /// Streamed over runs, a polynomial prefilter gives the sample-by-sample filter of each
    /// segment from rest bit for bit, and its forms those of the whole filtered record;
    /// the identity and the ones pass through; every row is visited once.
    #[test]
    fn runs_hold_the_whole_records_filtered_signals() {
        let lengths = [2 * STREAM_CHUNK + 3, 30, STREAM_CHUNK];
        let n: usize = lengths.iter().sum();
        let x = test_signal(n, 0.017);
        let poly = [1.0, -1.6, 0.75, -0.15];
        let mut segments = Vec::new();
        let mut start = 0;
        for &length in &lengths {
            segments.push((start, start + 5.min(length)..start + length));
            start += length;
        }
        let (pole, k, history) = (0.7, 2, 9);
        let filtered = direct_prefilter(&x, &poly, &lengths);
        let forms = laguerre_forms(&filtered, &lengths, pole, k);
        // Either way of forming and visiting the runs, the same runs.
        for mode in [Pipeline::Sequential, Pipeline::Overlapped] {
            let mut runs = Runs {
                sources: vec![
                    Source {
                        signal: Some(&x),
                        filter: RunFilter::polynomial(&poly),
                        forms: k,
                    },
                    Source {
                        signal: Some(&x),
                        filter: RunFilter::Identity,
                        forms: 0,
                    },
                    Source {
                        signal: None,
                        filter: RunFilter::Identity,
                        forms: 0,
                    },
                ],
                segments: &segments,
                pole,
                history,
            };
            let mut visits = vec![0usize; n];
            let mut worst_form = 0.0f64;
            runs.for_each_run_in(mode, |run, rows| {
                let at = run.origin;
                for t in rows.start.saturating_sub(history)..rows.end {
                    assert_eq!(run.signals[0][t], filtered[at + t], "sample {}", at + t);
                    for (got, want) in run.signals[1..=k].iter().zip(&forms) {
                        worst_form = worst_form.max((got[t] - want[at + t]).abs());
                    }
                    assert_eq!(run.signals[k + 1][t], x[at + t]);
                    assert_eq!(run.signals[k + 2][t], 1.0);
                }
                for t in rows {
                    visits[at + t] += 1;
                }
            })
            .unwrap();
            assert!(worst_form <= 1e-12, "{mode:?}: forms off by {worst_form}");
            for (start, rows) in &segments {
                for t in *start..rows.end {
                    let want = usize::from(rows.contains(&t));
                    assert_eq!(visits[t], want, "{mode:?}: sample {t}");
                }
            }
        }
    }
}
