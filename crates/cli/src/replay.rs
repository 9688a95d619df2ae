//! Controller replay: does the configured DMC explain the recorded input?
//!
//! For `source = "dmc"` the configured controller is run on the assessed record
//! ([`nomsens_mpc::Replay`]: at each sample the move it would have made from the
//! recorded r and y(k), its memory fed with the recorded inputs) and its moves
//! Δû(k) = û(k) − u(k−1) are compared with the recorded moves Δu(k) = u(k) − u(k−1) by the
//! NRMSE fit of MATLAB's `compare`, 100·(1 − ‖Δu − Δû‖₂/‖Δu − mean(Δu)‖₂)
//! ([`nomsens_ident::nrmse_fit_percent`]). Since û(k) starts from the recorded u(k−1),
//! u − û = Δu − Δû: the numerator is that of the fit on u, but the spread it is measured
//! against is that of the moves, which are what a control law decides. (Against the spread
//! of u, a slow signal next to its moves, any reasonable law scores high: a PI loop
//! replayed by a DMC scored 92 % in `tests/replay.rs`.) A record made by another controller
//! or tuning gives a low fit, and then S0, y0 and the verdict describe a loop that did not
//! run.

use nalgebra::DMatrix;
use nomsens_mpc::{DmcConfig, MimoDmc, Replay};
use serde::Serialize;

/// Below this fit (percent) the report warns that the data may come from another
/// controller or tuning.
pub const MIN_REPLAY_FIT_PERCENT: f64 = 90.0;

/// The controller replay as reported (`controller_replay` in `report.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerReplayJson {
    /// The NRMSE fit of the replayed moves Δû(k) = û(k) − u(k−1) to the recorded moves
    /// Δu(k), in percent (100 = the configured controller reproduces u exactly; it can be
    /// negative); `None` (null) when it is not defined, `reason` saying why.
    pub fit_percent: Option<f64>,
    /// The samples replayed.
    pub samples: usize,
    /// Why `fit_percent` is not defined (u never moves, or the replay failed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl ControllerReplayJson {
    /// The value of the report's data-quality row.
    pub fn quality_text(&self) -> String {
        match (self.fit_percent, &self.reason) {
            (Some(fit), _) => format!(
                "fit {fit:.2} % of the recorded moves of u by the configured DMC ({} samples)",
                self.samples
            ),
            (None, Some(reason)) => format!("not defined: {reason}"),
            (None, None) => "not defined".to_string(),
        }
    }
}

/// The replay of `dmc` (built for S0, possibly without preview) on the record, with the
/// configured tuning `configured`, and the warning it calls for, if any.
///
/// S0 does not depend on preview, so the S0 controller is built without it; the replay
/// must see the set-point as the controller did, so a controller with the configured
/// preview is built here when the two differ.
pub fn controller_replay(
    dmc: &MimoDmc,
    configured: &DmcConfig,
    set_point: &[f64],
    input: &[f64],
    output: &[f64],
) -> (ControllerReplayJson, Option<String>) {
    let samples = set_point.len();
    let rebuilt;
    let controller = if dmc.config().preview == configured.preview {
        dmc
    } else {
        match MimoDmc::siso(configured.clone(), dmc.model().element(0, 0)) {
            Ok(controller) => {
                rebuilt = controller;
                &rebuilt
            }
            Err(error) => return failed(samples, &error),
        }
    };
    let column = |v: &[f64]| DMatrix::from_column_slice(v.len(), 1, v);
    let mut replayed = match controller.replay(&column(set_point), &column(output), &column(input))
    {
        Ok(replayed) => replayed.as_slice().to_vec(),
        Err(error) => return failed(samples, &error),
    };
    // The fit is taken on the moves: û(k) = u(k−1) + Δû(k) starts from the recorded input,
    // so u − û = Δu − Δû, and against the spread of u itself (a slow signal next to its
    // moves) any law would score above 90 % (a PI loop replayed by a DMC scores 92 %).
    // u(−1) = 0: the replay's controller starts at rest.
    let mut recorded_moves = Vec::with_capacity(samples);
    let mut previous = 0.0;
    for (replayed, &recorded) in replayed.iter_mut().zip(input) {
        *replayed -= previous;
        recorded_moves.push(recorded - previous);
        previous = recorded;
    }
    let fit = nomsens_ident::nrmse_fit_percent(&recorded_moves, &replayed)
        .ok()
        .filter(|fit| fit.is_finite());
    let Some(fit) = fit else {
        let replay = ControllerReplayJson {
            fit_percent: None,
            samples,
            reason: Some(
                "the recorded moves of u are all equal (or their spread overflows), so no fit is defined"
                    .to_string(),
            ),
        };
        return (replay, None);
    };
    let warning = (fit < MIN_REPLAY_FIT_PERCENT).then(|| {
        format!(
            "controller replay: the configured DMC reproduces the recorded moves of u with a fit \
             of only {fit:.1} % (below {MIN_REPLAY_FIT_PERCENT} %): the data may come from another \
             controller or tuning (other weights, another weight_convention, other horizons, \
             another estimator or preview); S0, y0 and the verdict are not to be trusted until \
             [nominal.dmc] matches the controller that made the data"
        )
    });
    let replay = ControllerReplayJson {
        fit_percent: Some(fit),
        samples,
        reason: None,
    };
    (replay, warning)
}

/// A replay that could not run: reported as not defined, with a warning, since a
/// configured controller that cannot follow the record cannot be the one that made it.
fn failed(samples: usize, error: &nomsens_mpc::Error) -> (ControllerReplayJson, Option<String>) {
    let reason = format!("the replay failed: {error}");
    let warning = format!(
        "controller replay: the configured DMC could not be run on the record ({error}); the \
         data may come from another controller or tuning, and the verdict is not to be \
         trusted until [nominal.dmc] matches the controller that made the data"
    );
    let replay = ControllerReplayJson {
        fit_percent: None,
        samples,
        reason: Some(reason),
    };
    (replay, Some(warning))
}

/// The replay for the configured nominal source: for `source = "dmc"` the replay of the
/// controller built for S0 (`controller`), else `None` (the other sources configure no
/// controller to replay).
pub fn for_nominal(
    nominal: &crate::config::NominalSpec,
    controller: Option<&MimoDmc>,
    set_point: &[f64],
    input: &[f64],
    output: &[f64],
) -> (Option<ControllerReplayJson>, Option<String>) {
    match (nominal, controller) {
        (crate::config::NominalSpec::Dmc(configured), Some(dmc)) => {
            let (replay, warning) = controller_replay(dmc, configured, set_point, input, output);
            (Some(replay), warning)
        }
        _ => (None, None),
    }
}
