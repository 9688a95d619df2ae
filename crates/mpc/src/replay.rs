//! Controller replay: the inputs a configured controller would have applied on recorded
//! data (docs/method.md §8), for every controller of this crate through one trait,
//! [`Replay`].
//!
//! At each sample k the replay takes the recorded set-point and output, computes the input
//! û(k) exactly as the controller's own step does (the QP included for a constrained DMC,
//! the clipping for the LQ MPC), and then feeds the controller's memory of its inputs with
//! the *recorded* u(k) before going on. Its memory is therefore that of a controller which
//! applied the recorded inputs, whatever made them; û(k) is what this controller would have
//! done at sample k given everything that actually happened before it. Data made by this
//! controller give û = u bit for bit (at every sample it sees the same state and
//! measurement as when it ran, and performs the same operations; a recorded input equal to
//! the computed one leaves the memory untouched); data made by another controller (another
//! law, other weights or horizons, another estimator) do not, and the difference measures
//! how far apart the two laws are on this record.
//!
//! What "its memory of its inputs" is depends on the controller:
//! - [`MimoDmc`]: the held inputs and the newest past moves (the filtered-bias estimate
//!   already depends on the inputs up to k − 1 only); it starts at rest (u(−1) = 0, no past
//!   moves, zero estimates), in deviation variables, like [`crate::simulate_mimo_closed_loop`].
//!   With preview it sees r(k+1..k+P), the last recorded set-point held beyond the end.
//! - [`LqMpc`]: its Kalman predictor, updated with the recorded (applied) input, in
//!   absolute units with the controller's offsets, from x̂a(0) = 0.
//! - [`LinearController`]: none. Its states follow r and y only (the realisation assumes
//!   that the input it computes is applied), so its replay is its run on the recorded r and
//!   y, in absolute units with its offsets, from xc(0) = 0.

use nalgebra::DMatrix;

use crate::{Bounds, Error, LinearController, LqMpc, MimoDmc, Result};

/// A controller that can be replayed on a recorded loop (module documentation).
pub trait Replay {
    /// The inputs û (n_samples × m, one column per MV) the controller would have applied
    /// on the recorded loop: set-point `setpoint` (n_samples × its set-points), measured
    /// `output` (n_samples × p) and applied `input` (n_samples × m), its memory fed with the
    /// recorded inputs.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] naming `"setpoint"`, `"output"` or `"input"` when a signal
    /// does not have the controller's channels or the set-point's number of samples,
    /// [`Error::NonFiniteSample`] naming the signal and sample, and errors of the
    /// controller's step (for a constrained DMC [`Error::QpFailed`] with the sample index:
    /// recorded inputs far outside the configured bounds can make the QP infeasible).
    fn replay(
        &self,
        setpoint: &DMatrix<f64>,
        output: &DMatrix<f64>,
        input: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>>;
}

/// The shapes (set-points, outputs, inputs) of a controller's signals.
struct Channels {
    setpoints: usize,
    outputs: usize,
    inputs: usize,
}

/// Checks the record's shapes and finiteness against `channels`.
fn check_record(
    channels: Channels,
    setpoint: &DMatrix<f64>,
    output: &DMatrix<f64>,
    input: &DMatrix<f64>,
) -> Result<()> {
    let n = setpoint.nrows();
    for (field, signal, columns) in [
        ("setpoint", setpoint, channels.setpoints),
        ("output", output, channels.outputs),
        ("input", input, channels.inputs),
    ] {
        if signal.shape() != (n, columns) {
            return Err(Error::ShapeMismatch {
                field,
                expected: (n, columns),
                found: signal.shape(),
            });
        }
        if let Some(idx) = signal.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteSample {
                field,
                sample_idx: idx % n.max(1),
                value: signal[idx],
            });
        }
    }
    Ok(())
}

/// Row `k` of `signal` into `out`.
fn row_into(signal: &DMatrix<f64>, k: usize, out: &mut [f64]) {
    for (j, v) in out.iter_mut().enumerate() {
        *v = signal[(k, j)];
    }
}

impl Replay for MimoDmc {
    fn replay(
        &self,
        setpoint: &DMatrix<f64>,
        output: &DMatrix<f64>,
        input: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>> {
        let none = DMatrix::zeros(setpoint.nrows(), 0);
        self.replay_measured(setpoint, output, input, &none)
    }
}

impl MimoDmc {
    /// [`Replay::replay`] of a DMC with measured disturbances: `disturbance` holds d
    /// (n_samples × nd, one column per DV, in deviation variables; no column for a DMC
    /// without DVs), which the controller reads at every step as it did when it ran.
    ///
    /// # Errors
    /// As [`Replay::replay`], and [`Error::ShapeMismatch`] naming `"disturbance"`.
    pub fn replay_measured(
        &self,
        setpoint: &DMatrix<f64>,
        output: &DMatrix<f64>,
        input: &DMatrix<f64>,
        disturbance: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>> {
        let ny = self.n_outputs();
        // Sample-major, so that the step sees r(k), r(k+1), … as one slice.
        let n = setpoint.nrows();
        let r: Vec<f64> = if setpoint.shape() == (n, ny) {
            (0..n * ny)
                .map(|idx| setpoint[(idx / ny, idx % ny)])
                .collect()
        } else {
            Vec::new()
        };
        self.replay_with(
            setpoint,
            (output, input, disturbance),
            |dmc, state, y, d, k| dmc.step_measured(state, y, d, &r[k * ny..]),
        )
    }

    /// [`MimoDmc::replay_measured`] of a zone-controlled DMC ([`MimoDmc::step_in_zones`]):
    /// each CV's zone at each sample is `[low, high]` (n_samples × ny each, in deviation
    /// variables; a set-point CV's low and high both its set-point, ±∞ for an open side).
    ///
    /// # Errors
    /// As [`MimoDmc::replay_measured`], with `"low"` or `"high"` named for a shape or a
    /// NaN, and those of [`MimoDmc::step_in_zones`].
    pub fn replay_in_zones(
        &self,
        (low, high): (&DMatrix<f64>, &DMatrix<f64>),
        output: &DMatrix<f64>,
        input: &DMatrix<f64>,
        disturbance: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>> {
        let (n, ny) = (output.nrows(), self.n_outputs());
        for (field, limit) in [("low", low), ("high", high)] {
            if limit.shape() != (n, ny) {
                return Err(Error::ShapeMismatch {
                    field,
                    expected: (n, ny),
                    found: limit.shape(),
                });
            }
            if let Some(idx) = limit.iter().position(|v| v.is_nan()) {
                return Err(Error::NonFiniteSample {
                    field,
                    sample_idx: idx % n.max(1),
                    value: limit[idx],
                });
            }
        }
        let mut zones = vec![Bounds::UNBOUNDED; ny];
        self.replay_with(
            output,
            (output, input, disturbance),
            |dmc, state, y, d, k| {
                for (i, zone) in zones.iter_mut().enumerate() {
                    *zone = Bounds::new(low[(k, i)], high[(k, i)]);
                }
                dmc.step_in_zones(state, y, d, &zones)
            },
        )
    }

    /// The DMC's replay loop: `step` computes û(k) on the state, y(k), d(k) and k; the
    /// recorded u(k) then feeds the memory. `setpoint` is checked as the record's
    /// set-points (a zone replay passes the outputs, which it does not read).
    fn replay_with(
        &self,
        setpoint: &DMatrix<f64>,
        (output, input, disturbance): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
        mut step: impl for<'s> FnMut(
            &MimoDmc,
            &'s mut crate::MimoDmcState,
            &[f64],
            &[f64],
            usize,
        ) -> Result<&'s [f64]>,
    ) -> Result<DMatrix<f64>> {
        let (ny, nu, nd) = (self.n_outputs(), self.n_inputs(), self.n_disturbances());
        let channels = Channels {
            setpoints: ny,
            outputs: ny,
            inputs: nu,
        };
        check_record(channels, setpoint, output, input)?;
        let n = setpoint.nrows();
        if disturbance.shape() != (n, nd) {
            return Err(Error::ShapeMismatch {
                field: "disturbance",
                expected: (n, nd),
                found: disturbance.shape(),
            });
        }
        let mut state = self.new_state()?;
        let mut replayed = DMatrix::zeros(n, nu);
        let (mut y, mut d) = (vec![0.0; ny], vec![0.0; nd]);
        let (mut recorded, mut recorded_previous) = (vec![0.0; nu], vec![0.0; nu]);
        for k in 0..n {
            row_into(output, k, &mut y);
            row_into(disturbance, k, &mut d);
            let computed = step(self, &mut state, &y, &d, k)?;
            for (j, &u) in computed.iter().enumerate() {
                replayed[(k, j)] = u;
            }
            row_into(input, k, &mut recorded);
            state.overwrite_last_input(&recorded_previous, &recorded);
            std::mem::swap(&mut recorded, &mut recorded_previous);
        }
        Ok(replayed)
    }
}

/// The replay loop of a controller stepped sample by sample: `step(r(k), y(k), u(k)
/// recorded, û(k) out)` computes û(k) and then feeds the controller's memory.
fn replay_by_rows(
    channels: Channels,
    setpoint: &DMatrix<f64>,
    output: &DMatrix<f64>,
    input: &DMatrix<f64>,
    mut step: impl FnMut(&[f64], &[f64], &[f64], &mut [f64]) -> Result<()>,
) -> Result<DMatrix<f64>> {
    let (nr, p, m) = (channels.setpoints, channels.outputs, channels.inputs);
    check_record(channels, setpoint, output, input)?;
    let n = setpoint.nrows();
    let mut replayed = DMatrix::zeros(n, m);
    let (mut r, mut y) = (vec![0.0; nr], vec![0.0; p]);
    let (mut computed, mut recorded) = (vec![0.0; m], vec![0.0; m]);
    for k in 0..n {
        row_into(setpoint, k, &mut r);
        row_into(output, k, &mut y);
        row_into(input, k, &mut recorded);
        step(&r, &y, &recorded, &mut computed)?;
        for (j, &u) in computed.iter().enumerate() {
            replayed[(k, j)] = u;
        }
    }
    Ok(replayed)
}

impl Replay for LqMpc {
    fn replay(
        &self,
        setpoint: &DMatrix<f64>,
        output: &DMatrix<f64>,
        input: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>> {
        let law = self.linear_controller();
        let channels = Channels {
            setpoints: law.n_setpoints(),
            outputs: law.n_outputs(),
            inputs: law.n_inputs(),
        };
        let mut state = self.new_state();
        replay_by_rows(
            channels,
            setpoint,
            output,
            input,
            |r, y, recorded, computed| {
                self.step(&state, r, computed)?;
                self.update(&mut state, recorded, y)
            },
        )
    }
}

impl Replay for LinearController {
    fn replay(
        &self,
        setpoint: &DMatrix<f64>,
        output: &DMatrix<f64>,
        input: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>> {
        let channels = Channels {
            setpoints: self.n_setpoints(),
            outputs: self.n_outputs(),
            inputs: self.n_inputs(),
        };
        let mut state = self.new_state();
        replay_by_rows(channels, setpoint, output, input, |r, y, _, computed| {
            self.step(&state, r, y, computed)?;
            self.update(&mut state, r, y)
        })
    }
}
