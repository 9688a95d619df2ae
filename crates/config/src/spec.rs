//! The checked configuration: what a config's tables mean once their keys are checked
//! and their paths resolved. The loop itself is described in the pipeline's terms
//! ([`nomsens_pipeline::ModelSpec`], [`nomsens_pipeline::ControllerSpec`], …); a SISO
//! config is the 1 × 1 case of the same description.

use std::path::PathBuf;

use nomsens_pipeline::{
    ControllerSpec, GivenSpec, IdentifyStructure, Limits, ModelSpec, Settings, TimeUnit,
};

/// A zone limit: the header of a column, or a constant (±∞ for an open end).
#[derive(Debug, Clone, PartialEq)]
pub enum ZoneLimit {
    /// A column of the data, read as the CVs are.
    Column(String),
    /// The same value at every sample.
    Constant(f64),
}

/// A zone-controlled CV's zone (`[zones.CV]`).
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneSpec {
    /// The low limit (−∞ when not given).
    pub low: ZoneLimit,
    /// The high limit (+∞ when not given).
    pub high: ZoneLimit,
}

/// Where the columns of a loop's CSV are.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnNames {
    /// Headers of the set-point columns, one per CV without a zone, in CV order (default
    /// `r`; none when every CV has a zone).
    pub set_points: Vec<String>,
    /// Per CV (in CV order), its zone when it is zone-controlled (`[zones]`); such a CV has
    /// no set-point column.
    pub zones: Vec<Option<ZoneSpec>>,
    /// Headers of the controller output (manipulated variable) columns, one per MV
    /// (default `u`).
    pub inputs: Vec<String>,
    /// Headers of the measured output (controlled variable) columns, one per CV (default
    /// `y`).
    pub outputs: Vec<String>,
    /// Headers of the measured disturbance (DV, feedforward) columns, one per DV (none by
    /// default). G0's columns are the MVs' and then the DVs'.
    pub disturbances: Vec<String>,
    /// Header of the time column, and whether the user named it: a default `t` is used
    /// only when present, a named one must exist.
    pub time: (String, bool),
}

/// What a bad cell (not a number, empty, NaN) of a number column does.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub enum BadValues {
    /// It is an error naming the line and the column (the default).
    #[default]
    Error,
    /// Its row is read as NaN, which ends the segment there.
    DropSegment,
}

/// How a CSV file is written and read: the dialect (detected where not given), rows to
/// skip under the header, and what a bad cell does.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct CsvOptions {
    /// The field delimiter, or `None` to detect it from the header row.
    pub delimiter: Option<u8>,
    /// The decimal sign, or `None` to detect it from the first rows.
    pub decimal: Option<u8>,
    /// Rows under the header that are not data (a units row).
    pub skip_rows: usize,
    /// What a bad cell of a number column does.
    pub bad_values: BadValues,
}

/// The data of one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSpec {
    /// The CSV file, resolved against the config's directory.
    pub path: PathBuf,
    /// The headers to read.
    pub columns: ColumnNames,
    /// How the file is written (`delimiter`, `decimal`, `skip_rows`, `bad_values`).
    pub csv: CsvOptions,
    /// Which samples are assessed (`start`, `end`, `mode`/`auto`).
    pub selection: Selection,
}

/// A time-column value as a config gives it (`[data] start`, `end`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimePoint {
    /// A number, in the time unit.
    Number(f64),
    /// An ISO 8601 date-time, in seconds since 1970 (UTC when zoned).
    DateTime {
        /// Seconds since 1970-01-01T00:00:00.
        seconds: f64,
        /// Whether the text carried a zone.
        zoned: bool,
    },
}

/// `[data] mode` and `auto`: keep the samples whose mode cell is one of `auto`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSelection {
    /// The mode column's header.
    pub column: String,
    /// The values that mean automatic (compared trimmed, ASCII case ignored).
    pub auto: Vec<String>,
}

/// Which samples of the record are assessed; every continuous run of them is a segment.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    /// The first time stamp kept (inclusive).
    pub start: Option<TimePoint>,
    /// The last time stamp kept (inclusive).
    pub end: Option<TimePoint>,
    /// The mode column, when samples are kept by mode.
    pub mode: Option<ModeSelection>,
    /// Periods left out (`[[data.exclude]]`), each from its first to its last time stamp
    /// (inclusive).
    pub exclude: Vec<(TimePoint, TimePoint)>,
}

/// A base case for SQR: a CSV with the same rows as the data, one column per CV.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseSpec {
    /// The base case's CSV.
    pub path: PathBuf,
    /// Its columns, one per CV; `None` (the default): the CVs' own headers (for one CV,
    /// `y` when the base case has no column of the CV's header).
    pub columns: Option<Vec<String>>,
}

/// `[nominal.identify]`: a nominal closed-loop simulation in a CSV, to identify T0 from.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyFile {
    /// The simulation's CSV.
    pub path: PathBuf,
    /// Header of the set-point column.
    pub set_point: String,
    /// Header of the nominal output column.
    pub output: String,
    /// The model structure and its orders.
    pub structure: IdentifyStructure,
    /// The largest order tried by automatic selection.
    pub max_order: usize,
}

/// Where S0 comes from, as configured.
#[derive(Debug, Clone, PartialEq)]
pub enum NominalConfig {
    /// The controller's realisation (exact); it is also replayed on the record.
    Controller(ControllerSpec),
    /// T0 identified from a nominal simulation in a file (a 1 × 1 loop).
    Identify(IdentifyFile),
    /// Coefficients (a 1 × 1 loop).
    Given(GivenSpec),
}

impl NominalConfig {
    /// The source's name as the config spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Controller(spec) => spec.name(),
            Self::Identify(_) => "identify",
            Self::Given(_) => "given",
        }
    }
}

/// The controller's model G0 as a config gives it.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSource {
    /// Described in the config itself (a transfer matrix or a state space).
    Given(ModelSpec),
    /// A DMC's step-response table in a CSV (`[model] step_response`), read by the front
    /// end into [`ModelSpec::StepResponse`].
    StepResponse(StepResponseFile),
}

/// `[model] step_response`: a CSV with one column per channel, headed `CV:MV` with the
/// CV's and the MV's headers in the data, and optionally one index column; the rows are
/// the step response at samples 1, 2, … (or 0, 1, … when the index starts at 0, whose
/// row must then be zero).
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponseFile {
    /// The table, resolved against the config's directory.
    pub path: PathBuf,
    /// Per CV (in the order of data.y), whether it integrates (`[model] integrating`): its
    /// channels ramp beyond the table's end at their last slope.
    pub integrating: Vec<bool>,
}

/// A checked assessment configuration; paths are resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The configuration file itself, for messages.
    pub path: PathBuf,
    /// The sample time, in `time_unit`.
    pub sample_time: f64,
    /// The unit of the time column, the sample time and a continuous model's time.
    pub time_unit: TimeUnit,
    /// The loop's data.
    pub data: DataSpec,
    /// The controller's model G0.
    pub model: ModelSource,
    /// The MVs' operating point, when given.
    pub u_offset: Option<Vec<f64>>,
    /// The CVs' operating point, when given.
    pub y_offset: Option<Vec<f64>>,
    /// The DVs' operating point, when given.
    pub d_offset: Option<Vec<f64>>,
    /// The MV limits, when given.
    pub limits: Option<Limits>,
    /// Where S0 comes from.
    pub nominal: NominalConfig,
    /// The `[assess]` settings.
    pub settings: Settings,
    /// The base case for SQR, when given.
    pub base: Option<BaseSpec>,
}

impl Config {
    /// Every file the assessment reads: the config, the data, the step-response table,
    /// the nominal simulation and the base case.
    pub fn inputs(&self) -> Vec<&std::path::Path> {
        let mut inputs = vec![self.path.as_path(), self.data.path.as_path()];
        if let ModelSource::StepResponse(file) = &self.model {
            inputs.push(&file.path);
        }
        if let NominalConfig::Identify(identify) = &self.nominal {
            inputs.push(&identify.path);
        }
        if let Some(base) = &self.base {
            inputs.push(&base.path);
        }
        inputs
    }
}
