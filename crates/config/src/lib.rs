//! The nomsens assessment config: TOML text in, a checked [`Config`] out — the loop in
//! the pipeline's terms (`nomsens_pipeline::ModelSpec`, `ControllerSpec`, `Settings`),
//! where its data are and how to read them.
//!
//! One schema serves every loop: a SISO config's scalars (`r = "SP"`, `num = [3.04]`,
//! `u_offset = 30.0`, `cv_weight = 550.0`) are the 1 × 1 spelling of the lists and
//! matrices of a multivariable one, and give the same [`Config`]. The TOML is deserialised
//! by serde into private `Raw*` structs, the one list of key names and defaults (an
//! unknown key or value is named with the closest valid one, [`suggest`]); the checks
//! serde cannot express (required keys with a hint, ranges, shapes, limits that size
//! allocations) follow, and every path is resolved against the config's directory.
//!
//! The crate reads no file: the caller passes the text and the path it came from (for
//! messages and relative paths). docs/config.md documents every key.
//!
//! # Example
//! ```
//! use std::path::Path;
//! use nomsens_config::Config;
//!
//! let siso = r#"
//! sample_time = 15.0
//! [data]
//! path = "data.csv"
//! [model]
//! num = [3.04]
//! den = [63.1, 1.0]
//! [nominal]
//! source = "dmc"
//! [nominal.dmc]
//! prediction_horizon = 32
//! control_horizon = 8
//! cv_weight = 550.0
//! move_suppression = 100.0
//! weight_convention = "linear"
//! "#;
//! // The same loop in the multivariable spelling: lists of one.
//! let listed = siso
//!     .replace("path = \"data.csv\"", "path = \"data.csv\"\nr = [\"r\"]\nu = [\"u\"]\ny = [\"y\"]")
//!     .replace("num = [3.04]", "num = [[[3.04]]]")
//!     .replace("den = [63.1, 1.0]", "den = [[[63.1, 1.0]]]")
//!     .replace("cv_weight = 550.0", "cv_weight = [550.0]");
//! let a = Config::from_toml(siso, Path::new("loops/loop.toml"))?;
//! let b = Config::from_toml(&listed, Path::new("loops/loop.toml"))?;
//! assert_eq!(a, b);
//! assert_eq!(a.data.path, Path::new("loops/data.csv"));
//! // A typo is named with the closest key.
//! let typo = siso.replace("path =", "pth =");
//! let message = Config::from_toml(&typo, Path::new("loop.toml")).unwrap_err().to_string();
//! assert!(message.contains("unknown key `pth` in [data]; did you mean `path`?"), "{message}");
//! # Ok::<(), nomsens_config::Error>(())
//! ```
#![deny(missing_docs)]
// Errors carry the file, place and candidates a message needs; one is built per run at
// most, never on a hot path, so their size does not matter.
#![allow(clippy::result_large_err)]

use std::path::Path;

use nomsens_pipeline::TimeUnit;

mod check;
mod error;
mod manifest;
mod model;
mod nominal;
mod raw;
mod spec;
pub mod suggest;
pub mod time;
mod toml_error;

pub use error::{Error, MAX_LISTED, Result, bounded, listed, quoted};
pub use manifest::{LoopEntry, RESERVED_LOOP_NAMES, parse_manifest};
pub use nominal::MAX_IDENTIFY_ORDER;
pub use nomsens_lti::number_text as number;
pub use spec::{
    BadValues, BaseSpec, ColumnNames, Config, CsvOptions, DataSpec, IdentifyFile, ModeSelection,
    ModelSource, NominalConfig, Selection, StepResponseFile, TimePoint, ZoneLimit, ZoneSpec,
};

use check::{Checker, check_assess, check_data};
use raw::{RawConfig, TimeUnitName};
use toml_error::parse_toml;

/// The largest sample time a config accepts (in its time unit): beyond any record, and
/// far from where the time arithmetic loses precision.
pub const MAX_SAMPLE_TIME: f64 = 1e9;

impl Config {
    /// Parses and checks the TOML `text` of the config file `path` (named in messages;
    /// relative paths in the config are resolved against its directory).
    ///
    /// # Errors
    /// A syntax error or an unknown key (with its line and the closest valid name), a
    /// missing key (with what to set it to), or a value out of range or of the wrong
    /// shape (naming the dotted key).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let raw: RawConfig = parse_toml(text, path)?;
        let c = Checker::new(path);
        let sample_time = c.required(raw.sample_time, "", "sample_time", "the sample time")?;
        let sample_time = c.positive(sample_time, "sample_time")?;
        if sample_time >= MAX_SAMPLE_TIME {
            return Err(c.invalid(
                "sample_time",
                format!(
                    "is {sample_time:e}; a sample time is below {MAX_SAMPLE_TIME:e} (in time_unit), far beyond any record"
                ),
            ));
        }
        let data = c.required(raw.data, "", "data", "a [data] table, path = \"….csv\"")?;
        let model = c.required(raw.model, "", "model", "a [model] table: num, den")?;
        let nominal = c.required(raw.nominal, "", "nominal", "a [nominal] table")?;
        let time_unit = match raw.time_unit {
            TimeUnitName::Seconds => TimeUnit::Seconds,
            TimeUnitName::Minutes => TimeUnit::Minutes,
            TimeUnitName::Hours => TimeUnit::Hours,
        };
        let data = check_data(&c, data, raw.zones)?;
        let shape = (data.columns.outputs.len(), data.columns.inputs.len());
        let n_disturbances = data.columns.disturbances.len();
        let model::ModelTable {
            spec: model,
            u_offset,
            y_offset,
            d_offset,
        } = model::check_model(
            &c,
            model,
            (&data.columns.outputs, shape.1, n_disturbances),
            sample_time,
            time_unit,
        )?;
        let (nominal, limits) = nominal::check_nominal(&c, nominal, &model, shape)?;
        if n_disturbances > 0
            && let NominalConfig::Controller(
                spec @ (nomsens_pipeline::ControllerSpec::OffsetFreeLq(_)
                | nomsens_pipeline::ControllerSpec::Linear(_)),
            ) = &nominal
        {
            return Err(c.invalid(
                "data.d",
                format!(
                    "lists {n_disturbances} measured disturbances, but source = \"{}\" has no feedforward from them yet; use source = \"dmc\" (its prediction takes the DV channels of G0), \"identify\" or \"given\", or leave data.d out",
                    spec.name()
                ),
            ));
        }
        if let Some(cv) = data
            .columns
            .zones
            .iter()
            .zip(&data.columns.outputs)
            .find_map(|(zone, cv)| zone.as_ref().map(|_| cv))
        {
            let key = format!("zones.\"{}\"", error::quoted(cv));
            match &nominal {
                NominalConfig::Controller(nomsens_pipeline::ControllerSpec::Dmc(dmc))
                    if dmc.preview =>
                {
                    return Err(c.invalid(
                        &key,
                        "needs a DMC without preview: a zone has no future set-points; set nominal.dmc.preview = false",
                    ));
                }
                NominalConfig::Controller(nomsens_pipeline::ControllerSpec::Dmc(_)) => {}
                _ => {
                    return Err(c.invalid(
                        &key,
                        "needs [nominal] source = \"dmc\": zone control is assessed by replaying the DMC's zone law on G0, and the other sources have no zones",
                    ));
                }
            }
        }
        let (settings, base) = check_assess(&c, raw.assess, &data.columns.outputs)?;
        Ok(Self {
            path: path.to_path_buf(),
            sample_time,
            time_unit,
            data,
            model,
            u_offset,
            y_offset,
            d_offset,
            limits,
            nominal,
            settings,
            base,
        })
    }
}
