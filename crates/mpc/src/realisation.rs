//! The DMC's unconstrained law as a [`LinearController`], and its nominal loop.
//!
//! The law (module `mimo_dmc`) reads its past through the free response
//! Σ_j Σ_{n=1}^{N−1} (s_ij(min(n+t, N)) − s_ij(n))·Δu_j(k−n) and, with the filtered bias,
//! the truncated model's output ŷ_N(k). Two realisations hold that past:
//!
//! - [`MimoDmc::truncated_linear_controller`] keeps the N − 1 past moves of every input in
//!   shift registers: it is the law exactly as [`MimoDmc::step`] runs it, of order about
//!   nu·N.
//! - [`MimoDmc::linear_controller`] keeps instead the state x̂ of the model's own
//!   realisation G0 = (A, B, C, 0) (lti's `to_ss`), driven by the held inputs. With it the
//!   free prediction is the model's, C·A^t·x̂(k) + F_t·u(k−1) with F_t = Σ_{l<t} C·A^l·B,
//!   so the past-move term becomes G_x·x̂(k) + G_u·u(k−1) with
//!   G_x = Σ_t K_t·C·(A^t − I) and G_u = Σ_t K_t·F_t, and ŷ(k) = C·x̂(k). Its order is the
//!   model's plus nu (plus ny with the filtered bias, ny·(P − 1) with preview). It differs
//!   from the truncated law only through the step response beyond N, where the
//!   truncation holds s_ij at s_ij(N): by construction of N that tail is within the
//!   settling tolerance of the step response's size.
//!
//! Around its own model the low-order law leaves x − x̂ uncontrollable, so the nominal
//! loop's S0 has about the model's order plus nu (order two for a first-order SISO model).
//! [`MimoDmc::nominal_loop`] closes it through [`LinearController::nominal_loop`], the
//! route of every controller, and then checks the result against the truncated law
//! itself: the impulse responses of S0 (an additive output disturbance in each CV) and of
//! T_r (a set-point pulse in each CV) are taken by running the truncated law on the model
//! until they have decayed, and the low-order S0 and T_r are accepted when each is within
//! [`REDUCED_LAW_MAX_ERROR`] = 1e-3 of them in ℓ1, relative
//! (Σ_k Σ_ij |h − ĥ| ≤ tol·Σ_k Σ_ij |h|); the distances found are kept with the loop
//! ([`NominalLoop::output_sensitivity_error`]) and bound what they do to y0 (below 1e-3 of
//! ‖h‖₁·max|y − ŷ| per sample, far inside any interval of the matched index). The
//! acceptance does not follow the settling tolerance ε: the tail the low-order law adds is
//! within ε of the step response, but a loop can amplify it (by 50 for a 2 × 3 DMC at
//! ε = 10⁻⁶), and the truncated realisation it would otherwise take has about nu·N states,
//! whose reduction is cubic in them (seconds for N of a few hundred). The low-order
//! loop's own cuts are lti's `minreal` at [`crate::NOMINAL_LOOP_TOLERANCE`]: its order is
//! the smallest that reproduces the low-order law's S0 to that tolerance.
//! Otherwise (a loop too sensitive to the tail, or one that did not decay) the truncated
//! realisation's loop is reduced instead.
//!
//! With preview the law needs r(k+1), …, r(k+P), which no causal system takes from r(k);
//! both realisations take instead w(k) = r(k+P), the set-point P samples ahead, and keep
//! w(k−1), …, w(k−P+1) = r(k+P−1), …, r(k+1) in states (zero at rest). A set-point record
//! becomes w by [`MimoDmc::realisation_setpoint`].

use std::ops::{AddAssign, SubAssign};

use nalgebra::{DMatrix, DVector};
use nomsens_lti::DiscreteSs;

use crate::dmc::MimoDmc;
use crate::{Error, LinearController, NominalLoop, Result};

/// The largest distance (relative ℓ1 over the impulse responses) from the truncated law's
/// at which the low-order S0 and T_r are accepted, whatever the settling tolerance: a
/// coarser DMC (whose short model horizon makes its truncated realisation small anyway)
/// gets the truncated realisation's loop.
pub const REDUCED_LAW_MAX_ERROR: f64 = 1e-3;

/// The states above which the model's realisation is the compact one
/// ([`MimoDmc::model_realisation`]).
const COMPACT_ABOVE: usize = 400;

/// The tolerance of the compact realisation (ℓ1 of each row's impulse response, relative).
const COMPACT_TOLERANCE: f64 = 1e-9;

/// The most multiply-adds spent running the truncated law to obtain its impulse
/// responses; a loop that has not decayed within that budget is reduced from its
/// truncated realisation instead.
const IMPULSE_WORK_BUDGET: usize = 200_000_000;

/// A sample counts as decayed when every |y| and every |Δu| is below this fraction of the
/// ℓ1 norms of y and u so far: far below any tolerance the comparison uses. u itself need
/// only settle: an MV direction G0's gain does not see (more MVs than CVs) keeps whatever
/// value the transient left it at, as the DMC's move suppression makes it.
const DECAYED: f64 = 1e-17;

/// The tolerance at which the model's integrators are cut from the low-order law
/// ([`without_unread_modes`]): far below any other tolerance, so that only modes the law
/// does not read at all go.
const UNREAD_MODE_TOLERANCE: f64 = 1e-12;

/// `law` without the modes it never reads: with an integrating model, the integrator's
/// direction of x̂ drives no prediction difference C·(A^t − I)·x̂ (the plain bias reads a
/// level's change, not the level), so it is a mode at z = 1 that only counts up the
/// inputs; lti's `minreal` removes it, and the law's input–output map is unchanged (to
/// [`UNREAD_MODE_TOLERANCE`]).
fn without_unread_modes(
    law: &LinearController,
    domain: nomsens_lti::Discrete,
) -> Result<LinearController> {
    let nr = law.b_r().ncols();
    let b = DMatrix::from_fn(law.a().nrows(), nr + law.b_y().ncols(), |row, col| {
        if col < nr {
            law.b_r()[(row, col)]
        } else {
            law.b_y()[(row, col - nr)]
        }
    });
    let d = DMatrix::from_fn(law.c().nrows(), b.ncols(), |row, col| {
        if col < nr {
            law.d_r()[(row, col)]
        } else {
            law.d_y()[(row, col - nr)]
        }
    });
    let reduced = DiscreteSs::new(law.a().clone(), b, law.c().clone(), d, domain)?
        .minreal(UNREAD_MODE_TOLERANCE)?;
    let b = reduced.b();
    LinearController::new(
        reduced.a().clone(),
        b.columns(0, nr).into_owned(),
        b.columns(nr, b.ncols() - nr).into_owned(),
        reduced.c().clone(),
        reduced.d().columns(0, nr).into_owned(),
        reduced.d().columns(nr, b.ncols() - nr).into_owned(),
    )
}

/// What a realisation keeps of the past, z, and how the law reads it:
/// z(k+1) = a·z(k) + b_input·u(k) + b_move·Δu(k); the model output ŷ(k) = output·z(k) +
/// output_input·u(k−1); the past-move term of the law past·z(k) + past_input·u(k−1).
struct Memory {
    a: DMatrix<f64>,
    b_input: DMatrix<f64>,
    b_move: DMatrix<f64>,
    output: DMatrix<f64>,
    output_input: DMatrix<f64>,
    past: DMatrix<f64>,
    past_input: DMatrix<f64>,
}

impl MimoDmc {
    /// The unconstrained law as a [`LinearController`] from (r, y) to u, of low order: its
    /// prediction in the state space of the model's realisation (module documentation; for
    /// a constrained controller, the law it follows while no bound is active). Its states
    /// are x̂ (the model's, driven by the held inputs), the held inputs u(k−1), with the
    /// filtered bias the estimates d(k−1) per CV, and with preview the P − 1 future
    /// set-points; with preview its set-point input is w(k) = r(k+P).
    ///
    /// It equals the law [`MimoDmc::step`] runs up to the step response's tail beyond N;
    /// [`MimoDmc::truncated_linear_controller`] is that law exactly.
    ///
    /// # Errors
    /// [`Error::Lti`] when the model has no realisation (above lti's largest dense order).
    pub fn linear_controller(&self) -> Result<LinearController> {
        let model = self.model_realisation()?;
        let (a, b, c) = (model.a(), model.b(), model.c());
        let (ny, nu) = (self.n_outputs(), self.n_inputs());
        let n = a.nrows();
        let gain = self.gain();
        // G_x = Σ_t K_t·(C·A^t − C), G_u = Σ_t K_t·F_t, F_t = Σ_{l<t} C·A^l·B.
        let (mut past, mut past_input) = (DMatrix::zeros(nu, n), DMatrix::zeros(nu, nu));
        let mut power = c.clone();
        let mut held = DMatrix::zeros(ny, nu);
        for t in 1..=self.config().prediction_horizon {
            held += &power * b;
            power = &power * a;
            let block = gain.columns((t - 1) * ny, ny);
            past += block * (&power - c);
            past_input += block * &held;
        }
        let law = self.law_realisation(Memory {
            a: a.clone(),
            b_input: b.clone(),
            b_move: DMatrix::zeros(n, nu),
            output: c.clone(),
            output_input: DMatrix::zeros(ny, nu),
            past,
            past_input,
        })?;
        match self.is_integrating() {
            true => without_unread_modes(&law, model.domain()),
            false => Ok(law),
        }
    }

    /// The unconstrained law exactly as [`MimoDmc::step`] runs it, as a
    /// [`LinearController`]: the past moves of each input over N − 1 samples in shift
    /// registers (input by input, the newest first), then the held inputs u(k−1), with the
    /// filtered bias the estimates d(k−1) per CV, with preview the P − 1 future set-points.
    /// Its order is about nu·N, so what is cubic in it (its eigenvalues, a minimal
    /// realisation) is slow for long model horizons.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] or [`Error::NonFiniteEntry`] from
    /// [`LinearController::new`] (not expected for a validated controller).
    pub fn truncated_linear_controller(&self) -> Result<LinearController> {
        let (ny, nu) = (self.n_outputs(), self.n_inputs());
        let horizon = self.model_horizon();
        let n_past = horizon - 1;
        let nz = nu * n_past;
        let mut memory = Memory {
            a: DMatrix::zeros(nz, nz),
            b_input: DMatrix::zeros(nz, nu),
            b_move: DMatrix::zeros(nz, nu),
            output: DMatrix::zeros(ny, nz),
            output_input: DMatrix::zeros(ny, nu),
            past: DMatrix::zeros(nu, nz),
            past_input: DMatrix::zeros(nu, nu),
        };
        for j in 0..nu {
            let block = j * n_past;
            if n_past > 0 {
                // The newest past move of input j becomes Δu_j(k); the older ones shift.
                memory.b_move[(block, j)] = 1.0;
                for lag in 1..n_past {
                    memory.a[(block + lag, block + lag - 1)] = 1.0;
                }
            }
            for i in 0..ny {
                let settled = self.step_at(i, j, horizon);
                memory.output_input[(i, j)] = settled;
                for lag in 0..n_past {
                    memory.output[(i, block + lag)] = self.step_at(i, j, lag + 1) - settled;
                }
            }
            for a in 0..nu {
                for lag in 0..n_past {
                    memory.past[(a, block + lag)] = self.past_move_gain(j, a, lag + 1);
                }
                memory.past_input[(a, j)] = self.held_input_gain(j, a);
            }
        }
        self.law_realisation(memory)
    }

    /// The law around `memory` (module documentation), states [z; u(k−1); d(k−1); w].
    fn law_realisation(&self, memory: Memory) -> Result<LinearController> {
        let (ny, nu) = (self.n_outputs(), self.n_inputs());
        let p = self.config().prediction_horizon;
        let gain = self.gain();
        let nz = memory.a.nrows();
        let filter = self.filter_gains();
        let nd = if filter.is_some() { ny } else { 0 };
        let nw = if self.config().preview {
            ny * (p - 1)
        } else {
            0
        };
        let (iu, id, iw) = (nz, nz + nu, nz + nu + nd);
        let nc = iw + nw;
        let error_gain = DMatrix::from_row_slice(nu, ny, self.error_gain());
        // The level the prediction starts from: level = level_x·xc + level_y·y, y itself
        // for the plain bias, (1 − L)∘(ŷ + d(k−1)) + L∘y for the filtered one.
        let mut level_x = DMatrix::zeros(ny, nc);
        let mut level_y = DMatrix::identity(ny, ny);
        if let Some(gains) = filter {
            for (i, &l) in gains.iter().enumerate() {
                for col in 0..nz {
                    level_x[(i, col)] = (1.0 - l) * memory.output[(i, col)];
                }
                for j in 0..nu {
                    level_x[(i, iu + j)] = (1.0 - l) * memory.output_input[(i, j)];
                }
                level_x[(i, id + i)] = 1.0 - l;
                level_y[(i, i)] = l;
            }
        }
        // Δu(k) = Σ_t K_t·r(k+t) − K_r·level − past·z − past_input·u(k−1)
        //       = moves_x·xc + moves_r·r + moves_y·y.
        let mut moves_x = -(&error_gain * &level_x);
        moves_x.columns_mut(0, nz).sub_assign(&memory.past);
        moves_x.columns_mut(iu, nu).sub_assign(&memory.past_input);
        let moves_r = if self.config().preview {
            // r(k+t) for t < P is w(k−(P−t)), preview state P − t − 1; r(k+P) is w(k).
            for t in 1..p {
                let state = iw + (p - t - 1) * ny;
                moves_x
                    .columns_mut(state, ny)
                    .add_assign(&gain.columns((t - 1) * ny, ny));
            }
            gain.columns((p - 1) * ny, ny).into_owned()
        } else {
            error_gain.clone()
        };
        let moves_y = -(&error_gain * &level_y);
        // u(k) = u(k−1) + Δu(k).
        let mut c = moves_x.clone();
        for j in 0..nu {
            c[(j, iu + j)] += 1.0;
        }
        let mut a = DMatrix::zeros(nc, nc);
        let mut b_r = DMatrix::zeros(nc, ny);
        let mut b_y = DMatrix::zeros(nc, ny);
        // z(k+1) = a_z·z + b_input·u(k) + b_move·Δu(k).
        let mut z_rows = &memory.b_input * &c + &memory.b_move * &moves_x;
        z_rows.view_mut((0, 0), (nz, nz)).add_assign(&memory.a);
        a.rows_mut(0, nz).copy_from(&z_rows);
        let into_z = &memory.b_input + &memory.b_move;
        b_r.rows_mut(0, nz).copy_from(&(&into_z * &moves_r));
        b_y.rows_mut(0, nz).copy_from(&(&into_z * &moves_y));
        // The held inputs become u(k).
        a.rows_mut(iu, nu).copy_from(&c);
        b_r.rows_mut(iu, nu).copy_from(&moves_r);
        b_y.rows_mut(iu, nu).copy_from(&moves_y);
        if let Some(gains) = filter {
            // d(k) = (1 − L)∘d(k−1) + L∘(y − ŷ(k)).
            for (i, &l) in gains.iter().enumerate() {
                for col in 0..nz {
                    a[(id + i, col)] = -l * memory.output[(i, col)];
                }
                for j in 0..nu {
                    a[(id + i, iu + j)] = -l * memory.output_input[(i, j)];
                }
                a[(id + i, id + i)] = 1.0 - l;
                b_y[(id + i, i)] = l;
            }
        }
        if nw > 0 {
            // w(k) enters the newest preview state; the older ones shift.
            b_r.view_mut((iw, 0), (ny, ny)).fill_with_identity();
            for m in 1..p - 1 {
                for i in 0..ny {
                    a[(iw + m * ny + i, iw + (m - 1) * ny + i)] = 1.0;
                }
            }
        }
        LinearController::new(a, b_r, b_y, c, moves_r, moves_y)
    }

    /// The set-point input of the realisations for a set-point record (n_samples × ny):
    /// r itself without preview, r advanced by P samples (the last sample held) with it.
    pub fn realisation_setpoint(&self, setpoint: &DMatrix<f64>) -> DMatrix<f64> {
        let n = setpoint.nrows();
        let lead = if self.config().preview {
            self.config().prediction_horizon
        } else {
            0
        };
        DMatrix::from_fn(n, setpoint.ncols(), |k, i| {
            setpoint[((k + lead).min(n.saturating_sub(1)), i)]
        })
    }

    /// The spectral radius of the loop of `plant` (a strictly proper `DiscreteSs` with this
    /// controller's inputs and outputs) under the unconstrained law exactly as
    /// [`MimoDmc::step`] runs it: the eigenvalues of the loop of
    /// [`MimoDmc::truncated_linear_controller`], O((nu·N)³), stable or not. (The loop's
    /// modes of the low-order law are those of [`MimoDmc::linear_controller`]; the
    /// truncation adds modes whose moduli are set by the step response's tail.)
    ///
    /// # Errors
    /// As [`LinearController::nominal_spectral_radius`]; [`Error::Lti`] when the loop has
    /// more states than lti computes eigenvalues for (`nomsens_lti::MAX_ROOT_ORDER`).
    pub fn loop_spectral_radius(&self, plant: &DiscreteSs) -> Result<f64> {
        self.truncated_linear_controller()?
            .nominal_spectral_radius(plant)
    }

    /// The nominal loop: the unconstrained law around its own model, with S0 (p × p,
    /// D = I) and T_r (from w, the set-point as the realisations take it) of low order
    /// (module documentation: how they are formed and checked against the law that runs,
    /// within [`REDUCED_LAW_MAX_ERROR`];
    /// [`NominalLoop::output_sensitivity_error`] says how close they came). Its spectral radius is that of the low-order law's loop.
    ///
    /// # Errors
    /// [`Error::UnstableLoop`] with the spectral radius when the law does not stabilise
    /// its model, and errors of [`LinearController::nominal_loop`].
    pub fn nominal_loop(&self) -> Result<NominalLoop> {
        let model = self.model_realisation()?;
        let tolerance = REDUCED_LAW_MAX_ERROR;
        match self.linear_controller()?.nominal_loop(&model) {
            Ok(reduced) => {
                if let Some(law) = self.truncated_impulse_responses(&model)? {
                    let s0_error =
                        law.distance(&law.output_sensitivity, reduced.output_sensitivity());
                    let t_r_error =
                        law.distance(&law.setpoint_response, reduced.setpoint_response());
                    if s0_error <= tolerance && t_r_error <= tolerance {
                        return Ok(reduced.with_errors(s0_error, t_r_error));
                    }
                }
            }
            // Only the truncated law can tell whether a loop this close to the edge is stable.
            Err(Error::UnstableLoop { .. }) => {}
            Err(other) => return Err(other),
        }
        self.truncated_linear_controller()?.nominal_loop(&model)
    }

    /// The model's realisation the low-order law and the nominal loop are formed in: lti's
    /// `to_ss` (exact), or when that holds more than [`COMPACT_ABOVE`] states (an FIR
    /// model, a DMC's step-response table, has one per coefficient and element) its
    /// compact realisation (`compact_ss` at [`COMPACT_TOLERANCE`]), which the check
    /// against the truncated law then covers as it covers the tail beyond N.
    fn model_realisation(&self) -> Result<DiscreteSs> {
        match self.model().to_ss() {
            Ok(model) if model.n_states() <= COMPACT_ABOVE => Ok(model),
            Ok(_) | Err(nomsens_lti::Error::OrderTooHigh { .. }) => {
                Ok(self.model().compact_ss(COMPACT_TOLERANCE)?)
            }
            Err(other) => Err(other.into()),
        }
    }

    /// The impulse responses of S0 and T_r of the truncated law around `model`, by
    /// running it until they have decayed; `None` when that takes more than
    /// [`IMPULSE_WORK_BUDGET`] or the loop grows.
    fn truncated_impulse_responses(&self, model: &DiscreteSs) -> Result<Option<LawImpulses>> {
        let ny = self.n_outputs();
        let mut out = LawImpulses {
            n_outputs: ny,
            output_sensitivity: Vec::new(),
            setpoint_response: Vec::new(),
        };
        for disturbance in [true, false] {
            let mut channels = Vec::with_capacity(ny);
            for channel in 0..ny {
                match self.pulse_response(model, channel, disturbance)? {
                    Some(response) => channels.push(response),
                    None => return Ok(None),
                }
            }
            // Sample-major, k·ny·ny + output·ny + channel, zero beyond each channel's end.
            let len = channels.iter().map(|c| c.len() / ny).max().unwrap_or(0);
            let mut merged = vec![0.0; len * ny * ny];
            for (channel, response) in channels.iter().enumerate() {
                for (k, sample) in response.chunks_exact(ny).enumerate() {
                    for (output, &v) in sample.iter().enumerate() {
                        merged[(k * ny + output) * ny + channel] = v;
                    }
                }
            }
            if disturbance {
                out.output_sensitivity = merged;
            } else {
                out.setpoint_response = merged;
            }
        }
        Ok(Some(out))
    }

    /// y(k) (sample-major, ny per sample) of the truncated law's nominal loop after a unit
    /// pulse: an additive output disturbance in CV `channel` at k = 0 (`disturbance`), or
    /// the realisations' set-point w in that CV (r at k = P with preview, at k = 0
    /// without).
    fn pulse_response(
        &self,
        model: &DiscreteSs,
        channel: usize,
        disturbance: bool,
    ) -> Result<Option<Vec<f64>>> {
        let (ny, nu) = (self.n_outputs(), self.n_inputs());
        let n = model.n_states();
        let p = self.config().prediction_horizon;
        let memory = self.model_horizon() + p + n + 2;
        let per_sample = nu * nu * self.model_horizon() + n * (n + nu) + p * ny * nu + 1;
        let max_len = (IMPULSE_WORK_BUDGET / per_sample).max(4 * memory);
        let pulse_at = if self.config().preview && !disturbance {
            p
        } else {
            0
        };
        let mut pulse = vec![0.0; (pulse_at + 2) * ny];
        pulse[pulse_at * ny + channel] = 1.0;
        let zeros = vec![0.0; ny];
        let mut state = self.new_unconstrained_state();
        let (mut x, mut x_next) = (DVector::zeros(n), DVector::zeros(n));
        let mut u = DVector::zeros(nu);
        let mut u_before = DVector::zeros(nu);
        let mut y = DVector::zeros(ny);
        let mut response = Vec::new();
        let (mut y_norm, mut u_norm, mut quiet) = (0.0, 0.0, 0);
        for k in 0..max_len {
            y.gemv(1.0, model.c(), &x, 0.0);
            if disturbance && k == 0 {
                y[channel] += 1.0;
            }
            let setpoint: &[f64] = if !disturbance && k <= pulse_at {
                &pulse[k * ny..]
            } else {
                &zeros
            };
            let input = self.step_unconstrained(&mut state, y.as_slice(), setpoint)?;
            u_before.copy_from(&u);
            u.copy_from_slice(input);
            x_next.gemv(1.0, model.a(), &x, 0.0);
            x_next.gemv(1.0, model.b(), &u, 1.0);
            std::mem::swap(&mut x, &mut x_next);
            response.extend_from_slice(y.as_slice());
            let y_max = max_abs(y.as_slice());
            let move_max = u
                .iter()
                .zip(u_before.iter())
                .fold(0.0f64, |m, (now, before)| m.max((now - before).abs()));
            y_norm += y.iter().map(|v| v.abs()).sum::<f64>();
            u_norm += u.iter().map(|v| v.abs()).sum::<f64>();
            if !(y_norm + u_norm).is_finite() {
                return Ok(None);
            }
            let small = y_norm > 0.0
                && u_norm > 0.0
                && y_max <= DECAYED * y_norm
                && move_max <= DECAYED * u_norm;
            quiet = if small { quiet + 1 } else { 0 };
            if quiet >= memory {
                return Ok(Some(response));
            }
        }
        Ok(None)
    }
}

/// The truncated law's impulse responses, sample-major (k·ny·ny + output·ny + input).
struct LawImpulses {
    n_outputs: usize,
    output_sensitivity: Vec<f64>,
    setpoint_response: Vec<f64>,
}

impl LawImpulses {
    /// Σ_k Σ_ij |h − ĥ| / Σ_k Σ_ij |h| between `recorded` and the impulse response of
    /// `system` (ny outputs and inputs), `system` run on beyond the record until it too has
    /// decayed (its remaining ‖C‖·‖A^k·B‖ below 1e-17 of the norm for 32 samples); infinite
    /// when it does not within the record's length again.
    fn distance(&self, recorded: &[f64], system: &DiscreteSs) -> f64 {
        let ny = self.n_outputs;
        let width = ny * ny;
        let len = recorded.len() / width;
        let mut scale: f64 = recorded.iter().map(|v| v.abs()).sum();
        if scale == 0.0 {
            scale = 1.0;
        }
        let mut diff = 0.0;
        let c_norm = system.c().norm();
        let mut x = system.b().clone();
        let mut x_next = x.clone();
        let mut h = DMatrix::zeros(ny, ny);
        let mut quiet = 0;
        for k in 0..2 * len.max(32) {
            if k == 0 {
                h.copy_from(system.d());
            } else {
                h.gemm(1.0, system.c(), &x, 0.0);
                x_next.gemm(1.0, system.a(), &x, 0.0);
                std::mem::swap(&mut x, &mut x_next);
            }
            for output in 0..ny {
                for input in 0..ny {
                    let want = if k < len {
                        recorded[k * width + output * ny + input]
                    } else {
                        0.0
                    };
                    diff += (h[(output, input)] - want).abs();
                }
            }
            if k >= len {
                if c_norm * x.norm() <= DECAYED * scale {
                    quiet += 1;
                    if quiet >= 32 {
                        return diff / scale;
                    }
                } else {
                    quiet = 0;
                }
            }
        }
        f64::INFINITY
    }
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |acc, v| acc.max(v.abs()))
}
