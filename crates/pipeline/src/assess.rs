//! The assessment in two halves: [`Prepared::new`] (the record checked against the loop,
//! short segments dropped, each segment's start and operating point, ŷ and y0 per segment)
//! and [`Prepared::examine`] (the replay, the matched Ivar, the indices, the innovations),
//! joined by [`Prepared::finish`] into the [`Report`]. A front end may write the signals
//! ([`Prepared::signals`]) while the second half runs.

use std::borrow::Cow;

use nomsens_assess::{Diagnosis, DiagnosisSettings, MEMORY_HORIZON, RecordedLoop};
use rayon::prelude::*;

use crate::controller::{Controller, Estimation};
use crate::error::{Error, Place, Result, assess_error, invalid};
use crate::innovations::InnovationInputs;
use crate::mismatch::{EstimatorInput, Mismatch};
use crate::operating_point::Starts;
use crate::record::{BaseCase, Disturbances, Dropped, Names, Provenance, Record, Zone, ranges};
use crate::replay::{Replayed, Segment as ReplaySegment, SegmentZones};
use crate::report::{DataQuality, Innovations, Report, SaturationSource, Signals, Sqr};
use crate::settings::Settings;
use crate::system::System;

mod finish;
mod replay_twin;

/// The share of saturated samples above which a warning is given.
const SATURATION_WARNING: f64 = nomsens_assess::SATURATION_WARNING;

/// Assesses `record` with the loop `system` and `settings`: everything from the checked
/// record to the report.
///
/// # Errors
/// A record that does not fit the loop, no segment long enough for the settings, or a
/// quantity that cannot be computed (named with its [`Place`]).
pub fn assess(
    record: Record,
    system: &System,
    settings: &Settings,
    provenance: Provenance,
) -> Result<Report> {
    let prepared = Prepared::new(record, system, settings, provenance)?;
    let findings = prepared.examine()?;
    Ok(prepared.finish(findings))
}

/// The first half of an assessment: the record as assessed, with ŷ and y0.
#[derive(Debug)]
pub struct Prepared<'s> {
    system: &'s System,
    settings: &'s Settings,
    provenance: Provenance,
    names: Names,
    base: Option<BaseCase>,
    signals: Signals,
    /// The measured disturbances (DVs) of the segments kept, in absolute units.
    disturbances: Disturbances,
    /// Per DV, whether it moves within a segment kept.
    dv_moving: Vec<bool>,
    /// Per CV, its zone (absolute units) when it is zone-controlled.
    zones: Vec<Option<Zone>>,
    /// Per segment assessed, the operating point (u_offset then d_offset, y_offset).
    offsets: Vec<Offsets>,
    /// G0's inputs less their operating point, the MVs' then the DVs', when some offset
    /// is not zero (else the inputs themselves).
    input_deviations: Option<Vec<Vec<f64>>>,
    /// y0 − y_offset per CV, when some offset is not zero (else y0 itself).
    nominal_deviations: Option<Vec<Vec<f64>>>,
    quality: DataQuality,
    saturation: Vec<f64>,
    set_point_moves: Vec<usize>,
    step_sizes: Vec<f64>,
    /// Why the verdict is withheld by the record itself (every segment starts moving).
    start_withheld: bool,
    /// S0's memory in samples.
    memory: usize,
    warnings: Vec<String>,
}

/// The second half's findings.
#[derive(Debug)]
pub struct Findings {
    /// Whether the matched Ivar compares the loop with its replay twin (a controller that
    /// holds limits of its own) rather than the linear twin.
    twin: bool,
    /// Per zone-controlled CV, its measures against the replay twin.
    zones: Vec<Option<crate::twin::ZoneMeasures>>,
    mismatch: Mismatch,
    replay: Option<Replayed>,
    diagnoses: Vec<Diagnosis>,
    innovations: Vec<Innovations>,
    variances: Vec<(f64, f64)>,
    sqr: Option<Vec<Sqr>>,
}

/// A segment's operating point: (G0's inputs' (u_offset, then d_offset), y_offset).
type Offsets = (Vec<f64>, Vec<f64>);

/// Channel views of whole signals.
fn views(channels: &[Vec<f64>]) -> Vec<&[f64]> {
    channels.iter().map(Vec::as_slice).collect()
}

/// Each channel's samples `range`.
fn slice<'a>(channels: &[&'a [f64]], range: &std::ops::Range<usize>) -> Vec<&'a [f64]> {
    channels.iter().map(|c| &c[range.clone()]).collect()
}

/// Each channel's samples `range` less its offset, borrowed where the offset is zero.
fn shifted<'a>(
    channels: &'a [Vec<f64>],
    offsets: &[f64],
    range: &std::ops::Range<usize>,
) -> Vec<Cow<'a, [f64]>> {
    channels
        .iter()
        .zip(offsets)
        .map(|(c, &o)| {
            let part = &c[range.clone()];
            if o == 0.0 {
                Cow::Borrowed(part)
            } else {
                Cow::Owned(part.iter().map(|v| v - o).collect())
            }
        })
        .collect()
}

/// `values` less each segment's offset, per channel (`pick` chooses u's or y's).
fn deviations(
    channels: &[Vec<f64>],
    lengths: &[usize],
    offsets: &[Offsets],
    pick: fn(&Offsets) -> &[f64],
) -> Vec<Vec<f64>> {
    channels
        .iter()
        .enumerate()
        .map(|(c, values)| {
            let mut out = Vec::with_capacity(values.len());
            for (range, o) in ranges(lengths).into_iter().zip(offsets) {
                let offset = pick(o)[c];
                out.extend(values[range].iter().map(|v| v - offset));
            }
            out
        })
        .collect()
}

impl<'s> Prepared<'s> {
    /// Checks `record` against the loop, drops segments shorter than the settings allow,
    /// judges each segment's start (its operating point, or withheld), and computes ŷ and
    /// y0 in each segment from zero state.
    ///
    /// # Errors
    /// A record whose channels do not match the model, no segment long enough, or ŷ or y0
    /// not computable (named with its [`Place`]).
    pub fn new(
        mut record: Record,
        system: &'s System,
        settings: &'s Settings,
        provenance: Provenance,
    ) -> Result<Self> {
        let (p, m, q) = (
            system.n_outputs(),
            system.n_inputs(),
            system.n_disturbances(),
        );
        if record.disturbances.names.len() != q {
            return Err(Error::Shape {
                place: Place::Data,
                signal: "the record".to_string(),
                requirement: format!(
                    "names {} measured disturbances (DVs); the model G0 has {q} DV columns after its {m} MVs",
                    record.disturbances.names.len()
                ),
            });
        }
        if (record.names.cvs.len(), record.names.mvs.len()) != (p, m) {
            return Err(Error::Shape {
                place: Place::Data,
                signal: "the record".to_string(),
                requirement: format!(
                    "names {} CVs and {} MVs; the model G0 is {p} × {m} (CVs × MVs)",
                    record.names.cvs.len(),
                    record.names.mvs.len()
                ),
            });
        }
        if record.is_zoned()
            && !system
                .nominal
                .controller()
                .is_some_and(Controller::takes_zones)
        {
            return Err(invalid(
                "zones",
                "zone control needs [nominal] source = \"dmc\" without preview: the DMC's zone law is the one nomsens replays (the other sources have no zones)",
            ));
        }
        // Segments too short for the ACFs are dropped and counted.
        let minimum = settings.minimum_segment_length();
        let long_enough: Vec<bool> = record
            .segment_lengths
            .iter()
            .map(|&length| length >= minimum)
            .collect();
        let longest = record.segment_lengths.iter().copied().max().unwrap_or(0);
        if !long_enough.contains(&true) {
            return Err(Error::TooFewSamples {
                segments: record.segment_lengths.len(),
                purpose: format!(
                    "acf_lags = {} (at most a quarter of a segment)",
                    settings.acf_lags()
                ),
                required: minimum,
                found: longest,
            });
        }
        let short: Vec<usize> = record
            .segment_lengths
            .iter()
            .copied()
            .filter(|&length| length < minimum)
            .collect();
        let dropped = Dropped {
            segments: record.dropped.segments + short.len(),
            samples: record.dropped.samples + short.iter().sum::<usize>(),
        };
        record.retain_segments(&long_enough);

        let sensitivity = system.nominal.sensitivity();
        let n = record.n_samples();
        let memory = sensitivity
            .memory(0.01, n.min(MEMORY_HORIZON))
            .map_err(assess_error(Place::Config, "the memory of S0"))?;
        let starts = crate::operating_point::judge(
            &record,
            (
                system.u_offset.as_deref(),
                system.y_offset.as_deref(),
                system.d_offset.as_deref(),
            ),
            memory,
        )?;
        let n_before_withholding = record.n_samples();
        record.retain_segments(&starts.kept());
        let start_withheld = !starts.at_rest();
        let mut warnings = provenance.warnings.clone();
        let input_names: Vec<String> = record
            .names
            .mvs
            .iter()
            .chain(&record.disturbances.names)
            .cloned()
            .collect();
        warnings.extend(
            system
                .model
                .warnings(Some((&record.names.cvs, &input_names))),
        );
        warnings.extend(starts.warnings.iter().cloned());

        let mut prepared = Self::measure(record, system, settings, provenance, &starts, memory)?;
        prepared.start_withheld = start_withheld;
        prepared.quality.segments_dropped = dropped.segments;
        prepared.quality.samples_dropped = dropped.samples;
        // The record's own warnings: saturation, regulation data, dropped segments.
        let q = &prepared.quality;
        let holds_limits = system
            .nominal
            .controller()
            .is_some_and(|c| c.is_constrained());
        if q.saturated_fraction > SATURATION_WARNING && holds_limits {
            warnings.push(format!(
                "An MV sits at or beyond a limit on {:.1} % of the samples: there the loop runs open in that MV, not the unconstrained law that S0 describes. The configured controller holds these limits (its QP), so the matched Ivar and the verdict compare the loop with its replay twin, the controller itself run on G0 (docs/method.md §9); y0, Ivar (eq. 14) and the ACFs remain the unconstrained law's and mix mismatch with saturation.",
                100.0 * q.saturated_fraction
            ));
        } else if q.saturated_fraction > SATURATION_WARNING {
            warnings.push(match q.saturation_source {
                SaturationSource::Limits => format!(
                    "An MV sits at or beyond a limit on {:.1} % of the samples: the loop then runs open in that MV, not the unconstrained linear law that S0 describes, so y0 and the indices mix mismatch with saturation there; assess a window without saturation where you can.",
                    100.0 * q.saturated_fraction
                ),
                SaturationSource::RecordedExtremes => format!(
                    "An MV sits at its recorded limits on {:.1} % of the samples: a saturated loop is not the linear loop S0 describes, so the indices mix mismatch with saturation; assess a window without saturation.",
                    100.0 * q.saturated_fraction
                ),
            });
        }
        let names = &prepared.names;
        if prepared.set_point_moves.iter().all(|&moves| moves == 0) {
            warnings.push(
                "No set-point moves over the record (regulation data): without external excitation the model error is not identifiable from closed-loop data, so no verdict on the model can be drawn; the report gives what is measurable, the level of the controller's prediction errors (its innovations)."
                    .to_string(),
            );
        } else {
            for (i, &moves) in prepared.set_point_moves.iter().enumerate() {
                if moves == 0 {
                    warnings.push(format!(
                        "The {} of {} does not change over the record: Ivar is not defined for that CV (null), and its model error is not identifiable from this record.",
                        crate::verdict::set_point_words(&names.set_points[i]),
                        names.cvs[i]
                    ));
                }
            }
        }
        for (name, &moving) in prepared.disturbances.names.iter().zip(&prepared.dv_moving) {
            if !moving {
                warnings.push(format!(
                    "The measured disturbance {name} does not move within any segment assessed: its channels of G0 are not identified by this record (its constant effect is taken as an offset), and they are left out of the channel ranking."
                ));
            }
        }
        if dropped.segments > 0 {
            warnings.push(format!(
                "{} of {} selected segments were shorter than {minimum} samples (what acf_lags = {} needs) and were dropped; {} of {} selected samples were assessed.",
                dropped.segments,
                dropped.segments + starts.segments.len(),
                settings.acf_lags(),
                prepared.signals.time.len(),
                n_before_withholding + dropped.samples
            ));
        }
        prepared.warnings = warnings;
        Ok(prepared)
    }

    /// ŷ and y0 of the segments kept, and the data quality of what is assessed.
    fn measure(
        record: Record,
        system: &'s System,
        settings: &'s Settings,
        provenance: Provenance,
        starts: &Starts,
        memory: usize,
    ) -> Result<Self> {
        let Record {
            names,
            time,
            set_points,
            inputs,
            outputs,
            segment_lengths,
            dropped: _,
            base,
            disturbances,
            zones,
        } = record;
        let (p, m) = (outputs.len(), inputs.len());
        let n = time.len();
        let offsets: Vec<Offsets> = starts
            .segments
            .iter()
            .filter(|s| !s.withheld)
            .map(|s| {
                let inputs = s.u_offset.iter().chain(&s.d_offset).copied().collect();
                (inputs, s.y_offset.clone())
            })
            .collect();
        let at_origin = offsets
            .iter()
            .all(|(u, y)| u.iter().chain(y).all(|&v| v == 0.0));
        // G0's inputs: the MVs, then the DVs.
        let model_inputs: Vec<&[f64]> = views(&inputs)
            .into_iter()
            .chain(views(&disturbances.values))
            .collect();
        let input_deviations = (!at_origin).then(|| {
            model_inputs
                .iter()
                .enumerate()
                .map(|(c, values)| {
                    let mut out = Vec::with_capacity(values.len());
                    for (range, o) in ranges(&segment_lengths).into_iter().zip(&offsets) {
                        out.extend(values[range].iter().map(|v| v - o.0[c]));
                    }
                    out
                })
                .collect::<Vec<_>>()
        });
        let u_dev: Vec<&[f64]> = match &input_deviations {
            Some(deviations) => views(deviations),
            None => model_inputs,
        };
        let dv_moving: Vec<bool> = disturbances
            .values
            .iter()
            .map(|d| {
                ranges(&segment_lengths)
                    .into_iter()
                    .any(|range| d[range.clone()].iter().any(|v| *v != d[range.start]))
            })
            .collect();

        // Each segment from its own start: ŷ = G0·(u − u_offset) + y_offset and S0 from
        // zero state, as if it were a record of its own.
        let model = system.model.nominal();
        let sensitivity = system.nominal.sensitivity();
        let single = segment_lengths.len() == 1;
        let reserve = if single { 0 } else { n };
        let mut model_outputs = vec![Vec::with_capacity(reserve); p];
        let mut nominal_outputs = vec![Vec::with_capacity(reserve); p];
        for (range, (_, y_offset)) in ranges(&segment_lengths).into_iter().zip(&offsets) {
            let u_segment = slice(&u_dev, &range);
            let mut yhat = model
                .simulate_channels(&u_segment)
                .map_err(assess_error(Place::Data, "the model output"))?;
            for (channel, &offset) in yhat.iter_mut().zip(y_offset) {
                if offset != 0.0 {
                    for v in channel.iter_mut() {
                        *v += offset;
                    }
                }
            }
            let y0 = RecordedLoop::multivariable_with_outputs(
                &slice(&views(&set_points), &range),
                &u_segment,
                &slice(&views(&outputs), &range),
                &views(&yhat),
            )
            .map_err(assess_error(Place::Data, "the record"))?
            .nominal_outputs(sensitivity)
            .map_err(assess_error(Place::Data, "the nominal output y0"))?;
            if single {
                (model_outputs, nominal_outputs) = (yhat, y0);
            } else {
                for i in 0..p {
                    model_outputs[i].extend_from_slice(&yhat[i]);
                    nominal_outputs[i].extend_from_slice(&y0[i]);
                }
            }
        }
        let nominal_deviations = (!at_origin)
            .then(|| deviations(&nominal_outputs, &segment_lengths, &offsets, |o| &o.1));

        // Saturation: against the limits when the loop has them, else at the recorded
        // extremes of each MV.
        let (saturation, saturated_fraction, saturation_source) = match &system.limits {
            Some(limits) => {
                let s = nomsens_assess::saturation(&views(&inputs), &limits.u_min, &limits.u_max)
                    .map_err(assess_error(Place::Data, "the saturation check"))?;
                (s.per_input, s.any, SaturationSource::Limits)
            }
            None => {
                let per_mv = starts.saturated_at_extremes.clone();
                let largest = per_mv.iter().copied().fold(0.0, f64::max);
                (per_mv, largest, SaturationSource::RecordedExtremes)
            }
        };
        // The set-points' moves and their mean size, within segments.
        let step_sizes: Vec<f64> = set_points
            .iter()
            .zip(&starts.set_point_moves)
            .map(|(r, &moves)| {
                let total: f64 = ranges(&segment_lengths)
                    .into_iter()
                    .map(|range| {
                        r[range]
                            .windows(2)
                            .map(|w| (w[1] - w[0]).abs())
                            .sum::<f64>()
                    })
                    .sum();
                if moves > 0 { total / moves as f64 } else { 0.0 }
            })
            .collect();
        let q = disturbances.names.len();
        let first = offsets
            .first()
            .cloned()
            .unwrap_or((vec![0.0; m + q], vec![0.0; p]));
        let quality = DataQuality {
            samples_used: n,
            segments: segment_lengths.len(),
            segments_dropped: 0,
            samples_dropped: 0,
            segments_withheld: starts.segments.iter().filter(|s| s.withheld).count(),
            segment_starts: starts.segments.clone(),
            starts_at_rest: starts.at_rest(),
            operating_point: starts.source,
            u_offset: first.0[..m].to_vec(),
            y_offset: first.1,
            d_offset: first.0[m..].to_vec(),
            saturated_fraction,
            saturation_source,
        };
        Ok(Self {
            system,
            settings,
            provenance,
            names,
            base,
            signals: Signals {
                time,
                set_points,
                inputs,
                outputs,
                model_outputs,
                nominal_outputs,
                segment_lengths,
            },
            disturbances,
            dv_moving,
            zones,
            offsets,
            input_deviations,
            nominal_deviations,
            quality,
            saturation,
            set_point_moves: starts.set_point_moves.clone(),
            step_sizes,
            start_withheld: false,
            memory,
            warnings: Vec::new(),
        })
    }

    /// The signals of the record assessed, with ŷ and y0.
    pub fn signals(&self) -> &Signals {
        &self.signals
    }

    /// The names of the signals.
    pub fn names(&self) -> &Names {
        &self.names
    }

    /// The record's quality: its segments (which were withheld), the operating point,
    /// saturation.
    pub fn data_quality(&self) -> &DataQuality {
        &self.quality
    }

    /// The second half: the controller replay, the innovations and the indices per CV
    /// beside the matched Ivar, which then joins the indices. Each is deterministic, whatever the number of threads.
    ///
    /// # Errors
    /// A quantity that cannot be computed (a non-finite index, a base case that does not
    /// match), named with its [`Place`].
    pub fn examine(&self) -> Result<Findings> {
        let s = &self.signals;
        let lengths = &s.segment_lengths;
        let m = s.inputs.len();
        // G0's inputs less their operating point: the MVs', then the DVs'.
        let u_dev: Vec<&[f64]> = match &self.input_deviations {
            Some(deviations) => views(deviations),
            None => views(&s.inputs)
                .into_iter()
                .chain(views(&self.disturbances.values))
                .collect(),
        };
        let y0_dev = views(
            self.nominal_deviations
                .as_deref()
                .unwrap_or(&s.nominal_outputs),
        );
        let moving = self
            .set_point_moves
            .iter()
            .filter(|&&moves| moves > 0)
            .count();
        let zoned = self.zones.iter().any(Option::is_some);
        let replay = || {
            self.system.nominal.controller().map(|controller| {
                let segments = ranges(lengths).into_iter().zip(&self.offsets).map(
                    |(range, (u_off, y_off))| -> (ReplaySegment<'_>, Option<SegmentZones<'_>>, &[f64]) {
                        let zones = zoned.then(|| self.zone_deviations(y_off, &range));
                        (
                            [
                                shifted(&s.set_points, y_off, &range),
                                shifted(&s.outputs, y_off, &range),
                                shifted(&s.inputs, &u_off[..m], &range),
                                shifted(&self.disturbances.values, &u_off[m..], &range),
                            ],
                            zones,
                            &u_off[..m],
                        )
                    },
                );
                crate::replay::replay(controller, &self.names.mvs, s.time.len(), segments)
            })
        };
        let estimate = || {
            crate::mismatch::estimate(
                &EstimatorInput {
                    set_points: views(&s.set_points),
                    input_deviations: u_dev[..m].to_vec(),
                    disturbance_deviations: u_dev[m..].to_vec(),
                    outputs: views(&s.outputs),
                    model_outputs: views(&s.model_outputs),
                    nominal_deviations: y0_dev.clone(),
                    segment_lengths: lengths,
                },
                self.system.model.estimated_model(),
                self.system.nominal.sensitivity(),
                self.settings,
                moving,
            )
        };
        let spec = self.settings.spec();
        let y_offsets: Vec<&[f64]> = self.offsets.iter().map(|(_, y)| y.as_slice()).collect();
        let innovations = || {
            let estimation = self
                .system
                .nominal
                .controller()
                .map_or(Estimation::Bias, |c| c.estimator());
            crate::innovations::check(
                &estimation,
                self.system.nominal.innovation_filter(),
                &InnovationInputs {
                    outputs: &s.outputs,
                    model_outputs: &s.model_outputs,
                    input_deviations: &u_dev[..m],
                    y_offsets: &y_offsets,
                    segment_lengths: lengths,
                },
                spec.acf_lags,
                self.memory,
            )
        };
        let diagnosis_settings = DiagnosisSettings {
            ivar_lower: spec.ivar_lower,
            ivar_upper: spec.ivar_upper,
            max_lag: spec.acf_lags,
            ..DiagnosisSettings::default()
        };
        let p = s.outputs.len();
        // The indices and ACFs per CV; the matched Ivar joins them once estimated.
        let diagnose = || -> Result<Vec<Diagnosis>> {
            (0..p)
                .into_par_iter()
                .map(|i| {
                    nomsens_assess::diagnose_segmented(
                        &s.set_points[i],
                        &s.outputs[i],
                        &s.nominal_outputs[i],
                        lengths,
                        None,
                        &diagnosis_settings,
                    )
                    .map_err(assess_error(
                        Place::Data,
                        &format!(
                            "CV {}'s control error ({} − {}) in the diagnosis",
                            self.names.cvs[i], self.names.cvs[i], self.names.set_points[i]
                        ),
                    ))
                })
                .collect()
        };
        // The four are independent, and each is deterministic on its own.
        let (((replay, innovations), diagnoses), mismatch) = rayon::join(
            || rayon::join(|| rayon::join(replay, innovations), diagnose),
            estimate,
        );
        let mut mismatch = mismatch?;
        let twin = self.replay_twin(&mut mismatch, &u_dev)?;
        let diagnoses =
            self.with_twin(diagnoses?, &mismatch, twin.as_ref(), &diagnosis_settings)?;
        let innovations = innovations?;
        let variances = (0..p)
            .map(|i| {
                let variance = |signal: &[f64]| {
                    // Beyond the range of f64 the variance is infinite, which a report
                    // cannot show.
                    nomsens_assess::control_error_variance(signal, &s.set_points[i])
                        .and_then(|value| match value.is_finite() {
                            true => Ok(value),
                            false => Err(nomsens_assess::Error::NonFiniteIndex {
                                quantity: "the control-error variance",
                                value,
                            }),
                        })
                        .map_err(assess_error(Place::Data, "the control-error variance"))
                };
                if let Some(zone) = &self.zones[i] {
                    // The zone violations' variances, the loop's and the twin's; without
                    // a twin, y0's (S0's unconstrained loop without disturbances).
                    let measures = twin.as_ref().and_then(|t| t.zones[i].as_ref());
                    return Ok(match measures {
                        Some(z) => (z.loop_variance, z.twin_variance),
                        None => {
                            let violation = |signal: &[f64]| -> f64 {
                                let v: Vec<f64> = (0..s.time.len())
                                    .map(|k| zone.violation(k, signal[k]))
                                    .collect();
                                crate::twin::population_variance(&v)
                            };
                            (violation(&s.outputs[i]), violation(&s.nominal_outputs[i]))
                        }
                    });
                }
                Ok((variance(&s.outputs[i])?, variance(&s.nominal_outputs[i])?))
            })
            .collect::<Result<Vec<_>>>()?;
        let sqr = match &self.base {
            None => None,
            Some(base) => Some(
                (0..p)
                    .map(|i| {
                        let sqr = nomsens_assess::squared_residual(
                            &s.nominal_outputs[i],
                            &base.outputs[i],
                        )
                        .map_err(assess_error(Place::BaseCase, "SQR against the base case"))?;
                        Ok(Sqr {
                            sum: sqr.sum,
                            mean: sqr.mean,
                            n_samples: sqr.n_samples,
                            base: base.label.clone(),
                        })
                    })
                    .collect::<Result<Vec<_>>>()?,
            ),
        };
        let zones = twin
            .as_ref()
            .map_or_else(|| vec![None; p], |t| t.zones.clone());
        Ok(Findings {
            twin: twin.is_some(),
            zones,
            mismatch,
            replay,
            diagnoses,
            innovations,
            variances,
            sqr,
        })
    }
}

/// The notes every report carries, since they change how the indices are read.
pub fn notes() -> Vec<String> {
    vec![
        "Variances are population variances (divided by n).".to_string(),
        "y0 = y − S0·(y − ŷ) with S0 the output sensitivity of the controller's linear realisation around its model: the nominal set-point response for any linear controller. y0 also removes unmeasured disturbances and noise, so Ivar of eq. 14 exceeds 1 with any noise; the verdict rests on the matched Ivar, which compares the loop with the nominal loop under the same disturbances (the model error estimated with y0 as instrument), with a block-bootstrap interval.".to_string(),
        "ŷ = G0·(u − u_offset) + y_offset is simulated from zero state in each segment: the loop must be at rest at the operating point where a segment starts (see the data-quality section); ŷ and y0 are in the data's units.".to_string(),
        "The innovations' whiteness checks the controller's disturbance model: coloured innovations say that the model and the disturbance model together do not explain the data, not which of the two is wrong.".to_string(),
    ]
}
