//! The configuration schema as written in TOML: the serde `Raw*` structs, the enums of
//! names a value may take and the `default_*` functions, the one source of the key names
//! and of the defaults.

use nomsens_mpc::WeightConvention;
use serde::{Deserialize, Deserializer};

use super::multivariable;
use super::spec::Domain;
use crate::time::TimeUnit;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawConfig {
    pub(super) sample_time: Option<f64>,
    #[serde(default)]
    pub(super) time_unit: TimeUnit,
    pub(super) data: Option<RawData>,
    pub(super) model: Option<RawModel>,
    pub(super) nominal: Option<RawNominal>,
    #[serde(default)]
    pub(super) assess: RawAssess,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawData {
    pub(super) path: Option<String>,
    #[serde(default = "default_r_names")]
    pub(super) r: Names,
    #[serde(default = "default_u_names")]
    pub(super) u: Names,
    #[serde(default = "default_y_names")]
    pub(super) y: Names,
    pub(super) time: Option<String>,
    pub(super) delimiter: Option<DelimiterName>,
    pub(super) decimal: Option<DecimalName>,
    #[serde(default)]
    pub(super) skip_rows: usize,
    pub(super) start: Option<toml::Value>,
    pub(super) end: Option<toml::Value>,
    pub(super) mode: Option<String>,
    pub(super) auto: Option<Vec<String>>,
    #[serde(default)]
    pub(super) bad_values: BadValuesName,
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
    pub(super) fn is_list(&self) -> bool {
        matches!(self, Self::Many(_))
    }
    pub(super) fn into_vec(self) -> Vec<String> {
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
pub(super) struct RawModel {
    pub(super) num: Option<multivariable::Polynomials>,
    pub(super) den: Option<multivariable::Polynomials>,
    pub(super) dead_time: Option<multivariable::DeadTimes>,
    #[serde(default)]
    pub(super) domain: Domain,
    pub(super) a: Option<Vec<Vec<f64>>>,
    pub(super) b: Option<Vec<Vec<f64>>>,
    pub(super) c: Option<Vec<Vec<f64>>>,
    pub(super) d: Option<Vec<Vec<f64>>>,
    pub(super) u_offset: Option<multivariable::Values>,
    pub(super) y_offset: Option<multivariable::Values>,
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
    pub(super) offset_free_lq: Option<multivariable::RawOffsetFreeLq>,
    pub(super) controller: Option<multivariable::RawController>,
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
    pub(super) cv_weight: Option<multivariable::Values>,
    pub(super) move_suppression: Option<multivariable::Values>,
    pub(super) u_min: Option<Vec<f64>>,
    pub(super) u_max: Option<Vec<f64>>,
    #[serde(default, deserialize_with = "weight_convention")]
    pub(super) weight_convention: Option<WeightConvention>,
    #[serde(default)]
    pub(super) estimator: EstimatorName,
    pub(super) bias_gain: Option<f64>,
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
    #[serde(default = "default_y")]
    pub(super) base_column: String,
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
