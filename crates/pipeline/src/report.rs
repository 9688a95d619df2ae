//! The typed report model: what an assessment found, serialised by serde as
//! `report.json`. Verdicts are enums; a front end renders the rest.

use serde::Serialize;

use crate::model::ModelReport;
use crate::nominal::NominalReport;
use crate::record::{TimeRange, TimeUnit};

/// What the mismatch does to control at the current tuning, for one CV or the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// The whole interval of the matched Ivar within the thresholds: the mismatch does
    /// not matter for control.
    Negligible,
    /// The whole interval above the upper threshold: the mismatch degrades control.
    Degrades,
    /// The whole interval below the lower threshold: the mismatch happens to help.
    Helps,
    /// The data do not decide (the interval straddles a threshold, the evidence could not
    /// be formed, or the verdict is withheld).
    Inconclusive,
    /// No set-point moves: the model error is not identifiable from the record, and Ivar
    /// is not defined.
    NotDefined,
}

impl Effect {
    /// Whether this is a verdict on the mismatch (degrades, helps, negligible).
    pub fn is_judged(self) -> bool {
        matches!(self, Self::Negligible | Self::Degrades | Self::Helps)
    }

    /// The effect as the report spells it: `negligible`, `degrades`, `helps`,
    /// `inconclusive`, `not_defined`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Negligible => "negligible",
            Self::Degrades => "degrades",
            Self::Helps => "helps",
            Self::Inconclusive => "inconclusive",
            Self::NotDefined => "not_defined",
        }
    }
}

impl std::fmt::Display for Effect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a CV could not be judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Unjudged {
    /// Its set-point never moves (regulation data).
    RegulationData,
    /// The interval straddles a threshold.
    IntervalStraddles,
    /// The matched Ivar could not be estimated (see the warnings).
    NoEvidence,
    /// The record starts in a transient: the indices carry a start-up transient.
    StartsInTransient,
    /// The configured controller does not reproduce the recorded moves: S0 is not this
    /// loop's.
    ControllerMismatch,
    /// Its control error y − r (or the nominal one, y0 − r) is constant: the set-point
    /// tracks the measurement, and Ivar is not defined.
    ConstantControlError,
}

/// A CV that could not be judged, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnjudgedCv {
    /// The CV.
    pub cv: String,
    /// Why.
    pub reason: Unjudged,
}

/// The loop's verdict over its CVs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopVerdict {
    /// `degrades` when any CV degrades; else `inconclusive` when any CV could not be
    /// judged (`not_defined` when none could, for want of set-point moves); else `helps`
    /// when any CV helps, else `negligible`.
    pub effect: Effect,
    /// The CVs that could not be judged.
    pub unjudged: Vec<UnjudgedCv>,
    /// Sentences an engineer can act on: the verdict, where the mismatch sits, what
    /// withholds it.
    pub sentences: Vec<String>,
}

/// Which nominal twin the matched Ivar compares the loop with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Twin {
    /// The linear twin y − S0·(ΔĜ·u + ĉ): the controller's unconstrained law.
    Linear,
    /// The replay twin: the configured controller itself, its limits included, run on G0
    /// under the disturbance the data show with the estimated model error removed.
    Replay,
}

/// The matched Ivar with its bootstrap interval: the index the verdict rests on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MatchedIvar {
    /// var(y − r)/var(y_nom − r), y_nom the nominal twin under the same disturbances
    /// (`twin`), ΔG estimated by instrumental variables.
    pub index: f64,
    /// The interval's lower end.
    pub lower: f64,
    /// The interval's upper end.
    pub upper: f64,
    /// The interval's coverage.
    pub confidence: f64,
    /// The model error's FIR length L_g in samples.
    pub model_error_length: usize,
    /// The bootstrap's block length in samples.
    pub block_length: usize,
    /// The bootstrap replicates run.
    pub replicates: usize,
    /// The twin: `linear`, or `replay` for a controller that holds limits of its own.
    pub twin: Twin,
}

impl From<&nomsens_assess::Evidence> for MatchedIvar {
    fn from(e: &nomsens_assess::Evidence) -> Self {
        Self {
            twin: Twin::Linear,
            index: e.index(),
            lower: e.lower(),
            upper: e.upper(),
            confidence: e.confidence(),
            model_error_length: e.model_error_length(),
            block_length: e.block_length(),
            replicates: e.replicates(),
        }
    }
}

/// Where an ACF first changes sign and how negative it gets (an oscillation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Oscillation {
    /// The first lag at which the ACF is negative.
    pub first_sign_change: usize,
    /// The lag of the most negative value of the first negative lobe.
    pub most_negative_lag: usize,
    /// That value.
    pub most_negative_value: f64,
}

impl From<nomsens_assess::Oscillation> for Oscillation {
    fn from(o: nomsens_assess::Oscillation) -> Self {
        Self {
            first_sign_change: o.first_sign_change,
            most_negative_lag: o.most_negative_lag,
            most_negative_value: o.most_negative_value,
        }
    }
}

/// Whose one-step prediction errors the regulation check tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// The output bias (DMC's, and any controller's that corrects its model by the last
    /// output error): white only for a random-walk output disturbance.
    OutputBias,
    /// A filtered bias (a first-order disturbance model).
    FilteredBias,
    /// A Kalman predictor on a disturbance-augmented model (the offset-free LQ's).
    KalmanPredictor,
}

/// The regulation check of one CV: the controller's one-step prediction errors
/// (innovations), each segment from its own start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Innovations {
    /// Whose innovations.
    pub estimator: Estimator,
    /// Their root mean square, in the CV's units: the prediction error's level, which the
    /// record measures whether or not the set-point moves.
    pub rms: f64,
    /// The Ljung–Box statistic Q over `lags` lags (pooled ACF, lags within segments).
    pub statistic: f64,
    /// The lags (degrees of freedom of χ²).
    pub lags: usize,
    /// P(χ²_lags ≥ Q).
    pub p_value: f64,
    /// Whether p ≥ 0.05: the innovations look white, as the estimator's disturbance model
    /// predicts.
    pub white: bool,
}

/// SQR against a base case (the paper's Table 5).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sqr {
    /// Σ (y0 − y_base)².
    pub sum: f64,
    /// Σ / n.
    pub mean: f64,
    /// n.
    pub n_samples: usize,
    /// Where the base case comes from.
    pub base: String,
}

/// What a record would need for the matched Ivar's interval to decide.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Advice {
    /// The interval's width now.
    pub width: f64,
    /// The width that would decide: the interval inside one side of the nearest
    /// threshold (twice the index's distance to it).
    pub target_width: f64,
    /// The set-point moves of the record.
    pub moves: usize,
    /// Their mean absolute step size, in the set-point's units.
    pub step_size: f64,
    /// The moves of this size needed at the noise level measured: widths scale as
    /// 1/√moves, so moves·(width/target_width)².
    pub moves_needed: f64,
    /// The record's duration in days.
    pub days: f64,
    /// The days of data at the record's rate of moves that `moves_needed` takes.
    pub days_needed: f64,
}

/// One CV's findings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CvReport {
    /// The CV (its y column).
    pub name: String,
    /// Its set-point (its r column).
    pub set_point: String,
    /// Samples at which the set-point changes.
    pub set_point_moves: usize,
    /// Ivar = var(y − r)/var(y0 − r) (eq. 14); null when the set-point never moves. For a
    /// zone-controlled CV the variance ratio of its zone violation against the replay
    /// twin's (`zone`).
    pub ivar: Option<f64>,
    /// The matched Ivar and its interval; null where not defined or not estimable.
    pub matched_ivar: Option<MatchedIvar>,
    /// var(y − r), population variance (divided by n); for a zone CV the variance of
    /// its zone violation.
    pub var_control_error: f64,
    /// var(y0 − r), population variance; for a zone CV the variance of the replay twin's
    /// zone violation (of y0's when no twin could be run).
    pub var_nominal_control_error: f64,
    /// The ±1.96/√n band of the ACFs.
    pub acf_band: f64,
    /// ACF of y − r at lags 0..=acf_lags; null when y − r is constant.
    pub acf_y: Option<Vec<f64>>,
    /// ACF of y0 − r at lags 0..=acf_lags; null when y0 − r is constant.
    pub acf_y0: Option<Vec<f64>>,
    /// Oscillation in y − r, if any.
    pub oscillation_y: Option<Oscillation>,
    /// Oscillation in y0 − r, if any.
    pub oscillation_y0: Option<Oscillation>,
    /// The zone of a zone-controlled CV (null for a CV at its set-point).
    pub zone: Option<ZoneReport>,
    /// The verdict for this CV (after the withholding rules).
    pub effect: Effect,
    /// Why it could not be judged, when it could not.
    pub unjudged: Option<Unjudged>,
    /// The regulation check.
    pub innovations: Innovations,
    /// What a record would need to decide, when the interval straddles a threshold.
    pub advice: Option<Advice>,
    /// SQR against the base case, when one is given.
    pub sqr: Option<Sqr>,
    /// Sentences an engineer can act on.
    pub sentences: Vec<String>,
}

/// A zone-controlled CV's zone, and how the loop and its replay twin keep to it. Its
/// indices (`ivar`, `matched_ivar`, the ACFs, the variances) are those of the zone
/// violation y − clamp(y, low, high) against the twin's (docs/method.md §9).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneReport {
    /// The low limit: a column's header, or the constant (`-inf` for none).
    pub low: String,
    /// The high limit (`inf` for none).
    pub high: String,
    /// The share of samples (0–1) the loop spends outside its zone.
    pub time_outside: f64,
    /// The share the replay twin spends outside (null when it could not be run).
    pub twin_time_outside: Option<f64>,
    /// The variance of the loop's zone violation.
    pub violation_variance: f64,
    /// The variance of the twin's zone violation (null when it could not be run).
    pub twin_violation_variance: Option<f64>,
}

/// One MV's findings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MvReport {
    /// The MV (its u column).
    pub name: String,
    /// The share of samples (0–1) at which it sits at a limit.
    pub saturated_fraction: f64,
}

/// One measured disturbance (DV, a feedforward input of G0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DvReport {
    /// The DV (its d column).
    pub name: String,
    /// Whether it moves within a segment assessed: a DV that holds still identifies none
    /// of its channels, which are then left out of `channels`.
    pub moving: bool,
}

/// What drives a channel of G0: an MV or a measured disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum InputKind {
    /// A manipulated variable (data.u).
    Mv,
    /// A measured disturbance (data.d).
    Dv,
}

/// One channel of the localisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Channel {
    /// The CV.
    pub cv: String,
    /// The input: an MV, or a DV when `kind` says so.
    pub mv: String,
    /// Whether the input is an MV or a DV.
    pub kind: InputKind,
    /// The matched Ivar this channel's estimated error alone would give, on the CV it
    /// moves most: what ranks the channels.
    pub harm: f64,
    /// √max(0, ‖Δŝ‖₂² − noise_norm²) over the (floored) ‖s0‖₂: the estimated model
    /// error's step response, its estimation noise removed, relative to the model's.
    pub score: f64,
    /// ‖Δŝ‖₂.
    pub mismatch_norm: f64,
    /// √tr Cov(Δŝ), the estimation noise's size in the same norm.
    pub noise_norm: f64,
    /// ‖s0‖₂, the model's step response over the same window.
    pub model_norm: f64,
}

/// A channel's terms as fitted to its estimated model error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FittedTerms {
    /// The gain ratio, plant over model.
    pub gain_ratio: f64,
    /// The added dead time in samples (negative: the model's is too long).
    pub dead_time_samples: f64,
    /// The time-constant ratio, plant over model.
    pub time_constant_ratio: f64,
}

/// One channel's proposal: the model's channel corrected in process terms
/// (`nomsens_assess::propose_channels`). For a channel consistent with the model the
/// terms are 1, 0 and 1 and the intervals contain them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProposedChannel {
    /// The CV.
    pub cv: String,
    /// The input: an MV, or a DV when `kind` says so.
    pub mv: String,
    /// Whether the input is an MV or a DV.
    pub kind: InputKind,
    /// Whether the channel is proposed for change: the data resolve its error (an interval
    /// excludes no change) and a CV degrades.
    pub changed: bool,
    /// Whether the data resolve its error, whether or not a CV degrades.
    pub resolved: bool,
    /// The proposed gain ratio.
    pub gain_ratio: f64,
    /// Its interval.
    pub gain_ratio_interval: [f64; 2],
    /// The proposed added dead time, in samples.
    pub dead_time_samples: f64,
    /// Its interval, in samples.
    pub dead_time_interval: [f64; 2],
    /// The proposed added dead time in `time_unit`.
    pub dead_time: f64,
    /// The proposed time-constant ratio.
    pub time_constant_ratio: f64,
    /// Its interval.
    pub time_constant_interval: [f64; 2],
    /// The largest distance of a fitted term from no change in units of its interval's
    /// half-width (above one: changed); null when infinite.
    pub evidence: Option<f64>,
    /// The share of the corrected step response the fitted terms leave unexplained
    /// (√ of the misfit over ‖ŝ‖²).
    pub misfit: f64,
    /// The terms fitted, whether or not the channel is changed.
    pub fitted: FittedTerms,
}

/// What to change in the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProposalReport {
    /// The intervals' simultaneous confidence, over every channel's three terms.
    pub confidence: f64,
    /// The bootstrap replicates the intervals come from.
    pub replicates: usize,
    /// Whether a CV degrades: only then are channels proposed for change.
    pub harm_shown: bool,
    /// Every channel the model has, CV by CV.
    pub channels: Vec<ProposedChannel>,
}

/// Whether the data separate the channels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Localisation {
    /// The variance inflation 1/(1 − ρ²) of the worst-separated MV (null when infinite).
    pub input_condition: Option<f64>,
    /// The set-points that change over the record.
    pub moving_set_points: usize,
    /// Whether the channels of one CV can be told apart.
    pub separable: bool,
    /// The model error's window W in samples.
    pub model_error_length: usize,
}

/// How a segment starts, which decides its operating point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// At rest at the operating point in force.
    AtRest,
    /// Steady elsewhere: its means are its operating point.
    Settled,
    /// In a transient: withheld from the assessment (or, when every segment is, no
    /// verdict).
    Moving,
}

/// Where the operating point comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatingPointSource {
    /// Given (a config's `[model] u_offset`/`y_offset`).
    Given,
    /// The means of the record's settled start.
    Estimated,
    /// Given or estimated, and re-estimated where a later segment starts settled
    /// elsewhere.
    PerSegment,
    /// None: the record is in deviation variables.
    None,
}

/// One segment of the record assessed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    /// Its first sample in the record as given (after segments dropped as too short).
    pub start_sample: usize,
    /// Its samples.
    pub samples: usize,
    /// How it starts.
    pub start: Start,
    /// Whether it was withheld from the assessment (it starts in a transient while other
    /// segments do not).
    pub withheld: bool,
    /// The MVs' operating point subtracted in it.
    pub u_offset: Vec<f64>,
    /// The CVs' operating point subtracted in it.
    pub y_offset: Vec<f64>,
    /// The DVs' operating point subtracted in it (empty without DVs).
    pub d_offset: Vec<f64>,
}

/// Where saturation is judged from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SaturationSource {
    /// The controller's MV limits.
    Limits,
    /// The recorded extremes of each MV (no limits known): runs of at least three samples
    /// at an extreme that is hit again and again.
    RecordedExtremes,
}

/// What the record looks like, before any verdict: whether the verdict can be trusted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataQuality {
    /// Samples that entered the indices.
    pub samples_used: usize,
    /// Segments assessed (each from its own start).
    pub segments: usize,
    /// Segments dropped as too short (and their samples).
    pub segments_dropped: usize,
    /// The samples of the dropped segments.
    pub samples_dropped: usize,
    /// Segments withheld because they start in a transient.
    pub segments_withheld: usize,
    /// Every segment considered, in order.
    pub segment_starts: Vec<Segment>,
    /// Whether every segment assessed starts at rest or settled (not moving).
    pub starts_at_rest: bool,
    /// Where the operating point comes from.
    pub operating_point: OperatingPointSource,
    /// The MVs' operating point of the first segment assessed.
    pub u_offset: Vec<f64>,
    /// The CVs' operating point of the first segment assessed.
    pub y_offset: Vec<f64>,
    /// The DVs' operating point of the first segment assessed (empty without DVs).
    pub d_offset: Vec<f64>,
    /// The share of samples at which any MV sits at a limit.
    pub saturated_fraction: f64,
    /// Where saturation is judged from.
    pub saturation_source: SaturationSource,
}

/// The configured controller replayed on the record: does it make the recorded moves?
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerReplay {
    /// The controller (`dmc`, `offset_free_lq`, `controller`).
    pub controller: String,
    /// Per MV, the NRMSE fit in percent of the replayed moves to the recorded ones (100:
    /// the controller reproduces u; null where not defined).
    pub fit_percent: Vec<Option<f64>>,
    /// The samples replayed.
    pub samples: usize,
    /// Why a fit is not defined, or why there is no replay.
    pub reason: Option<String>,
}

/// The signals of the record assessed (not in the JSON: `y0.csv` and the plots).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Signals {
    /// The time of each sample, in the time unit.
    pub time: Vec<f64>,
    /// r per CV.
    pub set_points: Vec<Vec<f64>>,
    /// u per MV.
    pub inputs: Vec<Vec<f64>>,
    /// y per CV.
    pub outputs: Vec<Vec<f64>>,
    /// ŷ = G0·(u − u_offset) + y_offset per CV.
    pub model_outputs: Vec<Vec<f64>>,
    /// y0 = y − S0·(y − ŷ) per CV.
    pub nominal_outputs: Vec<Vec<f64>>,
    /// The segments' lengths.
    pub segment_lengths: Vec<usize>,
}

/// Everything one assessment found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The nomsens version that wrote the report.
    pub nomsens_version: String,
    /// The loop's description.
    pub config: String,
    /// The data.
    pub data: String,
    /// Samples assessed.
    pub n_samples: usize,
    /// The sample time, in `time_unit`.
    pub sample_time: f64,
    /// The unit of the sample time and the time axis.
    pub time_unit: TimeUnit,
    /// The first and last samples assessed.
    pub time_range: TimeRange,
    /// The ACFs' largest lag.
    pub acf_lags: usize,
    /// The threshold below which the mismatch helps.
    pub ivar_lower: f64,
    /// The threshold above which the mismatch degrades control.
    pub ivar_upper: f64,
    /// The loop's verdict.
    pub verdict: LoopVerdict,
    /// Per CV, in order.
    pub cvs: Vec<CvReport>,
    /// Per MV, in order.
    pub mvs: Vec<MvReport>,
    /// Per measured disturbance (DV), in order (empty without DVs).
    pub dvs: Vec<DvReport>,
    /// The channels ranked by harm, the most harmful first (empty when the model error could not
    /// be estimated).
    pub channels: Vec<Channel>,
    /// Whether the data separate the channels (null when not estimated).
    pub localisation: Option<Localisation>,
    /// What to change: each channel's error in process terms (null when not estimated).
    pub proposal: Option<ProposalReport>,
    /// The record's quality.
    pub data_quality: DataQuality,
    /// The controller replayed on the record (null when S0 does not come from a
    /// controller).
    pub controller_replay: Option<ControllerReplay>,
    /// The controller's model G0.
    pub g0: ModelReport,
    /// The nominal loop and S0.
    pub nominal: NominalReport,
    /// What may make the verdict untrustworthy: each a sentence naming the cause and what
    /// to do.
    pub warnings: Vec<String>,
    /// Caveats that hold for every report.
    pub notes: Vec<String>,
    /// The signals.
    #[serde(skip)]
    pub signals: Signals,
}
