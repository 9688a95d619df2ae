//! `report.md`: the page's content without plots, the ACFs as tables.

use std::fmt::Write as _;

use nomsens_pipeline::Report;

use crate::text::{
    effect_words, estimator_name, headline, input_label, matched_text, model_channels, number,
    proposal_note, proposal_rows, quality_rows, tf_text, time_range_text,
};

/// `report.md` of `a`.
pub(crate) fn render(a: &Report) -> String {
    let (title, _) = headline(a.verdict.effect);
    let (p, m) = (a.cvs.len(), a.mvs.len());
    let mut md = String::new();
    let shape = if p * m > 1 {
        format!(" ({p} × {m} loop)")
    } else {
        String::new()
    };
    let _ = writeln!(md, "# Model–plant mismatch assessment{shape}\n");
    let _ = writeln!(
        md,
        "{} · {} samples at {} {} · {} · nomsens {}\n",
        a.data,
        a.n_samples,
        a.sample_time,
        a.time_unit.symbol(),
        time_range_text(a),
        a.nomsens_version
    );
    let _ = writeln!(md, "## Data quality\n\n| | |\n|---|---|");
    for (name, value) in quality_rows(a) {
        let _ = writeln!(md, "| {name} | {value} |");
    }
    if !a.warnings.is_empty() {
        let _ = writeln!(md);
        for warning in &a.warnings {
            let _ = writeln!(md, "- **Warning:** {warning}");
        }
    }
    let big = if let [only] = a.cvs.as_slice() {
        matched_text(only, 3)
    } else {
        effect_words(a.verdict.effect)
    };
    let _ = writeln!(md, "\n## Verdict\n\n**{big}: {title}.**\n");
    for sentence in &a.verdict.sentences {
        let _ = writeln!(md, "- {sentence}");
    }
    let _ = writeln!(
        md,
        "\n## Indices\n\n| CV | effect | matched Ivar [interval] | Ivar (eq. 14) | var(y − r) | var(y0 − r) | innovations |\n|---|---|---|---|---|---|---|"
    );
    for cv in &a.cvs {
        let matched = cv.matched_ivar.map_or_else(
            || "not defined".to_string(),
            |e| format!("{:.4} [{:.4}, {:.4}]", e.index, e.lower, e.upper),
        );
        let i = &cv.innovations;
        let _ = writeln!(
            md,
            "| {} | {} | {matched} | {} | {:.6e} | {:.6e} | {}: rms {:.4}, p = {:.3} |",
            cv.name,
            effect_words(cv.effect),
            number(cv.ivar),
            cv.var_control_error,
            cv.var_nominal_control_error,
            estimator_name(i.estimator),
            i.rms,
            i.p_value
        );
    }
    for cv in &a.cvs {
        if let Some(s) = &cv.sqr {
            let _ = writeln!(
                md,
                "\nSQR of {}: Σ (y0 − y_base)² = {:.6e} against {} (mean {:.6e}).",
                cv.name, s.sum, s.base, s.mean
            );
        }
    }
    let _ = writeln!(
        md,
        "\nThresholds: below {} helps, above {} degrades.",
        a.ivar_lower, a.ivar_upper
    );
    if p * (m + a.dvs.len()) > 1 && !a.channels.is_empty() {
        let _ = writeln!(
            md,
            "\n## Channels (most harmful first)\n\n| CV | MV or DV | its error alone: matched Ivar | its size, % of the model's channel |\n|---|---|---|---|"
        );
        for c in &a.channels {
            let _ = writeln!(
                md,
                "| {} | {} | {:.4} | {:.1} |",
                c.cv,
                input_label(&c.mv, c.kind),
                c.harm,
                100.0 * c.score
            );
        }
    }
    if let (Some(rows), Some(note)) = (proposal_rows(a), proposal_note(a)) {
        let _ = writeln!(
            md,
            "\n## What to change\n\n| CV | input | proposal | gain ratio | added dead time, samples | time-constant ratio |\n|---|---|---|---|---|---|"
        );
        for row in rows {
            let _ = writeln!(md, "| {} |", row.join(" | "));
        }
        let _ = writeln!(md, "\n{note}");
    }
    for cv in &a.cvs {
        let _ = writeln!(md, "\n## CV {}\n", cv.name);
        for sentence in &cv.sentences {
            let _ = writeln!(md, "- {sentence}");
        }
        let _ = writeln!(
            md,
            "\nAutocorrelation (band ±{:.4}):\n\n| lag | y − r | y0 − r |\n|---|---|---|",
            cv.acf_band
        );
        let nominal = cv.acf_y0.as_deref().unwrap_or(&[]);
        let measured = cv.acf_y.as_deref().unwrap_or(&[]);
        let flag = |v: f64| if v.abs() > cv.acf_band { " *" } else { "" };
        let cell = |acf: &[f64], lag: usize| {
            acf.get(lag)
                .map_or_else(|| "—".to_string(), |v| format!("{v:.4}{}", flag(*v)))
        };
        for lag in 0..measured.len().max(nominal.len()) {
            let _ = writeln!(
                md,
                "| {lag} | {} | {} |",
                cell(measured, lag),
                cell(nominal, lag)
            );
        }
        let _ = writeln!(md, "\n\\* outside the band.");
    }
    let _ = writeln!(md, "\n## Models\n");
    match model_channels(a) {
        Some(channels) => {
            for (label, text) in channels {
                let label = if label.is_empty() {
                    label
                } else {
                    format!(" {label}")
                };
                let _ = writeln!(md, "- G0{label} (controller's model): {text}");
            }
        }
        None => {
            let _ = writeln!(
                md,
                "- G0 (controller's model): a state space of {} states",
                a.g0.order
            );
        }
    }
    let n = &a.nominal;
    let _ = writeln!(
        md,
        "- S0 (nominal output sensitivity, {}){}: order {}, spectral radius {:.4}",
        n.description,
        n.s0.as_ref()
            .map_or(String::new(), |tf| format!(": {}", tf_text(tf))),
        n.s0_order,
        n.spectral_radius
    );
    let _ = writeln!(md, "\n## Notes\n");
    for note in &a.notes {
        let _ = writeln!(md, "- {note}");
    }
    let _ = writeln!(
        md,
        "- Configuration: `{}`. Signals with ŷ and y0: `y0.csv`; every number: `report.json`.",
        a.config
    );
    md
}
