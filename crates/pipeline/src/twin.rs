//! The replay twin of a loop whose controller holds limits of its own (a constrained DMC)
//! or keeps CVs within zones:
//! the nominal twin is the configured controller itself, its QP and MV limits included, run
//! in closed loop on G0 under the disturbance the data show with the estimated model error
//! removed, v̂ = y − ŷ − ΔĜ·u − ĉ (`docs/method.md` §9). For a linear controller it is the
//! linear twin y − S0·(ΔĜ·u + ĉ) of the matched Ivar; while a limit binds it is what the
//! loop would have done with a perfect model, which S0 (the unconstrained law's) is not.

use nomsens_assess::{ChannelEvidence, Evidence};
use rayon::prelude::*;

use crate::controller::Controller;
use crate::error::{Place, Result, assess_error};
use crate::record::ranges;
use crate::twin_plant::TwinPlant;

/// What the twin is run on: the record in deviation variables, per channel.
pub(crate) struct TwinInputs<'a> {
    /// r − y_offset per CV (a zone CV's zone centre).
    pub(crate) set_points: Vec<Vec<f64>>,
    /// Per zone-controlled CV, its zone less y_offset (low, high); `None` for a CV at its
    /// set-point.
    pub(crate) zones: Vec<Option<(Vec<f64>, Vec<f64>)>>,
    /// y − ŷ per CV (absolute or in deviation alike).
    pub(crate) residuals: Vec<Vec<f64>>,
    /// y − y_offset per CV (a zone CV's violation is taken of it).
    pub(crate) outputs: Vec<Vec<f64>>,
    /// G0's inputs less their operating point: the MVs', then the DVs'.
    pub(crate) inputs: &'a [&'a [f64]],
    /// Per segment, the MVs' operating point (where the bounds are moved).
    pub(crate) u_offsets: Vec<&'a [f64]>,
    pub(crate) segment_lengths: &'a [usize],
}

impl TwinInputs<'_> {
    /// Whether any CV is zone-controlled.
    fn zoned(&self) -> bool {
        self.zones.iter().any(Option::is_some)
    }
}

/// A zone-controlled CV against its replay twin.
#[derive(Debug, Clone)]
pub(crate) struct ZoneMeasures {
    /// The variance of the loop's zone violation y − clamp(y, low, high).
    pub(crate) loop_variance: f64,
    /// The variance of the twin's violation.
    pub(crate) twin_variance: f64,
    /// The share the twin spends outside.
    pub(crate) twin_outside: f64,
    /// The loop's violation per sample.
    pub(crate) loop_violation: Vec<f64>,
    /// The twin's violation per sample.
    pub(crate) twin_violation: Vec<f64>,
}

/// What the replay twin gave: per CV the matched index against it (`None` where not
/// formed), and per zone-controlled CV its zone measures.
#[derive(Debug, Clone)]
pub(crate) struct TwinOutcome {
    pub(crate) evidence: Vec<Option<Evidence>>,
    pub(crate) zones: Vec<Option<ZoneMeasures>>,
}

/// One run of the twin: per CV var(y_twin − r) (a set-point CV) or its violation's
/// variance (a zone CV), and each zone CV's violation and share outside.
struct TwinRun {
    variances: Vec<f64>,
    violations: Vec<Option<(Vec<f64>, f64)>>,
}

/// The matched Ivar of every CV against the replay twin, and each zone CV's measures;
/// `Ok(None)` when the controller holds no limits of its own and no CV is
/// zone-controlled. Without `evidence` (no model error estimated) a zoned loop's twin is
/// run under y − ŷ itself, for the zone measures alone.
///
/// # Errors
/// The twin's run failing (a QP that cannot be solved on the twin's trajectory), or an
/// index that is not finite.
pub(crate) fn twin_evidence(
    controller: &Controller,
    model: &TwinPlant,
    evidence: Option<&ChannelEvidence>,
    inputs: &TwinInputs<'_>,
) -> Result<Option<TwinOutcome>> {
    let zoned = inputs.zoned();
    if !(controller.is_constrained() || zoned) {
        return Ok(None);
    }
    let m = inputs.u_offsets.first().map_or(0, |u| u.len());
    let p = inputs.set_points.len();
    let run = |effect: Option<Vec<Vec<f64>>>| -> Result<TwinRun> {
        twin_run(controller, model, inputs, effect.as_deref(), (m, p))
    };
    let Some(evidence) = evidence else {
        if !zoned {
            return Ok(None);
        }
        let twin = run(None)?;
        return Ok(Some(TwinOutcome {
            evidence: vec![None; p],
            zones: zone_measures(inputs, twin),
        }));
    };
    let estimate = evidence.model_error();
    let effect = estimate
        .effect(inputs.inputs, inputs.segment_lengths)
        .map_err(assess_error(
            Place::Data,
            "the estimated model error's effect",
        ))?;
    // The twin's nominal variance per CV under the estimate, then under each kept
    // replicate of it (in parallel; each run on its own).
    let twin = run(Some(effect))?;
    let replicates: Vec<Vec<f64>> = (0..estimate.kept_replicates())
        .into_par_iter()
        .map(|b| {
            let effect = estimate
                .replicate_effect(b, inputs.inputs, inputs.segment_lengths)
                .map_err(assess_error(
                    Place::Data,
                    "the estimated model error's effect",
                ))?;
            run(Some(effect)).map(|r| r.variances)
        })
        .collect::<Result<_>>()?;
    let variances = twin.variances.clone();
    let zones = zone_measures(inputs, twin);
    let evidence = (0..p)
        .map(|i| {
            let resampled: Vec<f64> = replicates.iter().map(|v| v[i]).collect();
            let formed = match &zones[i] {
                Some(zone) => {
                    evidence.zone_evidence(i, zone.loop_variance, zone.twin_variance, &resampled)
                }
                None => {
                    let resampled = (!resampled.is_empty()).then_some(resampled.as_slice());
                    evidence.twin_evidence_resampled(i, variances[i], resampled)
                }
            };
            formed.map_err(assess_error(
                Place::Data,
                "the matched Ivar against the replay twin",
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Some(TwinOutcome { evidence, zones }))
}

/// Each zone CV's measures from the twin's run and the loop's own outputs.
fn zone_measures(inputs: &TwinInputs<'_>, twin: TwinRun) -> Vec<Option<ZoneMeasures>> {
    twin.violations
        .into_iter()
        .enumerate()
        .map(|(i, run)| {
            let (twin_violation, twin_outside) = run?;
            let (low, high) = inputs.zones[i].as_ref()?;
            let loop_violation = violations(&inputs.outputs[i], low, high);
            Some(ZoneMeasures {
                loop_variance: population_variance(&loop_violation),
                twin_variance: population_variance(&twin_violation),
                twin_outside,
                loop_violation,
                twin_violation,
            })
        })
        .collect()
}

/// y − clamp(y, low, high) per sample.
fn violations(y: &[f64], low: &[f64], high: &[f64]) -> Vec<f64> {
    y.iter()
        .zip(low.iter().zip(high))
        .map(|(&y, (&lo, &hi))| y - y.clamp(lo, hi))
        .collect()
}

/// The share of `n` samples whose violation is not zero.
fn outside(violation: &[f64], n: usize) -> f64 {
    violation.iter().filter(|&&v| v != 0.0).count() as f64 / n.max(1) as f64
}

/// The twin run segment by segment under y − ŷ − `effect` (`None`: y − ŷ itself).
fn twin_run(
    controller: &Controller,
    model: &TwinPlant,
    inputs: &TwinInputs<'_>,
    effect: Option<&[Vec<f64>]>,
    (m, p): (usize, usize),
) -> Result<TwinRun> {
    let n: usize = inputs.segment_lengths.iter().sum();
    let mut errors = vec![Vec::with_capacity(n); p];
    let zoned = inputs.zoned();
    for (range, u_offset) in ranges(inputs.segment_lengths)
        .into_iter()
        .zip(&inputs.u_offsets)
    {
        let part = |c: &[f64]| -> Vec<f64> { c[range.clone()].to_vec() };
        let r: Vec<&[f64]> = inputs
            .set_points
            .iter()
            .map(|c| &c[range.clone()])
            .collect();
        let shown: Vec<Vec<f64>> = (0..p)
            .map(|i| match effect {
                Some(effect) => range
                    .clone()
                    .map(|k| inputs.residuals[i][k] - effect[i][k])
                    .collect(),
                None => part(&inputs.residuals[i]),
            })
            .collect();
        let shown_views: Vec<&[f64]> = shown.iter().map(Vec::as_slice).collect();
        let d: Vec<&[f64]> = inputs.inputs[m..]
            .iter()
            .map(|d| &d[range.clone()])
            .collect();
        // A set-point CV's zone is [r, r].
        let (low, high): (Vec<&[f64]>, Vec<&[f64]>) = (0..p)
            .map(|i| match &inputs.zones[i] {
                Some((low, high)) => (&low[range.clone()], &high[range.clone()]),
                None => (r[i], r[i]),
            })
            .unzip();
        let zones = zoned.then_some((low.as_slice(), high.as_slice()));
        let twin = controller
            .twin_at(u_offset, model, (&r, zones, &d, &shown_views))
            .expect("a constrained or zoned controller has a twin")
            .map_err(|source| crate::error::Error::Mpc {
                place: Place::Data,
                what: "the replay twin (the configured controller run on G0)".to_string(),
                source,
            })?;
        for i in 0..p {
            match &inputs.zones[i] {
                Some(_) => errors[i].extend(
                    twin[i]
                        .iter()
                        .zip(low[i].iter().zip(high[i]))
                        .map(|(&y, (&lo, &hi))| y - y.clamp(lo, hi)),
                ),
                None => errors[i].extend(twin[i].iter().zip(r[i]).map(|(y, r)| y - r)),
            }
        }
    }
    let variances = errors.iter().map(|e| population_variance(e)).collect();
    let violations = errors
        .into_iter()
        .zip(&inputs.zones)
        .map(|(e, zone)| {
            zone.as_ref().map(|_| {
                let share = outside(&e, n);
                (e, share)
            })
        })
        .collect();
    Ok(TwinRun {
        variances,
        violations,
    })
}

/// The population variance of `values` (their mean removed), the matched Ivar's.
pub(crate) fn population_variance(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}
