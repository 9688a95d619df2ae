//! Plots as inline SVG, drawn by plotters' string backend. Long records are decimated
//! for plotting by keeping each bucket's minimum and maximum, which keeps spikes and
//! oscillation envelopes visible while the page stays small.

use plotters::prelude::*;

/// Plot width and height in pixels.
const PLOT_SIZE: (u32, u32) = (1100, 340);
/// The number of buckets a long signal is decimated to (two points each).
const PLOT_BUCKETS: usize = 1500;

/// Colours of r, y, ŷ, y0: the set-point black, measured blue, model orange, nominal green.
pub(crate) const SET_POINT_COLOUR: RGBColor = RGBColor(30, 30, 30);
pub(crate) const OUTPUT_COLOUR: RGBColor = RGBColor(31, 119, 180);
pub(crate) const MODEL_COLOUR: RGBColor = RGBColor(255, 127, 14);
pub(crate) const NOMINAL_COLOUR: RGBColor = RGBColor(44, 160, 44);
pub(crate) const BAND_COLOUR: RGBColor = RGBColor(150, 150, 150);

/// One line of a plot: its legend, colour and points.
pub(crate) struct Line<'a> {
    pub(crate) label: &'a str,
    pub(crate) colour: RGBColor,
    pub(crate) x: &'a [f64],
    pub(crate) y: &'a [f64],
    pub(crate) width: u32,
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
pub(crate) fn time_unit(span_seconds: f64) -> (&'static str, f64) {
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
pub(crate) fn line_plot(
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
