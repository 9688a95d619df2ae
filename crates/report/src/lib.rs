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
//! ```
//! # fn report() -> nomsens_pipeline::Report { unimplemented!() }
//! # fn example() -> Result<(), nomsens_report::Error> {
//! let report = report(); // from nomsens_pipeline::assess
//! let page = nomsens_report::html(&report)?;
//! assert!(page.starts_with("<!DOCTYPE html>") && !page.contains("<script"));
//! let json: String = nomsens_report::json(&report);
//! assert!(json.contains("\"verdict\""));
//! # Ok(()) }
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
