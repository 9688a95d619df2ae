//! Closed-loop simulation of a plant under a DMC.

use crate::dmc::Dmc;
use crate::error::check_finite_signal;
use crate::linear::{check_loop_stable, check_sample_times, loop_spectral_radius};
use crate::mimo_closed_loop::{DIVERGENCE_FACTOR, QP_BREAKDOWN_FACTOR};
use crate::plant::{Plant, SsStepper};
use crate::{Error, Result};

/// The external signals of a closed-loop run, all of one length n.
#[derive(Debug, Clone, Copy)]
pub struct ExternalSignals<'a> {
    /// The set-point r(0..n). With preview the controller sees r(k+1..k+P), the last value
    /// held beyond the end.
    pub setpoint: &'a [f64],
    /// An additive output disturbance, part of the true output: y = G·u + disturbance.
    pub output_disturbance: Option<&'a [f64]>,
    /// Measurement noise, added to what the controller sees and to the recorded output.
    pub measurement_noise: Option<&'a [f64]>,
}

impl<'a> ExternalSignals<'a> {
    /// Set-point only: no disturbance, no noise.
    pub fn setpoint_only(setpoint: &'a [f64]) -> Self {
        Self {
            setpoint,
            output_disturbance: None,
            measurement_noise: None,
        }
    }
}

/// What a closed-loop run records, one entry per sample k = 0..n−1.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopRecord {
    /// r(k).
    pub setpoint: Vec<f64>,
    /// u(k), computed after y(k) was measured and held over [k, k+1).
    pub input: Vec<f64>,
    /// The measured output y(k) = G·u + output disturbance + measurement noise, as the
    /// controller saw it.
    pub output: Vec<f64>,
    /// ŷ(k) = G0·u: the controller's model (exact, as given to [`Dmc::new`]) driven by the
    /// recorded input from zero state.
    pub model_output: Vec<f64>,
    /// Δu(k) = u(k) − u(k−1), with u(−1) = 0.
    pub input_move: Vec<f64>,
}

impl ClosedLoopRecord {
    /// The number of samples.
    pub fn n_samples(&self) -> usize {
        self.setpoint.len()
    }
}

fn check_signal(field: &'static str, signal: Option<&[f64]>, n: usize) -> Result<()> {
    if let Some(values) = signal {
        if values.len() != n {
            return Err(Error::LengthMismatch {
                field,
                expected: n,
                found: values.len(),
            });
        }
        check_finite_signal(field, values)?;
    }
    Ok(())
}

/// Simulates `plant` under `dmc`: at each sample y(k) is measured, u(k) computed and held
/// (docs/method.md §1), the plant starting from zero state.
///
/// For the unconstrained controller the loop's spectral radius is computed first from the
/// linear realisation, and an unstable loop is refused with [`Error::UnstableLoop`] instead
/// of producing growing numbers. A constrained loop is watched as it runs and reported as
/// [`Error::Diverged`] (with the unconstrained law's spectral radius) when it grows past
/// [`DIVERGENCE_FACTOR`] times the external signals, or when its QP fails after it has grown
/// past [`QP_BREAKDOWN_FACTOR`] times them; a QP failure before that is [`Error::QpFailed`].
pub fn simulate_closed_loop<'p>(
    dmc: &Dmc,
    plant: impl Into<Plant<'p>>,
    signals: &ExternalSignals<'_>,
) -> Result<ClosedLoopRecord> {
    let plant = plant.into();
    let plant_ss = plant.to_ss()?;
    check_sample_times(dmc, &plant_ss)?;
    let setpoint = signals.setpoint;
    let n = setpoint.len();
    check_finite_signal("setpoint", setpoint)?;
    check_signal("output_disturbance", signals.output_disturbance, n)?;
    check_signal("measurement_noise", signals.measurement_noise, n)?;
    if !dmc.is_constrained() {
        check_loop_stable(dmc, &plant_ss)?;
    }
    let scale = 1.0
        + [
            Some(setpoint),
            signals.output_disturbance,
            signals.measurement_noise,
        ]
        .into_iter()
        .flatten()
        .flat_map(|s| s.iter())
        .fold(0.0f64, |acc, v| acc.max(v.abs()));
    let limit = DIVERGENCE_FACTOR * scale;

    let mut stepper = SsStepper::new(&plant_ss);
    let mut state = dmc.new_state()?;
    let mut input = vec![0.0; n];
    let mut output = vec![0.0; n];
    let mut input_move = vec![0.0; n];
    let mut previous_input = 0.0;
    let mut peak = 0.0f64;
    for k in 0..n {
        let disturbance = signals.output_disturbance.map_or(0.0, |d| d[k]);
        let noise = signals.measurement_noise.map_or(0.0, |v| v[k]);
        let measured = stepper.output() + disturbance + noise;
        peak = peak.max(measured.abs());
        let u = match dmc.step(&mut state, measured, &setpoint[k..]) {
            Ok(u) => u,
            Err(Error::QpFailed { .. }) if peak > QP_BREAKDOWN_FACTOR * scale => {
                return Err(Error::Diverged {
                    sample_idx: k,
                    magnitude: peak,
                    unconstrained_spectral_radius: loop_spectral_radius(dmc, &plant_ss)?,
                });
            }
            Err(e) => return Err(e),
        };
        peak = peak.max(u.abs());
        if dmc.is_constrained() {
            let magnitude = measured.abs().max(u.abs());
            // NaN compares false, so a non-finite signal also counts as diverged.
            if magnitude.is_nan() || magnitude > limit {
                let unconstrained_spectral_radius = loop_spectral_radius(dmc, &plant_ss)?;
                return Err(Error::Diverged {
                    sample_idx: k,
                    magnitude,
                    unconstrained_spectral_radius,
                });
            }
        }
        stepper.advance(u);
        output[k] = measured;
        input[k] = u;
        input_move[k] = u - previous_input;
        previous_input = u;
    }
    let model_output = dmc.model().filter(&input);
    Ok(ClosedLoopRecord {
        setpoint: setpoint.to_vec(),
        input,
        output,
        model_output,
        input_move,
    })
}
