//! Model-plant mismatch assessment by the nominal sensitivity: what the loop would have
//! done without mismatch, and how much the mismatch matters at the current tuning.
//!
//! The crate works on recorded data only; it knows nothing about MPC (any linear
//! controller will do) and depends on `nomsens-lti` for systems and simulation and on
//! `nomsens-ident` for the identified S0 and the Badwe et al. comparison.
//!
//! - [`RecordedLoop`]: the validated record r, u, y and ŷ = G0·u (given, or simulated from
//!   a [`NominalModel`]).
//! - [`NominalSensitivity`]: S0, the nominal output sensitivity, from the controller's
//!   linear realisation (exact, S0 = 1/(1 + G0·C_y)), from T0 as 1 − T0 (the paper's
//!   eq. 4, exact for one-degree-of-freedom controllers), or from coefficients.
//! - The nominal output y0 = y − S0·(y − ŷ) (eq. 4): [`RecordedLoop::nominal_output`]
//!   in three passes, or [`NominalOutputFilter`] in one pass from u and y into a
//!   caller's buffer.
//! - Indices: [`variance_index`] (Ivar, eq. 14), [`Autocorrelation`] with its
//!   ±1.96/√n band, [`squared_residual`] (SQR, Table 5).
//! - [`complementary_from_set_point_experiment`] and
//!   [`sensitivity_from_disturbance_experiment`]: S0 identified (ARX, `nomsens-ident`) from
//!   nominal closed-loop data, as the paper recommends, and
//!   [`identify_sensitivity_from_set_point`], the whole procedure with order selection.
//! - [`badwe_nominal_output`]: the Badwe et al. (2010) estimate (eqs. 15–17) for comparison.
//! - [`diagnose`]: Section 3's diagnosis with user-set [`DiagnosisSettings`] and sentences
//!   an engineer can act on.
//! - Multivariable loops are the general case: [`RecordedLoop::multivariable`] holds one
//!   channel per CV and MV, [`NominalSensitivity`] is p × p, and
//!   [`NominalOutputFilter::nominal_output_channels`] gives y0 per CV (SISO is the 1 × 1
//!   case, on the SISO kernels). [`mismatch_evidence_channels`] estimates the model error
//!   ΔG of every channel and the matched Ivar of every CV; [`localise_mismatch`] ranks the
//!   channels and says whether the data can separate them; [`propose_channels`] puts each
//!   channel's error in a step test's terms (gain ratio, added dead time, time-constant
//!   ratio, with simultaneous intervals); [`saturation`] counts samples
//!   at MV limits; [`ljung_box_segmented`] of the innovations ([`bias_innovations`],
//!   [`filtered_bias_innovations`], [`filter_innovations`]) is the regulation check on
//!   records whose set-points do not move.
//!
//! # Why y0 is exact
//! For a linear controller u = C_r·r − C_y·y, y − y0 = S0·(y − ŷ) holds as an identity,
//! with y0 the response of the nominal loop to the same r (`docs/method.md`, §2). Unmeasured
//! output disturbances and noise are removed from y0 too, so Ivar > 1 can come from them.
//!
//! # Example
//! An integral controller on the paper's model 3.04/(63.1 s + 1) at 15 s, with a plant
//! of 20 % more gain. The nominal output equals the nominal loop's response.
//! ```
//! use nomsens_assess::{NominalModel, NominalSensitivity, RecordedLoop, variance_index};
//! use nomsens_lti::{ContinuousTf, DiscreteTf};
//!
//! let ts = 15.0;
//! let model_tf = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?.zoh(ts)?;
//! let model = NominalModel::from_tf(&model_tf)?;
//! let (a, b) = (-model_tf.den()[1], model_tf.num()[0]);
//! let ki = 0.1;
//! // C_y = ki / (1 − z⁻¹): u(k) = u(k−1) + ki·(r(k) − y(k)), a one-degree-of-freedom loop.
//! let controller = DiscreteTf::new(vec![ki], vec![1.0, -1.0], ts)?;
//! let sensitivity = NominalSensitivity::from_loop_tf(&model, &controller)?;
//!
//! // A set-point step at k = 10 (Ivar needs a set-point that changes).
//! let r: Vec<f64> = (0..200).map(|k| if k < 10 { 0.0 } else { 1.0 }).collect();
//! let run = |gain: f64| {
//!     let (mut y, mut u) = (vec![0.0; 200], vec![0.0; 200]);
//!     for k in 0..200 {
//!         let (y_prev, u_prev) = if k > 0 { (y[k - 1], u[k - 1]) } else { (0.0, 0.0) };
//!         y[k] = a * y_prev + gain * b * u_prev;
//!         u[k] = u_prev + ki * (r[k] - y[k]);
//!     }
//!     (y, u)
//! };
//! let (y, u) = run(1.2);
//! let (y_nominal, _) = run(1.0);
//!
//! let data = RecordedLoop::with_model(&r, &u, &y, &model)?;
//! let y0 = data.nominal_output(&sensitivity)?;
//! assert!(y0.iter().zip(&y_nominal).all(|(a, b)| (a - b).abs() < 1e-12));
//! let ivar = variance_index(&r, &y, &y0)?;
//! assert!(ivar > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod badwe;
mod channels;
mod diagnosis;
mod error;
mod evidence;
mod identify;
mod indices;
mod integrating;
mod localise;
mod nominal_output;
mod proposal;
mod quality;
mod rational;
mod record;
mod saturation;
mod split;
mod systems;
mod whiteness;

pub use badwe::{BadweEstimate, BadweSettings, badwe_nominal_output};
pub use diagnosis::{
    Diagnosis, DiagnosisSettings, MismatchEffect, NotDefined, Oscillation, diagnose,
    diagnose_segmented,
};
pub use error::{Error, Result};
pub use evidence::{
    ChannelEvidence, DEFAULT_MODEL_ERROR_LENGTH, DEFAULT_NOISE_ORDER, DEFAULT_SEED,
    DEFAULT_TAIL_FUNCTIONS, Evidence, EvidenceSettings, FIR_BEYOND_DELAY, FIRST_STAGE_FOLDS,
    FIRST_STAGE_LAGS, FIRST_STAGE_TAILS, MAX_NOISE_ORDER, MAX_TAIL_FUNCTIONS, MEMORY_HORIZON,
    MIN_REPLICATES, ModelErrorEstimate, SAMPLES_PER_PARAMETER, mismatch_evidence,
    mismatch_evidence_channels,
};
pub use identify::{
    FIR_CANDIDATE_LENGTHS, IdentifiedSensitivity, MAX_SELECTED_ORDER, SetPointIdentification,
    T0Orders, T0Structure, complementary_from_set_point_experiment,
    identify_sensitivity_from_set_point, sensitivity_from_disturbance_experiment,
};
pub use indices::{
    ACF_BAND_QUANTILE, Autocorrelation, SquaredResidual, control_error_acf, control_error_variance,
    population_variance, squared_residual, variance_index,
};
pub use integrating::INTEGRAL_ACTION_TOLERANCE;
pub use localise::{ChannelScore, Localisation, SEPARABILITY_LIMIT, localise_mismatch};
pub use nominal_output::{CASCADE_MAX_ORDER, FIXED_MAX_STATES, Kernel, NominalOutputFilter};
pub use proposal::{
    ChannelProposal, MAX_ADDED_DEAD_TIME, MIN_PROPOSAL_REPLICATES, ProcessTerms, Proposal,
    TIME_CONSTANT_RANGE, TIME_CONSTANT_STEPS, propose_channels,
};
pub use quality::{LEVEL_TOLERANCE, RecordQuality, START_SAMPLES, StartState, record_quality};
pub use record::{MIN_SAMPLES, RecordedLoop};
pub use saturation::{LIMIT_TOLERANCE, SATURATION_WARNING, Saturation, saturation};
pub use systems::{NominalModel, NominalSensitivity};
pub use whiteness::{
    LjungBox, bias_innovations, chi_square_survival, filter_innovations, filtered_bias_innovations,
    ljung_box, ljung_box_segmented,
};
