//! Dynamic matrix control (DMC): the paper's controller, a constrained QP extension,
//! closed-loop simulation, and the controller's linear realisation.
//!
//! # Main types and how they interact
//! - [`DmcConfig`] is plain data: horizons P, M and N (or a settling tolerance that derives
//!   N), CV weight and move suppression with their [`WeightConvention`], the disturbance
//!   [`Estimator`], set-point preview, optional [`Constraints`].
//! - [`Dmc::new`] validates it against the controller's model (a stable, strictly proper
//!   [`nomsens_lti::DiscreteTf`], dead time included), takes the step coefficients from the
//!   model and computes the unconstrained gain once. [`Dmc::new_state`] makes the mutable
//!   [`DmcState`]; [`Dmc::step`] takes y(k) and the set-point and returns u(k). The
//!   unconstrained step is a closed form that allocates nothing; a constrained one takes
//!   the unconstrained plan when it is feasible, else the last step's active set (shifted
//!   by one move and corrected) when its KKT conditions prove it optimal, else solves the
//!   QP with clarabel, set up once per state and updated in place (module `qp`).
//! - [`simulate_closed_loop`] runs a plant ([`Plant`]: a `DiscreteTf` or `DiscreteSs` that
//!   may differ from the model) under the controller with [`ExternalSignals`] (set-point,
//!   optional output disturbance and measurement noise, see [`gaussian_noise`]) and returns
//!   a [`ClosedLoopRecord`] of r, u, measured y, ŷ = G0·u and Δu.
//! - [`Dmc::linear_realisation`] is the unconstrained law as a `DiscreteSs` from (r, y) to u
//!   (dense, of order about N). [`LinearLoop`] closes the law around a plant without
//!   forming that realisation when it need not: stability by the Schur–Cohn test on the
//!   loop's characteristic polynomial (O(N²)), T (r → y), the output sensitivity S
//!   (additive output disturbance → y) and the input channels from the loop's own impulse
//!   responses, each the lowest-order realisation that reproduces them to
//!   [`REDUCTION_TOLERANCE`] (the full one where none does). [`Dmc::nominal_loop`] closes
//!   it around the controller's own model: T0 and S0 of the paper (eq. 2), as state-space
//!   systems ready for filtering long signals.
//! - [`Dmc::replay`] runs the controller on a recorded loop (r, y and the applied u) and
//!   returns the inputs û it would have computed, its memory fed with the recorded inputs:
//!   û = u on data this controller made, and a difference on data made by another one.
//! - [`LinearController`] is the one MIMO realisation every linear controller reduces to
//!   (xc(k+1) = a·xc + b_r·r + b_y·y, u = c·xc + d_r·r + d_y·y); its
//!   [`LinearController::nominal_loop`] with a model G0 gives the spectral radius, S0 and
//!   T_r ([`NominalLoop`]).
//! - [`MimoDmc`] (from the plain [`MimoDmcConfig`], on a `DiscreteTfm`) is the
//!   multivariable DMC: per-CV weights, per-MV move suppression, output bias or filtered
//!   bias per CV ([`MimoEstimator`]);
//!   [`MimoDmc::step`] runs the unconstrained law in closed form without allocating, and
//!   with [`MimoConstraints`] (input and rate bounds per MV) goes through the same QP and
//!   active-set certificate as the SISO [`Dmc`] (its 1 × 1 case). [`MimoDmc::linear_controller`]
//!   is the unconstrained law's realisation (S0 and T_r from
//!   [`LinearController::nominal_loop`]) and [`simulate_mimo_closed_loop`] runs it on a
//!   MIMO plant.
//! - [`solve_discrete_are`] solves the discrete Riccati equation (structured doubling,
//!   the result checked to be stabilising); [`lqr_gain`] and [`kalman_predictor_gain`]
//!   are the LQR and the (dual) predictor-form Kalman gains.
//! - [`LqMpc`] (from the plain [`LqMpcConfig`]) is the offset-free linear-quadratic MPC of
//!   the TCLab data: Kalman predictor on the disturbance-augmented model, steady-state
//!   target, LQR gain from the Riccati equation, input limits as clipping. [`LqMpc::step`]
//!   and [`LqMpc::update`] run it on data without allocating; its unclipped law is
//!   [`LqMpc::linear_controller`], so S0 and T_r come from [`LinearController::nominal_loop`].
//!
//! # Timing
//! At sample k the output y(k) is measured, then u(k) is computed and held over [k, k+1)
//! (docs/method.md §1). Models and plants are strictly proper, so y(k) depends on u(k−1) and earlier.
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
//!     Dmc, DmcConfig, Estimator, ExternalSignals, ModelHorizon, WeightConvention,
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
//! let dmc = Dmc::new(config, &model)?;
//! let setpoint = vec![1.0; 200];
//! let run = simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&setpoint))?;
//! // The bias gives integral action: no offset once the step has settled.
//! assert!((run.output[199] - 1.0).abs() < 1e-9);
//! // The nominal loop as state-space systems: T0 (r → y), S0 (output disturbance → y).
//! let nominal = dmc.nominal_loop()?;
//! assert!(nominal.spectral_radius()? < 1.0);
//! let s0 = nominal.output_sensitivity();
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
mod controller_replay;
mod dare;
mod dmc;
mod dmc_checks;
mod dmc_state;
mod error;
mod linear;
mod linear_controller;
mod lq;
mod mimo_closed_loop;
mod mimo_dmc;
mod noise;
mod plant;
mod qp;
mod realisation;
mod reduce;
mod replay;
mod stability;
mod window_products;

pub use closed_loop::{ClosedLoopRecord, ExternalSignals, simulate_closed_loop};
pub use config::{
    Bounds, Constraints, DmcConfig, Estimator, MimoConstraints, MimoDmcConfig, MimoEstimator,
    ModelHorizon, WeightConvention, kalman_bias_gain,
};
pub use controller_replay::Replay;
pub use dare::{kalman_predictor_gain, lqr_gain, solve_discrete_are};
pub use dmc::{Dmc, DmcState, MAX_CONTROL_HORIZON, MAX_MODEL_HORIZON, MAX_PREDICTION_HORIZON};
pub use dmc_state::MimoDmcState;
pub use error::{Error, Result, SolverStatus};
pub use linear::{LinearLoop, MAX_DENSE_ORDER};
pub use linear_controller::{
    LinearController, LinearControllerState, NOMINAL_LOOP_TOLERANCE, NominalLoop,
};
pub use lq::{KalmanGain, LqMpc, LqMpcConfig, LqMpcState};
pub use mimo_closed_loop::{
    DIVERGENCE_FACTOR, MimoClosedLoopRecord, QP_BREAKDOWN_FACTOR, simulate_mimo_closed_loop,
};
pub use mimo_dmc::{MAX_MIMO_CHANNELS, MimoDmc};
pub use noise::gaussian_noise;
pub use plant::Plant;
pub use realisation::{REDUCED_LAW_MAX_ERROR, REDUCED_LAW_TOLERANCE_FACTOR};
pub use reduce::{MAX_REDUCED_DENOMINATOR, REDUCTION_TOLERANCE};
