//! `report.md` and `report.html` of a multivariable loop: the loop's verdict, a panel per
//! CV (r, y, y0; y, ŷ; the ACFs) and the channel map, a p × m heat map of the scores.

use std::fmt::Write as _;

use super::{
    Line, MODEL_COLOUR, NOMINAL_COLOUR, OUTPUT_COLOUR, SET_POINT_COLOUR, escape, headline,
    line_plot, time_unit,
};
use crate::multivariable::{MimoAssessment, score_matrix};

/// A heat map of the channel scores as inline SVG: one cell per (CV, MV), darker for a
/// larger score, the score written in it.
fn channel_map(a: &MimoAssessment) -> String {
    let scores = score_matrix(a);
    let (p, m) = scores.shape();
    let (cell_w, cell_h, left, top) = (150.0, 56.0, 150.0, 40.0);
    let width = left + cell_w * m as f64 + 20.0;
    let height = top + cell_h * p as f64 + 20.0;
    let largest = scores.iter().fold(0.0f64, |acc, v| acc.max(*v));
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {width} {height}\" width=\"{width}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"14\">"
    );
    for (j, mv) in a.mvs.iter().enumerate() {
        let x = left + cell_w * (j as f64 + 0.5);
        let _ = write!(
            svg,
            "<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">MV {}</text>",
            top - 12.0,
            escape(mv)
        );
    }
    for (i, cv) in a.cvs.iter().enumerate() {
        let y = top + cell_h * (i as f64 + 0.5) + 5.0;
        let _ = write!(
            svg,
            "<text x=\"{}\" y=\"{y}\" text-anchor=\"end\">CV {}</text>",
            left - 10.0,
            escape(cv)
        );
        for j in 0..m {
            let value = scores[(i, j)];
            let level = if largest > 0.0 { value / largest } else { 0.0 };
            // White to the mismatch red (214, 39, 40).
            let mix = |full: f64| (255.0 - level * (255.0 - full)).round() as u8;
            let (r, g, b) = (mix(214.0), mix(39.0), mix(40.0));
            let (x, y0) = (left + cell_w * j as f64, top + cell_h * i as f64);
            let text_colour = if level > 0.6 { "#fff" } else { "#222" };
            let _ = write!(
                svg,
                "<rect x=\"{x}\" y=\"{y0}\" width=\"{cell_w}\" height=\"{cell_h}\" fill=\"rgb({r},{g},{b})\" stroke=\"#999\"/><text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"{text_colour}\">{value:.3}</text>",
                x + cell_w / 2.0,
                y0 + cell_h / 2.0 + 5.0
            );
        }
    }
    svg.push_str("</svg>");
    svg
}

/// The page's time axis in a readable unit, from the first sample, and its label.
fn axis(a: &MimoAssessment) -> (Vec<f64>, String) {
    let unit_seconds = match a.time_unit.as_str() {
        "min" => 60.0,
        "h" => 3600.0,
        _ => 1.0,
    };
    let origin = a.signals.time.first().copied().unwrap_or(0.0);
    let seconds: Vec<f64> = a
        .signals
        .time
        .iter()
        .map(|t| (t - origin) * unit_seconds)
        .collect();
    let span = seconds.last().copied().unwrap_or(0.0);
    let (unit, scale) = time_unit(span);
    (
        seconds.iter().map(|t| t / scale).collect(),
        format!("time ({unit})"),
    )
}

/// The plots of CV `i`: r, y, y0; y and ŷ; the ACFs.
fn cv_panel(a: &MimoAssessment, i: usize, time: &[f64], x_label: &str) -> Result<String, String> {
    let s = &a.signals;
    let cv = &a.cvs[i];
    let outputs = line_plot(
        &format!("{cv}: set-point r, measured y and nominal y0"),
        x_label,
        cv,
        &[
            Line {
                label: "r",
                colour: SET_POINT_COLOUR,
                x: time,
                y: &s.set_points[i],
                width: 1,
            },
            Line {
                label: "y (measured)",
                colour: OUTPUT_COLOUR,
                x: time,
                y: &s.outputs[i],
                width: 1,
            },
            Line {
                label: "y0 (nominal)",
                colour: NOMINAL_COLOUR,
                x: time,
                y: &s.nominal_outputs[i],
                width: 1,
            },
        ],
        &[],
    )?;
    let model = line_plot(
        &format!("{cv}: measured y and model output ŷ = G0·u"),
        x_label,
        cv,
        &[
            Line {
                label: "y (measured)",
                colour: OUTPUT_COLOUR,
                x: time,
                y: &s.outputs[i],
                width: 1,
            },
            Line {
                label: "ŷ (model)",
                colour: MODEL_COLOUR,
                x: time,
                y: &s.model_outputs[i],
                width: 1,
            },
        ],
        &[],
    )?;
    let lags: Vec<f64> = (0..a.acf_y[i].len()).map(|k| k as f64).collect();
    let band = a.acf_band[i];
    let acf = line_plot(
        &format!("{cv}: autocorrelation of the control errors, ±1.96/√n band"),
        "lag (samples)",
        "ACF",
        &[
            Line {
                label: "y − r (measured)",
                colour: OUTPUT_COLOUR,
                x: &lags,
                y: &a.acf_y[i],
                width: 2,
            },
            Line {
                label: "y0 − r (nominal)",
                colour: NOMINAL_COLOUR,
                x: &lags,
                y: a.acf_y0[i].as_deref().unwrap_or(&[]),
                width: 2,
            },
        ],
        &[band, -band, 0.0],
    )?;
    Ok(format!(
        "<figure>{outputs}</figure>\n<figure>{model}</figure>\n<figure>{acf}</figure>\n"
    ))
}

fn number(value: Option<f64>) -> String {
    value.map_or_else(|| "not defined".to_string(), |v| format!("{v:.4}"))
}

/// The HTML page of a multivariable assessment.
pub fn render_mimo_html(a: &MimoAssessment) -> Result<String, String> {
    let (time, x_label) = axis(a);
    let (title, class) = headline(&a.loop_diagnosis.effect);
    let mut page = String::with_capacity(1 << 20);
    let _ = write!(
        page,
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>nomsens: {data}</title>
<style>
body {{ font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1140px; color: #222; line-height: 1.45; }}
.verdict {{ border-radius: 6px; padding: 0.8em 1.2em; margin: 1em 0; }}
.verdict.bad {{ background: #fdecea; border-left: 6px solid #d62728; }}
.verdict.good {{ background: #e9f6ec; border-left: 6px solid #2ca02c; }}
.verdict.ok {{ background: #eef3fb; border-left: 6px solid #1f77b4; }}
.verdict.unsure {{ background: #fff6e5; border-left: 6px solid #e69500; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
td, th {{ border-bottom: 1px solid #ddd; padding: 0.3em 0.9em; text-align: left; vertical-align: top; }}
td.num {{ font-variant-numeric: tabular-nums; text-align: right; white-space: nowrap; }}
figure svg {{ width: 100%; height: auto; }}
.notes {{ color: #555; font-size: 0.92em; }}
</style>
</head>
<body>
<h1>Model–plant mismatch assessment ({p} × {m} loop)</h1>
<p>{data} · {n} samples at {ts} {unit} · nomsens {version}</p>
"#,
        data = escape(&a.data.display().to_string()),
        p = a.cvs.len(),
        m = a.mvs.len(),
        n = a.n_samples,
        ts = a.sample_time,
        unit = escape(&a.time_unit),
        version = escape(&a.nomsens_version),
    );
    if !a.warnings.is_empty() {
        page.push_str("<ul class=\"warnings\">\n");
        for warning in &a.warnings {
            let _ = writeln!(
                page,
                "<li><strong>Warning:</strong> {}</li>",
                escape(warning)
            );
        }
        page.push_str("</ul>\n");
    }
    let _ = writeln!(
        page,
        "<h2>Verdict</h2>\n<div class=\"verdict {class}\">\n<div><strong>{}</strong> &nbsp; {title}</div>\n<ul>",
        escape(&a.loop_diagnosis.effect)
    );
    for sentence in &a.loop_diagnosis.sentences {
        let _ = writeln!(page, "<li>{}</li>", escape(sentence));
    }
    page.push_str("</ul>\n</div>\n<h2>Indices per CV</h2>\n<table>\n<tr><th>CV</th><th>Ivar (eq. 14)</th><th>matched Ivar [interval]</th><th>effect</th><th>innovations (Ljung–Box p)</th></tr>\n");
    for (i, cv) in a.cvs.iter().enumerate() {
        let matched = a.matched_ivar[i].map_or_else(
            || "not defined".to_string(),
            |e| format!("{:.3} [{:.3}, {:.3}]", e.index, e.lower, e.upper),
        );
        let innovation = a.innovation_whiteness.get(i).map_or_else(String::new, |w| {
            format!(
                "{:.3} ({})",
                w.p_value,
                if w.white { "white" } else { "coloured" }
            )
        });
        let _ = writeln!(
            page,
            "<tr><th>{}</th><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{}</td></tr>",
            escape(cv),
            number(a.ivar[i]),
            matched,
            escape(&a.diagnosis[i].effect),
            innovation
        );
    }
    page.push_str("</table>\n");
    if let Some(fraction) = a.saturated_fraction {
        let _ = writeln!(
            page,
            "<p>MVs at or beyond a limit on {:.2} % of the samples.</p>",
            100.0 * fraction
        );
    }
    page.push_str("<h2>Channel map</h2>\n");
    if a.channels.is_empty() {
        page.push_str("<p>The model error could not be estimated (see the warnings).</p>\n");
    } else {
        let _ = writeln!(
            page,
            "<p>Score of each channel: the estimated model error's impulse-response norm over the model's (larger: more mismatch).</p>\n<figure>{}</figure>",
            channel_map(a)
        );
    }
    for i in 0..a.cvs.len() {
        let _ = writeln!(page, "<h2>CV {}</h2>\n<ul>", escape(&a.cvs[i]));
        for sentence in &a.diagnosis[i].sentences {
            let _ = writeln!(page, "<li>{}</li>", escape(sentence));
        }
        page.push_str("</ul>\n");
        page.push_str(&cv_panel(a, i, &time, &x_label)?);
    }
    let orders = match (a.nominal.t_r_order, a.nominal.full_order) {
        (Some(t_r), Some(full)) => format!(" (T_r {t_r}), from {full} states"),
        _ => String::new(),
    };
    let _ = writeln!(
        page,
        "<h2>Nominal loop</h2>\n<p>source: {}; spectral radius {:.4}; S0 of order {}{orders}.</p>\n<h2>Notes</h2>\n<ul class=\"notes\">",
        escape(&a.nominal.source),
        a.nominal.spectral_radius,
        a.nominal.s0_order,
    );
    for note in &a.notes {
        let _ = writeln!(page, "<li>{}</li>", escape(note));
    }
    let _ = write!(
        page,
        "<li>Configuration: <code>{}</code>. Signals with ŷ and y0: <code>y0.csv</code>; every number: <code>report.json</code>.</li>\n</ul>\n</body>\n</html>\n",
        escape(&a.config.display().to_string())
    );
    Ok(page)
}

/// The Markdown report of a multivariable assessment.
pub fn render_mimo_markdown(a: &MimoAssessment) -> String {
    let (title, _) = headline(&a.loop_diagnosis.effect);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Model–plant mismatch assessment ({} × {} loop)\n\n{} · {} samples at {} {} · nomsens {}\n",
        a.cvs.len(),
        a.mvs.len(),
        a.data.display(),
        a.n_samples,
        a.sample_time,
        a.time_unit,
        a.nomsens_version
    );
    for warning in &a.warnings {
        let _ = writeln!(md, "- **Warning:** {warning}");
    }
    let _ = writeln!(
        md,
        "\n## Verdict\n\n**{}: {title}.**\n",
        a.loop_diagnosis.effect
    );
    for sentence in &a.loop_diagnosis.sentences {
        let _ = writeln!(md, "- {sentence}");
    }
    let _ = writeln!(
        md,
        "\n## Indices per CV\n\n| CV | Ivar (eq. 14) | matched Ivar [interval] | effect | innovations p |\n|---|---|---|---|---|"
    );
    for (i, cv) in a.cvs.iter().enumerate() {
        let matched = a.matched_ivar[i].map_or_else(
            || "not defined".to_string(),
            |e| format!("{:.3} [{:.3}, {:.3}]", e.index, e.lower, e.upper),
        );
        let p = a
            .innovation_whiteness
            .get(i)
            .map_or_else(String::new, |w| format!("{:.3}", w.p_value));
        let _ = writeln!(
            md,
            "| {cv} | {} | {matched} | {} | {p} |",
            number(a.ivar[i]),
            a.diagnosis[i].effect
        );
    }
    if !a.channels.is_empty() {
        let _ = writeln!(
            md,
            "\n## Channels (largest score first)\n\n| CV | MV | score |\n|---|---|---|"
        );
        for c in &a.channels {
            let _ = writeln!(md, "| {} | {} | {:.4} |", c.cv, c.mv, c.score);
        }
    }
    for (i, cv) in a.cvs.iter().enumerate() {
        let _ = writeln!(md, "\n## CV {cv}\n");
        for sentence in &a.diagnosis[i].sentences {
            let _ = writeln!(md, "- {sentence}");
        }
    }
    let _ = writeln!(md, "\n## Notes\n");
    for note in &a.notes {
        let _ = writeln!(md, "- {note}");
    }
    md
}
