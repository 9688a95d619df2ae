//! `report.html`: one self-contained page for every loop. Styles inline, plots as inline
//! SVG, no script, no font or image fetched, so it opens offline. The data quality comes
//! first (it says whether the verdict can be trusted), then the warnings, the verdict,
//! the indices per CV, the channel map (for more than one channel), a panel per CV, the
//! models and the notes.

use std::fmt::Write as _;

use nomsens_pipeline::{InputKind, Report};

use crate::plot::{
    Line, MODEL_COLOUR, NOMINAL_COLOUR, OUTPUT_COLOUR, SET_POINT_COLOUR, line_plot, time_unit,
};
use crate::text::{
    coefficients, effect_words, escape, estimator_name, headline, inputs, matched_text,
    model_channels, number, proposal_note, proposal_rows, quality_rows, samples, time_range_text,
};

/// A map of the channels as inline SVG: one cell per (CV, MV), coloured by the evidence
/// that its error is resolved (white: consistent with the model; red, the deeper the
/// stronger, when an interval of its terms excludes no change), with the error's size
/// relative to the model's channel written in it.
fn channel_map(a: &Report) -> String {
    let inputs = inputs(a);
    let (p, m) = (a.cvs.len(), inputs.len());
    let cell = |cv: &str, mv: &str, kind: InputKind| {
        let i = a.cvs.iter().position(|c| c.name == cv);
        let j = inputs
            .iter()
            .position(|(name, k)| *name == mv && *k == kind);
        i.zip(j)
    };
    let mut scores = vec![vec![None::<f64>; m]; p];
    for channel in &a.channels {
        if let Some((i, j)) = cell(&channel.cv, &channel.mv, channel.kind) {
            scores[i][j] = Some(channel.score);
        }
    }
    // The evidence of a changed channel, 0 for one consistent with the model.
    let mut evidence = vec![vec![0.0f64; m]; p];
    for channel in a.proposal.iter().flat_map(|p| &p.channels) {
        if let Some((i, j)) = cell(&channel.cv, &channel.mv, channel.kind) {
            evidence[i][j] = if channel.changed {
                channel.evidence.unwrap_or(f64::INFINITY)
            } else {
                0.0
            };
        }
    }
    let (cell_w, cell_h, left, top) = (150.0, 56.0, 150.0, 40.0);
    let width = left + cell_w * m as f64 + 20.0;
    let height = top + cell_h * p as f64 + 20.0;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {width} {height}\" width=\"{width}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"14\">"
    );
    for (j, (name, kind)) in inputs.iter().enumerate() {
        let x = left + cell_w * (j as f64 + 0.5);
        let role = match kind {
            InputKind::Mv => "MV",
            InputKind::Dv => "DV",
        };
        let _ = write!(
            svg,
            "<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">{role} {}</text>",
            top - 12.0,
            escape(name)
        );
    }
    for (i, cv) in a.cvs.iter().enumerate() {
        let y = top + cell_h * (i as f64 + 0.5) + 5.0;
        let _ = write!(
            svg,
            "<text x=\"{}\" y=\"{y}\" text-anchor=\"end\">CV {}</text>",
            left - 10.0,
            escape(&cv.name)
        );
        for (j, score) in scores[i].iter().enumerate() {
            // A changed channel from 0.35 (evidence just above one) to full at four.
            let e = evidence[i][j];
            let level = if e > 1.0 {
                0.35 + 0.65 * ((e - 1.0) / 3.0).min(1.0)
            } else {
                0.0
            };
            let text = score.map_or("–".to_string(), |s| format!("{:.1} %", 100.0 * s));
            // White to the mismatch red (214, 39, 40).
            let mix = |full: f64| (255.0 - level * (255.0 - full)).round() as u8;
            let (r, g, b) = (mix(214.0), mix(39.0), mix(40.0));
            let (x, y0) = (left + cell_w * j as f64, top + cell_h * i as f64);
            let text_colour = if level > 0.6 { "#fff" } else { "#222" };
            let _ = write!(
                svg,
                "<rect x=\"{x}\" y=\"{y0}\" width=\"{cell_w}\" height=\"{cell_h}\" fill=\"rgb({r},{g},{b})\" stroke=\"#999\"/><text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"{text_colour}\">{text}</text>",
                x + cell_w / 2.0,
                y0 + cell_h / 2.0 + 5.0
            );
        }
    }
    svg.push_str("</svg>");
    svg
}

/// The page's time axis in a readable unit, from the first sample, and its label.
fn axis(a: &Report) -> (Vec<f64>, String) {
    let unit_seconds = a.time_unit.seconds();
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
fn cv_panel(a: &Report, i: usize, time: &[f64], x_label: &str) -> Result<String, String> {
    let s = &a.signals;
    let cv = &a.cvs[i];
    let name = &cv.name;
    let outputs = line_plot(
        &format!(
            "{name}: set-point r, measured y and nominal y0 (what the loop would have done without mismatch)"
        ),
        x_label,
        name,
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
        &format!("{name}: measured y and model output ŷ = G0·u"),
        x_label,
        name,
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
    let measured = cv.acf_y.as_deref().unwrap_or(&[]);
    let nominal = cv.acf_y0.as_deref().unwrap_or(&[]);
    let lags: Vec<f64> = (0..measured.len().max(nominal.len()))
        .map(|k| k as f64)
        .collect();
    let band = cv.acf_band;
    let acf = line_plot(
        &format!("{name}: autocorrelation of the control errors, with the ±1.96/√n band"),
        "lag (samples)",
        "ACF",
        &[
            Line {
                label: "y − r (measured)",
                colour: OUTPUT_COLOUR,
                x: &lags[..measured.len()],
                y: measured,
                width: 2,
            },
            Line {
                label: "y0 − r (nominal, no mismatch)",
                colour: NOMINAL_COLOUR,
                x: &lags[..nominal.len()],
                y: nominal,
                width: 2,
            },
        ],
        &[band, -band, 0.0],
    )?;
    Ok(format!(
        "<figure>{outputs}</figure>\n<figure>{model}</figure>\n<figure>{acf}</figure>\n<p>The ACF of a well-tuned loop's control error decays without changing sign; a sign change flags oscillation.</p>\n"
    ))
}

/// The indices table: one row per CV.
fn indices_table(a: &Report) -> String {
    let mut t = String::from(
        "<table>\n<tr><th>CV</th><th>effect</th><th>matched Ivar [interval]</th><th>Ivar (eq. 14)</th><th>var(y − r)</th><th>var(y0 − r)</th><th>innovations</th></tr>\n",
    );
    for cv in &a.cvs {
        let matched = cv.matched_ivar.map_or_else(
            || "not defined".to_string(),
            |e| format!("{:.4} [{:.4}, {:.4}]", e.index, e.lower, e.upper),
        );
        let i = &cv.innovations;
        let _ = writeln!(
            t,
            "<tr><th>{}</th><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{:.6e}</td><td class=\"num\">{:.6e}</td><td>{}: rms {:.4}, Ljung–Box p = {:.3} ({})</td></tr>",
            escape(&cv.name),
            escape(&effect_words(cv.effect)),
            matched,
            number(cv.ivar),
            cv.var_control_error,
            cv.var_nominal_control_error,
            estimator_name(i.estimator),
            i.rms,
            i.p_value,
            if i.white { "white" } else { "coloured" }
        );
    }
    t.push_str("</table>\n");
    let first = a.cvs.iter().find_map(|c| c.matched_ivar);
    let _ = writeln!(
        t,
        "<p class=\"notes\">matched Ivar: var(y − r) / var(y_nom − r), y_nom = y − S0·ΔG·u the nominal loop under the same disturbances{}; its interval decides the verdict against the thresholds {} (helps below) and {} (degrades above). Ivar of eq. 14: var(y − r) / var(y0 − r), which noise inflates. Variances are population variances. Innovations: the controller's one-step prediction errors, a check of its disturbance model. ACF band ±1.96/√n, lags 0..{}; {} samples at {} {}.</p>",
        first.map_or(String::new(), |e| format!(
            " (ΔG an FIR of {} samples, y0 as instrument; {:.0} % block-bootstrap interval, {} replicates, blocks of {})",
            e.model_error_length,
            100.0 * e.confidence,
            e.replicates,
            e.block_length
        )),
        a.ivar_lower,
        a.ivar_upper,
        a.acf_lags,
        a.n_samples,
        a.sample_time,
        a.time_unit.symbol()
    );
    if let Some(rows) = sqr_rows(a) {
        t.push_str(&rows);
    }
    t
}

/// SQR per CV, when a base case was given.
fn sqr_rows(a: &Report) -> Option<String> {
    let rows: Vec<String> = a
        .cvs
        .iter()
        .filter_map(|cv| {
            cv.sqr.as_ref().map(|s| {
                format!(
                    "<tr><th>SQR {}</th><td class=\"num\">{:.6e}</td><td>Σ (y0 − y_base)² against {} (mean {:.6e})</td></tr>",
                    escape(&cv.name),
                    s.sum,
                    escape(&s.base),
                    s.mean
                )
            })
        })
        .collect();
    (!rows.is_empty()).then(|| format!("<table>\n{}\n</table>\n", rows.join("\n")))
}

/// The models' section: G0 and S0.
fn models(a: &Report) -> String {
    let mut t = String::from("<h2>Models</h2>\n<table>\n");
    let (p, m) = (a.cvs.len(), a.mvs.len() + a.dvs.len());
    let g0 = match model_channels(a) {
        Some(channels) if channels.len() <= 9 => channels
            .iter()
            .map(|(label, text)| {
                let label = if label.is_empty() {
                    String::new()
                } else {
                    format!("{label}: ")
                };
                format!("<code>{}{}</code>", escape(&label), escape(text))
            })
            .collect::<Vec<_>>()
            .join("<br>"),
        Some(_) if a.g0.step_response.is_some() => {
            format!("a {p} × {m} step-response table (every channel in report.json)")
        }
        Some(_) => format!(
            "a {p} × {m} transfer matrix, {} states (every element in report.json)",
            a.g0.order
        ),
        None => format!("a state space of {} states", a.g0.order),
    };
    let _ = writeln!(t, "<tr><th>G0 (controller's model)</th><td>{g0}</td></tr>");
    let n = &a.nominal;
    let orders = match (n.t_r_order, n.full_order) {
        (Some(t_r), Some(full)) => format!(" (T_r {t_r}), from {full} states"),
        _ => String::new(),
    };
    let coefficients_text = n.s0.as_ref().map_or(String::new(), |tf| {
        format!(
            "<code>num = {}<br>den = {}<br>delay = {}</code><br>",
            coefficients(&tf.num),
            coefficients(&tf.den),
            samples(tf.delay)
        )
    });
    let _ = writeln!(
        t,
        "<tr><th>S0 (nominal output sensitivity)</th><td>{coefficients_text}source: {}; spectral radius {:.4}; order {}{orders}</td></tr>\n</table>",
        escape(&n.description),
        n.spectral_radius,
        n.s0_order
    );
    t
}

/// `report.html`: one self-contained page.
///
/// # Errors
/// The reason when a plot cannot be drawn.
pub(crate) fn render(a: &Report) -> Result<String, String> {
    let (time, x_label) = axis(a);
    let (title, class) = headline(a.verdict.effect);
    let (p, m) = (a.cvs.len(), a.mvs.len());
    let shape = if p * m > 1 {
        format!(" ({p} × {m} loop)")
    } else {
        String::new()
    };
    let mut page = String::with_capacity(600_000 * p.max(1));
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
h1 {{ font-size: 1.5em; margin-bottom: 0.2em; }}
.sub {{ color: #666; margin-top: 0; }}
.verdict {{ border-radius: 6px; padding: 0.8em 1.2em; margin: 1em 0; }}
.verdict.bad {{ background: #fdecea; border-left: 6px solid #d62728; }}
.verdict.good {{ background: #e9f6ec; border-left: 6px solid #2ca02c; }}
.verdict.ok {{ background: #eef3fb; border-left: 6px solid #1f77b4; }}
.verdict.unsure {{ background: #fff6e5; border-left: 6px solid #e69500; }}
.verdict .ivar {{ font-size: 2em; font-weight: 600; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
td, th {{ border-bottom: 1px solid #ddd; padding: 0.3em 0.9em; text-align: left; vertical-align: top; }}
td.num {{ font-variant-numeric: tabular-nums; text-align: right; white-space: nowrap; }}
figure {{ margin: 1em 0; }}
figure svg {{ width: 100%; height: auto; }}
code {{ font-size: 0.9em; word-break: break-all; }}
.notes {{ color: #555; font-size: 0.92em; }}
</style>
</head>
<body>
<h1>Model–plant mismatch assessment{shape}</h1>
<p class="sub">{data} · {n} samples at {ts} {unit} · {range} · nomsens {version}</p>
"#,
        data = escape(&a.data),
        n = a.n_samples,
        ts = a.sample_time,
        unit = a.time_unit.symbol(),
        range = escape(&time_range_text(a)),
        version = escape(&a.nomsens_version),
    );
    page.push_str("<h2>Data quality</h2>\n<table>\n");
    for (name, value) in quality_rows(a) {
        let _ = writeln!(
            page,
            "<tr><th>{}</th><td>{}</td></tr>",
            escape(&name),
            escape(&value)
        );
    }
    page.push_str("</table>\n");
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
    let big = if let [only] = a.cvs.as_slice() {
        matched_text(only, 3)
    } else {
        effect_words(a.verdict.effect)
    };
    let _ = writeln!(
        page,
        "<h2>Verdict</h2>\n<div class=\"verdict {class}\">\n<div><span class=\"ivar\">{}</span> &nbsp; {title}</div>\n<ul>",
        escape(&big)
    );
    for sentence in &a.verdict.sentences {
        let _ = writeln!(page, "<li>{}</li>", escape(sentence));
    }
    page.push_str("</ul>\n</div>\n<h2>Indices</h2>\n");
    page.push_str(&indices_table(a));
    if p * (m + a.dvs.len()) > 1 {
        page.push_str("<h2>Channel map</h2>\n");
        if a.channels.is_empty() {
            page.push_str("<p>The model error could not be estimated (see the warnings).</p>\n");
        } else {
            let _ = writeln!(
                page,
                "<p>Each channel's estimated model error: its step response's size relative to the model channel's, its estimation noise removed; red where the data resolve the error (an interval of its gain, dead time or time constant excludes no change; the deeper, the stronger the evidence), white where the channel is consistent with the model.</p>\n<figure>{}</figure>",
                channel_map(a)
            );
        }
    }
    if let (Some(rows), Some(note)) = (proposal_rows(a), proposal_note(a)) {
        page.push_str("<h2>What to change</h2>\n<table>\n<tr><th>CV</th><th>input</th><th>proposal</th><th>gain ratio</th><th>added dead time, samples</th><th>time-constant ratio</th></tr>\n");
        for row in rows {
            let cells: Vec<String> = row.iter().map(|c| escape(c)).collect();
            let _ = writeln!(
                page,
                "<tr><th>{}</th><td>{}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                cells[0], cells[1], cells[2], cells[3], cells[4], cells[5]
            );
        }
        let _ = writeln!(page, "</table>\n<p class=\"notes\">{}</p>", escape(&note));
    }
    for i in 0..p {
        let _ = writeln!(page, "<h2>CV {}</h2>\n<ul>", escape(&a.cvs[i].name));
        for sentence in &a.cvs[i].sentences {
            let _ = writeln!(page, "<li>{}</li>", escape(sentence));
        }
        page.push_str("</ul>\n");
        page.push_str(&cv_panel(a, i, &time, &x_label)?);
    }
    page.push_str(&models(a));
    page.push_str("<h2>Notes</h2>\n<ul class=\"notes\">\n");
    for note in &a.notes {
        let _ = writeln!(page, "<li>{}</li>", escape(note));
    }
    let _ = write!(
        page,
        "<li>Configuration: <code>{}</code>. Signals with ŷ and y0: <code>y0.csv</code>; every number: <code>report.json</code>.</li>\n</ul>\n</body>\n</html>\n",
        escape(&a.config)
    );
    Ok(page)
}
