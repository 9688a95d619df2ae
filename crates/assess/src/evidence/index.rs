//! The matched Ivar as a quadratic form in the model error: S0's rows applied to the
//! regressors, and the variance of the nominal control error they give.

use nalgebra::{DMatrix, DVector};

use super::with_forms;
use crate::error::{Error, Result};

/// Per input channel k: each MV's S0-filtered signal and its forms, and the filtered 1.
pub(super) type IndexSignals = (Vec<Vec<Vec<f64>>>, Vec<Vec<f64>>);

/// The samples S0's column filters run at a time.
const FILTER_CHUNK: usize = 4096;

/// S0's row `i` applied to each source (scaled to CV i's units), per input channel k:
/// for each k, each MV's filtered signal and its K Laguerre forms, and the filtered 1.
pub(super) fn index_signals(
    filters: &mut [crate::systems::ColumnFilter],
    i: usize,
    (inputs, sy): (&[Vec<f64>], &[f64]),
    segment_lengths: &[usize],
    (pole, k_tail): (f64, usize),
) -> Result<IndexSignals> {
    let p = filters.len();
    let n: usize = segment_lengths.iter().sum();
    // The filters run a chunk at a time from the state the chunk before left, so that
    // their p outputs per sample need no buffer of the segment's length.
    let mut scratch = vec![0.0; FILTER_CHUNK * p];
    let ones = [1.0; FILTER_CHUNK];
    let mut run =
        |filter: &mut crate::systems::ColumnFilter, source: Option<&[f64]>, scale: f64| {
            let mut out = vec![0.0; n];
            let mut offset = 0;
            for &length in segment_lengths {
                filter.reset();
                let mut first = offset;
                while first < offset + length {
                    let last = (first + FILTER_CHUNK).min(offset + length);
                    let input = source.map_or(&ones[..last - first], |s| &s[first..last]);
                    let chunk = &mut scratch[..(last - first) * p];
                    filter.run(input, chunk)?;
                    for (o, sample) in out[first..last].iter_mut().zip(chunk.chunks_exact(p)) {
                        *o = sample[i] * scale;
                    }
                    first = last;
                }
                offset += length;
            }
            Ok::<_, Error>(out)
        };
    let mut blocks = Vec::with_capacity(p);
    let mut constants = Vec::with_capacity(p);
    for (k, filter) in filters.iter_mut().enumerate() {
        let scale = sy[i] / sy[k];
        let mut block = Vec::with_capacity(inputs.len() * (1 + k_tail));
        for u in inputs {
            block.extend(with_forms(
                run(filter, Some(u), scale)?,
                segment_lengths,
                pole,
                k_tail,
            ));
        }
        blocks.push(block);
        constants.push(run(filter, None, scale)?);
    }
    Ok((blocks, constants))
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
