//! The DMC's control step on its state: the unconstrained closed form, the constrained
//! QP, the estimators' levels and the feedforward of measured disturbances (the parent
//! module documents the law).

use nomsens_lti::DiscreteTfm;

use crate::config::Bounds;
use crate::dmc_checks::check_measurement;
use crate::dmc_state::MimoDmcState;
use crate::feedforward::Feedforward;
use crate::qp::add_free_response;
use crate::window_products::Windows;
use crate::{Error, Result};

use super::MimoDmc;

impl MimoDmc {
    /// One control step: y(k) (`measured_output`, ny values) has been measured and
    /// u(k) = u(k−1) + Δu(k) is computed, kept in the state and returned (nu values). The
    /// unconstrained step is the closed form and allocates nothing.
    ///
    /// `setpoint` holds r(k), r(k+1), … sample after sample (ny values each, a whole number
    /// of samples): without preview only r(k), the first ny values, is used and held over
    /// the horizon; with preview r(k+t), t = 1..P, is sample t, the last given sample held
    /// when the slice is shorter. In a record stored sample-major (`r[k·ny + i]`) that is
    /// `&r[k·ny..]`.
    ///
    /// A constrained controller first forms the unconstrained plan over all M moves of
    /// every input; when it satisfies every bound it is the QP's solution and is applied
    /// without a solve (the law equals the unconstrained one where no bound is active).
    /// Otherwise the previous step's active set is tried (accepted only with a KKT proof of
    /// optimality), and clarabel solves the QP when that fails, its status checked.
    ///
    /// # Errors
    /// [`Error::ForeignState`], [`Error::LengthMismatch`] (a `setpoint` that is empty or not
    /// a whole number of samples), [`Error::NonFiniteSample`] (a measurement, or a
    /// set-point the law uses), and for a constrained controller [`Error::QpFailed`] (for
    /// example an infeasible QP: the held inputs outside their bounds by more than one move
    /// can reach) or [`Error::QpSetup`].
    pub fn step<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        setpoint: &[f64],
    ) -> Result<&'s [f64]> {
        self.step_measured(state, measured_output, &[], setpoint)
    }

    /// As [`MimoDmc::step`], with the measured disturbances d(k) (`measured_disturbance`,
    /// one per DV of [`MimoDmc::with_measured_disturbances`], in deviation variables; empty
    /// for a DMC without DVs), which enter the prediction as feedforward.
    ///
    /// # Errors
    /// As [`MimoDmc::step`]; [`Error::LengthMismatch`] (`"measured_disturbance"`) when
    /// there is not one value per DV, [`Error::NonFiniteSample`] for a value that is not
    /// finite.
    pub fn step_measured<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        measured_disturbance: &[f64],
        setpoint: &[f64],
    ) -> Result<&'s [f64]> {
        self.check_disturbance(measured_disturbance, state.step_idx)?;
        self.step_with(
            state,
            (measured_output, Some(measured_disturbance)),
            Target::SetPoint(setpoint),
            Law::Configured {
                always_solve: false,
            },
        )
    }

    /// Zone (range) control: as [`MimoDmc::step_measured`], but each CV is kept within its
    /// zone `zones[i]` (one per CV, in deviation variables) rather than at a set-point.
    /// The error the cost weighs at each sample t of the horizon is the prediction's
    /// distance outside the zone: the target is the free response clamped to the zone,
    /// target_i(k+t) = min(max(f_i(k+t), low_i), high_i), so a CV predicted inside its zone
    /// costs nothing and one predicted outside is driven to the nearer limit (the
    /// zone-control formulation of DMC-type products; docs/method.md §9). A zone of zero
    /// width [r, r] is the set-point r, and the step is then the set-point step (the same
    /// law, formed from the free response; equal to rounding). An infinite end leaves that
    /// side open; a zone (−∞, ∞) leaves the CV uncontrolled. The controller's QP, when it
    /// has constraints, holds its limits as in a set-point step; without constraints the
    /// moves are the unconstrained plan's first moves, K·(target − f).
    ///
    /// # Errors
    /// As [`MimoDmc::step_measured`]; [`Error::LengthMismatch`] (`"zones"`) without one
    /// zone per CV, [`Error::InvalidZone`] for a zone that is not an interval, and
    /// [`Error::ZonesWithPreview`] for a DMC with preview.
    pub fn step_in_zones<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        measured_disturbance: &[f64],
        zones: &[Bounds],
    ) -> Result<&'s [f64]> {
        if self.config.preview {
            return Err(Error::ZonesWithPreview);
        }
        self.check_disturbance(measured_disturbance, state.step_idx)?;
        check_zones(zones, self.n_outputs, state.step_idx)?;
        self.step_with(
            state,
            (measured_output, Some(measured_disturbance)),
            Target::Zones(zones),
            Law::Configured {
                always_solve: false,
            },
        )
    }

    /// The number of measured disturbances (DVs; 0 for a DMC built by [`MimoDmc::new`]).
    pub fn n_disturbances(&self) -> usize {
        self.feedforward
            .as_ref()
            .map_or(0, Feedforward::n_disturbances)
    }

    /// The DV channels of the model (ny × nd), when the DMC has DVs.
    pub fn disturbance_model(&self) -> Option<&DiscreteTfm> {
        self.disturbance_model.as_ref()
    }

    /// One value per DV, each finite.
    fn check_disturbance(&self, disturbance: &[f64], step_idx: usize) -> Result<()> {
        let nd = self.n_disturbances();
        if disturbance.len() != nd {
            return Err(Error::LengthMismatch {
                field: "measured_disturbance",
                expected: nd,
                found: disturbance.len(),
            });
        }
        match disturbance.iter().find(|v| !v.is_finite()) {
            Some(&value) => Err(Error::NonFiniteSample {
                field: "measured_disturbance",
                sample_idx: step_idx,
                value,
            }),
            None => Ok(()),
        }
    }

    /// As [`MimoDmc::step`], but a constrained controller always solves the QP with
    /// clarabel, even when the unconstrained plan or the last active set would do: for
    /// checking the QP against the closed form and the certificate, and for timing solves.
    /// For an unconstrained controller it is [`MimoDmc::step`].
    ///
    /// # Errors
    /// As [`MimoDmc::step`].
    pub fn step_solving_qp<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        setpoint: &[f64],
    ) -> Result<&'s [f64]> {
        self.check_disturbance(&[], state.step_idx)?;
        self.step_with(
            state,
            (measured_output, None),
            Target::SetPoint(setpoint),
            Law::Configured { always_solve: true },
        )
    }

    /// One step of the unconstrained closed-form law whatever the configuration, on a state
    /// from [`MimoDmc::new_unconstrained_state`]: the law a constrained controller follows
    /// while no bound is active, which its nominal loop is made of (the DVs, if any, held
    /// at zero: they are not in the feedback loop).
    pub(crate) fn step_unconstrained<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        setpoint: &[f64],
    ) -> Result<&'s [f64]> {
        self.step_with(
            state,
            (measured_output, None),
            Target::SetPoint(setpoint),
            Law::Unconstrained,
        )
    }

    #[inline]
    /// A step on y(k) and, with DVs, d(k) (`None`: every DV at zero).
    fn step_with<'s>(
        &self,
        state: &'s mut MimoDmcState,
        (measured_output, measured_disturbance): (&[f64], Option<&[f64]>),
        target: Target<'_>,
        law: Law,
    ) -> Result<&'s [f64]> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let n_past = self.model_horizon - 1;
        let (constrained, always_solve) = match law {
            Law::Configured { always_solve } => (self.config.constraints.is_some(), always_solve),
            Law::Unconstrained => (false, false),
        };
        let reference = if self.config.preview {
            self.config.prediction_horizon * ny
        } else {
            0
        };
        if !state.fits(n_past, nu, ny, reference, constrained) {
            return Err(Error::ForeignState {
                expected: n_past,
                found: state.n_past,
            });
        }
        let step_idx = state.step_idx;
        check_measurement("measured_output", measured_output, ny, step_idx)?;
        // A zone step forms the free response (and clamps it) whether or not a QP follows.
        let (setpoint, explicit) = match target {
            Target::SetPoint(setpoint) => (setpoint, constrained),
            Target::Zones(_) => (&[][..], true),
        };
        if let Target::SetPoint(setpoint) = target {
            self.check_setpoint(setpoint, step_idx)?;
            if self.config.preview {
                self.fill_reference(&mut state.reference, setpoint);
            }
        }
        if let Some(feedforward) = &self.feedforward {
            if state.dv.current.len() != feedforward.n_disturbances() {
                return Err(Error::ForeignState {
                    expected: n_past,
                    found: state.n_past,
                });
            }
            match measured_disturbance {
                Some(d) if !d.is_empty() => feedforward.measure(&mut state.dv, d),
                _ => feedforward.measure_zero(&mut state.dv),
            }
        }
        // The unconstrained law with the plain bias reads y(k) itself as its level.
        if explicit || self.filter_gains.is_some() {
            self.estimate(state, measured_output);
        }
        if explicit {
            self.explicit_moves(state, target, always_solve)?;
        } else {
            // Σ_j Σ_n g_j(n)·Δu_j(k−n) for every output move in one pass over the windows
            // (every other step from the part the step before computed ahead, adding only
            // the newest moves: module `window_products`), then Δu(k) = K_r·(r − level)
            // (with preview Σ_t K_t·r(k+t) − K_r·level) minus it, each in a register.
            state.past_term_ahead.products(
                self.arch,
                &self.past_move_gain,
                Windows::doubled_ring(&state.past_moves, nu, n_past, state.head),
                step_idx,
                &mut state.past_term,
            );
            // The plain bias's level is y(k) itself.
            let level = match self.filter_gains {
                None => measured_output,
                Some(_) => &state.level,
            };
            if self.config.preview {
                let width = self.config.prediction_horizon * ny;
                for (a, (input_move, &past)) in state
                    .input_move
                    .iter_mut()
                    .zip(&state.past_term)
                    .enumerate()
                {
                    let row = &self.preview_gain[a * width..(a + 1) * width];
                    let mut reference = 0.0;
                    for (&k, &r) in row.iter().zip(&state.reference) {
                        reference += k * r;
                    }
                    let mut correction = 0.0;
                    for (&k, &level) in self.error_gain[a * ny..(a + 1) * ny].iter().zip(level) {
                        correction += k * level;
                    }
                    *input_move = (reference - correction) - past - self.ramp_term(a, &state.input);
                }
            } else {
                for (a, (input_move, &past)) in state
                    .input_move
                    .iter_mut()
                    .zip(&state.past_term)
                    .enumerate()
                {
                    let error_gain = &self.error_gain[a * ny..(a + 1) * ny];
                    let mut feedback = 0.0;
                    for ((&k, &r), &level) in error_gain.iter().zip(setpoint).zip(level) {
                        feedback += k * (r - level);
                    }
                    *input_move = feedback - past - self.ramp_term(a, &state.input);
                }
            }
            if let Some(feedforward) = &self.feedforward {
                feedforward.subtract_from_moves(&state.dv, &mut state.input_move);
            }
        }
        if self.filter_gains.is_some() {
            // d(k) = level − ŷ(k), kept only once the step has succeeded; ŷ(k) is the one
            // the estimate used (the past moves and held inputs have not changed since).
            for i in 0..ny {
                state.disturbance[i] = state.level[i] - state.model_output[i];
            }
        }
        state.push_moves();
        state.step_idx += 1;
        Ok(&state.input)
    }

    /// A `setpoint` slice is a whole, non-zero number of samples, and every value the law
    /// reads from it is finite: r(k) without preview, r(k+1..k+P) (the last sample held)
    /// with it.
    #[inline]
    fn check_setpoint(&self, setpoint: &[f64], step_idx: usize) -> Result<()> {
        let ny = self.n_outputs;
        // One sample, the usual slice without preview, needs no division.
        if setpoint.len() != ny && (setpoint.len() < ny || setpoint.len() % ny != 0) {
            return Err(Error::LengthMismatch {
                field: "setpoint",
                expected: ny,
                found: setpoint.len(),
            });
        }
        let used = if self.config.preview {
            let p = self.config.prediction_horizon;
            let last = (setpoint.len() / ny - 1).min(p);
            // Sample 0 is r(k), which preview does not read, unless it is the only one.
            &setpoint[ny.min(last * ny)..(last + 1) * ny]
        } else {
            &setpoint[..ny]
        };
        match used.iter().find(|v| !v.is_finite()) {
            Some(&value) => Err(Error::NonFiniteSample {
                field: "setpoint",
                sample_idx: step_idx,
                value,
            }),
            None => Ok(()),
        }
    }

    /// r(k+t), t = 1..P, into `reference` (P·ny, sample by sample): sample t of
    /// `setpoint`, the last one held.
    #[inline]
    fn fill_reference(&self, reference: &mut [f64], setpoint: &[f64]) {
        let ny = self.n_outputs;
        let last = setpoint.len() / ny - 1;
        for (t, target) in reference.chunks_exact_mut(ny).enumerate() {
            let sample = (t + 1).min(last);
            target.copy_from_slice(&setpoint[sample * ny..(sample + 1) * ny]);
        }
    }

    /// ŷ_i(k) = Σ_j s_ij(N)·u_j(k−1) + Σ_j Σ_{n=1}^{N−1} (s_ij(n) − s_ij(N))·Δu_j(k−n) for
    /// every output into `state.model_output`: the truncated step-response model's output,
    /// which the filtered bias uses.
    fn model_outputs(&self, state: &mut MimoDmcState) {
        let Some(model_output_gain) = &self.model_output_gain else {
            return;
        };
        let nu = self.n_inputs;
        let len = self.model_horizon + 1;
        state.model_output_ahead.products(
            self.arch,
            model_output_gain,
            Windows::doubled_ring(&state.past_moves, nu, state.n_past, state.head),
            state.step_idx,
            &mut state.model_output,
        );
        for (i, model_output) in state.model_output.iter_mut().enumerate() {
            for (j, &input) in state.input.iter().enumerate() {
                let settled = self.step_response[(i * nu + j) * len + self.model_horizon];
                *model_output += settled * input;
            }
        }
        if let Some(feedforward) = &self.feedforward {
            feedforward.add_to_model_output(&state.dv, &mut state.model_output);
        }
    }

    /// The level each prediction starts from, into `state.level`: y_i(k) for the plain
    /// bias, ŷ_i(k) + d_i(k) with d_i(k) = d_i(k−1) + L_i·(y_i − ŷ_i − d_i(k−1)) for the
    /// filtered one.
    fn estimate(&self, state: &mut MimoDmcState, measured_output: &[f64]) {
        match &self.filter_gains {
            None => {
                // Element by element: for a few values cheaper than a call to copy memory.
                for (level, &y) in state.level.iter_mut().zip(measured_output) {
                    *level = y;
                }
            }
            Some(gains) => {
                self.model_outputs(state);
                for (i, &gain) in gains.iter().enumerate() {
                    let model_output = state.model_output[i];
                    let previous = state.disturbance[i];
                    let disturbance =
                        previous + gain * (measured_output[i] - model_output - previous);
                    state.level[i] = model_output + disturbance;
                }
            }
        }
    }

    /// Σ_j h_j[a]·u_j(k−1), the held inputs' term of MV `a`'s move (`held` = u(k−1)): the
    /// ramp the model predicts from the moves older than N; zero without integrating
    /// channels.
    #[inline]
    fn ramp_term(&self, a: usize, held: &[f64]) -> f64 {
        if self.held_input_gain.is_empty() {
            return 0.0;
        }
        let nu = self.n_inputs;
        let row = &self.held_input_gain[a * nu..(a + 1) * nu];
        row.iter().zip(held).map(|(h, u)| h * u).sum()
    }

    /// The moves of a constrained or zone step into `state.input_move`: the free response
    /// over the horizon (from the estimator's level), the target (r(k) held, the preview,
    /// or the free response clamped to the zones), then the QP (module `qp`), or without
    /// one the unconstrained plan's first moves K·(target − f).
    fn explicit_moves(
        &self,
        state: &mut MimoDmcState,
        target: Target<'_>,
        always_solve: bool,
    ) -> Result<()> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let len = self.model_horizon + 1;
        let preview = self.config.preview;
        for (row, free) in state.free_response.iter_mut().enumerate() {
            *free = state.level[row % ny];
        }
        for i in 0..ny {
            for j in 0..nu {
                let start = (i * nu + j) * len;
                let step_response = &self.step_response[start..start + len];
                let window_start = j * 2 * state.n_past + state.head;
                let window = &state.past_moves[window_start..window_start + state.n_past];
                add_free_response(step_response, window, &mut state.free_response[i..], ny);
                let slope = self.slopes[i * nu + j];
                if slope != 0.0 {
                    add_ramp(
                        slope,
                        window,
                        state.input[j],
                        &mut state.free_response[i..],
                        ny,
                    );
                }
            }
        }
        if let Some(feedforward) = &self.feedforward {
            feedforward.add_to_free_response(&state.dv, &mut state.free_response);
        }
        for (row, (goal, &free)) in state
            .target
            .iter_mut()
            .zip(&state.free_response)
            .enumerate()
        {
            *goal = match target {
                Target::SetPoint(_) if preview => state.reference[row],
                Target::SetPoint(setpoint) => setpoint[row % ny],
                // Validated: low ≤ high, neither NaN.
                Target::Zones(zones) => free.clamp(zones[row % ny].min, zones[row % ny].max),
            };
        }
        let Some(qp) = state.qp.as_mut() else {
            // The unconstrained plan's first moves.
            for (a, input_move) in state.input_move.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (row, (&goal, &free)) in
                    state.target.iter().zip(&state.free_response).enumerate()
                {
                    acc += self.gain[(a, row)] * (goal - free);
                }
                *input_move = acc;
            }
            return Ok(());
        };
        let shortcut = !always_solve
            && qp.feasible_unconstrained_move(&state.target, &state.free_response, &state.input);
        if !shortcut {
            qp.solve(
                &state.target,
                &state.free_response,
                &state.input,
                state.step_idx,
                !always_solve,
            )?;
        }
        state.input_move.copy_from_slice(qp.first_moves());
        Ok(())
    }
}

/// Adds to `out[(t−1)·stride]` what an integrating channel's ramp adds to
/// [`add_free_response`]'s free response: with the step response s_N + m·c beyond N, each
/// past move Δu(k−n) of `window` (n = 1..N−1) whose n + t passes N adds
/// c·(n + t − N)·Δu(k−n), and the moves older than N add t·c·u(k−N), with
/// u(k−N) = u(k−1) − Σ_n Δu(k−n) (`held` = u(k−1)).
fn add_ramp(slope: f64, window: &[f64], held: f64, out: &mut [f64], stride: usize) {
    let n_past = window.len();
    let oldest = held - window.iter().sum::<f64>();
    for (idx, free) in out.iter_mut().step_by(stride).enumerate() {
        let t = idx + 1;
        // n + t > N = n_past + 1 for n ≥ n_past + 2 − t.
        let first = (n_past + 2).saturating_sub(t).max(1);
        let mut beyond = 0.0;
        for n in first..=n_past {
            beyond += (n + t - n_past - 1) as f64 * window[n - 1];
        }
        *free += slope * (beyond + t as f64 * oldest);
    }
}

/// What a step drives the CVs to.
#[derive(Debug, Clone, Copy)]
enum Target<'a> {
    /// The set-points r(k) (and with preview r(k+1..k+P)), sample-major.
    SetPoint(&'a [f64]),
    /// A zone per CV.
    Zones(&'a [Bounds]),
}

/// One zone per CV, each an interval.
fn check_zones(zones: &[Bounds], ny: usize, step_idx: usize) -> Result<()> {
    if zones.len() != ny {
        return Err(Error::LengthMismatch {
            field: "zones",
            expected: ny,
            found: zones.len(),
        });
    }
    for (output, zone) in zones.iter().enumerate() {
        let valid = !zone.min.is_nan()
            && !zone.max.is_nan()
            && zone.min <= zone.max
            && zone.min != f64::INFINITY
            && zone.max != f64::NEG_INFINITY;
        if !valid {
            return Err(Error::InvalidZone {
                output,
                step_idx,
                low: zone.min,
                high: zone.max,
            });
        }
    }
    Ok(())
}

/// Which law a step runs.
#[derive(Debug, Clone, Copy)]
enum Law {
    /// The configured one: the QP when constrained (`always_solve` skips the shortcuts).
    Configured { always_solve: bool },
    /// The unconstrained closed form, on a state without a QP.
    Unconstrained,
}
