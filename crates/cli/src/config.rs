//! The assessment configuration: TOML in, a checked [`AssessConfig`] out.
//!
//! The TOML is deserialised by serde into the private `Raw*` structs below, which are the
//! one source of the key names and of the defaults: an unknown key or value is reported by
//! serde with the list of valid ones, and `toml_error` turns that into a message with the
//! line and the closest valid name. The checks that serde cannot express (required keys
//! with a hint, ranges, limits that size allocations) follow in [`AssessConfig::from_file`],
//! which also resolves every path relative to the configuration file, so that a config can
//! be run from any directory.

use std::path::{Path, PathBuf};

use nomsens_lti::MAX_DELAY_SAMPLES;
use nomsens_mpc::{DmcConfig, Estimator, ModelHorizon, WeightConvention};
use serde::{Deserialize, Deserializer};

use crate::data::{BadValues, CsvOptions};
use crate::error::{Error, Result, bounded, quoted};
use crate::suggest::closest;
use crate::time::{TimeUnit, parse_iso};

mod multivariable;

pub use multivariable::{
    ControllerSpec, MimoModelSpec, MimoNominalSpec, MimoSystem, OffsetFreeLqSpec,
};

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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    sample_time: Option<f64>,
    #[serde(default)]
    time_unit: TimeUnit,
    data: Option<RawData>,
    model: Option<RawModel>,
    nominal: Option<RawNominal>,
    #[serde(default)]
    assess: RawAssess,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawData {
    path: Option<String>,
    #[serde(default = "default_r_names")]
    r: Names,
    #[serde(default = "default_u_names")]
    u: Names,
    #[serde(default = "default_y_names")]
    y: Names,
    time: Option<String>,
    delimiter: Option<DelimiterName>,
    decimal: Option<DecimalName>,
    #[serde(default)]
    skip_rows: usize,
    start: Option<toml::Value>,
    end: Option<toml::Value>,
    mode: Option<String>,
    auto: Option<Vec<String>>,
    #[serde(default)]
    bad_values: BadValuesName,
}

/// A field delimiter as written in a config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
enum DelimiterName {
    #[serde(rename = ",")]
    Comma,
    #[serde(rename = ";")]
    Semicolon,
    #[serde(rename = "\t")]
    Tab,
    #[serde(rename = "|")]
    Bar,
}

/// A decimal sign as written in a config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
enum DecimalName {
    #[serde(rename = ".")]
    Point,
    #[serde(rename = ",")]
    Comma,
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum BadValuesName {
    #[default]
    Error,
    DropSegment,
}

/// One column header (a SISO loop), or a list of them (one per CV or MV).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(crate) enum Names {
    One(String),
    Many(Vec<String>),
}

impl Names {
    fn is_list(&self) -> bool {
        matches!(self, Self::Many(_))
    }
    fn into_vec(self) -> Vec<String> {
        match self {
            Self::One(name) => vec![name],
            Self::Many(names) => names,
        }
    }
}

fn default_r_names() -> Names {
    Names::One(default_r())
}
fn default_u_names() -> Names {
    Names::One(default_u())
}
fn default_y_names() -> Names {
    Names::One(default_y())
}

fn default_r() -> String {
    "r".to_string()
}
fn default_u() -> String {
    "u".to_string()
}
fn default_y() -> String {
    "y".to_string()
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    num: Option<multivariable::Polynomials>,
    den: Option<multivariable::Polynomials>,
    dead_time: Option<multivariable::DeadTimes>,
    #[serde(default)]
    domain: Domain,
    a: Option<Vec<Vec<f64>>>,
    b: Option<Vec<Vec<f64>>>,
    c: Option<Vec<Vec<f64>>>,
    d: Option<Vec<Vec<f64>>>,
    u_offset: Option<multivariable::Values>,
    y_offset: Option<multivariable::Values>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Source {
    Dmc,
    Identify,
    Given,
    OffsetFreeLq,
    Controller,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNominal {
    source: Option<Source>,
    dmc: Option<RawDmc>,
    identify: Option<RawIdentify>,
    given: Option<RawGiven>,
    offset_free_lq: Option<multivariable::RawOffsetFreeLq>,
    controller: Option<multivariable::RawController>,
}

/// `nomsens_mpc::WeightConvention` as it is spelled in a config.
#[derive(Deserialize)]
#[serde(remote = "WeightConvention", rename_all = "lowercase")]
enum WeightConventionDef {
    Linear,
    Squared,
}

fn weight_convention<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> std::result::Result<Option<WeightConvention>, D::Error> {
    #[derive(Deserialize)]
    struct Wrapped(#[serde(with = "WeightConventionDef")] WeightConvention);
    Ok(Option::<Wrapped>::deserialize(deserializer)?.map(|Wrapped(convention)| convention))
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum EstimatorName {
    #[default]
    Bias,
    FilteredBias,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDmc {
    prediction_horizon: Option<usize>,
    control_horizon: Option<usize>,
    model_horizon: Option<usize>,
    #[serde(default = "default_settling_tolerance")]
    settling_tolerance: f64,
    cv_weight: Option<multivariable::Values>,
    move_suppression: Option<multivariable::Values>,
    u_min: Option<Vec<f64>>,
    u_max: Option<Vec<f64>>,
    #[serde(default, deserialize_with = "weight_convention")]
    weight_convention: Option<WeightConvention>,
    #[serde(default)]
    estimator: EstimatorName,
    bias_gain: Option<f64>,
    disturbance_to_noise_ratio: Option<f64>,
    #[serde(default)]
    preview: bool,
}

fn default_settling_tolerance() -> f64 {
    1e-6
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum StructureName {
    #[default]
    Arx,
    Fir,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIdentify {
    path: Option<String>,
    #[serde(default = "default_r")]
    r: String,
    #[serde(default = "default_y")]
    y: String,
    #[serde(default)]
    structure: StructureName,
    na: Option<usize>,
    nb: Option<usize>,
    nk: Option<usize>,
    length: Option<usize>,
    #[serde(default = "default_max_order")]
    max_order: usize,
}

fn default_max_order() -> usize {
    6
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum KindName {
    T0,
    S0,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGiven {
    kind: Option<KindName>,
    num: Option<Vec<f64>>,
    den: Option<Vec<f64>>,
    #[serde(default)]
    delay: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAssess {
    #[serde(default = "default_acf_lags")]
    acf_lags: usize,
    base: Option<String>,
    #[serde(default = "default_y")]
    base_column: String,
    #[serde(default = "default_ivar_lower")]
    ivar_lower: f64,
    #[serde(default = "default_ivar_upper")]
    ivar_upper: f64,
    model_error_length: Option<usize>,
    #[serde(default = "default_replicates")]
    bootstrap_replicates: usize,
    #[serde(default = "default_confidence")]
    confidence: f64,
    #[serde(default = "default_seed")]
    seed: u64,
}

impl Default for RawAssess {
    fn default() -> Self {
        Self {
            acf_lags: default_acf_lags(),
            base: None,
            base_column: default_y(),
            ivar_lower: default_ivar_lower(),
            ivar_upper: default_ivar_upper(),
            model_error_length: None,
            bootstrap_replicates: default_replicates(),
            confidence: default_confidence(),
            seed: default_seed(),
        }
    }
}

fn default_replicates() -> usize {
    nomsens_assess::EvidenceSettings::default().replicates
}

fn default_confidence() -> f64 {
    nomsens_assess::EvidenceSettings::default().confidence
}

fn default_seed() -> u64 {
    nomsens_assess::DEFAULT_SEED
}

fn default_acf_lags() -> usize {
    30
}
fn default_ivar_lower() -> f64 {
    0.95
}
fn default_ivar_upper() -> f64 {
    1.05
}

/// Where the columns of a loop's CSV are.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnNames {
    /// Headers of the set-point columns, one per CV in CV order (default `r`).
    pub set_points: Vec<String>,
    /// Headers of the controller output (manipulated variable) columns, one per MV
    /// (default `u`).
    pub inputs: Vec<String>,
    /// Headers of the measured output (controlled variable) columns, one per CV (default
    /// `y`).
    pub outputs: Vec<String>,
    /// Header of the time column, and whether the user named it: a default `t` is used
    /// only when present, a named one must exist.
    pub time: (String, bool),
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
}

/// Which variable the model's coefficients are polynomials in.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Domain {
    /// Descending powers of s; discretised by ZOH at the sample time.
    #[default]
    Continuous,
    /// Ascending powers of z⁻¹, at the sample time.
    Discrete,
}

/// The controller's model G0 as written in the config.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
    /// Dead time in the time unit (continuous), or a whole number of samples' worth of it
    /// (discrete).
    pub dead_time: f64,
    /// The variable the coefficients are in.
    pub domain: Domain,
    /// The input's operating point, subtracted from u (and from nothing else) so that the
    /// model sees deviation variables; `None`: detected from the record's start.
    pub u_offset: Option<f64>,
    /// The output's operating point, subtracted from y and r.
    pub y_offset: Option<f64>,
}

/// The model structure fitted to a nominal closed-loop simulation; orders left out are
/// selected automatically, nk defaults to the model's delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdentifyStructure {
    /// ARX r → y with (na, nb).
    Arx {
        /// (na, nb), or automatic.
        orders: Option<(usize, usize)>,
        /// The input delay, or the model's.
        nk: Option<usize>,
    },
    /// FIR r → y.
    Fir {
        /// The number of coefficients, or automatic.
        length: Option<usize>,
        /// The input delay, or the model's.
        nk: Option<usize>,
    },
}

/// `[nominal.identify]`: T0 identified from a nominal closed-loop simulation, S0 = 1 − T0.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifySpec {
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

/// Whether given coefficients are T0 or S0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GivenKind {
    /// The nominal complementary sensitivity; S0 = 1 − T0.
    Complementary,
    /// The nominal output sensitivity itself.
    Sensitivity,
}

/// `[nominal.given]`: coefficients in ascending powers of z⁻¹.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenSpec {
    /// T0 or S0.
    pub kind: GivenKind,
    /// Numerator.
    pub num: Vec<f64>,
    /// Denominator.
    pub den: Vec<f64>,
    /// Whole-sample input delay.
    pub delay: usize,
}

/// Where S0 comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum NominalSpec {
    /// Computed from the DMC's linear realisation (exact).
    Dmc(DmcConfig),
    /// Identified from a nominal closed-loop simulation.
    Identify(IdentifySpec),
    /// Given as coefficients.
    Given(GivenSpec),
}

/// A base case for SQR.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseSpec {
    /// The base case's CSV.
    pub path: PathBuf,
    /// The column holding the base-case output.
    pub column: String,
}

/// `[assess]`: indices and diagnosis settings.
#[derive(Debug, Clone, PartialEq)]
pub struct AssessSpec {
    /// Number of ACF lags (default 30).
    pub acf_lags: usize,
    /// Optional base case for SQR.
    pub base: Option<BaseSpec>,
    /// Ivar below this: the mismatch helps (default 0.95).
    pub ivar_lower: f64,
    /// Ivar above this: the mismatch degrades control (default 1.05).
    pub ivar_upper: f64,
    /// The FIR length of the model error ΔG in samples, for the matched Ivar; `None`: the
    /// model's memory (99 % of its impulse response) plus five samples, within 10..=60.
    pub model_error_length: Option<usize>,
    /// Bootstrap replicates of the set-point evidence (default 200).
    pub bootstrap_replicates: usize,
    /// The interval's coverage (default 0.95).
    pub confidence: f64,
    /// The bootstrap generator's seed.
    pub seed: u64,
}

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

/// The loop's model and nominal loop: the SISO forms (a transfer function; DMC, identified
/// or given S0), or the multivariable ones (a transfer matrix or state space; MIMO DMC,
/// offset-free LQ or a given linear controller), which also take a 1 × 1 loop.
#[derive(Debug, Clone, PartialEq)]
pub enum SystemSpec {
    /// One CV, one MV, in the SISO forms.
    Siso {
        /// The controller's model G0.
        model: Box<ModelSpec>,
        /// Where S0 comes from.
        nominal: Box<NominalSpec>,
    },
    /// Any shape, in the multivariable forms.
    Multivariable {
        /// The controller's model G0 (p × m).
        model: Box<MimoModelSpec>,
        /// The controller, whose linear realisation gives S0 and T_r.
        nominal: Box<MimoNominalSpec>,
    },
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

fn check_data(c: &Checker<'_>, data: RawData, multivariable: bool) -> Result<DataSpec> {
    let time_point = |value: Option<toml::Value>, key: &str| -> Result<Option<TimePoint>> {
        let field = format!("data.{key}");
        match value {
            None => Ok(None),
            Some(toml::Value::Integer(value)) => Ok(Some(TimePoint::Number(value as f64))),
            Some(toml::Value::Float(value)) if value.is_finite() => {
                Ok(Some(TimePoint::Number(value)))
            }
            Some(toml::Value::String(text)) => match text.trim().parse::<f64>() {
                Ok(value) if value.is_finite() => Ok(Some(TimePoint::Number(value))),
                _ => parse_iso(&text)
                    .map(|date_time| {
                        Some(TimePoint::DateTime {
                            seconds: date_time.seconds,
                            zoned: date_time.zoned,
                        })
                    })
                    .map_err(|reason| {
                        c.invalid(
                            &field,
                            format!(
                                "= \"{}\" is not a time-column value ({reason}); give a number in time_unit or an ISO 8601 date-time such as \"2026-11-01T06:00:00\"",
                                quoted(&text)
                            ),
                        )
                    }),
            },
            Some(toml::Value::Datetime(date_time)) => parse_iso(&date_time.to_string())
                .map(|date_time| {
                        Some(TimePoint::DateTime {
                            seconds: date_time.seconds,
                            zoned: date_time.zoned,
                        })
                    })
                .map_err(|reason| {
                    c.invalid(&field, format!("= {date_time} needs a date and a time of day ({reason})"))
                }),
            Some(other) => Err(c.invalid(
                &field,
                format!(
                    "must be a number or an ISO 8601 date-time, got {}",
                    other.type_str()
                ),
            )),
        }
    };
    let start = time_point(data.start, "start")?;
    let end = time_point(data.end, "end")?;
    if let (Some(start), Some(end)) = (start, end) {
        let ordered = match (start, end) {
            (TimePoint::Number(a), TimePoint::Number(b))
            | (TimePoint::DateTime { seconds: a, .. }, TimePoint::DateTime { seconds: b, .. }) => {
                a <= b
            }
            _ => {
                return Err(c.invalid(
                    "data.end",
                    "and data.start must both be numbers or both date-times",
                ));
            }
        };
        if !ordered {
            return Err(c.invalid("data.end", "is before data.start"));
        }
    }
    let mode = match (data.mode, data.auto) {
        (Some(column), auto) => {
            let auto = auto.unwrap_or_else(|| vec!["AUTO".to_string()]);
            if auto.is_empty() || auto.iter().any(|value| value.trim().is_empty()) {
                return Err(c.invalid(
                    "data.auto",
                    "must list the mode column's values that mean automatic, such as [\"AUTO\", \"CAS\"]",
                ));
            }
            Some(ModeSelection { column, auto })
        }
        (None, Some(_)) => {
            return Err(c.invalid(
                "data.auto",
                "needs data.mode, the column holding the controller's mode",
            ));
        }
        (None, None) => None,
    };
    let delimiter = data.delimiter.map(|name| match name {
        DelimiterName::Comma => b',',
        DelimiterName::Semicolon => b';',
        DelimiterName::Tab => b'\t',
        DelimiterName::Bar => b'|',
    });
    let decimal = data.decimal.map(|name| match name {
        DecimalName::Point => b'.',
        DecimalName::Comma => b',',
    });
    if delimiter == Some(b',') && decimal == Some(b',') {
        return Err(c.invalid(
            "data.decimal",
            "= \",\" cannot go with delimiter = \",\"; set delimiter to the file's (usually \";\")",
        ));
    }
    if multivariable {
        multivariable::check_names(c, &data.r, &data.u, &data.y)?;
    }
    Ok(DataSpec {
        path: c.resolve(&c.required(data.path, "data", "path", "the loop's CSV")?),
        columns: ColumnNames {
            set_points: data.r.into_vec(),
            inputs: data.u.into_vec(),
            outputs: data.y.into_vec(),
            time: match data.time {
                Some(name) => (name, true),
                None => ("t".to_string(), false),
            },
        },
        csv: CsvOptions {
            delimiter,
            decimal,
            skip_rows: data.skip_rows,
            bad_values: match data.bad_values {
                BadValuesName::Error => BadValues::Error,
                BadValuesName::DropSegment => BadValues::DropSegment,
            },
        },
        selection: Selection { start, end, mode },
    })
}

fn check_model(
    c: &Checker<'_>,
    model: RawModel,
    sample_time: f64,
    unit: TimeUnit,
) -> Result<ModelSpec> {
    multivariable::refuse_state_space_keys(c, &model)?;
    let dead_time = match model.dead_time {
        None => 0.0,
        Some(multivariable::DeadTimes::Scalar(value)) => value,
        Some(multivariable::DeadTimes::Matrix(_)) => {
            return Err(c.invalid(
                "model.dead_time",
                "is a matrix, but num and den are one transfer function; give one dead time",
            ));
        }
    };
    let unit = unit.symbol();
    if !(dead_time.is_finite() && dead_time >= 0.0) {
        return Err(c.invalid(
            "model.dead_time",
            format!("must be a non-negative time in time_unit ({unit}), got {dead_time}"),
        ));
    }
    let samples = dead_time / sample_time;
    // Checked here, before anything is sized by it: the delay becomes a shift register.
    if samples > MAX_DELAY_SAMPLES as f64 {
        return Err(c.invalid(
            "model.dead_time",
            format!(
                "= {dead_time} {unit} is {samples:.3e} samples of {sample_time} {unit}; at most {MAX_DELAY_SAMPLES} samples are supported"
            ),
        ));
    }
    if model.domain == Domain::Discrete
        && (samples - samples.round()).abs() > 1e-9 * samples.max(1.0)
    {
        let (below, above) = (samples.floor(), samples.ceil());
        return Err(c.invalid(
            "model.dead_time",
            format!(
                "= {dead_time} {unit} is {samples:.4} samples of {sample_time} {unit}, but a discrete model's dead time is a whole number of samples, given in {unit}: write dead_time = {} ({below} samples) or {} ({above} samples)",
                below * sample_time,
                above * sample_time
            ),
        ));
    }
    let mut offsets = [None, None];
    for (slot, (key, value)) in offsets.iter_mut().zip([
        ("model.u_offset", model.u_offset),
        ("model.y_offset", model.y_offset),
    ]) {
        *slot = match value {
            None => None,
            Some(multivariable::Values::Scalar(v)) if v.is_finite() => Some(v),
            Some(multivariable::Values::Scalar(_)) => {
                return Err(c.invalid(key, "must be a finite number (in the data's units)"));
            }
            Some(multivariable::Values::List(_)) => {
                return Err(c.invalid(
                    key,
                    "is a list, but the loop has one MV and one CV; give one number",
                ));
            }
        };
    }
    let siso = |value: Option<multivariable::Polynomials>, key: &str, hint: &str| {
        match c.required(value, "model", key, hint)? {
            multivariable::Polynomials::Siso(coefficients) => Ok(coefficients),
            multivariable::Polynomials::Mimo(_) => Err(c.invalid(
                &format!("model.{key}"),
                "is a transfer matrix, but [data] names one r, u and y column; list the columns, one per CV and MV",
            )),
        }
    };
    Ok(ModelSpec {
        num: siso(model.num, "num", "the numerator coefficients")?,
        den: siso(model.den, "den", "the denominator coefficients")?,
        dead_time,
        domain: model.domain,
        u_offset: offsets[0],
        y_offset: offsets[1],
    })
}

fn check_nominal(c: &Checker<'_>, nominal: RawNominal) -> Result<NominalSpec> {
    let hint = "\"dmc\", \"identify\", \"given\", \"offset_free_lq\" or \"controller\"";
    Ok(
        match c.required(nominal.source, "nominal", "source", hint)? {
            // Routed to the multivariable forms before this.
            Source::OffsetFreeLq | Source::Controller => unreachable_source(c)?,
            Source::Dmc => NominalSpec::Dmc(check_dmc(
                c,
                c.required(nominal.dmc, "nominal", "dmc", "a [nominal.dmc] table")?,
            )?),
            Source::Identify => NominalSpec::Identify(check_identify(
                c,
                c.required(
                    nominal.identify,
                    "nominal",
                    "identify",
                    "a [nominal.identify] table",
                )?,
            )?),
            Source::Given => NominalSpec::Given(check_given(
                c,
                c.required(nominal.given, "nominal", "given", "a [nominal.given] table")?,
            )?),
        },
    )
}

fn unreachable_source(c: &Checker<'_>) -> Result<NominalSpec> {
    Err(c.invalid(
        "nominal.source",
        "needs the multivariable forms of [data] and [model]",
    ))
}

fn check_dmc(c: &Checker<'_>, dmc: RawDmc) -> Result<DmcConfig> {
    const T: &str = "nominal.dmc";
    let prediction_horizon = c.required(dmc.prediction_horizon, T, "prediction_horizon", "P")?;
    let control_horizon = c.required(dmc.control_horizon, T, "control_horizon", "M")?;
    if control_horizon == 0 || control_horizon > prediction_horizon {
        return Err(c.invalid(
            "nominal.dmc.control_horizon",
            format!(
                "must be between 1 and prediction_horizon = {prediction_horizon}, got {control_horizon}"
            ),
        ));
    }
    let weight_convention = c.required(
        dmc.weight_convention,
        T,
        "weight_convention",
        "\"linear\" (textbook DMC) or \"squared\" (MATLAB MPC Toolbox), which read the same weights differently",
    )?;
    let estimator = match dmc.estimator {
        EstimatorName::Bias => Estimator::Bias,
        EstimatorName::FilteredBias => {
            let gain = match (dmc.bias_gain, dmc.disturbance_to_noise_ratio) {
                (Some(gain), None) => gain,
                (None, Some(ratio)) => nomsens_mpc::kalman_bias_gain(
                    c.positive(ratio, "nominal.dmc.disturbance_to_noise_ratio")?,
                ),
                _ => {
                    return Err(c.invalid(
                        "nominal.dmc.estimator",
                        "= \"filtered_bias\" needs exactly one of bias_gain (L in (0, 1]) or disturbance_to_noise_ratio (Kalman gain)",
                    ));
                }
            };
            if !(gain > 0.0 && gain <= 1.0) {
                return Err(c.invalid(
                    "nominal.dmc.bias_gain",
                    format!("must be in (0, 1], got {gain}"),
                ));
            }
            Estimator::FilteredBias { gain }
        }
    };
    if dmc.u_min.is_some() || dmc.u_max.is_some() {
        return Err(c.invalid(
            "nominal.dmc.u_min",
            "(and u_max) are for a multivariable loop; a SISO DMC's saturation is read from the record",
        ));
    }
    let scalar = |value: multivariable::Values, key: &str| match value {
        multivariable::Values::Scalar(v) => Ok(v),
        multivariable::Values::List(_) => Err(c.invalid(
            &format!("nominal.dmc.{key}"),
            "is a list, but the loop has one MV and one CV; give one number",
        )),
    };
    let cv_weight = scalar(
        c.required(dmc.cv_weight, T, "cv_weight", "the CV (output) weight")?,
        "cv_weight",
    )?;
    let move_suppression = scalar(
        c.required(dmc.move_suppression, T, "move_suppression", "λ")?,
        "move_suppression",
    )?;
    if !(move_suppression.is_finite() && move_suppression >= 0.0) {
        return Err(c.invalid(
            "nominal.dmc.move_suppression",
            format!("must be a non-negative number, got {move_suppression}"),
        ));
    }
    Ok(DmcConfig {
        prediction_horizon,
        control_horizon,
        model_horizon: dmc
            .model_horizon
            .map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
        settling_tolerance: c.positive(dmc.settling_tolerance, "nominal.dmc.settling_tolerance")?,
        cv_weight: c.positive(cv_weight, "nominal.dmc.cv_weight")?,
        move_suppression,
        weight_convention,
        estimator,
        preview: dmc.preview,
        constraints: None,
    })
}

fn check_identify(c: &Checker<'_>, identify: RawIdentify) -> Result<IdentifySpec> {
    let path = c.required(
        identify.path,
        "nominal.identify",
        "path",
        "a CSV of the nominal loop's simulated response (columns r, y)",
    )?;
    let structure = match identify.structure {
        StructureName::Arx => {
            if identify.length.is_some() {
                return Err(c.invalid(
                    "nominal.identify.length",
                    "is for structure = \"fir\"; an ARX model takes na, nb (and nk)",
                ));
            }
            match (identify.na, identify.nb) {
                (None, None) => IdentifyStructure::Arx {
                    orders: None,
                    nk: identify.nk,
                },
                (Some(na), Some(nb)) => {
                    if nb == 0 {
                        return Err(c.invalid(
                            "nominal.identify.nb",
                            "must be at least 1 (the number of numerator coefficients)",
                        ));
                    }
                    IdentifyStructure::Arx {
                        orders: Some((na, nb)),
                        nk: identify.nk,
                    }
                }
                _ => {
                    return Err(c.invalid(
                        "nominal.identify",
                        "with structure = \"arx\" give both na and nb (nk defaults to the model's delay), or neither for automatic selection",
                    ));
                }
            }
        }
        StructureName::Fir => {
            if identify.na.is_some() || identify.nb.is_some() {
                return Err(c.invalid(
                    "nominal.identify",
                    "with structure = \"fir\" give length (and nk), not na/nb",
                ));
            }
            if identify.length == Some(0) {
                return Err(c.invalid(
                    "nominal.identify.length",
                    "must be at least 1 (the number of FIR coefficients)",
                ));
            }
            IdentifyStructure::Fir {
                length: identify.length,
                nk: identify.nk,
            }
        }
    };
    if !(1..=MAX_IDENTIFY_ORDER).contains(&identify.max_order) {
        return Err(c.invalid(
            "nominal.identify.max_order",
            format!(
                "must be between 1 and {MAX_IDENTIFY_ORDER}, got {}",
                identify.max_order
            ),
        ));
    }
    Ok(IdentifySpec {
        path: c.resolve(&path),
        set_point: identify.r,
        output: identify.y,
        structure,
        max_order: identify.max_order,
    })
}

fn check_given(c: &Checker<'_>, given: RawGiven) -> Result<GivenSpec> {
    const T: &str = "nominal.given";
    let coefficients = "the coefficients in ascending powers of z^-1";
    if given.delay > MAX_DELAY_SAMPLES {
        return Err(c.invalid(
            "nominal.given.delay",
            format!(
                "= {} samples; at most {MAX_DELAY_SAMPLES} are supported",
                given.delay
            ),
        ));
    }
    Ok(GivenSpec {
        kind: match c.required(given.kind, T, "kind", "\"t0\" or \"s0\"")? {
            KindName::T0 => GivenKind::Complementary,
            KindName::S0 => GivenKind::Sensitivity,
        },
        num: c.required(given.num, T, "num", coefficients)?,
        den: c.required(given.den, T, "den", coefficients)?,
        delay: given.delay,
    })
}

fn check_assess(c: &Checker<'_>, assess: RawAssess) -> Result<AssessSpec> {
    if !(1..=MAX_ACF_LAGS).contains(&assess.acf_lags) {
        return Err(c.invalid(
            "assess.acf_lags",
            format!(
                "must be between 1 and {MAX_ACF_LAGS}, got {}",
                assess.acf_lags
            ),
        ));
    }
    if !(assess.ivar_lower > 0.0 && assess.ivar_lower <= 1.0) {
        return Err(c.invalid(
            "assess.ivar_lower",
            format!("must be in (0, 1], got {}", assess.ivar_lower),
        ));
    }
    if !(assess.ivar_upper.is_finite() && assess.ivar_upper >= 1.0) {
        return Err(c.invalid(
            "assess.ivar_upper",
            format!("must be at least 1, got {}", assess.ivar_upper),
        ));
    }
    if assess
        .model_error_length
        .is_some_and(|l| !(1..=MAX_MODEL_ERROR_LENGTH).contains(&l))
    {
        return Err(c.invalid(
            "assess.model_error_length",
            format!(
                "must be between 1 and {MAX_MODEL_ERROR_LENGTH} samples, got {}",
                assess.model_error_length.unwrap_or(0)
            ),
        ));
    }
    let min = nomsens_assess::MIN_REPLICATES;
    if !(min..=MAX_REPLICATES).contains(&assess.bootstrap_replicates) {
        return Err(c.invalid(
            "assess.bootstrap_replicates",
            format!(
                "must be between {min} and {MAX_REPLICATES}, got {}",
                assess.bootstrap_replicates
            ),
        ));
    }
    if !(assess.confidence > 0.5 && assess.confidence < 1.0) {
        return Err(c.invalid(
            "assess.confidence",
            format!("must lie in (0.5, 1), got {}", assess.confidence),
        ));
    }
    Ok(AssessSpec {
        acf_lags: assess.acf_lags,
        base: assess.base.map(|base| BaseSpec {
            path: c.resolve(&base),
            column: assess.base_column,
        }),
        ivar_lower: assess.ivar_lower,
        ivar_upper: assess.ivar_upper,
        model_error_length: assess.model_error_length,
        bootstrap_replicates: assess.bootstrap_replicates,
        confidence: assess.confidence,
        seed: assess.seed,
    })
}

/// Checks required keys and value ranges of one config, naming the dotted key.
struct Checker<'a> {
    path: &'a Path,
    directory: PathBuf,
}

impl<'a> Checker<'a> {
    fn new(path: &'a Path) -> Self {
        let directory = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::new(),
        };
        Self { path, directory }
    }

    /// `value`, or an error naming the key and what to set it to.
    fn required<T>(&self, value: Option<T>, table: &str, key: &str, hint: &str) -> Result<T> {
        value.ok_or_else(|| Error::MissingKey {
            path: self.path.to_path_buf(),
            table: table_name(table),
            key: key.to_string(),
            hint: format!("; set it to {hint}"),
        })
    }

    fn invalid(&self, field: &str, requirement: impl Into<String>) -> Error {
        Error::InvalidSetting {
            path: self.path.to_path_buf(),
            field: field.to_string(),
            requirement: requirement.into(),
        }
    }

    fn positive(&self, value: f64, field: &str) -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.invalid(field, format!("must be a positive number, got {value}")))
        }
    }

    fn resolve(&self, file: &str) -> PathBuf {
        self.directory.join(file)
    }
}

/// `[table]`, or "the top level".
fn table_name(table: &str) -> String {
    if table.is_empty() {
        "the top level".to_string()
    } else {
        format!("[{table}]")
    }
}

/// Reads a TOML file into `T`.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|error| toml_error(path, &text, &error))
}

/// A TOML or serde error as a message a person can act on.
///
/// Serde names an unknown key or value together with every valid one (`unknown field
/// `pth`, expected one of `path`, `r`, …`), so the struct and enum definitions above are
/// the only list of names; this picks the closest for a "did you mean".
fn toml_error(path: &Path, text: &str, error: &toml::de::Error) -> Error {
    let start = error.span().map(|span| span.start.min(text.len()));
    let line = start.map(|offset| text[..offset].matches('\n').count() + 1);
    let message = error.message();
    if let Some((key, expected)) = unknown_name(message, "unknown field `") {
        return Error::UnknownKey {
            path: path.to_path_buf(),
            line,
            table: table_name(&start.map_or_else(String::new, |offset| table_at(text, offset))),
            key: quoted(&key),
            suggestion: closest(&key, expected.iter().map(String::as_str)).map(str::to_string),
        };
    }
    if let Some((value, expected)) = unknown_name(message, "unknown variant `") {
        let suggestion = closest(&value, expected.iter().map(String::as_str))
            .map(|name| format!(" (did you mean \"{name}\"?)"))
            .unwrap_or_default();
        let listed: Vec<String> = expected
            .iter()
            .map(|name| format!("\"{}\"", name.escape_default()))
            .collect();
        return Error::ConfigSyntax {
            path: path.to_path_buf(),
            line,
            message: format!(
                "{}is \"{}\"{suggestion}; it must be one of {}",
                start.map_or_else(String::new, |offset| key_at(text, offset)),
                quoted(&value),
                listed.join(", ")
            ),
        };
    }
    Error::ConfigSyntax {
        path: path.to_path_buf(),
        line,
        message: bounded(
            &message.split_whitespace().collect::<Vec<_>>().join(" "),
            200,
        ),
    }
}

/// From serde's "unknown field `x`, expected one of `a`, `b`" (or "expected `a` or `b`"),
/// the name `x` and the valid names.
fn unknown_name(message: &str, prefix: &str) -> Option<(String, Vec<String>)> {
    let rest = &message[message.find(prefix)? + prefix.len()..];
    let (name, rest) = rest.split_once('`')?;
    let expected = rest
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    Some((name.to_string(), expected))
}

/// The dotted name of the table that holds byte `offset`: the last `[header]` before it
/// (`[[loop]]` gives `loop`), or the top level.
fn table_at(text: &str, offset: usize) -> String {
    text[..offset]
        .lines()
        .rev()
        .map(str::trim)
        .find(|line| line.starts_with('['))
        .map(|line| {
            let line = line.split('#').next().unwrap_or(line).trim();
            line.trim_matches(['[', ']', ' ']).to_string()
        })
        .unwrap_or_default()
}

/// "`table.key` " for the assignment on the line holding byte `offset`, or nothing.
fn key_at(text: &str, offset: usize) -> String {
    let line_start = text[..offset].rfind('\n').map_or(0, |index| index + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let table = table_at(text, line_start);
    match line.split_once('=') {
        Some((key, _)) if !key.trim().is_empty() => {
            let key = key.trim();
            let dotted = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            format!("`{}` ", quoted(&dotted))
        }
        _ => String::new(),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    #[serde(rename = "loop", default)]
    loops: Vec<RawLoopEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLoopEntry {
    name: Option<String>,
    config: Option<String>,
}

/// One loop of a batch manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopEntry {
    /// The loop's name: its row in the summary and its output sub-directory.
    pub name: String,
    /// Its assessment config, resolved against the manifest's directory.
    pub config: PathBuf,
}

/// Names a loop cannot have: the batch's own output files.
pub const RESERVED_LOOP_NAMES: &[&str] = &["summary.csv"];

/// Reads a batch manifest: `[[loop]]` tables with `name` and `config`.
///
/// The manifest itself must be valid (every loop named, names unique and usable as
/// directory names, none of them the batch's own output files); the loops' configs are
/// only read when each loop runs, so one bad config fails its loop, not the batch.
pub fn read_manifest(path: &Path) -> Result<Vec<LoopEntry>> {
    let raw: RawManifest = read_toml(path)?;
    let checker = Checker::new(path);
    if raw.loops.is_empty() {
        return Err(checker.invalid(
            "loop",
            "is empty: add [[loop]] tables with name = \"…\" and config = \"….toml\"",
        ));
    }
    let mut entries = Vec::with_capacity(raw.loops.len());
    for (index, entry) in raw.loops.into_iter().enumerate() {
        let table = format!("loop #{}", index + 1);
        let name = checker.required(entry.name, &table, "name", "the loop's name")?;
        let config = checker.required(entry.config, &table, "config", "its config file")?;
        let usable = !name.is_empty()
            && name.len() <= 200
            && name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
            && name != "."
            && name != "..";
        if !usable {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{}\" must be 1 to 200 letters, digits, '-', '_' or '.', since it names the loop's output directory", quoted(&name)),
            ));
        }
        if RESERVED_LOOP_NAMES
            .iter()
            .any(|reserved| reserved.eq_ignore_ascii_case(&name))
        {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{name}\" is the name of the batch's summary file; choose another"),
            ));
        }
        if entries.iter().any(|e: &LoopEntry| e.name == name) {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{name}\" is used twice; loop names must be unique"),
            ));
        }
        entries.push(LoopEntry {
            name,
            config: checker.resolve(&config),
        });
    }
    Ok(entries)
}
