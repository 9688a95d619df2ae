//! The replay twin of a loop whose controller holds limits of its own (a constrained DMC):
//! the nominal twin is the configured controller itself, its QP and MV limits included, run
//! in closed loop on G0 under the disturbance the data show with the estimated model error
//! removed, v̂ = y − ŷ − ΔĜ·u − ĉ (`docs/method.md` §9). For a linear controller it is the
//! linear twin y − S0·(ΔĜ·u + ĉ) of the matched Ivar; while a limit binds it is what the
//! loop would have done with a perfect model, which S0 (the unconstrained law's) is not.

use nomsens_assess::{ChannelEvidence, Evidence};
use nomsens_lti::DiscreteSs;
use rayon::prelude::*;

use crate::controller::Controller;
use crate::error::{Place, Result, assess_error};
use crate::record::ranges;

/// What the twin is run on: the record in deviation variables, per channel.
pub(crate) struct TwinInputs<'a> {
    /// r − y_offset per CV.
    pub(crate) set_points: Vec<Vec<f64>>,
    /// y − ŷ per CV (absolute or in deviation alike).
    pub(crate) residuals: Vec<Vec<f64>>,
    /// G0's inputs less their operating point: the MVs', then the DVs'.
    pub(crate) inputs: &'a [&'a [f64]],
    /// Per segment, the MVs' operating point (where the bounds are moved).
    pub(crate) u_offsets: Vec<&'a [f64]>,
    pub(crate) segment_lengths: &'a [usize],
}

/// The matched Ivar of every CV against the replay twin, and the twin's nominal variance
/// var(y_twin − r) per CV; `Ok(None)` when the controller holds no limits of its own.
///
/// # Errors
/// The twin's run failing (a QP that cannot be solved on the twin's trajectory), or an
/// index that is not finite.
pub(crate) fn twin_evidence(
    controller: &Controller,
    model: &DiscreteSs,
    evidence: &ChannelEvidence,
    inputs: &TwinInputs<'_>,
) -> Result<Option<Vec<Option<Evidence>>>> {
    if !controller.is_constrained() {
        return Ok(None);
    }
    let effect = evidence
        .model_error()
        .effect(inputs.inputs, inputs.segment_lengths)
        .map_err(assess_error(
            Place::Data,
            "the estimated model error's effect",
        ))?;
    let m = inputs.u_offsets.first().map_or(0, |u| u.len());
    let p = inputs.set_points.len();
    let estimate = evidence.model_error();
    // The twin's nominal variance per CV under the estimate, then under each kept
    // replicate of it (in parallel; each run on its own).
    let run = |effect: Vec<Vec<f64>>| -> Result<Vec<f64>> {
        twin_variances(controller, model, inputs, &effect, (m, p))
    };
    let variances = run(effect)?;
    let replicates: Vec<Vec<f64>> = (0..estimate.kept_replicates())
        .into_par_iter()
        .map(|b| {
            let effect = estimate
                .replicate_effect(b, inputs.inputs, inputs.segment_lengths)
                .map_err(assess_error(
                    Place::Data,
                    "the estimated model error's effect",
                ))?;
            run(effect)
        })
        .collect::<Result<_>>()?;
    (0..p)
        .map(|i| {
            let resampled: Vec<f64> = replicates.iter().map(|v| v[i]).collect();
            let resampled = (!resampled.is_empty()).then_some(resampled.as_slice());
            evidence
                .twin_evidence_resampled(i, variances[i], resampled)
                .map_err(assess_error(
                    Place::Data,
                    "the matched Ivar against the replay twin",
                ))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// var(y_twin − r) per CV: the twin run segment by segment under y − ŷ − `effect`.
fn twin_variances(
    controller: &Controller,
    model: &DiscreteSs,
    inputs: &TwinInputs<'_>,
    effect: &[Vec<f64>],
    (m, p): (usize, usize),
) -> Result<Vec<f64>> {
    let n: usize = inputs.segment_lengths.iter().sum();
    let mut errors = vec![Vec::with_capacity(n); p];
    for (range, u_offset) in ranges(inputs.segment_lengths)
        .into_iter()
        .zip(&inputs.u_offsets)
    {
        let r: Vec<&[f64]> = inputs
            .set_points
            .iter()
            .map(|c| &c[range.clone()])
            .collect();
        let shown: Vec<Vec<f64>> = (0..p)
            .map(|i| {
                range
                    .clone()
                    .map(|k| inputs.residuals[i][k] - effect[i][k])
                    .collect()
            })
            .collect();
        let shown_views: Vec<&[f64]> = shown.iter().map(Vec::as_slice).collect();
        let d: Vec<&[f64]> = inputs.inputs[m..]
            .iter()
            .map(|d| &d[range.clone()])
            .collect();
        let twin = controller
            .twin_at(u_offset, model, (&r, &d, &shown_views))
            .expect("a constrained controller has a twin")
            .map_err(|source| crate::error::Error::Mpc {
                place: Place::Data,
                what: "the replay twin (the configured controller run on G0)".to_string(),
                source,
            })?;
        for i in 0..p {
            errors[i].extend(twin[i].iter().zip(r[i]).map(|(y, r)| y - r));
        }
    }
    Ok(errors.iter().map(|e| population_variance(e)).collect())
}

/// The population variance of `values` (their mean removed), the matched Ivar's.
fn population_variance(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}
