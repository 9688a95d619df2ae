//! The configuration schema as written in TOML (one schema for every loop: a SISO loop's
//! scalars are the 1 × 1 spelling of the lists and matrices): the serde `Raw*` structs, the enums of
//! names a value may take and the `default_*` functions, the one source of the key names
//! and of the defaults.

use nomsens_mpc::WeightConvention;
use serde::{Deserialize, Deserializer};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawConfig {
    pub(super) sample_time: Option<f64>,
    #[serde(default)]
    pub(super) time_unit: TimeUnitName,
    pub(super) data: Option<RawData>,
    pub(super) model: Option<RawModel>,
    pub(super) nominal: Option<RawNominal>,
    #[serde(default)]
    pub(super) assess: RawAssess,
    /// Zone-controlled CVs, keyed by their header of `data.y` (none by default).
    pub(super) zones: Option<std::collections::BTreeMap<String, RawZone>>,
}

/// One `[zones.CV]` table: the CV's low and high limits, each a column's header or a
/// constant (an end not given is open).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawZone {
    pub(super) low: Option<RawLimit>,
    pub(super) high: Option<RawLimit>,
}

/// A zone limit as written: a constant, or the header of a column.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum RawLimit {
    Constant(f64),
    Column(String),
}

/// `time_unit` as written.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
pub(super) enum TimeUnitName {
    #[default]
    #[serde(rename = "s")]
    Seconds,
    #[serde(rename = "min")]
    Minutes,
    #[serde(rename = "h")]
    Hours,
}

/// `[model] domain` as written.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum DomainName {
    #[default]
    Continuous,
    Discrete,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawData {
    pub(super) path: Option<String>,
    /// The set-points' headers: by default `r`, or none when every CV has a zone.
    pub(super) r: Option<Names>,
    #[serde(default = "default_u_names")]
    pub(super) u: Names,
    #[serde(default = "default_y_names")]
    pub(super) y: Names,
    /// The measured disturbances' (DVs') headers, none by default.
    pub(super) d: Option<Names>,
    pub(super) time: Option<String>,
    pub(super) delimiter: Option<DelimiterName>,
    pub(super) decimal: Option<DecimalName>,
    #[serde(default)]
    pub(super) skip_rows: usize,
    pub(super) start: Option<toml::Value>,
    pub(super) end: Option<toml::Value>,
    #[serde(default)]
    pub(super) exclude: Vec<RawWindow>,
    pub(super) mode: Option<String>,
    pub(super) auto: Option<Vec<String>>,
    #[serde(default)]
    pub(super) bad_values: BadValuesName,
}

/// One `[[data.exclude]]` table: a period left out of the assessment.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawWindow {
    pub(super) start: Option<toml::Value>,
    pub(super) end: Option<toml::Value>,
}

/// A field delimiter as written in a config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub(super) enum DelimiterName {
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
pub(super) enum DecimalName {
    #[serde(rename = ".")]
    Point,
    #[serde(rename = ",")]
    Comma,
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum BadValuesName {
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
    pub(crate) fn into_vec(self) -> Vec<String> {
        match self {
            Self::One(name) => vec![name],
            Self::Many(names) => names,
        }
    }
}

fn default_u_names() -> Names {
    Names::One(default_u())
}
fn default_y_names() -> Names {
    Names::One(default_y())
}

pub(super) fn default_r() -> String {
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
pub(super) struct RawModel {
    pub(super) num: Option<Polynomials>,
    pub(super) den: Option<Polynomials>,
    pub(super) dead_time: Option<DeadTimes>,
    pub(super) domain: Option<DomainName>,
    pub(super) a: Option<Vec<Vec<f64>>>,
    pub(super) b: Option<Vec<Vec<f64>>>,
    pub(super) c: Option<Vec<Vec<f64>>>,
    pub(super) d: Option<Vec<Vec<f64>>>,
    pub(super) step_response: Option<String>,
    pub(super) integrating: Option<Names>,
    pub(super) u_offset: Option<Values>,
    pub(super) y_offset: Option<Values>,
    pub(super) d_offset: Option<Values>,
}

/// `num` or `den`: one polynomial (a 1 × 1 loop), or a p × m matrix of them.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum Polynomials {
    One(Vec<f64>),
    Matrix(Vec<Vec<Vec<f64>>>),
}

/// `dead_time`: one time (a 1 × 1 loop), or a p × m matrix.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum DeadTimes {
    Scalar(f64),
    Matrix(Vec<Vec<f64>>),
}

/// A number (for every channel), or a list of them (one per CV or MV).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum Values {
    Scalar(f64),
    List(Vec<f64>),
}

/// `[nominal.offset_free_lq]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOffsetFreeLq {
    pub(super) bd: Option<Vec<Vec<f64>>>,
    pub(super) cd: Option<Vec<Vec<f64>>>,
    pub(super) kalman_gain: Option<Vec<Vec<f64>>>,
    pub(super) output_weight: Option<Vec<Vec<f64>>>,
    pub(super) input_weight: Option<Vec<Vec<f64>>>,
    pub(super) u_min: Option<Values>,
    pub(super) u_max: Option<Values>,
}

/// `[nominal.controller]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawController {
    pub(super) a: Option<Vec<Vec<f64>>>,
    pub(super) b_r: Option<Vec<Vec<f64>>>,
    pub(super) b_y: Option<Vec<Vec<f64>>>,
    pub(super) c: Option<Vec<Vec<f64>>>,
    pub(super) d_r: Option<Vec<Vec<f64>>>,
    pub(super) d_y: Option<Vec<Vec<f64>>>,
    pub(super) u_min: Option<Values>,
    pub(super) u_max: Option<Values>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Source {
    Dmc,
    Identify,
    Given,
    OffsetFreeLq,
    Controller,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawNominal {
    pub(super) source: Option<Source>,
    pub(super) dmc: Option<RawDmc>,
    pub(super) identify: Option<RawIdentify>,
    pub(super) given: Option<RawGiven>,
    pub(super) offset_free_lq: Option<RawOffsetFreeLq>,
    pub(super) controller: Option<RawController>,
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
pub(super) enum EstimatorName {
    #[default]
    Bias,
    FilteredBias,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDmc {
    pub(super) prediction_horizon: Option<usize>,
    pub(super) control_horizon: Option<usize>,
    pub(super) model_horizon: Option<usize>,
    #[serde(default = "default_settling_tolerance")]
    pub(super) settling_tolerance: f64,
    pub(super) cv_weight: Option<Values>,
    pub(super) move_suppression: Option<Values>,
    pub(super) u_min: Option<Values>,
    pub(super) u_max: Option<Values>,
    pub(super) du_max: Option<Values>,
    #[serde(default, deserialize_with = "weight_convention")]
    pub(super) weight_convention: Option<WeightConvention>,
    #[serde(default)]
    pub(super) estimator: EstimatorName,
    pub(super) bias_gain: Option<Values>,
    pub(super) disturbance_to_noise_ratio: Option<f64>,
    #[serde(default)]
    pub(super) preview: bool,
}

fn default_settling_tolerance() -> f64 {
    1e-6
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum StructureName {
    #[default]
    Arx,
    Fir,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIdentify {
    pub(super) path: Option<String>,
    #[serde(default = "default_r")]
    pub(super) r: String,
    #[serde(default = "default_y")]
    pub(super) y: String,
    #[serde(default)]
    pub(super) structure: StructureName,
    pub(super) na: Option<usize>,
    pub(super) nb: Option<usize>,
    pub(super) nk: Option<usize>,
    pub(super) length: Option<usize>,
    #[serde(default = "default_max_order")]
    pub(super) max_order: usize,
}

fn default_max_order() -> usize {
    6
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum KindName {
    T0,
    S0,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGiven {
    pub(super) kind: Option<KindName>,
    pub(super) num: Option<Vec<f64>>,
    pub(super) den: Option<Vec<f64>>,
    #[serde(default)]
    pub(super) delay: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAssess {
    #[serde(default = "default_acf_lags")]
    pub(super) acf_lags: usize,
    pub(super) base: Option<String>,
    pub(super) base_column: Option<Names>,
    #[serde(default = "default_ivar_lower")]
    pub(super) ivar_lower: f64,
    #[serde(default = "default_ivar_upper")]
    pub(super) ivar_upper: f64,
    pub(super) model_error_length: Option<usize>,
    #[serde(default = "default_replicates")]
    pub(super) bootstrap_replicates: usize,
    #[serde(default = "default_confidence")]
    pub(super) confidence: f64,
    #[serde(default = "default_seed")]
    pub(super) seed: u64,
}

impl Default for RawAssess {
    fn default() -> Self {
        Self {
            acf_lags: default_acf_lags(),
            base: None,
            base_column: None,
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
    nomsens_pipeline::SettingsSpec::default().bootstrap_replicates
}

fn default_confidence() -> f64 {
    nomsens_pipeline::SettingsSpec::default().confidence
}

fn default_seed() -> u64 {
    nomsens_pipeline::SettingsSpec::default().seed
}

fn default_acf_lags() -> usize {
    nomsens_pipeline::SettingsSpec::default().acf_lags
}
fn default_ivar_lower() -> f64 {
    nomsens_pipeline::SettingsSpec::default().ivar_lower
}
fn default_ivar_upper() -> f64 {
    nomsens_pipeline::SettingsSpec::default().ivar_upper
}
