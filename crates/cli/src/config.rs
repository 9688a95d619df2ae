//! The assessment configuration: TOML in, a checked [`AssessConfig`] out.
//!
//! The TOML is deserialised by serde into the private `Raw*` structs of `raw`, which are
//! the one source of the key names and of the defaults: an unknown key or value is reported
//! by serde with the list of valid ones, and `toml_error` turns that into a message with
//! the line and the closest valid name. The checks that serde cannot express (required keys
//! with a hint, ranges, limits that size allocations) follow in [`AssessConfig::from_file`]
//! (`check`, `check_nominal`, and `multivariable` for the multivariable forms), which also
//! resolves every path relative to the configuration file, so that a config can be run
//! from any directory. The checked types are in `spec`; a batch manifest is read by
//! `manifest`.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::time::TimeUnit;

mod check;
mod check_nominal;
mod manifest;
mod multivariable;
mod raw;
mod spec;
mod toml_error;

use check::{Checker, check_assess, check_data, check_model};
use check_nominal::check_nominal;
pub use manifest::{LoopEntry, RESERVED_LOOP_NAMES, read_manifest};
pub use multivariable::{
    ControllerSpec, MimoModelSpec, MimoNominalSpec, MimoSystem, OffsetFreeLqSpec,
};
use raw::RawConfig;
pub use spec::{
    AssessSpec, BaseSpec, ColumnNames, DataSpec, Domain, GivenKind, GivenSpec, IdentifySpec,
    IdentifyStructure, ModeSelection, ModelSpec, NominalSpec, Selection, SystemSpec, TimePoint,
};
use toml_error::read_toml;

/// The largest number of ACF lags: the ACF costs n·lags, and oscillation shows within a
/// few settling times, far below this.
pub const MAX_ACF_LAGS: usize = 5000;

/// The longest model-error FIR the matched Ivar may be given: it sizes about 2·L
/// regressors and instruments, whose cross products cost (2·L)² per sample.
pub const MAX_MODEL_ERROR_LENGTH: usize = 1000;

/// The most bootstrap replicates: each costs a pass over the record.
pub const MAX_REPLICATES: usize = 10_000;

/// The largest order tried by automatic order selection of an identified T0.
pub const MAX_IDENTIFY_ORDER: usize = 30;

/// A checked assessment configuration; paths are resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct AssessConfig {
    /// The configuration file itself, for messages.
    pub path: PathBuf,
    /// The sample time, in `time_unit`.
    pub sample_time: f64,
    /// The unit of the time column, the sample time and a continuous model's time.
    pub time_unit: TimeUnit,
    /// The loop's data.
    pub data: DataSpec,
    /// The controller's model G0 and where S0 comes from.
    pub system: SystemSpec,
    /// Indices and diagnosis.
    pub assess: AssessSpec,
}

impl AssessConfig {
    /// Reads and checks an assessment config.
    pub fn from_file(path: &Path) -> Result<Self> {
        let raw: RawConfig = read_toml(path)?;
        let c = Checker::new(path);
        let sample_time = c.required(raw.sample_time, "", "sample_time", "the sample time")?;
        let sample_time = c.positive(sample_time, "sample_time")?;
        let data = c.required(raw.data, "", "data", "a [data] table, path = \"….csv\"")?;
        let model = c.required(raw.model, "", "model", "a [model] table: num, den")?;
        let nominal = c.required(raw.nominal, "", "nominal", "a [nominal] table")?;
        let unit = raw.time_unit;
        let multivariable = multivariable::is_multivariable(&data, &model, &nominal);
        let data = check_data(&c, data, multivariable)?;
        let system = if multivariable {
            multivariable::check(&c, &data.columns, model, nominal, sample_time, unit)?
        } else {
            SystemSpec::Siso {
                model: Box::new(check_model(&c, model, sample_time, unit)?),
                nominal: Box::new(check_nominal(&c, nominal)?),
            }
        };
        Ok(Self {
            path: path.to_path_buf(),
            sample_time,
            time_unit: unit,
            data,
            system,
            assess: check_assess(&c, raw.assess)?,
        })
    }

    /// The SISO model and nominal loop, when the config is in the SISO forms.
    pub fn siso(&self) -> Option<(&ModelSpec, &NominalSpec)> {
        match &self.system {
            SystemSpec::Siso { model, nominal } => Some((model.as_ref(), nominal.as_ref())),
            SystemSpec::Multivariable { .. } => None,
        }
    }
}

impl AssessConfig {
    /// Every file the assessment reads: the config, the data, the nominal simulation and
    /// the base case.
    pub fn inputs(&self) -> Vec<&Path> {
        let mut inputs = vec![self.path.as_path(), self.data.path.as_path()];
        if let Some((_, NominalSpec::Identify(identify))) = self.siso() {
            inputs.push(&identify.path);
        }
        if let Some(base) = &self.assess.base {
            inputs.push(&base.path);
        }
        inputs
    }
}
