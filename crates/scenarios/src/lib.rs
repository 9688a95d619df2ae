//! The paper's SISO MPC case study as data, and its deterministic runs.
//!
//! This crate is the fixture of nomsens: `cargo xtask reproduce-paper` renders what it
//! computes, and tests and benches take their loops from it. It does no I/O.
//!
//! - [`paper`]: Table 1's models ([`Model`]), Table 2's tunings ([`Tuning`]), Table 3's grid
//!   ([`SCENARIOS`]), and the values of Tables 4 and 5 for comparison.
//! - [`SetpointSequence`]: the stored set-point sequence (the paper gives none) and the
//!   alternatives of the sensitivity study.
//! - [`Convention`]: how Table 2's numbers become DMC weights: `Linear` (textbook),
//!   `Squared` (MATLAB's MPC Toolbox), or `Calibrated` with a move suppression per tuning
//!   fitted to Table 4 by [`calibrate`].
//! - [`run`] and [`run_grid`]: pure and deterministic; a loop whose closed-loop spectral
//!   radius is at least one is reported as unstable, never simulated into huge numbers.
//!   Each stable run holds the record (r, u, y, ŷ), y0 with S0 computed from the
//!   controller's realisation and with T0 identified from a nominal experiment, Ivar, the
//!   ACFs, the Badwe et al. (2010) estimate and the diagnosis.
//!
//! # Example
//! ```
//! use nomsens_scenarios::{Convention, Scenario, Settings, run};
//!
//! let settings = Settings::paper();
//! // Table 2's fast tuning with Model 2 as plant is unstable under the literal numbers.
//! let m2f = run(&Scenario::by_id("M2F")?, &Convention::Linear, &settings)?;
//! assert!(m2f.stable.is_none());
//! println!("M2F, linear weights: spectral radius {:.3}", m2f.spectral_radius);
//! assert!(m2f.spectral_radius > 1.0);
//! # Ok::<(), nomsens_scenarios::Error>(())
//! ```
#![deny(missing_docs)]

mod calibrate;
pub mod calibration_study;
mod error;
pub mod mimo_study;
pub mod paper;
mod run;
mod setpoint;
mod summary;

pub use calibrate::{LOG10_RANGE, calibrate, calibrate_tuning, objective};
pub use error::{Error, Result};
pub use paper::{Model, SAMPLE_TIME, SCENARIOS, Scenario, TABLE4_IVAR, TABLE5_SQR, Tuning};
pub use run::{
    Calibration, Convention, GridRun, IdentificationSettings, SETTLING_TOLERANCE, ScenarioRun,
    Settings, StableRun, controller, dmc_config, identified_sensitivity, ivar_only, run, run_grid,
};
pub use setpoint::{SetpointSequence, identification_setpoint};
pub use summary::{
    CalibrationSummary, DRIFT_ATOL, DRIFT_RTOL, GOLDEN_SUMMARY, GridSummary, ScenarioSummary,
    Summary, golden_summary,
};
