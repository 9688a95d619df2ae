//! Closed-loop simulation of a plant under a DMC: [`simulate_mimo_closed_loop`] for any
//! shape, [`simulate_closed_loop`] its 1 × 1 spelling on SISO signals.

use nalgebra::{DMatrix, DVector};
use nomsens_lti::DiscreteSs;

use crate::dmc::MimoDmc;
use crate::error::check_finite_signal;
use crate::plant::Plant;
use crate::{Error, Result};

/// A constrained loop counts as diverged once |y| or |u| exceeds this factor times the
/// size of the external signals (plus one): far beyond anything a bounded loop produces,
/// and far below overflow.
pub const DIVERGENCE_FACTOR: f64 = 1e6;

/// A QP that fails after |y| or |u| has grown past this factor times the external signals
/// is reported as a divergence: the solver broke down on a loop that was already running away.
pub const QP_BREAKDOWN_FACTOR: f64 = 1e3;

/// A recorded closed loop: time along rows, one column per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoClosedLoopRecord {
    /// r (n_samples × ny).
    pub setpoint: DMatrix<f64>,
    /// u (n_samples × nu), u(k) computed from y(k) and held over [k, k+1).
    pub input: DMatrix<f64>,
    /// Measured y (n_samples × ny), output disturbance included.
    pub output: DMatrix<f64>,
}

/// Runs `plant` (a strictly proper `DiscreteSs`, ny × nu, from zero state; a `DiscreteTfm`
/// through its `to_ss`) under `dmc` for the set-point `setpoint` (n_samples × ny; with
/// preview the controller sees r(k+1..k+P), the last sample held beyond the end) and an
/// optional additive output disturbance of the same shape, which the controller measures.
/// At sample k: y(k) = C·x(k) + v(k) is measured, u(k) computed and held,
/// x(k+1) = A·x(k) + B·u(k).
///
/// For an unconstrained controller the loop's spectral radius is computed first, from the
/// low-order realisation ([`MimoDmc::linear_controller`], whatever N), and an unstable loop
/// is refused with [`Error::UnstableLoop`] instead of producing growing numbers. Every loop
/// is also watched as it runs and reported as [`Error::Diverged`] (with that spectral
/// radius) when it grows past [`DIVERGENCE_FACTOR`] times the external signals (a
/// constrained loop whose law is unstable, or a loop that only the truncation of the step
/// model makes unstable), or when its QP fails after it has grown past
/// [`QP_BREAKDOWN_FACTOR`] times them; a QP failure before that is [`Error::QpFailed`].
///
/// # Errors
/// [`Error::InvalidMimoPlant`] (shape or feedthrough), [`Error::SampleTimeMismatch`],
/// [`Error::ShapeMismatch`] for the signals, [`Error::NonFiniteSample`], the two above, and
/// errors of [`MimoDmc::step`].
pub fn simulate_mimo_closed_loop(
    dmc: &MimoDmc,
    plant: &DiscreteSs,
    setpoint: &DMatrix<f64>,
    output_disturbance: Option<&DMatrix<f64>>,
) -> Result<MimoClosedLoopRecord> {
    let (ny, nu) = (dmc.n_outputs(), dmc.n_inputs());
    check_plant(dmc, plant)?;
    let n_samples = setpoint.nrows();
    if setpoint.ncols() != ny {
        return Err(Error::ShapeMismatch {
            field: "setpoint",
            expected: (n_samples, ny),
            found: setpoint.shape(),
        });
    }
    if let Some(v) = output_disturbance
        && v.shape() != setpoint.shape()
    {
        return Err(Error::ShapeMismatch {
            field: "output_disturbance",
            expected: setpoint.shape(),
            found: v.shape(),
        });
    }
    for (field, signal) in [
        ("setpoint", Some(setpoint)),
        ("output_disturbance", output_disturbance),
    ] {
        if let Some(signal) = signal
            && let Some(idx) = signal.iter().position(|v| !v.is_finite())
        {
            return Err(Error::NonFiniteSample {
                field,
                sample_idx: idx % n_samples,
                value: signal[idx],
            });
        }
    }
    let law = dmc.linear_controller()?;
    if !dmc.is_constrained() {
        let spectral_radius = law.nominal_spectral_radius(plant)?;
        // A CV that integrates through several MVs has, in a realisation of its elements,
        // one integrator per element: their differences are modes at z = 1 that neither
        // the loop's inputs nor its outputs see (marginal within rounding, not unstable).
        let marginal = if dmc.is_integrating() {
            crate::MARGINAL_ROUNDING
        } else {
            0.0
        };
        if spectral_radius.is_nan() || spectral_radius >= 1.0 + marginal {
            return Err(Error::UnstableLoop { spectral_radius });
        }
    }
    let scale = 1.0
        + setpoint
            .iter()
            .chain(output_disturbance.into_iter().flatten())
            .fold(0.0f64, |acc, v| acc.max(v.abs()));
    let limit = DIVERGENCE_FACTOR * scale;
    // Sample-major, so that the step sees r(k), r(k+1), … as one slice.
    let r: Vec<f64> = (0..n_samples * ny)
        .map(|idx| setpoint[(idx / ny, idx % ny)])
        .collect();
    let mut state = dmc.new_state()?;
    let mut x = DVector::zeros(plant.n_states());
    let mut x_next = DVector::zeros(plant.n_states());
    let mut u = DVector::zeros(nu);
    let mut y = DVector::zeros(ny);
    let mut record = MimoClosedLoopRecord {
        setpoint: setpoint.clone(),
        input: DMatrix::zeros(n_samples, nu),
        output: DMatrix::zeros(n_samples, ny),
    };
    let mut peak = 0.0f64;
    for k in 0..n_samples {
        y.gemv(1.0, plant.c(), &x, 0.0);
        for i in 0..ny {
            if let Some(v) = output_disturbance {
                y[i] += v[(k, i)];
            }
            record.output[(k, i)] = y[i];
        }
        peak = peak.max(max_abs(y.as_slice()));
        let input = match dmc.step(&mut state, y.as_slice(), &r[k * ny..]) {
            Ok(input) => input,
            Err(Error::QpFailed { .. }) if peak > QP_BREAKDOWN_FACTOR * scale => {
                return Err(Error::Diverged {
                    sample_idx: k,
                    magnitude: peak,
                    unconstrained_spectral_radius: law.nominal_spectral_radius(plant)?,
                });
            }
            Err(e) => return Err(e),
        };
        u.copy_from_slice(input);
        let magnitude = max_abs(y.as_slice()).max(max_abs(u.as_slice()));
        peak = peak.max(magnitude);
        // A non-finite signal also counts as diverged.
        if magnitude.is_nan() || magnitude > limit {
            return Err(Error::Diverged {
                sample_idx: k,
                magnitude,
                unconstrained_spectral_radius: law.nominal_spectral_radius(plant)?,
            });
        }
        for j in 0..nu {
            record.input[(k, j)] = u[j];
        }
        x_next.gemv(1.0, plant.a(), &x, 0.0);
        x_next.gemv(1.0, plant.b(), &u, 1.0);
        std::mem::swap(&mut x, &mut x_next);
    }
    Ok(record)
}

/// The external signals of a SISO closed-loop run, all of one length n.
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

/// What a SISO closed-loop run records, one entry per sample k = 0..n−1.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopRecord {
    /// r(k).
    pub setpoint: Vec<f64>,
    /// u(k), computed after y(k) was measured and held over [k, k+1).
    pub input: Vec<f64>,
    /// The measured output y(k) = G·u + output disturbance + measurement noise, as the
    /// controller saw it.
    pub output: Vec<f64>,
    /// ŷ(k) = G0·u: the controller's model (exact, as given) driven by the recorded input
    /// from zero state.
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

/// [`simulate_mimo_closed_loop`] for a 1 × 1 `dmc` (made by [`MimoDmc::siso`]) on SISO
/// signals: `plant` a strictly proper `DiscreteTf` or `DiscreteSs` (it may differ from the
/// model), the output disturbance and the measurement noise both added to the output the
/// controller measures and the record holds.
///
/// # Errors
/// [`Error::ShapeMismatch`] (field `"dmc"`) for a controller that is not 1 × 1,
/// [`Error::InvalidPlant`], [`Error::LengthMismatch`] and [`Error::NonFiniteSample`] for
/// the signals, and the errors of [`simulate_mimo_closed_loop`].
pub fn simulate_closed_loop<'p>(
    dmc: &MimoDmc,
    plant: impl Into<Plant<'p>>,
    signals: &ExternalSignals<'_>,
) -> Result<ClosedLoopRecord> {
    let shape = (dmc.n_outputs(), dmc.n_inputs());
    if shape != (1, 1) {
        return Err(Error::ShapeMismatch {
            field: "dmc",
            expected: (1, 1),
            found: shape,
        });
    }
    let plant = plant.into().to_ss()?;
    let setpoint = signals.setpoint;
    let n = setpoint.len();
    check_finite_signal("setpoint", setpoint)?;
    let mut measured = vec![0.0; n];
    for (field, signal) in [
        ("output_disturbance", signals.output_disturbance),
        ("measurement_noise", signals.measurement_noise),
    ] {
        let Some(values) = signal else {
            continue;
        };
        if values.len() != n {
            return Err(Error::LengthMismatch {
                field,
                expected: n,
                found: values.len(),
            });
        }
        check_finite_signal(field, values)?;
        for (m, v) in measured.iter_mut().zip(values) {
            *m += v;
        }
    }
    let any_disturbance =
        signals.output_disturbance.is_some() || signals.measurement_noise.is_some();
    let disturbance = DMatrix::from_column_slice(n, 1, &measured);
    let record = simulate_mimo_closed_loop(
        dmc,
        &plant,
        &DMatrix::from_column_slice(n, 1, setpoint),
        any_disturbance.then_some(&disturbance),
    )?;
    let input: Vec<f64> = record.input.as_slice().to_vec();
    let mut previous = 0.0;
    let input_move = input
        .iter()
        .map(|&u| {
            let du = u - previous;
            previous = u;
            du
        })
        .collect();
    Ok(ClosedLoopRecord {
        setpoint: setpoint.to_vec(),
        model_output: dmc.model().element(0, 0).filter(&input),
        output: record.output.as_slice().to_vec(),
        input,
        input_move,
    })
}

/// The plant has the controller's shape, no feedthrough and its sample time.
fn check_plant(dmc: &MimoDmc, plant: &DiscreteSs) -> Result<()> {
    if plant.n_outputs() != dmc.n_outputs() || plant.n_inputs() != dmc.n_inputs() {
        return Err(Error::InvalidMimoPlant {
            reason: "its inputs and outputs differ from the controller's model",
        });
    }
    if plant.d().iter().any(|&v| v != 0.0) {
        return Err(Error::InvalidMimoPlant {
            reason: "it has direct feedthrough (D ≠ 0)",
        });
    }
    let (model_ts, plant_ts) = (dmc.model().sample_time(), plant.sample_time());
    if (model_ts - plant_ts).abs() > 1e-12 * model_ts.abs().max(plant_ts.abs()) {
        return Err(Error::SampleTimeMismatch {
            model: model_ts,
            plant: plant_ts,
        });
    }
    Ok(())
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |acc, v| acc.max(v.abs()))
}
