//! The controllers of nomsens and their nominal loops: dynamic matrix control (DMC, the
//! paper's controller, with a constrained QP extension), the offset-free LQ MPC, and any
//! linear controller; closed-loop simulation, controller replay on recorded data, and the
//! nominal sensitivity S0 of each.
//!
//! # Main types and how they interact
//! - [`MimoDmc`] is the one DMC, for any number of CVs and MVs (the SISO DMC is its 1 × 1
//!   case). [`MimoDmcConfig`] is plain data: horizons P, M and N (or a settling tolerance
//!   that derives N), a weight per CV and a move suppression per MV with their
//!   [`WeightConvention`], the disturbance estimator per CV ([`MimoEstimator`]), set-point
//!   preview, optional [`MimoConstraints`] (input, rate and soft output bounds).
//!   [`MimoDmc::new`] validates it against the controller's model (a stable, strictly
//!   proper [`nomsens_lti::DiscreteTfm`], dead times included), takes the step
//!   coefficients and computes the gains once; [`MimoDmc::siso`] does the same from the
//!   scalar [`DmcConfig`] and a [`nomsens_lti::DiscreteTf`].
//! - [`MimoDmc::with_measured_disturbances`] adds measured disturbances (DVs): their
//!   channels of the model enter the prediction as feedforward, [`MimoDmc::step_measured`]
//!   takes d(k) with y(k), [`MimoDmc::replay_measured`] replays with the recorded d. The
//!   feedforward has no path from y, so the nominal loop (S0, T_r) is the DMC's without
//!   DVs.
//! - [`MimoDmc::new_state`] makes the mutable [`MimoDmcState`]; [`MimoDmc::step`] takes y(k)
//!   and the set-point and returns u(k). The unconstrained step is a closed form that
//!   allocates nothing; a constrained one takes the unconstrained plan when it is
//!   feasible, else the last step's active set when its KKT conditions prove it optimal,
//!   else solves the QP with clarabel (set up once per state, updated in place) and
//!   polishes its solution to the exact minimiser of its active set.
//! - [`simulate_mimo_closed_loop`] runs a plant (a `DiscreteSs` that may differ from the
//!   model) under the controller; [`simulate_closed_loop`] is its 1 × 1 spelling on SISO
//!   signals ([`ExternalSignals`], see [`gaussian_noise`]), returning a
//!   [`ClosedLoopRecord`] of r, u, measured y, ŷ = G0·u and Δu.
//! - [`LinearController`] is the one realisation every linear controller reduces to
//!   (xc(k+1) = a·xc + b_r·r + b_y·y, u = c·xc + d_r·r + d_y·y), and
//!   [`LinearController::nominal_loop`] with a model G0 is the one route to the nominal
//!   loop ([`NominalLoop`]: the spectral radius, S0 and T_r, reduced, with bounds on how
//!   far the reduction moved them). [`MimoDmc::linear_controller`] is the DMC's, of low
//!   order (its prediction in the model's own state space), and [`MimoDmc::nominal_loop`]
//!   checks the loop it gives against the law that runs.
//! - [`LqMpc`] (from the plain [`LqMpcConfig`]) is the offset-free linear-quadratic MPC of
//!   the TCLab data: Kalman predictor on the disturbance-augmented model, steady-state
//!   target, LQR gain from the Riccati equation ([`solve_discrete_are`], [`lqr_gain`],
//!   [`kalman_predictor_gain`]), input limits as clipping. [`LqMpc::step`] and
//!   [`LqMpc::update`] run it on data without allocating; its unclipped law is
//!   [`LqMpc::linear_controller`].
//! - [`Replay`] runs any of the three on a recorded loop and returns the inputs it would
//!   have applied, its memory fed with the recorded inputs: on data it made, the recorded
//!   inputs bit for bit.
//!
//! # Timing
//! At sample k the output y(k) is measured, then u(k) is computed and held over [k, k+1)
//! (docs/method.md §1). Models and plants are strictly proper, so y(k) depends on u(k−1)
//! and earlier.
//!
//! # One or two degrees of freedom
//! With the plain output bias and no preview, u depends on r − y only, and S0 = 1 − T0
//! (the paper's eq. 4). Preview or the filtered bias make the law two-degree-of-freedom;
//! then S0 ≠ 1 − T0 and only S0 gives y − y0 = S0·(y − ŷ).
//!
//! # Example
//! The paper's fast tuning (Table 2, linear convention) on its model 3.04/(63.1 s + 1):
//! ```
//! use nomsens_lti::ContinuousTf;
//! use nomsens_mpc::{
//!     DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
//!     simulate_closed_loop,
//! };
//!
//! let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?.zoh(15.0)?;
//! let config = DmcConfig {
//!     prediction_horizon: 32,
//!     control_horizon: 8,
//!     model_horizon: ModelHorizon::Settled,
//!     settling_tolerance: 1e-6,
//!     cv_weight: 550.0,
//!     move_suppression: 100.0,
//!     weight_convention: WeightConvention::Linear,
//!     estimator: Estimator::Bias,
//!     preview: false,
//!     constraints: None,
//! };
//! let dmc = MimoDmc::siso(config, &model)?;
//! let setpoint = vec![1.0; 200];
//! let run = simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&setpoint))?;
//! // The bias gives integral action: no offset once the step has settled.
//! assert!((run.output[199] - 1.0).abs() < 1e-9);
//! // The nominal loop: S0 (output disturbance → y) of the model's order plus one.
//! let nominal = dmc.nominal_loop()?;
//! assert!(nominal.spectral_radius() < 1.0);
//! let s0 = nominal.output_sensitivity();
//! assert_eq!(s0.n_states(), 2);
//! let step = s0.step(400)?;
//! // S0 starts at one (the disturbance shows at once) and ends at zero (integral action).
//! assert!((step[0] - 1.0).abs() < 1e-12 && step[399].abs() < 1e-9);
//! # Ok::<(), nomsens_mpc::Error>(())
//! ```
#![deny(missing_docs)]

mod active_set;
mod checks;
mod closed_loop;
mod config;
mod dare;
mod dare_doubling;
mod dmc;
mod dmc_checks;
mod dmc_state;
mod error;
mod feedforward;
mod linear_controller;
mod lq;
mod noise;
mod plant;
mod qp;
mod qz;
mod realisation;
mod replay;
mod window_products;

pub use closed_loop::{
    ClosedLoopRecord, DIVERGENCE_FACTOR, ExternalSignals, MimoClosedLoopRecord,
    QP_BREAKDOWN_FACTOR, simulate_closed_loop, simulate_mimo_closed_loop,
};
pub use config::{
    Bounds, Constraints, DmcConfig, Estimator, MimoConstraints, MimoDmcConfig, MimoEstimator,
    ModelHorizon, WeightConvention, kalman_bias_gain,
};
pub use dare::{
    kalman_predictor_gain, lqr_gain, solve_discrete_are, solve_discrete_are_with_cross_term,
};
pub use dmc::{
    MAX_CONTROL_HORIZON, MAX_MIMO_CHANNELS, MAX_MODEL_HORIZON, MAX_PREDICTION_HORIZON, MimoDmc,
};
pub use dmc_state::MimoDmcState;
pub use error::{Error, Result, SolverStatus};
pub use linear_controller::{
    LinearController, LinearControllerState, MARGINAL_ROUNDING, NOMINAL_LOOP_TOLERANCE, NominalLoop,
};
pub use lq::{KalmanGain, LqMpc, LqMpcConfig, LqMpcState};
pub use noise::gaussian_noise;
pub use plant::Plant;
pub use realisation::REDUCED_LAW_MAX_ERROR;
pub use replay::Replay;
