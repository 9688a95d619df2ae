//! The wording and number formats every rendering shares: headlines, effects, the data
//! quality rows, coefficients, and the lines `nomsens assess` prints.

use nomsens_pipeline::{
    CvReport, Effect, Estimator, InputKind, OperatingPointSource, Report, SaturationSource, Start,
    StepReport, TfReport,
};

/// Coefficient vectors longer than this are elided in the pages (all are in report.json).
const MAX_SHOWN_COEFFICIENTS: usize = 12;

/// Escapes text for HTML.
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(ch),
        }
    }
    out
}

/// A coefficient with six significant digits, in exponent form when small.
fn coefficient(value: f64) -> String {
    if value == 0.0 || (1e-3..1e6).contains(&value.abs()) {
        format!("{value:.6}")
    } else {
        format!("{value:.5e}")
    }
}

/// Coefficients, elided in the middle when long.
pub(crate) fn coefficients(values: &[f64]) -> String {
    let shown: Vec<String> = if values.len() <= MAX_SHOWN_COEFFICIENTS {
        values.iter().map(|&v| coefficient(v)).collect()
    } else {
        let mut shown: Vec<String> = values[..MAX_SHOWN_COEFFICIENTS - 2]
            .iter()
            .map(|&v| coefficient(v))
            .collect();
        shown.push(format!(
            "… ({} more, all in report.json) …",
            values.len() - MAX_SHOWN_COEFFICIENTS + 1
        ));
        shown.push(coefficient(values[values.len() - 1]));
        shown
    };
    format!("[{}]", shown.join(", "))
}

/// "1 sample", "3 samples".
pub(crate) fn samples(n: usize) -> String {
    if n == 1 {
        "1 sample".to_string()
    } else {
        format!("{n} samples")
    }
}

/// A transfer function as `num = […], den = […], delay = n samples`.
pub(crate) fn tf_text(tf: &TfReport) -> String {
    format!(
        "num = {}, den = {}, delay = {}",
        coefficients(&tf.num),
        coefficients(&tf.den),
        samples(tf.delay)
    )
}

/// One channel of a step-response table: its coefficients, s(N) and where it moves.
pub(crate) fn step_text(step: &StepReport) -> String {
    if step.dead_time >= step.coefficients {
        return format!(
            "step-response table of {} coefficients, no effect",
            step.coefficients
        );
    }
    format!(
        "step-response table of {} coefficients, s(N) = {}, moving after {}",
        step.coefficients,
        coefficient(step.gain),
        samples(step.dead_time)
    )
}

/// G0's inputs as the pages name them: the MVs, then the measured disturbances, each
/// with its kind.
pub(crate) fn inputs(a: &Report) -> Vec<(String, InputKind)> {
    a.mvs
        .iter()
        .map(|m| (m.name.clone(), InputKind::Mv))
        .chain(a.dvs.iter().map(|d| (d.name.clone(), InputKind::Dv)))
        .collect()
}

/// An input's name as a channel's label gives it: a DV marked `(DV)`.
pub(crate) fn input_label(name: &str, kind: InputKind) -> String {
    match kind {
        InputKind::Mv => name.to_string(),
        InputKind::Dv => format!("{name} (DV)"),
    }
}

/// G0's channels as the pages list them, one text per (CV, MV) in row order with its
/// label `CV ← MV` (none for a 1 × 1 model): a step-response table's summaries, or the
/// transfer functions; `None` for a state space.
pub(crate) fn model_channels(a: &Report) -> Option<Vec<(String, String)>> {
    let inputs = inputs(a);
    let label = |i: usize, j: usize| {
        if a.cvs.len() * inputs.len() == 1 {
            String::new()
        } else {
            let (name, kind) = &inputs[j];
            format!("{} ← {}", a.cvs[i].name, input_label(name, *kind))
        }
    };
    let cells = |rows: &[Vec<String>]| {
        rows.iter()
            .enumerate()
            .flat_map(|(i, row)| row.iter().enumerate().map(move |(j, t)| (i, j, t.clone())))
            .map(|(i, j, t)| (label(i, j), t))
            .collect()
    };
    if let Some(rows) = &a.g0.step_response {
        let texts: Vec<Vec<String>> = rows
            .iter()
            .map(|row| row.iter().map(step_text).collect())
            .collect();
        return Some(cells(&texts));
    }
    a.g0.elements.as_ref().map(|rows| {
        let texts: Vec<Vec<String>> = rows
            .iter()
            .map(|row| row.iter().map(tf_text).collect())
            .collect();
        cells(&texts)
    })
}

/// The headline of an effect and its CSS class. Only a judged verdict of every CV opens
/// blue or green; a loop with a CV not judged is amber.
pub(crate) fn headline(effect: Effect) -> (&'static str, &'static str) {
    match effect {
        Effect::Degrades => ("The mismatch degrades control at this tuning", "bad"),
        Effect::Helps => (
            "The mismatch happens to help control at this tuning",
            "good",
        ),
        Effect::Negligible => (
            "The mismatch does not matter for control at this tuning",
            "ok",
        ),
        Effect::Inconclusive => (
            "Inconclusive: the data do not decide whether the mismatch matters",
            "unsure",
        ),
        Effect::NotDefined => (
            "Not judged: without set-point moves the model error is not identifiable from the record",
            "unsure",
        ),
    }
}

/// An effect in words.
pub(crate) fn effect_words(effect: Effect) -> String {
    effect.as_str().replace('_', " ")
}

/// "matched Ivar = x, 95 % interval [a, b]" at `digits` decimals, or why there is none.
pub(crate) fn matched_text(cv: &CvReport, digits: usize) -> String {
    match &cv.matched_ivar {
        Some(e) => format!(
            "matched Ivar = {:.digits$}, {:.0} % interval [{:.digits$}, {:.digits$}]",
            e.index,
            100.0 * e.confidence,
            e.lower,
            e.upper
        ),
        None => "matched Ivar not defined".to_string(),
    }
}

/// A number with four decimals, or "not defined".
pub(crate) fn number(value: Option<f64>) -> String {
    value.map_or_else(|| "not defined".to_string(), |v| format!("{v:.4}"))
}

/// The estimator's name.
pub(crate) fn estimator_name(estimator: Estimator) -> &'static str {
    match estimator {
        Estimator::OutputBias => "output bias",
        Estimator::FilteredBias => "filtered bias",
        Estimator::KalmanPredictor => "Kalman predictor",
    }
}

/// The time range analysed: "time t0 to t1" (with the unit for numbers).
pub(crate) fn time_range_text(a: &Report) -> String {
    let range = &a.time_range;
    let unit = match range.first {
        nomsens_pipeline::TimeStamp::Number(_) => format!(" {}", a.time_unit.symbol()),
        nomsens_pipeline::TimeStamp::Iso(_) => String::new(),
    };
    let from = if range.from_column {
        "time"
    } else {
        "sample time"
    };
    format!("{from} {} to {}{unit}", range.first, range.last)
}

/// `name v` per channel, joined.
fn per_channel<T>(
    names: impl Iterator<Item = String>,
    values: impl Iterator<Item = T>,
    f: impl Fn(T) -> String,
) -> String {
    names
        .zip(values)
        .map(|(name, v)| format!("{name} {}", f(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The data-quality table's rows (name, value).
pub(crate) fn quality_rows(a: &Report) -> Vec<(String, String)> {
    let q = &a.data_quality;
    let one = a.cvs.len() == 1 && a.mvs.len() == 1;
    let mut rows = vec![
        ("samples used".to_string(), q.samples_used.to_string()),
        ("segments".to_string(), q.segments.to_string()),
    ];
    if q.segments_dropped > 0 {
        rows.push((
            "segments dropped (too short)".to_string(),
            format!("{} ({})", q.segments_dropped, samples(q.samples_dropped)),
        ));
    }
    if q.segments_withheld > 0 {
        let withheld: Vec<String> = q
            .segment_starts
            .iter()
            .enumerate()
            .filter(|(_, s)| s.withheld)
            .map(|(i, s)| format!("{} ({})", i + 1, samples(s.samples)))
            .collect();
        rows.push((
            "segments withheld (start in a transient)".to_string(),
            withheld.join(", "),
        ));
    }
    rows.push((
        "set-point moves".to_string(),
        if one {
            a.cvs[0].set_point_moves.to_string()
        } else {
            per_channel(
                a.cvs.iter().map(|c| c.set_point.clone()),
                a.cvs.iter().map(|c| c.set_point_moves),
                |v| v.to_string(),
            )
        },
    ));
    let source = match q.saturation_source {
        SaturationSource::Limits => "at the controller's limits",
        _ => "at the recorded extremes",
    };
    rows.push((
        "input saturated".to_string(),
        if one {
            format!(
                "{:.1} % of samples ({source})",
                100.0 * a.mvs[0].saturated_fraction
            )
        } else {
            format!(
                "{} % of samples ({source})",
                per_channel(
                    a.mvs.iter().map(|m| m.name.clone()),
                    a.mvs.iter().map(|m| m.saturated_fraction),
                    |v| format!("{:.1}", 100.0 * v),
                )
            )
        },
    ));
    rows.push((
        "starts at rest".to_string(),
        if q.starts_at_rest { "yes" } else { "no" }.to_string(),
    ));
    let settled = q
        .segment_starts
        .iter()
        .filter(|s| s.start == Start::Settled)
        .count();
    let point = match q.operating_point {
        OperatingPointSource::Given => "given".to_string(),
        OperatingPointSource::Estimated => "estimated from the settled start".to_string(),
        OperatingPointSource::PerSegment => {
            format!("per segment ({settled} settled elsewhere)")
        }
        _ => "none (deviation variables)".to_string(),
    };
    rows.push((
        "operating point".to_string(),
        format!(
            "{point}: {}",
            per_channel(
                a.mvs
                    .iter()
                    .map(|m| m.name.clone())
                    .chain(a.dvs.iter().map(|d| d.name.clone()))
                    .chain(a.cvs.iter().map(|c| c.name.clone())),
                q.u_offset.iter().chain(&q.d_offset).chain(&q.y_offset),
                |v| format!("{v:.6}"),
            )
        ),
    ));
    if let Some(replay) = &a.controller_replay {
        let fits: Vec<String> = replay
            .fit_percent
            .iter()
            .zip(&a.mvs)
            .map(|(fit, mv)| match fit {
                Some(fit) if one => format!("{fit:.2} %"),
                Some(fit) => format!("{} {fit:.2} %", mv.name),
                None if one => "not defined".to_string(),
                None => format!("{} not defined", mv.name),
            })
            .collect();
        let value = match &replay.reason {
            Some(reason) if replay.fit_percent.iter().all(Option::is_none) => {
                format!("not defined: {reason}")
            }
            _ => format!(
                "fit {} of the recorded moves by the configured {} controller ({} samples)",
                fits.join(", "),
                replay.controller,
                replay.samples
            ),
        };
        rows.push(("controller replay".to_string(), value));
    }
    rows
}

/// The lines `nomsens assess` prints: the loop's verdict and its sentences, the warnings,
/// then each CV's index with the sentences of its own that the loop's do not already say.
pub fn console_text(a: &Report) -> String {
    let mut text = format!(
        "{} ({} × {} loop, {} samples)\n",
        effect_words(a.verdict.effect),
        a.cvs.len(),
        a.mvs.len(),
        a.n_samples
    );
    for sentence in &a.verdict.sentences {
        text.push_str(&format!("  {sentence}\n"));
    }
    for warning in &a.warnings {
        text.push_str(&format!("  warning: {warning}\n"));
    }
    for cv in &a.cvs {
        text.push_str(&format!(
            "  {}: {}, {} (Ivar of eq. 14 = {})\n",
            cv.name,
            effect_words(cv.effect),
            matched_text(cv, 3),
            number(cv.ivar)
        ));
        for sentence in cv
            .sentences
            .iter()
            .filter(|s| !a.verdict.sentences.contains(s))
        {
            text.push_str(&format!("    {sentence}\n"));
        }
    }
    text
}

/// The proposal's table, one row per channel the model has: CV, input, whether it is
/// proposed for change, then the gain ratio, the added dead time (samples and time units)
/// and the time-constant ratio, each with its interval; `None` without a proposal.
pub(crate) fn proposal_rows(a: &Report) -> Option<Vec<[String; 6]>> {
    let proposal = a.proposal.as_ref()?;
    let unit = a.time_unit.symbol();
    Some(
        proposal
            .channels
            .iter()
            .map(|c| {
                [
                    c.cv.clone(),
                    input_label(&c.mv, c.kind),
                    if c.changed {
                        "change".to_string()
                    } else {
                        "consistent with the model".to_string()
                    },
                    format!(
                        "×{:.3} [{:.3}, {:.3}]",
                        c.gain_ratio, c.gain_ratio_interval[0], c.gain_ratio_interval[1]
                    ),
                    format!(
                        "{:+.1} [{:+.1}, {:+.1}] ({:+.4} {unit})",
                        c.dead_time_samples,
                        c.dead_time_interval[0],
                        c.dead_time_interval[1],
                        c.dead_time
                    ),
                    format!(
                        "×{:.3} [{:.3}, {:.3}]",
                        c.time_constant_ratio,
                        c.time_constant_interval[0],
                        c.time_constant_interval[1]
                    ),
                ]
            })
            .collect(),
    )
}

/// The line under the proposal's table.
pub(crate) fn proposal_note(a: &Report) -> Option<String> {
    let p = a.proposal.as_ref()?;
    Some(format!(
        "The corrected channel G0 + ΔĜ fitted to the model channel's own shape, stretched and shifted: gain ratio, added dead time (samples), time-constant ratio (plant over model); intervals from {} bootstrap replicates at {:.0} % simultaneous over every channel's three terms; a channel is proposed for change when an interval excludes no change (×1, +0, ×1), and its terms are otherwise the model's.",
        p.replicates,
        100.0 * p.confidence
    ))
}
