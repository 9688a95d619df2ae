//! The replay twins of the study's constrained and zone classes, as the product runs them
//! (`nomsens-pipeline`'s twin): the controller itself on G0 under the disturbance the data
//! show with the estimated model error removed, and under each kept replicate.

use nalgebra::DMatrix;
use nomsens_assess::Evidence;

use super::{Controller, Prepared, ZONE_HALF_WIDTH, columns, population_variance, refs};
use crate::error::Result;

/// A zone loop's zones: (low, high) per sample and CV, and which CVs have a zone.
#[derive(Clone)]
pub(super) struct Zones {
    pub(super) low: DMatrix<f64>,
    pub(super) high: DMatrix<f64>,
    pub(super) zoned: Vec<bool>,
}

impl Zones {
    /// The first ⌈p/2⌉ CVs in zones [r − w, r + w], w = [`ZONE_HALF_WIDTH`], the others
    /// at r.
    pub(super) fn around(r: &DMatrix<f64>) -> Self {
        let (n, p) = r.shape();
        let zoned: Vec<bool> = (0..p).map(|i| i < p.div_ceil(2)).collect();
        let width = |i: usize| if zoned[i] { ZONE_HALF_WIDTH } else { 0.0 };
        Self {
            low: DMatrix::from_fn(n, p, |k, i| r[(k, i)] - width(i)),
            high: DMatrix::from_fn(n, p, |k, i| r[(k, i)] + width(i)),
            zoned,
        }
    }

    /// CV i's error at sample k of `y`: its violation y − clamp(y, low, high) (a
    /// set-point CV's y − r).
    fn error(&self, y: &DMatrix<f64>, k: usize, i: usize) -> f64 {
        let value = y[(k, i)];
        value - value.clamp(self.low[(k, i)], self.high[(k, i)])
    }

    /// Per CV, the variance of its error over `y`.
    pub(super) fn variances(&self, y: &DMatrix<f64>) -> Vec<f64> {
        let n = y.nrows();
        (0..y.ncols())
            .map(|i| population_variance((0..n).map(|k| self.error(y, k, i))))
            .collect()
    }
}

/// The replicates the constrained class's replay twin is re-simulated under.
pub(super) const TWIN_REPLICATES: usize = 200;

/// The matched Ivar of every CV against the replay twin: `controller` (the constrained
/// DMC) run on G0 under y − ŷ − ΔĜ·u − ĉ, and under each kept replicate of the estimate,
/// as the product does (`nomsens-pipeline`'s twin).
pub(super) fn replay_twin(
    controller: &Controller,
    prepared: &Prepared,
    evidence: &nomsens_assess::ChannelEvidence,
    (r, u, y): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
    model_outputs: Vec<&[f64]>,
) -> Result<Vec<Option<Evidence>>> {
    let (n, p) = r.shape();
    let model = prepared.model.to_ss()?;
    let uc = columns(u);
    let inputs = refs(&uc);
    let variances = |effect: Vec<Vec<f64>>| -> Result<Vec<f64>> {
        let shown = DMatrix::from_fn(n, p, |k, i| y[(k, i)] - model_outputs[i][k] - effect[i][k]);
        let (_, twin) = controller.simulate(&model, r, &shown)?;
        Ok((0..p)
            .map(|i| population_variance((0..n).map(|k| twin[(k, i)] - r[(k, i)])))
            .collect())
    };
    let estimate = evidence.model_error();
    let at_estimate = variances(estimate.effect(&inputs, &[n])?)?;
    let replicates: Vec<Vec<f64>> = (0..estimate.kept_replicates())
        .map(|b| variances(estimate.replicate_effect(b, &inputs, &[n])?))
        .collect::<Result<_>>()?;
    (0..p)
        .map(|i| {
            let resampled: Vec<f64> = replicates.iter().map(|v| v[i]).collect();
            Ok(evidence.twin_evidence_resampled(i, at_estimate[i], Some(&resampled))?)
        })
        .collect()
}

/// The index of every CV against the zone loop's replay twin: `controller` (the DMC in
/// zone control) run on G0 under y − ŷ − ΔĜ·u − ĉ and under each kept replicate of the
/// estimate, as the product does: a zone CV's the variance ratio of its violation
/// ([`nomsens_assess::ChannelEvidence::zone_evidence`]), a set-point CV's the replay
/// twin's matched Ivar.
pub(super) fn zone_twin(
    controller: &Controller,
    prepared: &Prepared,
    evidence: &nomsens_assess::ChannelEvidence,
    (zones, u, y): (&Zones, &DMatrix<f64>, &DMatrix<f64>),
    model_outputs: Vec<&[f64]>,
) -> Result<Vec<Option<Evidence>>> {
    let (n, p) = y.shape();
    let model = prepared.model.to_ss()?;
    let uc = columns(u);
    let inputs = refs(&uc);
    let variances = |effect: Vec<Vec<f64>>| -> Result<Vec<f64>> {
        let shown = DMatrix::from_fn(n, p, |k, i| y[(k, i)] - model_outputs[i][k] - effect[i][k]);
        let (_, twin) = controller.simulate_in_zones(&model, (&zones.low, &zones.high), &shown)?;
        Ok(zones.variances(&twin))
    };
    let estimate = evidence.model_error();
    let at_estimate = variances(estimate.effect(&inputs, &[n])?)?;
    let replicates: Vec<Vec<f64>> = (0..estimate.kept_replicates())
        .map(|b| variances(estimate.replicate_effect(b, &inputs, &[n])?))
        .collect::<Result<_>>()?;
    let loop_variances = zones.variances(y);
    (0..p)
        .map(|i| {
            let resampled: Vec<f64> = replicates.iter().map(|v| v[i]).collect();
            Ok(if zones.zoned[i] {
                evidence.zone_evidence(i, loop_variances[i], at_estimate[i], &resampled)?
            } else {
                evidence.twin_evidence_resampled(i, at_estimate[i], Some(&resampled))?
            })
        })
        .collect()
}
