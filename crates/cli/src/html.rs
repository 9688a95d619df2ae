//! `report.md` and `report.html`: the assessment as a person reads it.
//!
//! The HTML page is self-contained: styles inline, plots as inline SVG drawn by plotters'
//! string backend, no script, no font or image fetched, so it opens offline. Long records
//! are decimated for plotting by keeping each bucket's minimum and maximum, which keeps
//! spikes and oscillation envelopes visible while the page stays small.

use std::fmt::Write as _;

use plotters::prelude::*;

use crate::report::Assessment;

mod multivariable;

pub use multivariable::{render_mimo_html, render_mimo_markdown};

/// Plot width and height in pixels.
const PLOT_SIZE: (u32, u32) = (1100, 340);
/// The number of buckets a long signal is decimated to (two points each).
const PLOT_BUCKETS: usize = 1500;
/// Coefficient vectors longer than this are elided in the page (all are in report.json).
const MAX_SHOWN_COEFFICIENTS: usize = 12;

/// Colours of r, y, ŷ, y0: the set-point black, measured blue, model orange, nominal green.
const SET_POINT_COLOUR: RGBColor = RGBColor(30, 30, 30);
const OUTPUT_COLOUR: RGBColor = RGBColor(31, 119, 180);
const MODEL_COLOUR: RGBColor = RGBColor(255, 127, 14);
const NOMINAL_COLOUR: RGBColor = RGBColor(44, 160, 44);
const BAND_COLOUR: RGBColor = RGBColor(150, 150, 150);

/// One line of a plot: its legend, colour and points.
struct Line<'a> {
    label: &'a str,
    colour: RGBColor,
    x: &'a [f64],
    y: &'a [f64],
    width: u32,
}

/// Keeps, for each of `buckets` consecutive index ranges, its minimum and maximum in index
/// order, so the decimated line has the same envelope as the full one.
fn decimate(x: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= 2 * buckets {
        return x.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let mut points = Vec::with_capacity(2 * buckets);
    for bucket in 0..buckets {
        let start = bucket * n / buckets;
        let end = ((bucket + 1) * n / buckets).max(start + 1);
        let (mut low, mut high) = (start, start);
        for k in start..end {
            if y[k] < y[low] {
                low = k;
            }
            if y[k] > y[high] {
                high = k;
            }
        }
        let (first, second) = if low <= high {
            (low, high)
        } else {
            (high, low)
        };
        points.push((x[first], y[first]));
        if second != first {
            points.push((x[second], y[second]));
        }
    }
    points
}

/// The range of the finite values, padded by 5 % (and widened when flat).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (low, high) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !low.is_finite() {
        return (-1.0, 1.0);
    }
    let span = high - low;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.5 * low.abs().max(1.0)
    };
    (low - pad, high + pad)
}

/// A time unit that keeps axis numbers readable: seconds, hours or days.
fn time_unit(span_seconds: f64) -> (&'static str, f64) {
    if span_seconds <= 4.0 * 3600.0 {
        ("s", 1.0)
    } else if span_seconds <= 4.0 * 86400.0 {
        ("h", 3600.0)
    } else {
        ("d", 86400.0)
    }
}

/// A tick label with as many decimals as the axis span needs, and no "-0".
fn tick_label(value: f64, span: f64) -> String {
    let decimals = if span >= 20.0 {
        0
    } else {
        (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    };
    let text = format!("{value:.decimals$}");
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

/// An SVG line plot as a string, or an explanation of why it could not be drawn.
fn line_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line<'_>],
    bands: &[f64],
) -> Result<String, String> {
    let decimated: Vec<Vec<(f64, f64)>> = lines
        .iter()
        .map(|line| decimate(line.x, line.y, PLOT_BUCKETS))
        .collect();
    let (x_low, x_high) = {
        let xs = decimated.iter().flatten().map(|p| p.0);
        let (low, high) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        if low.is_finite() && high > low {
            (low, high)
        } else {
            (0.0, 1.0)
        }
    };
    let (y_low, y_high) = padded_range(
        decimated
            .iter()
            .flatten()
            .map(|p| p.1)
            .chain(bands.iter().copied()),
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, PLOT_SIZE).into_drawing_area();
        let error = |e: &dyn std::fmt::Display| format!("cannot draw \"{title}\": {e}");
        root.fill(&WHITE).map_err(|e| error(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x_low..x_high, y_low..y_high)
            .map_err(|e| error(&e))?;
        let x_format = |v: &f64| tick_label(*v, x_high - x_low);
        let y_format = |v: &f64| tick_label(*v, y_high - y_low);
        chart
            .configure_mesh()
            .x_label_formatter(&x_format)
            .y_label_formatter(&y_format)
            .x_desc(x_label)
            .y_desc(y_label)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| error(&e))?;
        for &band in bands {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x_low, band), (x_high, band)],
                    6,
                    4,
                    BAND_COLOUR.stroke_width(1),
                ))
                .map_err(|e| error(&e))?;
        }
        for (line, points) in lines.iter().zip(&decimated) {
            let colour = line.colour;
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    colour.stroke_width(line.width),
                ))
                .map_err(|e| error(&e))?
                .label(line.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()
            .map_err(|e| error(&e))?;
        root.present().map_err(|e| error(&e))?;
    }
    Ok(svg)
}

/// An ACF plot: both ACFs as lines with markers and the ±band as dashed lines.
fn acf_plot(assessment: &Assessment) -> Result<String, String> {
    let lags: Vec<f64> = (0..assessment.acf_y.len()).map(|k| k as f64).collect();
    let band = assessment.acf_band;
    line_plot(
        "Autocorrelation of the control errors, with the ±1.96/√n band",
        "lag (samples)",
        "ACF",
        &[
            Line {
                label: "y − r (measured)",
                colour: OUTPUT_COLOUR,
                x: &lags,
                y: &assessment.acf_y,
                width: 2,
            },
            Line {
                label: "y0 − r (nominal, no mismatch)",
                colour: NOMINAL_COLOUR,
                x: &lags,
                y: assessment.acf_y0.as_deref().unwrap_or(&[]),
                width: 2,
            },
        ],
        &[band, -band, 0.0],
    )
}

/// Escapes text for HTML.
fn escape(text: &str) -> String {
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
fn coefficients(values: &[f64]) -> String {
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
fn samples(n: usize) -> String {
    if n == 1 {
        "1 sample".to_string()
    } else {
        format!("{n} samples")
    }
}

/// A headline for the effect.
fn headline(effect: &str) -> (&'static str, &'static str) {
    match effect {
        "degrades" => ("The mismatch degrades control at this tuning", "bad"),
        "helps" => (
            "The mismatch happens to help control at this tuning",
            "good",
        ),
        "inconclusive" => (
            "Inconclusive: the data do not decide whether the mismatch matters",
            "unsure",
        ),
        _ => (
            "The mismatch does not matter for control at this tuning",
            "ok",
        ),
    }
}

/// Rows of the indices table: (name, value, meaning).
fn index_rows(a: &Assessment) -> Vec<(String, String, String)> {
    let mut rows = innovation_rows(a);
    rows.splice(0..0, index_rows_without_innovations(a));
    rows
}

/// The regulation check's row: the innovations' Ljung–Box p-value.
fn innovation_rows(a: &Assessment) -> Vec<(String, String, String)> {
    a.innovation_whiteness
        .iter()
        .map(|w| {
            (
                "innovations (Ljung–Box)".to_string(),
                format!("p = {:.3}", w.p_value),
                format!(
                    "Q = {:.1} over {} lags of the {} predictor's one-step errors: {} (mixes model and disturbance-model errors)",
                    w.statistic,
                    w.lags,
                    w.estimator,
                    if w.white { "white" } else { "coloured" }
                ),
            )
        })
        .collect()
}

fn index_rows_without_innovations(a: &Assessment) -> Vec<(String, String, String)> {
    let mut rows = vec![
        (
            "matched Ivar".to_string(),
            a.matched_ivar.map_or("not defined".to_string(), |e| {
                format!("{:.4} [{:.4}, {:.4}]", e.index, e.lower, e.upper)
            }),
            a.matched_ivar.map_or(String::new(), |e| {
                format!(
                    "var(y − r) / var(y_nom − r), y_nom = y − S0·ΔG·u the nominal loop under \
                     the same disturbances (ΔG an FIR of {} samples, y0 as instrument); {:.0} % \
                     block-bootstrap interval ({} replicates, blocks of {}): the verdict's index",
                    e.model_error_length,
                    100.0 * e.confidence,
                    e.replicates,
                    e.block_length
                )
            }),
        ),
        (
            "Ivar".to_string(),
            a.ivar_text(4),
            "var(y − r) / var(y0 − r), eq. 14 (noise inflates it)".to_string(),
        ),
        (
            "var(y − r)".to_string(),
            format!("{:.6e}", a.var_control_error),
            "measured control error, population variance".to_string(),
        ),
        (
            "var(y0 − r)".to_string(),
            format!("{:.6e}", a.var_nominal_control_error),
            "nominal control error, population variance".to_string(),
        ),
        (
            "ACF band".to_string(),
            format!("±{:.4}", a.acf_band),
            format!("±1.96/√n, lags 0..{}", a.acf_lags),
        ),
        (
            "samples".to_string(),
            a.n_samples.to_string(),
            format!("at {} {}", a.sample_time, a.time_unit.symbol()),
        ),
    ];
    if let Some(sqr) = &a.sqr {
        rows.push((
            "SQR".to_string(),
            format!("{:.6e}", sqr.sum),
            format!(
                "Σ (y0 − y_base)² against {} (mean {:.6e})",
                sqr.base.display(),
                sqr.mean
            ),
        ));
    }
    rows.push((
        "Ivar thresholds".to_string(),
        format!("{} / {}", a.diagnosis.ivar_lower, a.diagnosis.ivar_upper),
        "below: helps; above: degrades".to_string(),
    ));
    rows
}

/// `report.html`: one self-contained page.
pub fn render_html(a: &Assessment) -> Result<String, String> {
    let signals = &a.signals;
    // The axis in seconds from the first sample assessed (date-time stamps are seconds
    // since 1970, numbers are in the time unit).
    let axis = signals.time_axis(a.sample_time);
    let origin = axis.first().copied().unwrap_or(0.0);
    let unit_seconds = a.time_unit.seconds();
    let time_seconds: Vec<f64> = axis.iter().map(|t| (t - origin) * unit_seconds).collect();
    let span =
        time_seconds.last().copied().unwrap_or(0.0) - time_seconds.first().copied().unwrap_or(0.0);
    let (unit, scale) = time_unit(span);
    let time: Vec<f64> = time_seconds.iter().map(|t| t / scale).collect();
    let x_label = format!("time ({unit})");
    let r = &signals.set_point.values;
    let y = &signals.output.values;
    let outputs_plot = line_plot(
        "Set-point r, measured output y and nominal output y0 (what the loop would have done without mismatch)",
        &x_label,
        &signals.output.name,
        &[
            Line {
                label: "r",
                colour: SET_POINT_COLOUR,
                x: &time,
                y: r,
                width: 1,
            },
            Line {
                label: "y (measured)",
                colour: OUTPUT_COLOUR,
                x: &time,
                y,
                width: 1,
            },
            Line {
                label: "y0 (nominal)",
                colour: NOMINAL_COLOUR,
                x: &time,
                y: &signals.nominal_output,
                width: 1,
            },
        ],
        &[],
    )?;
    let model_plot = line_plot(
        "Measured output y and model output ŷ = G0·u",
        &x_label,
        &signals.output.name,
        &[
            Line {
                label: "y (measured)",
                colour: OUTPUT_COLOUR,
                x: &time,
                y,
                width: 1,
            },
            Line {
                label: "ŷ (model)",
                colour: MODEL_COLOUR,
                x: &time,
                y: &signals.model_output,
                width: 1,
            },
        ],
        &[],
    )?;
    let acf = acf_plot(a)?;
    let (title, class) = headline(&a.diagnosis.effect);

    let mut page = String::with_capacity(600_000);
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
<h1>Model–plant mismatch assessment</h1>
<p class="sub">{data} · {n} samples at {ts} {unit} · {range} · nomsens {version}</p>
"#,
        data = escape(&a.data.display().to_string()),
        n = a.n_samples,
        ts = a.sample_time,
        unit = a.time_unit.symbol(),
        range = escape(&time_range_text(a)),
        version = escape(&a.nomsens_version),
    );
    // What the record is like comes first: it says whether the verdict can be trusted.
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
    let _ = writeln!(
        page,
        "<h2>Verdict</h2>\n<div class=\"verdict {class}\">\n<div><span class=\"ivar\">{}</span> &nbsp; {title}</div>\n<ul>",
        escape(&a.verdict_text(3))
    );
    for sentence in &a.diagnosis.sentences {
        let _ = writeln!(page, "<li>{}</li>", escape(sentence));
    }
    page.push_str("</ul>\n</div>\n");
    page.push_str("<h2>Indices</h2>\n<table>\n");
    for (name, value, meaning) in index_rows(a) {
        let _ = writeln!(
            page,
            "<tr><th>{}</th><td class=\"num\">{}</td><td>{}</td></tr>",
            escape(&name),
            escape(&value),
            escape(&meaning)
        );
    }
    page.push_str("</table>\n<h2>Signals</h2>\n");
    for svg in [&outputs_plot, &model_plot] {
        let _ = writeln!(page, "<figure>{svg}</figure>");
    }
    page.push_str("<h2>Autocorrelation</h2>\n");
    let _ = writeln!(page, "<figure>{acf}</figure>");
    let _ = write!(
        page,
        "<p>The ACF of a well-tuned loop's control error decays without changing sign; a sign change flags oscillation.</p>\n\
         <h2>Models</h2>\n<table>\n\
         <tr><th>G0 (controller's model)</th><td><code>num = {}<br>den = {}<br>delay = {}</code></td></tr>\n\
         <tr><th>S0 (nominal output sensitivity)</th><td><code>num = {}<br>den = {}<br>delay = {}</code><br>source: {}; largest pole modulus {:.4}</td></tr>\n\
         </table>\n<h2>Notes</h2>\n<ul class=\"notes\">\n",
        coefficients(&a.g0.num),
        coefficients(&a.g0.den),
        samples(a.g0.delay),
        coefficients(&a.s0.tf.num),
        coefficients(&a.s0.tf.den),
        samples(a.s0.tf.delay),
        escape(&a.s0.source),
        a.s0.spectral_radius,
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

/// "time t0 to t1" (with the unit for numbers), the time range analysed.
fn time_range_text(a: &Assessment) -> String {
    let range = &a.time_range;
    let unit = match range.first {
        crate::report::TimeStamp::Number(_) => format!(" {}", a.time_unit.symbol()),
        crate::report::TimeStamp::Iso(_) => String::new(),
    };
    let from = if range.from_column {
        "time"
    } else {
        "sample time"
    };
    format!("{from} {} to {}{unit}", range.first, range.last)
}

/// The data-quality table's rows (name, value).
fn quality_rows(a: &Assessment) -> Vec<(String, String)> {
    let q = &a.data_quality;
    let mut rows = vec![
        ("samples used".to_string(), q.samples_used.to_string()),
        ("segments".to_string(), q.segments.to_string()),
    ];
    if q.segments_dropped > 0 {
        rows.push((
            "segments dropped (too short)".to_string(),
            q.segments_dropped.to_string(),
        ));
    }
    rows.push(("set-point moves".to_string(), q.set_point_moves.to_string()));
    rows.push((
        "input saturated".to_string(),
        format!("{:.1} % of samples", 100.0 * q.saturation_fraction),
    ));
    rows.push((
        "starts at rest".to_string(),
        if q.starts_at_rest { "yes" } else { "no" }.to_string(),
    ));
    if let Some(replay) = &a.controller_replay {
        rows.push(("controller replay".to_string(), replay.quality_text()));
    }
    rows
}

/// `report.md`: the same content without plots.
pub fn render_markdown(a: &Assessment) -> String {
    let (title, _) = headline(&a.diagnosis.effect);
    let mut md = String::new();
    let _ = writeln!(md, "# Model–plant mismatch assessment\n");
    let _ = writeln!(
        md,
        "{} · {} samples at {} {} · {} · nomsens {}\n",
        a.data.display(),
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
    let _ = writeln!(md, "\n## Verdict\n");
    let _ = writeln!(md, "**{}: {title}.**\n", a.verdict_text(3));
    for sentence in &a.diagnosis.sentences {
        let _ = writeln!(md, "- {sentence}");
    }
    let _ = writeln!(
        md,
        "\n## Indices\n\n| index | value | meaning |\n|---|---|---|"
    );
    for (name, value, meaning) in index_rows(a) {
        let _ = writeln!(md, "| {name} | {value} | {meaning} |");
    }
    let _ = writeln!(
        md,
        "\n## Autocorrelation (band ±{:.4})\n\n| lag | y − r | y0 − r |\n|---|---|---|",
        a.acf_band
    );
    let nominal_acf = a.acf_y0.as_deref().unwrap_or(&[]);
    for (lag, (measured, nominal)) in a.acf_y.iter().zip(nominal_acf).enumerate() {
        let flag = |v: f64| if v.abs() > a.acf_band { " *" } else { "" };
        let _ = writeln!(
            md,
            "| {lag} | {measured:.4}{} | {nominal:.4}{} |",
            flag(*measured),
            flag(*nominal)
        );
    }
    let _ = writeln!(md, "\n\\* outside the band.\n\n## Models\n");
    let _ = writeln!(
        md,
        "- G0 (controller's model): num = {}, den = {}, delay = {}",
        coefficients(&a.g0.num),
        coefficients(&a.g0.den),
        samples(a.g0.delay)
    );
    let _ = writeln!(
        md,
        "- S0 (nominal output sensitivity, {}): num = {}, den = {}, delay = {}, largest pole modulus {:.4}",
        a.s0.source,
        coefficients(&a.s0.tf.num),
        coefficients(&a.s0.tf.den),
        samples(a.s0.tf.delay),
        a.s0.spectral_radius
    );
    let _ = writeln!(md, "\n## Notes\n");
    for note in &a.notes {
        let _ = writeln!(md, "- {note}");
    }
    let _ = writeln!(
        md,
        "- Configuration: `{}`. Signals with ŷ and y0: `y0.csv`; every number: `report.json`.",
        a.config.display()
    );
    md
}
