//! The numbers of a reproduction, without the signals: what `results.json` reports per
//! scenario and what the committed golden file pins, so that drift is caught.

use serde::{Deserialize, Serialize};

use crate::run::{Calibration, GridRun};

/// The indices of one scenario under one convention.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioSummary {
    /// Whether the loop is stable.
    pub stable: bool,
    /// Its closed-loop spectral radius.
    pub spectral_radius: f64,
    /// Ivar with the computed S0 (`None` when unstable).
    pub ivar: Option<f64>,
    /// Ivar with the identified S0.
    pub ivar_identified: Option<f64>,
    /// SQR Σ of the proposed y0 against the base case (mismatch scenarios).
    pub sqr_proposed: Option<f64>,
    /// SQR Σ of Badwe et al.'s y0 against the base case (mismatch scenarios).
    pub sqr_badwe: Option<f64>,
}

/// One convention's grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridSummary {
    /// "linear", "squared" or "calibrated".
    pub convention: String,
    /// Per scenario id, in Table 3's order.
    pub scenarios: Vec<(String, ScenarioSummary)>,
}

/// The golden record: the calibration and the three grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The fitted move suppressions.
    pub calibration: CalibrationSummary,
    /// The grids, linear, squared, calibrated.
    pub grids: Vec<GridSummary>,
}

/// [`Calibration`] as stored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSummary {
    /// λ of the slow tuning.
    pub slow: f64,
    /// λ of the fast tuning.
    pub fast: f64,
    /// RMS of the Ivar residuals against Table 4.
    pub rms: f64,
}

impl From<Calibration> for CalibrationSummary {
    fn from(c: Calibration) -> Self {
        Self {
            slow: c.slow,
            fast: c.fast,
            rms: c.rms,
        }
    }
}

impl From<CalibrationSummary> for Calibration {
    fn from(c: CalibrationSummary) -> Self {
        Self {
            slow: c.slow,
            fast: c.fast,
            rms: c.rms,
        }
    }
}

impl GridSummary {
    /// The summary of a grid run.
    pub fn of(grid: &GridRun) -> Self {
        let scenarios = grid
            .runs
            .iter()
            .map(|run| {
                let sqr = grid.sqr.iter().find(|(id, _, _)| *id == run.scenario.id);
                let summary = ScenarioSummary {
                    stable: run.stable.is_some(),
                    spectral_radius: run.spectral_radius,
                    ivar: run.stable.as_ref().map(|s| s.ivar),
                    ivar_identified: run.stable.as_ref().map(|s| s.ivar_identified),
                    sqr_proposed: sqr.map(|(_, p, _)| p.sum),
                    sqr_badwe: sqr.map(|(_, _, b)| b.sum),
                };
                (run.scenario.id.to_owned(), summary)
            })
            .collect();
        Self {
            convention: grid.convention.key().to_owned(),
            scenarios,
        }
    }
}

/// Relative tolerance of the drift check, plus an absolute floor for values near zero.
///
/// The computation is deterministic; the tolerance only absorbs differences of floating
/// point evaluation order between compilers and machines, far below anything reported.
pub const DRIFT_RTOL: f64 = 1e-6;
/// The absolute floor of the drift check, for values near zero (the proposed SQR, zero for
/// the exact S0, is of the order of the squared distance of the order-two S0 from it).
pub const DRIFT_ATOL: f64 = 1e-12;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= DRIFT_RTOL * a.abs().max(b.abs()) + DRIFT_ATOL
}

fn compare_option(what: &str, a: Option<f64>, b: Option<f64>, out: &mut Vec<String>) {
    match (a, b) {
        (Some(x), Some(y)) if close(x, y) => {}
        (None, None) => {}
        _ => out.push(format!("{what}: {a:?} (now) vs {b:?} (golden)")),
    }
}

impl Summary {
    /// Every difference between `self` (just computed) and `golden`, one line each.
    pub fn drift_from(&self, golden: &Summary) -> Vec<String> {
        let mut out = Vec::new();
        let (a, b) = (self.calibration, golden.calibration);
        for (what, x, y) in [
            ("calibration.slow", a.slow, b.slow),
            ("calibration.fast", a.fast, b.fast),
            ("calibration.rms", a.rms, b.rms),
        ] {
            if !close(x, y) {
                out.push(format!("{what}: {x} (now) vs {y} (golden)"));
            }
        }
        for golden_grid in &golden.grids {
            let Some(grid) = self
                .grids
                .iter()
                .find(|g| g.convention == golden_grid.convention)
            else {
                out.push(format!("grid {} missing", golden_grid.convention));
                continue;
            };
            for (id, want) in &golden_grid.scenarios {
                let Some((_, got)) = grid.scenarios.iter().find(|(i, _)| i == id) else {
                    out.push(format!("{}.{id} missing", grid.convention));
                    continue;
                };
                let p = format!("{}.{id}", grid.convention);
                if got.stable != want.stable {
                    out.push(format!(
                        "{p}.stable: {} (now) vs {} (golden)",
                        got.stable, want.stable
                    ));
                }
                compare_option(
                    &format!("{p}.spectral_radius"),
                    Some(got.spectral_radius),
                    Some(want.spectral_radius),
                    &mut out,
                );
                compare_option(&format!("{p}.ivar"), got.ivar, want.ivar, &mut out);
                compare_option(
                    &format!("{p}.ivar_identified"),
                    got.ivar_identified,
                    want.ivar_identified,
                    &mut out,
                );
                compare_option(
                    &format!("{p}.sqr_proposed"),
                    got.sqr_proposed,
                    want.sqr_proposed,
                    &mut out,
                );
                compare_option(
                    &format!("{p}.sqr_badwe"),
                    got.sqr_badwe,
                    want.sqr_badwe,
                    &mut out,
                );
            }
        }
        out
    }
}

/// The golden record committed with the crate (`golden/summary.json`), written by
/// `cargo xtask reproduce-paper --bless`.
pub const GOLDEN_SUMMARY: &str = include_str!("../golden/summary.json");

/// The committed golden record, parsed.
pub fn golden_summary() -> Result<Summary, serde_json::Error> {
    serde_json::from_str(GOLDEN_SUMMARY)
}
