//! The checked configuration types: what a config's tables mean once their keys are
//! checked and their paths resolved.

use std::path::PathBuf;

use nomsens_mpc::DmcConfig;
use serde::Deserialize;

use super::multivariable::{MimoModelSpec, MimoNominalSpec};
use crate::data::CsvOptions;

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
