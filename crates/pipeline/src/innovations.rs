//! The regulation check: the controller's one-step prediction errors (innovations), each
//! segment from its own start, their level and the Ljung–Box test of their whiteness.
//!
//! The test checks the estimator's disturbance model, not G0: the output bias of DMC
//! predicts y(k) by ŷ(k) + e(k − 1), which leaves white innovations only when the output
//! disturbance is a random walk; any other disturbance colours them with a perfect model.

use nomsens_lti::DiscreteSs;

use crate::controller::Estimation;
use crate::error::{Place, Result, assess_error};
use crate::record::ranges;
use crate::report::{Estimator, Innovations};

/// The p-value below which the innovations of a CV are called coloured.
pub const WHITENESS_LEVEL: f64 = 0.05;

/// What the innovations are computed from, one slice per channel over the whole record.
pub(crate) struct InnovationInputs<'a> {
    /// y per CV (absolute).
    pub(crate) outputs: &'a [Vec<f64>],
    /// ŷ per CV (absolute).
    pub(crate) model_outputs: &'a [Vec<f64>],
    /// u − u_offset per MV.
    pub(crate) input_deviations: &'a [&'a [f64]],
    /// Per segment, the CVs' operating point.
    pub(crate) y_offsets: &'a [&'a [f64]],
    /// The segments' lengths.
    pub(crate) segment_lengths: &'a [usize],
}

/// The innovations' check of every CV. A Kalman predictor runs from zero state in each
/// segment and its first `skip` samples there (its start-up) are left out; a bias
/// estimator's innovations start at each segment's second sample.
pub(crate) fn check(
    estimation: &Estimation,
    filter: Option<&DiscreteSs>,
    inputs: &InnovationInputs<'_>,
    lags: usize,
    skip: usize,
) -> Result<Vec<Innovations>> {
    let p = inputs.outputs.len();
    let segments = ranges(inputs.segment_lengths);
    let mut series = vec![Vec::new(); p];
    let mut lengths = Vec::with_capacity(segments.len());
    let estimator = match (estimation, filter) {
        (Estimation::Kalman, Some(filter)) => {
            for (range, y_offset) in segments.iter().zip(inputs.y_offsets) {
                let u: Vec<&[f64]> = inputs
                    .input_deviations
                    .iter()
                    .map(|u| &u[range.clone()])
                    .collect();
                let y: Vec<Vec<f64>> = inputs
                    .outputs
                    .iter()
                    .zip(*y_offset)
                    .map(|(y, offset)| y[range.clone()].iter().map(|v| v - offset).collect())
                    .collect();
                let y: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
                let nu = nomsens_assess::filter_innovations(filter, &u, &y)
                    .map_err(assess_error(Place::Data, "the innovations"))?;
                let start = skip.min(range.len() / 4);
                for (out, nu) in series.iter_mut().zip(&nu) {
                    out.extend_from_slice(&nu[start..]);
                }
                lengths.push(range.len() - start);
            }
            Estimator::KalmanPredictor
        }
        (Estimation::FilteredBias(gains), _) => {
            for range in &segments {
                for (i, out) in series.iter_mut().enumerate() {
                    let residual = residual(inputs, i, range.clone());
                    out.extend(nomsens_assess::filtered_bias_innovations(
                        &residual, gains[i],
                    ));
                }
                lengths.push(range.len().saturating_sub(1));
            }
            Estimator::FilteredBias
        }
        _ => {
            for range in &segments {
                for (i, out) in series.iter_mut().enumerate() {
                    let residual = residual(inputs, i, range.clone());
                    out.extend(nomsens_assess::bias_innovations(&residual));
                }
                lengths.push(range.len().saturating_sub(1));
            }
            Estimator::OutputBias
        }
    };
    series
        .iter()
        .map(|nu| {
            let test = nomsens_assess::ljung_box_segmented(nu, &lengths, lags)
                .map_err(assess_error(Place::Data, "the innovations"))?;
            // Scaled by the largest |value|, so that the squares cannot overflow: the rms
            // is at most that value.
            let scale = nu.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let rms = if scale > 0.0 {
                scale
                    * (nu.iter().map(|v| (v / scale) * (v / scale)).sum::<f64>() / nu.len() as f64)
                        .sqrt()
            } else {
                0.0
            };
            Ok(Innovations {
                estimator,
                rms,
                statistic: test.statistic,
                lags: test.lags,
                p_value: test.p_value,
                white: test.p_value >= WHITENESS_LEVEL,
            })
        })
        .collect()
}

/// y − ŷ of CV `i` over `range`.
fn residual(inputs: &InnovationInputs<'_>, i: usize, range: std::ops::Range<usize>) -> Vec<f64> {
    inputs.outputs[i][range.clone()]
        .iter()
        .zip(&inputs.model_outputs[i][range])
        .map(|(y, yh)| y - yh)
        .collect()
}
