//! Line charts as SVG strings (plotters), the one drawing routine every figure uses.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A colour-blind-safe palette (Okabe–Ito).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // green
    RGBColor(204, 121, 167), // purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky
    RGBColor(0, 0, 0),       // black
];

/// One curve.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Stroke width in pixels.
    pub width: u32,
}

impl Series {
    /// A solid series of width 2.
    pub fn solid(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            dashed: false,
            width: 2,
        }
    }
    /// A dashed series of width 2.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            dashed: true,
            width: 2,
        }
    }
}

/// One panel: title, axis labels with units, curves, optional horizontal band lines.
pub struct Panel {
    /// Caption above the panel.
    pub title: String,
    /// x-axis label, with its unit.
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// A logarithmic x axis.
    pub log_x: bool,
    /// Where the legend goes.
    pub legend: Legend,
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy)]
pub enum Legend {
    /// Top left corner.
    UpperLeft,
    /// Top right corner.
    UpperRight,
    /// Bottom right corner.
    LowerRight,
}

impl Legend {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::UpperRight => SeriesLabelPosition::UpperRight,
            Legend::LowerRight => SeriesLabelPosition::LowerRight,
        }
    }
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// Draws a panel onto a drawing area.
pub fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = {
        let xs = panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0));
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        (lo, hi)
    };
    let (y0, y1) = bounds(
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1)),
    );
    // Tick labels with enough digits for the axis span: deviations of 1e-7 must not all
    // print as "0.0".
    let span = (y1 - y0).abs();
    let y_format = move |v: &f64| {
        if span < 1e-2 {
            format!("{v:.1e}")
        } else if span < 1.0 {
            format!("{v:.3}")
        } else {
            format!("{v:.1}")
        }
    };
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .y_label_formatter(&y_format)
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 18))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(plot_err)?;
            for s in &panel.series {
                let style = ShapeStyle {
                    color: s.color.to_rgba(),
                    filled: false,
                    stroke_width: s.width,
                };
                let color = s.color;
                let anno = if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(s.points.iter().copied(), 8, 5, style))
                        .map_err(plot_err)?
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), style))
                        .map_err(plot_err)?
                };
                if !s.label.is_empty() {
                    // A dashed series gets a dashed swatch: two segments with a gap.
                    let gap = if s.dashed { 6 } else { 0 };
                    let swatch = ShapeStyle {
                        color: color.to_rgba(),
                        filled: false,
                        stroke_width: 3,
                    };
                    anno.label(s.label.as_str()).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (9, 0)], swatch)
                            + PathElement::new(vec![(9 + gap, 0), (24, 0)], swatch)
                    });
                }
            }
            chart
                .configure_series_labels()
                .position(panel.legend.position())
                .label_font(("sans-serif", 16))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .draw()
                .map_err(plot_err)?;
        }};
    }
    if panel.log_x {
        body!(
            builder
                .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                .map_err(plot_err)?
        );
    } else {
        body!(
            builder
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(plot_err)?
        );
    }
    Ok(())
}

/// Panels stacked vertically (rows × 1) or in a grid, rendered to one SVG string.
pub fn render(panels: &[Panel], columns: usize, panel_size: (u32, u32)) -> Result<String> {
    let rows = panels.len().div_ceil(columns);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(
            &mut svg,
            (panel_size.0 * columns as u32, panel_size.1 * rows as u32),
        )
        .into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let areas = root.split_evenly((rows, columns));
        for (area, panel) in areas.iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
