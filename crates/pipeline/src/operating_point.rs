//! How each segment starts, which decides its operating point (`nomsens_assess`'s
//! `record_quality`): the given offsets, or zero, when it starts at rest there; its own
//! means when it starts settled elsewhere (a linear loop's deviations from any steady
//! state follow G0 from zero state); withheld when it starts in a transient, since ŷ from
//! zero state would then carry a start-up transient that the indices mistake for
//! mismatch.

use nomsens_assess::StartState;

use crate::error::{Place, Result, assess_error};
use crate::record::{Names, Record};
use crate::report::{OperatingPointSource, Segment, Start};

/// The fewest samples over which a segment's start is judged.
const START_WINDOW_MIN: usize = 10;

/// What the starts of the segments decided.
#[derive(Debug, Clone)]
pub(crate) struct Starts {
    /// Per segment, in order: how it starts and its operating point.
    pub(crate) segments: Vec<Segment>,
    /// Where the operating point comes from.
    pub(crate) source: OperatingPointSource,
    /// Per CV, the set-point moves over every segment.
    pub(crate) set_point_moves: Vec<usize>,
    /// Per MV, the share of samples at the recorded extremes (pooled over segments).
    pub(crate) saturated_at_extremes: Vec<f64>,
    /// The warnings, one per segment that does not start at rest.
    pub(crate) warnings: Vec<String>,
}

impl Starts {
    /// Whether a segment is kept for the assessment.
    pub(crate) fn kept(&self) -> Vec<bool> {
        self.segments.iter().map(|s| !s.withheld).collect()
    }

    /// Whether every segment kept starts at rest or settled.
    pub(crate) fn at_rest(&self) -> bool {
        self.segments
            .iter()
            .filter(|s| !s.withheld)
            .all(|s| s.start != Start::Moving)
    }
}

/// Each channel's samples `range`.
fn slices<'a>(channels: &'a [Vec<f64>], range: &std::ops::Range<usize>) -> Vec<&'a [f64]> {
    channels.iter().map(|c| &c[range.clone()]).collect()
}

/// `name = value` for each channel, six decimals.
fn levels(names: &[String], values: &[f64]) -> String {
    names
        .iter()
        .zip(values)
        .map(|(name, value)| format!("{name} = {value:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The operating point a config gives, each part optional: (u_offset, y_offset,
/// d_offset).
pub(crate) type GivenOffsets<'a> = (Option<&'a [f64]>, Option<&'a [f64]>, Option<&'a [f64]>);

/// Judges the start of every segment of `record`, over S0's `memory` (at least
/// [`START_WINDOW_MIN`] samples, at most a tenth of the segment), from the `given`
/// operating point (u_offset, y_offset, d_offset; zero where not given). The DVs are
/// judged as G0's inputs, as the MVs are.
pub(crate) fn judge(record: &Record, given: GivenOffsets<'_>, memory: usize) -> Result<Starts> {
    let Names {
        cvs,
        mvs,
        set_points: _,
    } = &record.names;
    let dvs = &record.disturbances.names;
    let (p, m, q) = (cvs.len(), mvs.len(), dvs.len());
    // The inputs of G0: the MVs, then the DVs, judged alike (their operating point is
    // what G0 sees as zero).
    let all_inputs: Vec<&Vec<f64>> = record
        .inputs
        .iter()
        .chain(&record.disturbances.values)
        .collect();
    let offset_keys = if q == 0 {
        "u_offset and y_offset"
    } else {
        "u_offset, y_offset and d_offset"
    };
    let input_names: Vec<String> = mvs.iter().chain(dvs).cloned().collect();
    let mvs = &input_names;
    let given_any = given.0.is_some() || given.1.is_some() || given.2.is_some();
    let mut offsets = (
        given
            .0
            .map_or_else(|| vec![0.0; m], <[f64]>::to_vec)
            .into_iter()
            .chain(given.2.map_or_else(|| vec![0.0; q], <[f64]>::to_vec))
            .collect::<Vec<f64>>(),
        given.1.map_or_else(|| vec![0.0; p], <[f64]>::to_vec),
    );
    let mut source = if given_any {
        OperatingPointSource::Given
    } else {
        OperatingPointSource::None
    };
    let ranges = record.segment_ranges();
    let n_segments = ranges.len();
    let mut segments = Vec::with_capacity(n_segments);
    let mut warnings = Vec::new();
    // Per segment: the set-point moves of each CV and the samples at the extremes of each
    // MV, summed over the segments kept once it is known which are.
    let mut counts: Vec<(Vec<usize>, Vec<f64>)> = Vec::with_capacity(n_segments);
    for (index, range) in ranges.iter().enumerate() {
        let length = range.len();
        let window = memory.clamp(START_WINDOW_MIN, (length / 10).max(START_WINDOW_MIN));
        // A zone-controlled CV has no set-point to rest at: the start is judged as if its
        // set-point sat at the operating point, moving only as its zone's centre moves.
        let judged: Vec<std::borrow::Cow<'_, [f64]>> = (0..p)
            .map(|i| match &record.zones[i] {
                None => std::borrow::Cow::Borrowed(&record.set_points[i][range.clone()]),
                Some(_) => {
                    let r = &record.set_points[i][range.clone()];
                    let first = r.first().copied().unwrap_or(0.0);
                    std::borrow::Cow::Owned(r.iter().map(|c| offsets.1[i] + c - first).collect())
                }
            })
            .collect();
        let judged: Vec<&[f64]> = judged.iter().map(|c| c.as_ref()).collect();
        let quality = nomsens_assess::record_quality(
            &judged,
            &all_inputs
                .iter()
                .map(|c| &c[range.clone()])
                .collect::<Vec<_>>(),
            &slices(&record.outputs, range),
            window,
            (&offsets.0, &offsets.1),
        )
        .map_err(assess_error(Place::Data, "the record"))?;
        counts.push((
            quality.set_point_moves.clone(),
            quality
                .saturation_fraction
                .iter()
                .take(m)
                .map(|share| share * length as f64)
                .collect(),
        ));
        let which = if n_segments == 1 {
            "The record".to_string()
        } else {
            format!(
                "Segment {} of {n_segments} (samples {} to {})",
                index + 1,
                range.start,
                range.end - 1
            )
        };
        let start = match quality.start {
            StartState::AtRest => Start::AtRest,
            StartState::Settled {
                inputs,
                outputs,
                samples,
            } => {
                let first_unknown = index == 0 && !given_any;
                warnings.push(format!(
                    "{which} starts settled at {}, {} (the means of its first {samples} samples){}: that steady state is its operating point, subtracted so that the model sees deviation variables{}.",
                    levels(mvs, &inputs),
                    levels(cvs, &outputs),
                    if first_unknown {
                        String::new()
                    } else {
                        format!(", away from {}, {}", levels(mvs, &offsets.0), levels(cvs, &offsets.1))
                    },
                    if first_unknown {
                        format!("; state it as [model] {offset_keys} if it is known")
                    } else {
                        String::new()
                    }
                ));
                offsets = (inputs, outputs);
                source = if first_unknown {
                    OperatingPointSource::Estimated
                } else {
                    OperatingPointSource::PerSegment
                };
                Start::Settled
            }
            _ => Start::Moving,
        };
        segments.push(Segment {
            start_sample: range.start,
            samples: length,
            start,
            withheld: false,
            u_offset: offsets.0[..m].to_vec(),
            y_offset: offsets.1.clone(),
            d_offset: offsets.0[m..].to_vec(),
        });
    }
    // A segment that starts in a transient is withheld while others remain; when every
    // segment does, none can be assessed cleanly and the verdict is withheld instead.
    let any_clean = segments.iter().any(|s| s.start != Start::Moving);
    for (index, segment) in segments.iter_mut().enumerate() {
        if segment.start != Start::Moving {
            continue;
        }
        segment.withheld = any_clean;
        let which = if n_segments == 1 {
            "The record".to_string()
        } else {
            format!(
                "Segment {} of {n_segments} (samples {} to {})",
                index + 1,
                segment.start_sample,
                segment.start_sample + segment.samples - 1
            )
        };
        let at = if given_any || index > 0 {
            let inputs: Vec<f64> = segment
                .u_offset
                .iter()
                .chain(&segment.d_offset)
                .copied()
                .collect();
            format!(
                " at the operating point {}, {}",
                levels(mvs, &inputs),
                levels(cvs, &segment.y_offset)
            )
        } else {
            " and no operating point is given".to_string()
        };
        let consequence = if segment.withheld {
            "it is withheld from the assessment"
        } else {
            "the verdict is withheld"
        };
        let what_to_do = if given_any {
            "Start the record (or the window) where the loop is settled, before a set-point move."
        } else {
            &format!(
                "Start the record (or the window) where the loop is settled, or give [model] {offset_keys}."
            )
        };
        warnings.push(format!(
            "{which} does not start at rest{at}: ŷ = G0·u from zero state then carries a start-up transient that the indices would mistake for mismatch, so {consequence}. {what_to_do}"
        ));
    }
    let mut set_point_moves = vec![0usize; p];
    let mut saturated = vec![0.0f64; m];
    let mut n_kept = 0usize;
    for (segment, (moves, at_extremes)) in segments.iter().zip(&counts) {
        if segment.withheld {
            continue;
        }
        n_kept += segment.samples;
        for (total, moves) in set_point_moves.iter_mut().zip(moves) {
            *total += moves;
        }
        for (total, samples) in saturated.iter_mut().zip(at_extremes) {
            *total += samples;
        }
    }
    let n = n_kept.max(1) as f64;
    Ok(Starts {
        segments,
        source,
        set_point_moves,
        saturated_at_extremes: saturated.iter().map(|s| s / n).collect(),
        warnings,
    })
}
