//! The assessment configuration: TOML in, a checked [`AssessConfig`] out.
//!
//! Parsing is two passes. The first walks the raw TOML table against the schema below and
//! rejects any key nomsens does not know, naming it and suggesting the closest valid key
//! (serde's `deny_unknown_fields` would name the key but not guess what was meant). The
//! second deserialises into plain serde structs and checks values, resolving every path
//! relative to the configuration file, so that a config can be run from any directory.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::suggest::closest;

/// The keys each table of an assessment config may hold. Sub-tables are listed as keys too.
const ASSESS_SCHEMA: &[(&str, &[&str])] = &[
    ("", &["sample_time", "data", "model", "nominal", "assess"]),
    ("data", &["path", "r", "u", "y", "time"]),
    ("model", &["num", "den", "dead_time", "domain"]),
    ("nominal", &["source", "dmc", "identify", "given"]),
    (
        "nominal.dmc",
        &[
            "prediction_horizon",
            "control_horizon",
            "model_horizon",
            "settling_tolerance",
            "cv_weight",
            "move_suppression",
            "weight_convention",
            "estimator",
            "bias_gain",
            "disturbance_to_noise_ratio",
            "preview",
        ],
    ),
    (
        "nominal.identify",
        &[
            "path",
            "r",
            "y",
            "structure",
            "na",
            "nb",
            "nk",
            "length",
            "max_order",
        ],
    ),
    ("nominal.given", &["kind", "num", "den", "delay"]),
    (
        "assess",
        &[
            "acf_lags",
            "base",
            "base_column",
            "ivar_lower",
            "ivar_upper",
        ],
    ),
];

/// The keys of a batch manifest.
const MANIFEST_SCHEMA: &[(&str, &[&str])] = &[("", &["loop"]), ("loop", &["name", "config"])];

/// Reads a TOML file, checks its keys against `schema` and deserialises it.
fn read_toml<T: serde::de::DeserializeOwned>(
    path: &Path,
    schema: &[(&str, &[&str])],
) -> Result<(T, String)> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let syntax_error = |error: toml::de::Error| Error::ConfigSyntax {
        path: path.to_path_buf(),
        line: error.span().map(|span| line_of_offset(&text, span.start)),
        message: one_line(error.message()),
    };
    let table: toml::Table = toml::from_str(&text).map_err(syntax_error)?;
    check_keys(path, &text, &table, "", schema)?;
    let value: T = toml::from_str(&text).map_err(syntax_error)?;
    Ok((value, text))
}

/// Rejects keys that are not in the schema, recursing into known sub-tables and arrays of tables.
fn check_keys(
    path: &Path,
    text: &str,
    table: &toml::Table,
    prefix: &str,
    schema: &[(&str, &[&str])],
) -> Result<()> {
    let Some(&(_, known)) = schema.iter().find(|(name, _)| *name == prefix) else {
        return Ok(());
    };
    for (key, value) in table {
        if !known.contains(&key.as_str()) {
            return Err(Error::UnknownKey {
                path: path.to_path_buf(),
                line: line_of_key(text, key),
                table: if prefix.is_empty() {
                    "the top level".to_string()
                } else {
                    format!("[{prefix}]")
                },
                key: key.clone(),
                suggestion: closest(key, known.iter().copied()).map(str::to_string),
            });
        }
        let child = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(sub) => check_keys(path, text, sub, &child, schema)?,
            toml::Value::Array(items) => {
                for item in items {
                    if let toml::Value::Table(sub) = item {
                        check_keys(path, text, sub, &child, schema)?;
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The 1-based line holding byte `offset`.
fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// The first line that assigns `key` or opens a table named by it: good enough to point a
/// person at a typo, which is all it is used for.
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|line| {
            let line = line.trim_start();
            let assigns = line
                .strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with(['=', '.']));
            let header = line
                .trim_start_matches('[')
                .trim_end()
                .trim_end_matches(']');
            assigns || header.rsplit('.').next() == Some(key) && line.starts_with('[')
        })
        .map(|index| index + 1)
}

/// Collapses a parser message onto one line.
fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    sample_time: Option<f64>,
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
    r: Option<String>,
    u: Option<String>,
    y: Option<String>,
    time: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    num: Option<Vec<f64>>,
    den: Option<Vec<f64>>,
    dead_time: Option<f64>,
    domain: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNominal {
    source: Option<String>,
    dmc: Option<RawDmc>,
    identify: Option<RawIdentify>,
    given: Option<RawGiven>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDmc {
    prediction_horizon: Option<usize>,
    control_horizon: Option<usize>,
    model_horizon: Option<usize>,
    settling_tolerance: Option<f64>,
    cv_weight: Option<f64>,
    move_suppression: Option<f64>,
    weight_convention: Option<String>,
    estimator: Option<String>,
    bias_gain: Option<f64>,
    disturbance_to_noise_ratio: Option<f64>,
    preview: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIdentify {
    path: Option<String>,
    r: Option<String>,
    y: Option<String>,
    structure: Option<String>,
    na: Option<usize>,
    nb: Option<usize>,
    nk: Option<usize>,
    length: Option<usize>,
    max_order: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGiven {
    kind: Option<String>,
    num: Option<Vec<f64>>,
    den: Option<Vec<f64>>,
    delay: Option<usize>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAssess {
    acf_lags: Option<usize>,
    base: Option<String>,
    base_column: Option<String>,
    ivar_lower: Option<f64>,
    ivar_upper: Option<f64>,
}

/// Where the columns of a loop's CSV are.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnNames {
    /// Header of the set-point column (default `r`).
    pub set_point: String,
    /// Header of the controller output (manipulated variable) column (default `u`).
    pub input: String,
    /// Header of the measured output (controlled variable) column (default `y`).
    pub output: String,
    /// Header of the time column, and whether the user named it: a default `t` is used
    /// only when present, a named one must exist.
    pub time: Option<(String, bool)>,
}

/// The data of one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct DataSpec {
    /// The CSV file, resolved against the config's directory.
    pub path: PathBuf,
    /// The headers to read.
    pub columns: ColumnNames,
}

/// Which variable the model's coefficients are polynomials in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// Descending powers of s; discretised by ZOH at the sample time.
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
    /// Dead time in seconds (continuous) or whole samples' worth of seconds (discrete).
    pub dead_time: f64,
    /// The variable the coefficients are in.
    pub domain: Domain,
}

/// How the DMC weights enter its cost (METHOD.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightConvention {
    /// Textbook DMC: q = CV weight, λ = move suppression.
    Linear,
    /// MATLAB's MPC Toolbox: q = w_y², λ = w_Δu².
    Squared,
}

/// The DMC's disturbance estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EstimatorSpec {
    /// The standard output bias.
    Bias,
    /// A filtered bias with gain L in (0, 1].
    FilteredBias {
        /// The filter gain.
        gain: f64,
    },
}

/// The DMC tuning, from `[nominal.dmc]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DmcSpec {
    /// P.
    pub prediction_horizon: usize,
    /// M.
    pub control_horizon: usize,
    /// N, or `None` for "until the step response settles".
    pub model_horizon: Option<usize>,
    /// The settling tolerance that derives N (default 1e-6).
    pub settling_tolerance: f64,
    /// The CV weight.
    pub cv_weight: f64,
    /// The move suppression.
    pub move_suppression: f64,
    /// How the weights enter the cost.
    pub weight_convention: WeightConvention,
    /// The disturbance estimator.
    pub estimator: EstimatorSpec,
    /// Whether the controller sees future set-points.
    pub preview: bool,
}

/// The model structure fitted to a nominal closed-loop simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdentifyStructure {
    /// ARX r → y; orders `None` means automatic selection up to `max_order`.
    Arx {
        /// (na, nb, nk), or automatic.
        orders: Option<(usize, usize, usize)>,
    },
    /// FIR r → y; length `None` means automatic selection up to `max_order`.
    Fir {
        /// (length, nk), or automatic.
        orders: Option<(usize, usize)>,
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
    /// The model structure.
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
    Dmc(DmcSpec),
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
}

/// A checked assessment configuration; paths are resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct AssessConfig {
    /// The configuration file itself, for messages.
    pub path: PathBuf,
    /// The sample time in seconds.
    pub sample_time: f64,
    /// The loop's data.
    pub data: DataSpec,
    /// The controller's model G0.
    pub model: ModelSpec,
    /// Where S0 comes from.
    pub nominal: NominalSpec,
    /// Indices and diagnosis.
    pub assess: AssessSpec,
}

/// Checks required keys and value ranges of one config, naming the dotted key.
struct Checker<'a> {
    path: &'a Path,
    directory: PathBuf,
}

impl Checker<'_> {
    fn required<T>(&self, value: Option<T>, table: &str, key: &str, hint: &str) -> Result<T> {
        value.ok_or_else(|| Error::MissingKey {
            path: self.path.to_path_buf(),
            table: if table.is_empty() {
                "the top level".to_string()
            } else {
                format!("[{table}]")
            },
            key: key.to_string(),
            hint: if hint.is_empty() {
                String::new()
            } else {
                format!("; {hint}")
            },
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

    fn choice<'c>(&self, value: &str, field: &str, choices: &[&'c str]) -> Result<&'c str> {
        choices
            .iter()
            .copied()
            .find(|choice| *choice == value)
            .ok_or_else(|| {
                let suggestion = closest(value, choices.iter().copied())
                    .map(|c| format!(" (did you mean \"{c}\"?)"))
                    .unwrap_or_default();
                let listed: Vec<String> = choices.iter().map(|c| format!("\"{c}\"")).collect();
                self.invalid(
                    field,
                    format!(
                        "is \"{value}\"{suggestion}; it must be one of {}",
                        listed.join(", ")
                    ),
                )
            })
    }
}

/// The directory relative paths in `config_path` are resolved against.
fn directory_of(config_path: &Path) -> PathBuf {
    match config_path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => PathBuf::new(),
    }
}

impl AssessConfig {
    /// Reads and checks an assessment config.
    pub fn from_file(path: &Path) -> Result<Self> {
        let (raw, _text): (RawConfig, String) = read_toml(path, ASSESS_SCHEMA)?;
        let checker = Checker {
            path,
            directory: directory_of(path),
        };
        let c = &checker;
        let sample_time = c.positive(
            c.required(
                raw.sample_time,
                "",
                "sample_time",
                "set it to the sample time in seconds",
            )?,
            "sample_time",
        )?;

        let data = c.required(
            raw.data,
            "",
            "data",
            "add a [data] table with path = \"….csv\"",
        )?;
        let data_path = c.required(
            data.path,
            "data",
            "path",
            "set it to the CSV file with the loop's r, u, y",
        )?;
        let data = DataSpec {
            path: c.resolve(&data_path),
            columns: ColumnNames {
                set_point: data.r.unwrap_or_else(|| "r".to_string()),
                input: data.u.unwrap_or_else(|| "u".to_string()),
                output: data.y.unwrap_or_else(|| "y".to_string()),
                time: Some(match data.time {
                    Some(name) => (name, true),
                    None => ("t".to_string(), false),
                }),
            },
        };

        let model = c.required(
            raw.model,
            "",
            "model",
            "add a [model] table with the controller's model: num, den",
        )?;
        let domain = match model.domain.as_deref() {
            None => Domain::Continuous,
            Some(value) => match c.choice(value, "model.domain", &["continuous", "discrete"])? {
                "continuous" => Domain::Continuous,
                _ => Domain::Discrete,
            },
        };
        let dead_time = model.dead_time.unwrap_or(0.0);
        if !(dead_time.is_finite() && dead_time >= 0.0) {
            return Err(c.invalid(
                "model.dead_time",
                format!("must be a non-negative number of seconds, got {dead_time}"),
            ));
        }
        let model = ModelSpec {
            num: c.required(model.num, "model", "num", "give the numerator coefficients")?,
            den: c.required(
                model.den,
                "model",
                "den",
                "give the denominator coefficients",
            )?,
            dead_time,
            domain,
        };

        let nominal = c.required(
            raw.nominal,
            "",
            "nominal",
            "add a [nominal] table with source = \"dmc\", \"identify\" or \"given\"",
        )?;
        let source = c.required(
            nominal.source,
            "nominal",
            "source",
            "set it to \"dmc\", \"identify\" or \"given\"",
        )?;
        let nominal = match c.choice(&source, "nominal.source", &["dmc", "identify", "given"])? {
            "dmc" => {
                let dmc = c.required(nominal.dmc, "nominal", "dmc", "add a [nominal.dmc] table")?;
                NominalSpec::Dmc(check_dmc(c, dmc)?)
            }
            "identify" => {
                let identify = c.required(
                    nominal.identify,
                    "nominal",
                    "identify",
                    "add a [nominal.identify] table",
                )?;
                NominalSpec::Identify(check_identify(c, identify)?)
            }
            _ => {
                let given = c.required(
                    nominal.given,
                    "nominal",
                    "given",
                    "add a [nominal.given] table",
                )?;
                NominalSpec::Given(check_given(c, given)?)
            }
        };

        let raw_assess = raw.assess;
        let assess = AssessSpec {
            acf_lags: raw_assess.acf_lags.unwrap_or(30),
            base: raw_assess.base.map(|base| BaseSpec {
                path: c.resolve(&base),
                column: raw_assess
                    .base_column
                    .clone()
                    .unwrap_or_else(|| "y".to_string()),
            }),
            ivar_lower: raw_assess.ivar_lower.unwrap_or(0.95),
            ivar_upper: raw_assess.ivar_upper.unwrap_or(1.05),
        };
        if assess.acf_lags == 0 {
            return Err(c.invalid("assess.acf_lags", "must be at least 1"));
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
        Ok(Self {
            path: path.to_path_buf(),
            sample_time,
            data,
            model,
            nominal,
            assess,
        })
    }
}

fn check_dmc(c: &Checker<'_>, dmc: RawDmc) -> Result<DmcSpec> {
    const T: &str = "nominal.dmc";
    let prediction_horizon = c.required(
        dmc.prediction_horizon,
        T,
        "prediction_horizon",
        "give P in samples",
    )?;
    let control_horizon = c.required(
        dmc.control_horizon,
        T,
        "control_horizon",
        "give M in samples",
    )?;
    if control_horizon == 0 || control_horizon > prediction_horizon {
        return Err(c.invalid(
            "nominal.dmc.control_horizon",
            format!(
                "must be between 1 and prediction_horizon = {prediction_horizon}, got {control_horizon}"
            ),
        ));
    }
    let convention = c.required(
        dmc.weight_convention,
        T,
        "weight_convention",
        "set it to \"linear\" (textbook DMC) or \"squared\" (MATLAB MPC Toolbox), which read the same weights differently",
    )?;
    let weight_convention = match c.choice(
        &convention,
        "nominal.dmc.weight_convention",
        &["linear", "squared"],
    )? {
        "linear" => WeightConvention::Linear,
        _ => WeightConvention::Squared,
    };
    let estimator_name = dmc.estimator.as_deref().unwrap_or("bias");
    let estimator = match c.choice(
        estimator_name,
        "nominal.dmc.estimator",
        &["bias", "filtered_bias"],
    )? {
        "bias" => EstimatorSpec::Bias,
        _ => {
            let gain = match (dmc.bias_gain, dmc.disturbance_to_noise_ratio) {
                (Some(gain), None) => gain,
                (None, Some(ratio)) => {
                    let ratio = c.positive(ratio, "nominal.dmc.disturbance_to_noise_ratio")?;
                    nomsens_mpc::kalman_bias_gain(ratio)
                }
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
            EstimatorSpec::FilteredBias { gain }
        }
    };
    let settling_tolerance = match dmc.settling_tolerance {
        Some(value) => c.positive(value, "nominal.dmc.settling_tolerance")?,
        None => 1e-6,
    };
    Ok(DmcSpec {
        prediction_horizon,
        control_horizon,
        model_horizon: dmc.model_horizon,
        settling_tolerance,
        cv_weight: c.positive(
            c.required(dmc.cv_weight, T, "cv_weight", "give the CV (output) weight")?,
            "nominal.dmc.cv_weight",
        )?,
        move_suppression: {
            let value = c.required(
                dmc.move_suppression,
                T,
                "move_suppression",
                "give the move suppression λ",
            )?;
            if !(value.is_finite() && value >= 0.0) {
                return Err(c.invalid(
                    "nominal.dmc.move_suppression",
                    format!("must be a non-negative number, got {value}"),
                ));
            }
            value
        },
        weight_convention,
        estimator,
        preview: dmc.preview.unwrap_or(false),
    })
}

fn check_identify(c: &Checker<'_>, identify: RawIdentify) -> Result<IdentifySpec> {
    const T: &str = "nominal.identify";
    let path = c.required(
        identify.path,
        T,
        "path",
        "set it to a CSV of the nominal loop's simulated response (columns r, y)",
    )?;
    let structure = identify.structure.unwrap_or_else(|| "arx".to_string());
    let structure = match c.choice(&structure, "nominal.identify.structure", &["arx", "fir"])? {
        "arx" => IdentifyStructure::Arx {
            orders: match (identify.na, identify.nb, identify.nk) {
                (None, None, None) => None,
                (Some(na), Some(nb), nk) => Some((na, nb, nk.unwrap_or(1))),
                _ => {
                    return Err(c.invalid(
                        "nominal.identify",
                        "with structure = \"arx\" give both na and nb (nk defaults to 1), or none for automatic selection",
                    ));
                }
            },
        },
        _ => IdentifyStructure::Fir {
            orders: identify
                .length
                .map(|length| (length, identify.nk.unwrap_or(1))),
        },
    };
    if let IdentifyStructure::Fir { .. } = structure
        && (identify.na.is_some() || identify.nb.is_some())
    {
        return Err(c.invalid(
            "nominal.identify",
            "with structure = \"fir\" give length (and nk), not na/nb",
        ));
    }
    Ok(IdentifySpec {
        path: c.resolve(&path),
        set_point: identify.r.unwrap_or_else(|| "r".to_string()),
        output: identify.y.unwrap_or_else(|| "y".to_string()),
        structure,
        max_order: identify.max_order.unwrap_or(6),
    })
}

fn check_given(c: &Checker<'_>, given: RawGiven) -> Result<GivenSpec> {
    const T: &str = "nominal.given";
    let kind = c.required(given.kind, T, "kind", "set it to \"t0\" or \"s0\"")?;
    let kind = match c.choice(&kind, "nominal.given.kind", &["t0", "s0"])? {
        "t0" => GivenKind::Complementary,
        _ => GivenKind::Sensitivity,
    };
    Ok(GivenSpec {
        kind,
        num: c.required(
            given.num,
            T,
            "num",
            "give the coefficients in ascending powers of z^-1",
        )?,
        den: c.required(
            given.den,
            T,
            "den",
            "give the coefficients in ascending powers of z^-1",
        )?,
        delay: given.delay.unwrap_or(0),
    })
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

/// Reads a batch manifest: `[[loop]]` tables with `name` and `config`.
///
/// The manifest itself must be valid (every loop named, names unique and usable as
/// directory names); the loops' configs are only read when each loop runs, so one bad
/// config fails its loop, not the batch.
pub fn read_manifest(path: &Path) -> Result<Vec<LoopEntry>> {
    let (raw, _text): (RawManifest, String) = read_toml(path, MANIFEST_SCHEMA)?;
    let checker = Checker {
        path,
        directory: directory_of(path),
    };
    if raw.loops.is_empty() {
        return Err(checker.invalid(
            "loop",
            "is empty: add [[loop]] tables with name = \"…\" and config = \"….toml\"",
        ));
    }
    let mut entries = Vec::with_capacity(raw.loops.len());
    for (index, entry) in raw.loops.into_iter().enumerate() {
        let table = format!("loop #{}", index + 1);
        let name = checker.required(entry.name, &table, "name", "")?;
        let config = checker.required(entry.config, &table, "config", "")?;
        let usable = !name.is_empty()
            && name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
            && name != "."
            && name != "..";
        if !usable {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{name}\" must be letters, digits, '-', '_' or '.', since it names the loop's output directory"),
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
