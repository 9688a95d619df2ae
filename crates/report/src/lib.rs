//! The nomsens report rendered for people and programs: [`json`] (`report.json`, the
//! typed report model of `nomsens-pipeline` as serde writes it), [`markdown`]
//! (`report.md`), [`html`] (`report.html`, one self-contained page with inline SVG plots,
//! no script, nothing fetched) and [`console_text`] (what `nomsens assess` prints).
//!
//! One page serves every loop: the data quality first, the warnings, the verdict, the
//! indices per CV, the channel map when there is more than one channel, a panel of plots
//! per CV, the models and the notes. Nothing here reads or writes a file.
//!
//! # Example
//! An integral controller on the paper's model (a given linear controller), its plant 20 %
//! stronger, assessed by the pipeline and rendered.
//! ```
//! use nalgebra::DMatrix;
//! use nomsens_pipeline::{
//!     ControllerSpec, LinearSpec, LoopSpec, ModelSpec, Names, NominalSpec, Provenance, Record,
//!     Settings, System, TimeRange, TimeStamp, TimeUnit,
//! };
//!
//! let (ts, ki) = (15.0, 0.1);
//! let a = (-ts / 63.1f64).exp();
//! let b = 3.04 * (1.0 - a);
//! let m = |v: f64| DMatrix::from_element(1, 1, v);
//! let spec = LoopSpec {
//!     model: ModelSpec::StateSpace { a: m(a), b: m(b), c: m(1.0), d: m(0.0) },
//!     n_disturbances: 0,
//!     u_offset: None,
//!     y_offset: None,
//!     d_offset: None,
//!     limits: None,
//!     // u(k) = u(k−1) + ki·(r(k) − y(k)): xc the summed error, u = ki·(xc + r − y).
//!     nominal: NominalSpec::Controller(ControllerSpec::Linear(LinearSpec {
//!         a: m(1.0), b_r: m(1.0), b_y: m(-1.0), c: m(ki), d_r: m(ki), d_y: m(-ki),
//!     })),
//! };
//! let system = System::new(&spec, ts)?;
//! let n = 1200;
//! let r: Vec<f64> = (0..n).map(|k| if (k / 100) % 2 == 1 { 1.0 } else { 0.0 }).collect();
//! let (mut y, mut u) = (vec![0.0; n], vec![0.0; n]);
//! for k in 0..n {
//!     let (y_prev, u_prev) = if k > 0 { (y[k - 1], u[k - 1]) } else { (0.0, 0.0) };
//!     y[k] = a * y_prev + 1.2 * b * u_prev;
//!     u[k] = u_prev + ki * (r[k] - y[k]);
//! }
//! let time: Vec<f64> = (0..n).map(|k| k as f64 * ts).collect();
//! let record = Record::new(Names::numbered(1, 1), time, vec![r], vec![u], vec![y], vec![n])?;
//! let provenance = Provenance {
//!     config: "<example>".into(),
//!     data: "<simulated>".into(),
//!     time_unit: TimeUnit::Seconds,
//!     time_range: TimeRange {
//!         first: TimeStamp::Number(0.0),
//!         last: TimeStamp::Number((n - 1) as f64 * ts),
//!         from_column: false,
//!     },
//!     warnings: Vec::new(),
//! };
//! let report = nomsens_pipeline::assess(record, &system, &Settings::default(), provenance)?;
//!
//! let page = nomsens_report::html(&report)?;
//! assert!(page.starts_with("<!DOCTYPE html>") && !page.contains("<script"));
//! assert_eq!(page.matches("<svg").count(), 3); // r, y, y0; y and ŷ; the ACFs
//! let json: serde_json::Value = serde_json::from_str(&nomsens_report::json(&report))?;
//! assert_eq!(json["verdict"]["effect"], report.verdict.effect.as_str());
//! assert!(nomsens_report::console_text(&report).starts_with(report.verdict.effect.as_str()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod html;
mod markdown;
mod plot;
mod text;

pub use text::console_text;

use nomsens_pipeline::Report;

/// What can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A plot of the HTML page could not be drawn.
    #[error("cannot render report.html: {message}")]
    Render {
        /// The plotting library's reason.
        message: String,
    },
}

/// `report.json`: the report as pretty-printed JSON (the signals are not in it).
pub fn json(report: &Report) -> String {
    // The report holds plain numbers, strings, lists and enums: serialising it cannot fail.
    serde_json::to_string_pretty(report).unwrap_or_default()
}

/// `report.md`: the verdict, the data quality, the indices, the sentences per CV, the ACFs
/// as tables, the models and the notes.
pub fn markdown(report: &Report) -> String {
    markdown::render(report)
}

/// `report.html`: one self-contained page.
///
/// # Errors
/// [`Error::Render`] when a plot cannot be drawn.
pub fn html(report: &Report) -> Result<String, Error> {
    html::render(report).map_err(|message| Error::Render { message })
}
