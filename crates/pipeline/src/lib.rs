//! The one assessment of nomsens: a segmented p × m record and its loop in, one typed
//! report out. A SISO loop is the 1 × 1 case; there is no other path.
//!
//! # How the pieces fit
//! - [`LoopSpec`] describes the loop as plain data: the controller's model G0
//!   ([`ModelSpec`]: a transfer matrix, continuous or discrete, or a discrete state space),
//!   its operating point and MV limits, and where S0 comes from ([`NominalSpec`]: the
//!   controller's realisation, [`ControllerSpec`], or for a 1 × 1 loop an identified T0 or
//!   given coefficients). [`System::new`] builds it: [`Model`] (G0, checked), [`Nominal`]
//!   (S0 with the spectral radius and orders of the nominal loop, the estimator's
//!   innovations filter and the [`Controller`] to replay).
//! - [`Record`] holds the signals in absolute units, one vector per channel, the segments
//!   concatenated; [`Settings`] are the validated `[assess]` settings; [`Provenance`] says
//!   where the record comes from.
//! - [`assess`] runs everything; [`Prepared`] splits it in two so that a front end can
//!   write the signals while the second half runs. The first half drops segments too short
//!   for the ACFs, judges each segment's start (at rest, settled elsewhere: its operating
//!   point, or in a transient: withheld), and computes ŷ = G0·(u − u_offset) + y_offset
//!   and y0 = y − S0·(y − ŷ) per segment from zero state. The second half replays the
//!   controller, estimates the model error and the matched Ivar of every CV (the verdict's
//!   index) and localises it, computes Ivar, the ACFs and the innovations' whiteness per
//!   CV, and applies the verdict's withholding rules.
//! - [`Report`] is the typed result (serde): per CV and per MV, the loop's
//!   [`LoopVerdict`] with [`Effect`] enums, the data quality, the replay, the channels,
//!   G0 and S0, warnings and notes; the signals ride along for `y0.csv` and the plots.
//!
//! No file is read or written here, and nothing is printed: the front ends (the `nomsens`
//! command, the Python module) read the files and render the report.
//!
//! # Example
//! A 1 × 1 DMC loop whose plant has 20 % more gain than the model, on a record made
//! here, assessed end to end; y0 is the nominal loop's response to the same set-point.
//! ```
//! use nomsens_lti::ContinuousTf;
//! use nomsens_mpc::{DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention};
//! use nomsens_pipeline::{
//!     ControllerSpec, DmcEstimator, DmcSpec, Domain, Effect, LoopSpec, ModelSpec, Names,
//!     NominalSpec, Provenance, Record, Settings, System, TimeRange, TimeStamp, TimeUnit,
//!     TransferElement, assess,
//! };
//!
//! let ts = 15.0;
//! let element = TransferElement { num: vec![3.04], den: vec![63.1, 1.0], dead_time: 0.0 };
//! let tuning = DmcSpec {
//!     prediction_horizon: 32,
//!     control_horizon: 8,
//!     model_horizon: ModelHorizon::Settled,
//!     settling_tolerance: 1e-6,
//!     cv_weights: vec![550.0],
//!     move_suppressions: vec![15_778.8],
//!     weight_convention: WeightConvention::Linear,
//!     estimator: DmcEstimator::Bias,
//!     preview: false,
//!     du_max: None,
//! };
//! let spec = LoopSpec {
//!     model: ModelSpec::Transfer { elements: vec![vec![element]], domain: Domain::Continuous },
//!     n_disturbances: 0,
//!     u_offset: None,
//!     y_offset: None,
//!     d_offset: None,
//!     limits: None,
//!     nominal: NominalSpec::Controller(ControllerSpec::Dmc(tuning)),
//! };
//! let system = System::new(&spec, ts)?;
//!
//! // The record: the same DMC on a plant of 20 % more gain, set-point steps.
//! let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?.zoh(ts)?;
//! let plant = ContinuousTf::new(vec![1.2 * 3.04], vec![63.1, 1.0])?.zoh(ts)?;
//! let dmc = MimoDmc::siso(
//!     DmcConfig {
//!         prediction_horizon: 32,
//!         control_horizon: 8,
//!         model_horizon: ModelHorizon::Settled,
//!         settling_tolerance: 1e-6,
//!         cv_weight: 550.0,
//!         move_suppression: 15_778.8,
//!         weight_convention: WeightConvention::Linear,
//!         estimator: Estimator::Bias,
//!         preview: false,
//!         constraints: None,
//!     },
//!     &model,
//! )?;
//! let n = 2000;
//! let r: Vec<f64> = (0..n).map(|k| if (k / 200) % 2 == 1 { 1.0 } else { 0.0 }).collect();
//! let run = nomsens_mpc::simulate_closed_loop(&dmc, &plant, &ExternalSignals::setpoint_only(&r))?;
//! let record = Record::new(
//!     Names::numbered(1, 1),
//!     (0..n).map(|k| k as f64 * ts).collect(),
//!     vec![run.setpoint.clone()],
//!     vec![run.input.clone()],
//!     vec![run.output.clone()],
//!     vec![n],
//! )?;
//! let provenance = Provenance {
//!     config: "<example>".into(),
//!     data: "<simulated>".into(),
//!     time_unit: TimeUnit::Seconds,
//!     time_range: TimeRange {
//!         first: TimeStamp::Number(0.0),
//!         last: TimeStamp::Number((n - 1) as f64 * ts),
//!         from_column: false,
//!     },
//!     warnings: Vec::new(),
//! };
//! let report = assess(record, &system, &Settings::default(), provenance)?;
//! let cv = &report.cvs[0];
//! // The controller that made the data is the configured one: its replay fits exactly.
//! let fit = report.controller_replay.as_ref().and_then(|r| r.fit_percent[0]);
//! assert!(fit.is_some_and(|f| f > 99.999));
//! // A noise-free record of a stronger plant: the verdict is confident, never green.
//! assert!(cv.effect.is_judged() && cv.effect != Effect::Negligible);
//! assert_eq!(report.verdict.effect, cv.effect);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod assess;
mod controller;
mod error;
mod innovations;
mod mismatch;
mod model;
mod nominal;
mod operating_point;
mod proposal;
mod record;
mod replay;
mod report;
mod settings;
mod system;
mod twin;
mod twin_plant;
mod verdict;

pub use assess::{Findings, Prepared, assess, notes};
pub use controller::{
    Controller, ControllerSpec, DmcEstimator, DmcSpec, Limits, LinearSpec, LqSpec,
};
pub use error::{Error, Place, Result};
pub use innovations::WHITENESS_LEVEL;
pub use model::{
    Discretized, Domain, MAX_STEP_COEFFICIENTS, Model, ModelReport, ModelSpec,
    NEGLIGIBLE_COEFFICIENT, StepReport, TfReport, TransferElement, discretize,
};
pub use nominal::{
    GivenKind, GivenSpec, IdentifySpec, IdentifyStructure, Nominal, NominalReport, NominalSpec,
};
pub use record::{
    BaseCase, Disturbances, Dropped, MAX_MAGNITUDE, Names, Provenance, Record, TimeRange,
    TimeStamp, TimeUnit, Zone,
};
pub use replay::{MIN_REPLAY_FIT_PERCENT, REPLAY_VERDICT_FIT};
pub use report::{
    Advice, Channel, ControllerReplay, CvReport, DataQuality, DvReport, Effect, Estimator,
    FittedTerms, Innovations, InputKind, Localisation, LoopVerdict, MatchedIvar, MvReport,
    OperatingPointSource, Oscillation, ProposalReport, ProposedChannel, Report, SaturationSource,
    Segment, Signals, Sqr, Start, Unjudged, UnjudgedCv, ZoneReport,
};
pub use settings::{MAX_ACF_LAGS, MAX_MODEL_ERROR_LENGTH, MAX_REPLICATES, Settings, SettingsSpec};
pub use system::{LoopSpec, System};
pub use verdict::loop_effect;
