//! The multivariable DMC: [`MimoDmcConfig`] validated against a [`DiscreteTfm`] into
//! [`MimoDmc`], its run-time [`MimoDmcState`], its linear realisation as a
//! [`LinearController`] and a closed-loop simulation on a MIMO plant. With
//! [`MimoConstraints`] (bounds per MV on the inputs and on their moves) a step solves the
//! QP of module `qp`, the same one the SISO `Dmc` solves (it is its 1 × 1 case), with the
//! same active-set certificate before clarabel.
//!
//! With ny outputs (CVs), nu inputs (MVs) and the step coefficients s_ij(n) of the channel
//! from input j to output i (s_ij(0) = 0, s_ij(n) = s_ij(N) for n ≥ N), the prediction of
//! output i, t samples ahead, under the plain output bias d_i(k) = y_i(k) − ŷ_i(k) held over
//! the horizon, is
//!
//! ŷ_i(k+t) = y_i(k) + Σ_j Σ_{n=1}^{N−1} (s_ij(n+t) − s_ij(n))·Δu_j(k−n)
//!            + Σ_j Σ_{l=0}^{M−1} s_ij(t−l)·Δu_j(k+l).
//!
//! Stacking the predictions t = 1..P (output index fastest) and the moves l = 0..M−1 (input
//! index fastest) gives the dynamic matrix A (P·ny × M·nu), A[(t−1)·ny + i, l·nu + j] =
//! s_ij(t−l). The cost Σ_t Σ_i q_i·e_i(k+t)² + Σ_l Σ_j λ_j·Δu_j(k+l)² is minimised by the
//! moves (AᵀQA + Λ)⁻¹AᵀQ·(r − f), f the free response; the first nu rows K of that gain
//! give Δu(k). Rearranged for the per-step closed form,
//!
//! Δu(k) = K_r·(r(k) − y(k)) − Σ_j Σ_{n=1}^{N−1} g_j(n)·Δu_j(k−n),
//! K_r[a, i] = Σ_t K[a, (t−1)·ny + i],
//! g_j(n)[a] = Σ_t Σ_i K[a, (t−1)·ny + i]·(s_ij(n+t) − s_ij(n)),
//!
//! with r(k) held over the horizon: O(nu·ny + nu²·N) work per step, no allocation. The law
//! depends on r − y only (one degree of freedom), so S0 = 1 − T0 on the nominal loop.
//!
//! With the filtered bias ([`MimoEstimator::FilteredBias`], the SISO estimator per CV),
//! y(k) above is replaced by the level ŷ(k) + d(k), ŷ the truncated step-response model's
//! output and d_i(k) = d_i(k−1) + L_i·(y_i(k) − ŷ_i(k) − d_i(k−1)): O(ny·nu·N) more work
//! per step, a two-degree-of-freedom law (S0 ≠ 1 − T0), still exactly realised by
//! [`MimoDmc::linear_controller`].

use nalgebra::{DMatrix, DVector};
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm};
use pulp::Arch;

use crate::config::{Bounds, ModelHorizon, WeightConvention};
use crate::dmc::{check_dead_time, check_horizons, poles_at_one, settling_horizon};
use crate::qp::{QpProblem, QpSpec, add_free_response};
use crate::window_products::{CoefficientRows, ProductsAhead, Windows};
use crate::{Error, LinearController, NominalLoop, Result};

/// The largest number of outputs or of inputs of a [`MimoDmc`]'s model: the stacked
/// dynamic matrix is P·ny × M·nu and the Hessian M·nu square.
pub const MAX_MIMO_CHANNELS: usize = 32;

/// Hard bounds of a constrained multivariable DMC, one pair per MV, applied to every move
/// of the control horizon; an infinite end means no bound on that side.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoConstraints {
    /// Bounds on each input u_j(k+l), l = 0..M−1 (one per MV).
    pub input: Vec<Bounds>,
    /// Bounds on each move Δu_j(k+l) = u_j(k+l) − u_j(k+l−1), l = 0..M−1 (one per MV).
    pub rate: Vec<Bounds>,
}

/// The disturbance estimator of a multivariable DMC, per CV: the SISO [`crate::Estimator`]
/// applied to each output.
#[derive(Debug, Clone, PartialEq)]
pub enum MimoEstimator {
    /// The output bias d_i(k) = y_i(k) − ŷ_i(k) per CV, held over the horizon: the law
    /// depends on r − y only (one degree of freedom).
    Bias,
    /// A filtered bias per CV, d_i(k) = d_i(k−1) + L_i·(y_i(k) − ŷ_i(k) − d_i(k−1)), gains
    /// L_i in (0, 1] (one per CV; L_i = 1 is the plain bias); ŷ_i is the truncated
    /// step-response model's output. The law becomes two-degree-of-freedom.
    FilteredBias {
        /// The filter gains L_i, one per CV.
        gains: Vec<f64>,
    },
}

/// The unchecked configuration of a multivariable DMC: plain data, validated by
/// [`MimoDmc::new`]. The set-point is held over the horizon (no preview).
#[derive(Debug, Clone, PartialEq)]
pub struct MimoDmcConfig {
    /// Prediction horizon P (samples).
    pub prediction_horizon: usize,
    /// Control horizon M (moves), at most P.
    pub control_horizon: usize,
    /// Model horizon N: fixed, or the smallest N by which every channel has settled.
    pub model_horizon: ModelHorizon,
    /// The relative settling tolerance of each channel's step response (as the SISO DMC's).
    pub settling_tolerance: f64,
    /// One weight per CV (output), positive.
    pub cv_weights: Vec<f64>,
    /// One move suppression per MV (input), positive.
    pub move_suppressions: Vec<f64>,
    /// How the weights enter the cost (no default).
    pub weight_convention: WeightConvention,
    /// The disturbance estimator (output bias or filtered bias per CV).
    pub estimator: MimoEstimator,
    /// Bounds on the inputs and their moves; `None` runs the unconstrained closed-form law.
    pub constraints: Option<MimoConstraints>,
}

/// A validated multivariable DMC (module documentation: the unconstrained law; with
/// constraints, [`MimoDmc::step`]).
///
/// # Example
/// The Wood–Berry column (minutes, sampled every minute) with P = 30, M = 5:
/// ```
/// use nalgebra::DMatrix;
/// use nomsens_lti::{ContinuousTf, ContinuousTfm};
/// use nomsens_mpc::{
///     MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
///     simulate_mimo_closed_loop,
/// };
///
/// let fopdt = |k: f64, tau: f64, dead: f64| {
///     ContinuousTf::new(vec![k], vec![tau, 1.0])?.with_dead_time(dead)
/// };
/// let model = ContinuousTfm::new(vec![
///     vec![fopdt(12.8, 16.7, 1.0)?, fopdt(-18.9, 21.0, 3.0)?],
///     vec![fopdt(6.6, 10.9, 7.0)?, fopdt(-19.4, 14.4, 3.0)?],
/// ])?
/// .zoh(1.0)?;
/// let config = MimoDmcConfig {
///     prediction_horizon: 30,
///     control_horizon: 5,
///     model_horizon: ModelHorizon::Settled,
///     settling_tolerance: 1e-3,
///     cv_weights: vec![1.0, 1.0],
///     move_suppressions: vec![0.5, 0.5],
///     weight_convention: WeightConvention::Linear,
///     estimator: MimoEstimator::Bias,
///     constraints: None,
/// };
/// let dmc = MimoDmc::new(config, &model)?;
/// // A step on the first set-point: both outputs end at their set-points.
/// let setpoint = DMatrix::from_fn(300, 2, |k, c| if c == 0 && k >= 5 { 1.0 } else { 0.0 });
/// let run = simulate_mimo_closed_loop(&dmc, &model.to_ss()?, &setpoint, None)?;
/// assert!((run.output[(299, 0)] - 1.0).abs() < 1e-6 && run.output[(299, 1)].abs() < 1e-6);
/// // S0 and T_r from the realisation, through LinearController::nominal_loop.
/// let nominal = dmc.nominal_loop()?;
/// assert!(nominal.spectral_radius() < 1.0);
/// # Ok::<(), nomsens_mpc::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct MimoDmc {
    config: MimoDmcConfig,
    model: DiscreteTfm,
    n_outputs: usize,
    n_inputs: usize,
    model_horizon: usize,
    /// s_ij(0..=N) at `((i·nu + j)·(N + 1)) + n`.
    step_response: Vec<f64>,
    dynamic_matrix: DMatrix<f64>,
    gain: DMatrix<f64>,
    /// K_r (nu × ny), row-major: `a·ny + i`.
    error_gain: Vec<f64>,
    /// g_j(n)[a] as row a of input j, lag n − 1: the rows of one input together, so that
    /// one pass over its past moves serves every output move.
    past_move_gain: CoefficientRows,
    /// With the filtered bias, s_ij(n) − s_ij(N) as row i of input j, lag n − 1: the
    /// truncated model's output in the same layout (`None` for the plain bias).
    model_output_gain: Option<CoefficientRows>,
    /// The weights after the convention: q per CV, λ per MV.
    cv_weights_effective: Vec<f64>,
    move_weights_effective: Vec<f64>,
    /// The filtered bias's gains L_i (`None` for the plain bias).
    filter_gains: Option<Vec<f64>>,
    /// The instruction set the per-step products run on, detected once.
    arch: Arch,
}

impl MimoDmc {
    /// Validates `config` against the controller's `model` (ny × nu, every element stable,
    /// strictly proper and not integrating, dead time included) and computes the step
    /// coefficients and the gains.
    ///
    /// # Errors
    /// [`Error::ZeroHorizon`], [`Error::HorizonTooLarge`],
    /// [`Error::ControlHorizonExceedsPrediction`], [`Error::InvalidSettlingTolerance`],
    /// [`Error::ShapeMismatch`] when the weights do not match the model,
    /// [`Error::InvalidChannelWeight`], [`Error::InvalidChannelBounds`] (or
    /// [`Error::ShapeMismatch`] when there is not one pair per MV) for the constraints,
    /// [`Error::MimoChannel`] for an element that is not
    /// strictly proper, integrates, is unstable or does not settle within a fixed N,
    /// [`Error::InputWithoutEffect`], [`Error::ModelTooSlow`], [`Error::WeightsOutOfRange`].
    pub fn new(config: MimoDmcConfig, model: &DiscreteTfm) -> Result<Self> {
        let (ny, nu) = model.shape();
        validate(&config, ny, nu)?;
        let n = model_horizon(&config, model)?;
        let p = config.prediction_horizon;
        let m = config.control_horizon;
        let mut step_response = vec![0.0; ny * nu * (n + 1)];
        for i in 0..ny {
            for j in 0..nu {
                let element = model.element(i, j);
                if !is_zero(element) {
                    let step = element.step(n + 1);
                    step_response[(i * nu + j) * (n + 1)..(i * nu + j + 1) * (n + 1)]
                        .copy_from_slice(&step);
                }
            }
        }
        let s = |i: usize, j: usize, idx: usize| step_response[(i * nu + j) * (n + 1) + idx.min(n)];
        let dynamic_matrix = DMatrix::from_fn(p * ny, m * nu, |row, col| {
            let (t, i) = (row / ny + 1, row % ny);
            let (l, j) = (col / nu, col % nu);
            if t > l { s(i, j, t - l) } else { 0.0 }
        });
        let (q, lambda) = effective_weights(&config);
        let gain = first_moves_gain(&dynamic_matrix, &q, &lambda, ny, nu)?;
        let mut error_gain = vec![0.0; nu * ny];
        for a in 0..nu {
            for t in 0..p {
                for i in 0..ny {
                    error_gain[a * ny + i] += gain[(a, t * ny + i)];
                }
            }
        }
        let past_move_gain = CoefficientRows::new(nu, nu, n - 1, |j, a, lag| {
            let lag = lag + 1;
            let mut acc = 0.0;
            for t in 1..=p {
                for i in 0..ny {
                    acc += gain[(a, (t - 1) * ny + i)] * (s(i, j, lag + t) - s(i, j, lag));
                }
            }
            acc
        });
        let model_output_gain = match config.estimator {
            MimoEstimator::Bias => None,
            MimoEstimator::FilteredBias { .. } => {
                Some(CoefficientRows::new(nu, ny, n - 1, |j, i, lag| {
                    s(i, j, lag + 1) - s(i, j, n)
                }))
            }
        };
        Ok(Self {
            model: model.clone(),
            n_outputs: ny,
            n_inputs: nu,
            model_horizon: n,
            step_response,
            dynamic_matrix,
            gain,
            error_gain,
            past_move_gain,
            model_output_gain,
            cv_weights_effective: q,
            move_weights_effective: lambda,
            filter_gains: match &config.estimator {
                MimoEstimator::Bias => None,
                MimoEstimator::FilteredBias { gains } => Some(gains.clone()),
            },
            arch: Arch::new(),
            config,
        })
    }

    /// The configuration this controller was built from.
    pub fn config(&self) -> &MimoDmcConfig {
        &self.config
    }
    /// The controller's model.
    pub fn model(&self) -> &DiscreteTfm {
        &self.model
    }
    /// Outputs ny (CVs).
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }
    /// Inputs nu (MVs).
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }
    /// Model horizon N (given or derived, the same for every channel).
    pub fn model_horizon(&self) -> usize {
        self.model_horizon
    }
    /// The step coefficients s_ij(1..=N) of the channel from input `input` to output
    /// `output`.
    ///
    /// # Panics
    /// When `output` or `input` is out of range (a bug in the caller).
    #[track_caller]
    pub fn step_coefficients(&self, output: usize, input: usize) -> &[f64] {
        assert!(output < self.n_outputs && input < self.n_inputs);
        let len = self.model_horizon + 1;
        let start = (output * self.n_inputs + input) * len;
        &self.step_response[start + 1..start + len]
    }
    /// The stacked dynamic matrix A (P·ny × M·nu), A[(t−1)·ny + i, l·nu + j] = s_ij(t−l).
    pub fn dynamic_matrix(&self) -> &DMatrix<f64> {
        &self.dynamic_matrix
    }
    /// The unconstrained gain K (nu × P·ny): the first nu rows of (AᵀQA + Λ)⁻¹AᵀQ.
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// True when constraints are configured (a step then goes through the QP).
    pub fn is_constrained(&self) -> bool {
        self.config.constraints.is_some()
    }

    /// A fresh run-time state: zero past moves, zero held inputs.
    ///
    /// For a constrained controller this sets up the QP solver once.
    ///
    /// # Errors
    /// [`Error::QpSetup`] when clarabel refuses the QP's data (not expected for a validated
    /// controller).
    pub fn new_state(&self) -> Result<MimoDmcState> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let n_past = self.model_horizon - 1;
        let p = self.config.prediction_horizon;
        let qp = match &self.config.constraints {
            None => None,
            Some(constraints) => Some(QpProblem::new(&QpSpec {
                dynamic_matrix: &self.dynamic_matrix,
                cv_weights: &self.cv_weights_effective,
                move_weights: &self.move_weights_effective,
                input: &constraints.input,
                rate: &constraints.rate,
                output: &vec![Bounds::UNBOUNDED; ny],
                output_slack_weight: 1.0,
            })?),
        };
        let stacked = if qp.is_some() { p * ny } else { 0 };
        Ok(MimoDmcState {
            past_moves: vec![0.0; nu * 2 * n_past],
            n_past,
            head: 0,
            input: vec![0.0; nu],
            input_move: vec![0.0; nu],
            step_idx: 0,
            disturbance: vec![0.0; ny],
            level: vec![0.0; ny],
            model_output: vec![0.0; ny],
            past_term: vec![0.0; nu],
            past_term_ahead: ProductsAhead::new(nu),
            model_output_ahead: ProductsAhead::new(if self.model_output_gain.is_some() {
                ny
            } else {
                0
            }),
            qp,
            free_response: vec![0.0; stacked],
            target: vec![0.0; stacked],
        })
    }

    /// One control step: y(k) (`measured_output`, ny) has been measured, r(k) (`setpoint`,
    /// ny) is held over the horizon; u(k) = u(k−1) + Δu(k) is computed, kept in the state
    /// and returned (nu). The unconstrained step is the closed form and allocates nothing.
    ///
    /// A constrained controller first forms the unconstrained plan over all M moves of
    /// every input; when it satisfies every bound it is the QP's solution and is applied
    /// without a solve (the law equals the unconstrained one where no bound is active).
    /// Otherwise the previous step's active set is tried (accepted only with a KKT proof of
    /// optimality), and clarabel solves the QP when that fails, its status checked.
    ///
    /// # Errors
    /// [`Error::ForeignState`], [`Error::LengthMismatch`], [`Error::NonFiniteSample`], and
    /// for a constrained controller [`Error::QpFailed`] (for example an infeasible QP: the
    /// held inputs outside their bounds by more than one move can reach) or
    /// [`Error::QpSetup`].
    pub fn step<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        setpoint: &[f64],
    ) -> Result<&'s [f64]> {
        self.step_with(state, measured_output, setpoint, false)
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
        self.step_with(state, measured_output, setpoint, true)
    }

    fn step_with<'s>(
        &self,
        state: &'s mut MimoDmcState,
        measured_output: &[f64],
        setpoint: &[f64],
        always_solve: bool,
    ) -> Result<&'s [f64]> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let n_past = self.model_horizon - 1;
        let constrained = self.config.constraints.is_some();
        if state.n_past != n_past
            || state.input.len() != nu
            || state.level.len() != ny
            || state.qp.is_some() != constrained
        {
            return Err(Error::ForeignState {
                expected: n_past,
                found: state.n_past,
            });
        }
        check_sample("measured_output", measured_output, ny, state.step_idx)?;
        check_sample("setpoint", setpoint, ny, state.step_idx)?;
        // The unconstrained law with the plain bias reads y(k) itself as its level.
        if constrained || self.filter_gains.is_some() {
            self.estimate(state, measured_output);
        }
        if constrained {
            self.constrained_moves(state, setpoint, always_solve)?;
        } else {
            // Σ_j Σ_n g_j(n)·Δu_j(k−n) for every output move in one pass over the windows
            // (every other step from the part the step before computed ahead, adding only
            // the newest moves: module `window_products`), then Δu(k) = K_r·(r − level)
            // minus it, each in a register.
            state.past_term_ahead.products(
                self.arch,
                &self.past_move_gain,
                Windows::doubled_ring(&state.past_moves, nu, n_past, state.head),
                state.step_idx,
                &mut state.past_term,
            );
            // The plain bias's level is y(k) itself.
            let level = match self.filter_gains {
                None => measured_output,
                Some(_) => &state.level,
            };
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
                *input_move = feedback - past;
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

    /// ŷ_i(k) = Σ_j s_ij(N)·u_j(k−1) + Σ_j Σ_{n=1}^{N−1} (s_ij(n) − s_ij(N))·Δu_j(k−n) for
    /// every output into `state.model_output`: the truncated step-response model's output
    /// (as the SISO DMC's filtered bias uses it). Only for the filtered bias.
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

    /// The constrained step's moves into `state.input_move`: the free response over the
    /// horizon (from the estimator's level, r held), then the QP (module `qp`).
    fn constrained_moves(
        &self,
        state: &mut MimoDmcState,
        setpoint: &[f64],
        always_solve: bool,
    ) -> Result<()> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let len = self.model_horizon + 1;
        for (row, (free, target)) in state
            .free_response
            .iter_mut()
            .zip(state.target.iter_mut())
            .enumerate()
        {
            *free = state.level[row % ny];
            *target = setpoint[row % ny];
        }
        for i in 0..ny {
            for j in 0..nu {
                let start = (i * nu + j) * len;
                let step_response = &self.step_response[start..start + len];
                let window_start = j * 2 * state.n_past + state.head;
                let window = &state.past_moves[window_start..window_start + state.n_past];
                add_free_response(step_response, window, &mut state.free_response[i..], ny);
            }
        }
        let Some(qp) = state.qp.as_mut() else {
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

    /// The unconstrained law as a [`LinearController`] from (r, y) to u (for a constrained
    /// controller the law it follows while no bound is active). Its states are the
    /// past moves of each input over N − 1 samples (input by input, the newest first), the
    /// held inputs u(k−1) and, with the filtered bias, the estimates d(k−1) per CV; with
    /// them u(k) = u(k−1) + Δu(k) as [`MimoDmc::step`] computes.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] or [`Error::NonFiniteEntry`] from
    /// [`LinearController::new`] (not expected for a validated controller).
    pub fn linear_controller(&self) -> Result<LinearController> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let n_past = self.model_horizon - 1;
        let held = nu * n_past;
        // The filtered bias adds d(k−1) per CV after the held inputs.
        let n_filtered = if self.filter_gains.is_some() { ny } else { 0 };
        let filtered = held + nu;
        let nc = filtered + n_filtered;
        let len = self.model_horizon + 1;
        // ŷ_i(k) = W_i·xc: s_ij(N) on the held input j, s_ij(n) − s_ij(N) on Δu_j(k−n).
        let mut model_output = DMatrix::zeros(ny, nc);
        for i in 0..ny {
            for j in 0..nu {
                let s = &self.step_response[(i * nu + j) * len..(i * nu + j + 1) * len];
                let settled = s[self.model_horizon];
                model_output[(i, held + j)] = settled;
                for lag in 0..n_past {
                    model_output[(i, j * n_past + lag)] = s[lag + 1] - settled;
                }
            }
        }
        // The level the prediction starts from: level = Λ_y·y + level_x·xc, with
        // level = y (plain bias), or (1 − L)∘(ŷ + d(k−1)) + L∘y (filtered).
        let mut level_x = DMatrix::zeros(ny, nc);
        let mut level_y = DMatrix::identity(ny, ny);
        if let Some(gains) = &self.filter_gains {
            for (i, &gain) in gains.iter().enumerate() {
                for col in 0..nc {
                    level_x[(i, col)] = (1.0 - gain) * model_output[(i, col)];
                }
                level_x[(i, filtered + i)] += 1.0 - gain;
                level_y[(i, i)] = gain;
            }
        }
        let error_gain = DMatrix::from_row_slice(nu, ny, &self.error_gain);
        // Δu(k) = K_r·(r − level) − Σ g·past = moves_x·xc + K_r·r + moves_y·y.
        let mut moves_x = -(&error_gain * &level_x);
        for a in 0..nu {
            for j in 0..nu {
                for lag in 0..n_past {
                    moves_x[(a, j * n_past + lag)] -= self.past_move_gain.get(j, a, lag);
                }
            }
        }
        let moves_y = -(&error_gain * &level_y);
        // u(k) = u(k−1) + Δu(k).
        let mut c = moves_x.clone();
        for a in 0..nu {
            c[(a, held + a)] += 1.0;
        }
        let d_r = error_gain.clone();
        let d_y = moves_y.clone();
        let mut a = DMatrix::zeros(nc, nc);
        let mut b_r = DMatrix::zeros(nc, ny);
        let mut b_y = DMatrix::zeros(nc, ny);
        for j in 0..nu {
            let block = j * n_past;
            if n_past > 0 {
                // The newest past move of input j becomes Δu_j(k); the older ones shift.
                a.row_mut(block).copy_from(&moves_x.row(j));
                b_r.row_mut(block).copy_from(&d_r.row(j));
                b_y.row_mut(block).copy_from(&moves_y.row(j));
                for lag in 1..n_past {
                    a[(block + lag, block + lag - 1)] = 1.0;
                }
            }
            // The held input becomes u(k).
            a.row_mut(held + j).copy_from(&c.row(j));
            b_r.row_mut(held + j).copy_from(&d_r.row(j));
            b_y.row_mut(held + j).copy_from(&moves_y.row(j));
        }
        if let Some(gains) = &self.filter_gains {
            // d(k) = level − ŷ(k) = −L∘ŷ(k) + (1 − L)∘d(k−1) + L∘y.
            for (i, &gain) in gains.iter().enumerate() {
                for col in 0..nc {
                    a[(filtered + i, col)] = -gain * model_output[(i, col)];
                }
                a[(filtered + i, filtered + i)] += 1.0 - gain;
                b_y[(filtered + i, i)] = gain;
            }
        }
        LinearController::new(a, b_r, b_y, c, d_r, d_y)
    }

    /// The nominal loop around the controller's own model (realised by `to_ss`): S0 and T_r
    /// from [`LinearController::nominal_loop`].
    ///
    /// # Errors
    /// As [`LinearController::nominal_loop`], and [`Error::Lti`] from the realisation.
    pub fn nominal_loop(&self) -> Result<NominalLoop> {
        self.linear_controller()?.nominal_loop(&self.model.to_ss()?)
    }
}

/// The mutable part of a running [`MimoDmc`]: past moves per input, the held inputs and,
/// for a constrained controller, the QP solver. Made by [`MimoDmc::new_state`].
#[derive(Debug)]
pub struct MimoDmcState {
    /// Per input j a doubled ring buffer of its N − 1 past moves at
    /// `j·2(N−1) + head ..`, Δu_j(k−1) first.
    past_moves: Vec<f64>,
    n_past: usize,
    head: usize,
    input: Vec<f64>,
    input_move: Vec<f64>,
    step_idx: usize,
    /// The filtered bias's d(k−1) per CV (zero for the plain bias).
    disturbance: Vec<f64>,
    /// Workspace: the level each prediction starts from (ny).
    level: Vec<f64>,
    /// Workspace: the truncated model's output ŷ(k) of the filtered bias (ny).
    model_output: Vec<f64>,
    /// Workspace: the past-move term Σ_j Σ_n g_j(n)·Δu_j(k−n) of the law (nu).
    past_term: Vec<f64>,
    /// The next step's past-move term (nu) and truncated model output (ny, with the
    /// filtered bias) without their newest moves, computed ahead.
    past_term_ahead: ProductsAhead,
    model_output_ahead: ProductsAhead,
    qp: Option<QpProblem>,
    /// The free response and the target over the horizon (P·ny, output index fastest);
    /// empty for an unconstrained controller.
    free_response: Vec<f64>,
    target: Vec<f64>,
}

impl MimoDmcState {
    /// The inputs held now, u(k−1) before a step and u(k) after it.
    pub fn input(&self) -> &[f64] {
        &self.input
    }
    /// The moves Δu(k) of the last step.
    pub fn last_move(&self) -> &[f64] {
        &self.input_move
    }
    /// The filtered bias's estimate d(k−1) per CV (zeros for the plain bias).
    pub fn disturbance_estimate(&self) -> &[f64] {
        &self.disturbance
    }
    /// Steps taken.
    pub fn n_steps(&self) -> usize {
        self.step_idx
    }
    /// The interior-point iterations of the last step's QP solve: zero when no solve was
    /// needed (the unconstrained plan was feasible, or the last active set was certified
    /// optimal), `None` for an unconstrained controller or before the first step.
    pub fn qp_iterations(&self) -> Option<u32> {
        self.qp
            .as_ref()
            .filter(|_| self.step_idx > 0)
            .map(QpProblem::iterations)
    }

    fn push_moves(&mut self) {
        let len = self.n_past;
        if len > 0 {
            self.head = if self.head == 0 {
                len - 1
            } else {
                self.head - 1
            };
        }
        for (j, &input_move) in self.input_move.iter().enumerate() {
            self.input[j] += input_move;
            if len > 0 {
                let base = j * 2 * len + self.head;
                self.past_moves[base] = input_move;
                self.past_moves[base + len] = input_move;
            }
        }
    }
}

/// A recorded MIMO closed loop: time along rows, one column per channel.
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
/// through its `to_ss`) under `dmc` for the set-point `setpoint` (n_samples × ny) and an
/// optional additive output disturbance of the same shape. At sample k: y(k) = C·x(k) + v(k)
/// is measured, u(k) computed and held, x(k+1) = A·x(k) + B·u(k).
///
/// # Errors
/// [`Error::InvalidMimoPlant`] (shape or feedthrough), [`Error::SampleTimeMismatch`],
/// [`Error::ShapeMismatch`] for the signals, [`Error::UnstableLoop`] (refused before the
/// simulation, from the spectral radius of the loop with this plant), and errors of
/// [`MimoDmc::step`].
pub fn simulate_mimo_closed_loop(
    dmc: &MimoDmc,
    plant: &DiscreteSs,
    setpoint: &DMatrix<f64>,
    output_disturbance: Option<&DMatrix<f64>>,
) -> Result<MimoClosedLoopRecord> {
    let (ny, nu) = (dmc.n_outputs(), dmc.n_inputs());
    if plant.n_outputs() != ny || plant.n_inputs() != nu {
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
    if (model_ts - plant_ts).abs() > 1e-12 * model_ts.abs() {
        return Err(Error::SampleTimeMismatch {
            model: model_ts,
            plant: plant_ts,
        });
    }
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
    let spectral_radius = dmc.linear_controller()?.nominal_spectral_radius(plant)?;
    if spectral_radius.is_nan() || spectral_radius >= 1.0 {
        return Err(Error::UnstableLoop { spectral_radius });
    }
    let mut state = dmc.new_state()?;
    let mut x = DVector::zeros(plant.n_states());
    let mut x_next = DVector::zeros(plant.n_states());
    let mut u = DVector::zeros(nu);
    let mut y = vec![0.0; ny];
    let mut r = vec![0.0; ny];
    let mut record = MimoClosedLoopRecord {
        setpoint: setpoint.clone(),
        input: DMatrix::zeros(n_samples, nu),
        output: DMatrix::zeros(n_samples, ny),
    };
    let c = plant.c();
    for k in 0..n_samples {
        for i in 0..ny {
            let mut acc = output_disturbance.map_or(0.0, |v| v[(k, i)]);
            for s in 0..x.len() {
                acc += c[(i, s)] * x[s];
            }
            y[i] = acc;
            r[i] = setpoint[(k, i)];
            record.output[(k, i)] = acc;
        }
        let input = dmc.step(&mut state, &y, &r)?;
        for j in 0..nu {
            u[j] = input[j];
            record.input[(k, j)] = input[j];
        }
        x_next.gemv(1.0, plant.a(), &x, 0.0);
        x_next.gemv(1.0, plant.b(), &u, 1.0);
        std::mem::swap(&mut x, &mut x_next);
    }
    Ok(record)
}

fn check_sample(
    field: &'static str,
    values: &[f64],
    expected: usize,
    step_idx: usize,
) -> Result<()> {
    if values.len() != expected {
        return Err(Error::LengthMismatch {
            field,
            expected,
            found: values.len(),
        });
    }
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(Error::NonFiniteSample {
            field,
            sample_idx: step_idx,
            value,
        }),
        None => Ok(()),
    }
}

fn is_zero(element: &DiscreteTf) -> bool {
    element.num().iter().all(|&c| c == 0.0)
}

fn validate(config: &MimoDmcConfig, ny: usize, nu: usize) -> Result<()> {
    check_horizons(
        config.prediction_horizon,
        config.control_horizon,
        config.model_horizon,
        &[
            ("n_outputs", ny, MAX_MIMO_CHANNELS),
            ("n_inputs", nu, MAX_MIMO_CHANNELS),
        ],
    )?;
    if config.cv_weights.len() != ny {
        return Err(Error::ShapeMismatch {
            field: "cv_weights",
            expected: (ny, 1),
            found: (config.cv_weights.len(), 1),
        });
    }
    if config.move_suppressions.len() != nu {
        return Err(Error::ShapeMismatch {
            field: "move_suppressions",
            expected: (nu, 1),
            found: (config.move_suppressions.len(), 1),
        });
    }
    for (field, weights) in [
        ("cv_weights", &config.cv_weights),
        ("move_suppressions", &config.move_suppressions),
    ] {
        if let Some(index) = weights.iter().position(|&w| !(w.is_finite() && w > 0.0)) {
            return Err(Error::InvalidChannelWeight {
                field,
                index,
                value: weights[index],
            });
        }
    }
    let tolerance = config.settling_tolerance;
    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
        return Err(Error::InvalidSettlingTolerance { value: tolerance });
    }
    if let MimoEstimator::FilteredBias { gains } = &config.estimator {
        if gains.len() != ny {
            return Err(Error::ShapeMismatch {
                field: "estimator.gains",
                expected: (ny, 1),
                found: (gains.len(), 1),
            });
        }
        if let Some(index) = gains
            .iter()
            .position(|&g| !(g.is_finite() && g > 0.0 && g <= 1.0))
        {
            return Err(Error::InvalidChannelEstimatorGain {
                index,
                value: gains[index],
            });
        }
    }
    if let Some(constraints) = &config.constraints {
        for (field, bounds) in [
            ("constraints.input", &constraints.input),
            ("constraints.rate", &constraints.rate),
        ] {
            if bounds.len() != nu {
                return Err(Error::ShapeMismatch {
                    field,
                    expected: (nu, 1),
                    found: (bounds.len(), 1),
                });
            }
            for (index, b) in bounds.iter().enumerate() {
                if b.validate(field).is_err() {
                    return Err(Error::InvalidChannelBounds {
                        field,
                        index,
                        min: b.min,
                        max: b.max,
                    });
                }
            }
        }
    }
    Ok(())
}

/// The model horizon over all channels, after checking every element; the checks on
/// dead time and integrators come before any settling computation is sized.
fn model_horizon(config: &MimoDmcConfig, model: &DiscreteTfm) -> Result<usize> {
    let (ny, nu) = model.shape();
    let p = config.prediction_horizon;
    let tolerance = config.settling_tolerance;
    let at = |output: usize, input: usize| {
        move |source: Error| Error::MimoChannel {
            output,
            input,
            source: Box::new(source),
        }
    };
    let mut reaches = vec![false; nu];
    for i in 0..ny {
        for j in 0..nu {
            let element = model.element(i, j);
            if !element.is_strictly_proper() {
                return Err(at(i, j)(Error::ModelNotStrictlyProper));
            }
            if is_zero(element) {
                continue;
            }
            reaches[j] |= check_dead_time(element, p).is_ok();
            let n_integrators = poles_at_one(element.den());
            if n_integrators > 0 {
                return Err(at(i, j)(Error::IntegratingModel { n_integrators }));
            }
        }
    }
    if let Some(input) = reaches.iter().position(|&r| !r) {
        return Err(Error::InputWithoutEffect {
            input,
            prediction_horizon: p,
        });
    }
    let mut required = 1;
    for i in 0..ny {
        for j in 0..nu {
            let element = model.element(i, j);
            if is_zero(element) {
                continue;
            }
            let spectral_radius = element.spectral_radius().map_err(|e| at(i, j)(e.into()))?;
            if spectral_radius.is_nan() || spectral_radius >= 1.0 {
                return Err(at(i, j)(Error::UnstableModel { spectral_radius }));
            }
            let channel = settling_horizon(element, spectral_radius, tolerance)?;
            if let ModelHorizon::Fixed(n) = config.model_horizon
                && n < channel
            {
                return Err(at(i, j)(Error::ModelHorizonTooShort {
                    model_horizon: n,
                    required: channel,
                    tolerance,
                }));
            }
            required = required.max(channel);
        }
    }
    Ok(match config.model_horizon {
        ModelHorizon::Fixed(n) => n,
        ModelHorizon::Settled => required,
    })
}

fn effective_weights(config: &MimoDmcConfig) -> (Vec<f64>, Vec<f64>) {
    let apply = |w: &[f64]| -> Vec<f64> {
        match config.weight_convention {
            WeightConvention::Linear => w.to_vec(),
            WeightConvention::Squared => w.iter().map(|v| v * v).collect(),
        }
    };
    (apply(&config.cv_weights), apply(&config.move_suppressions))
}

/// The first nu rows of (AᵀQA + Λ)⁻¹AᵀQ, Q = diag(q) repeated over the horizon, Λ =
/// diag(λ) repeated over the moves; by Cholesky, since the Hessian is positive definite.
fn first_moves_gain(
    dynamic_matrix: &DMatrix<f64>,
    q: &[f64],
    lambda: &[f64],
    ny: usize,
    nu: usize,
) -> Result<DMatrix<f64>> {
    let out_of_range = || Error::WeightsOutOfRange {
        cv_weight_effective: q.iter().copied().fold(f64::NAN, f64::max),
        move_suppression_effective: lambda.iter().copied().fold(f64::NAN, f64::min),
    };
    if q.iter().chain(lambda).any(|&w| !(w.is_finite() && w > 0.0)) {
        return Err(out_of_range());
    }
    let mut weighted_t = dynamic_matrix.transpose();
    for (col, mut column) in weighted_t.column_iter_mut().enumerate() {
        column *= q[col % ny];
    }
    let mut hessian = &weighted_t * dynamic_matrix;
    for d in 0..hessian.nrows() {
        hessian[(d, d)] += lambda[d % nu];
    }
    if hessian.iter().any(|v| !v.is_finite()) {
        return Err(out_of_range());
    }
    let cholesky = hessian.cholesky().ok_or_else(out_of_range)?;
    let full_gain = cholesky.solve(&weighted_t);
    Ok(full_gain.rows(0, nu).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller(move_suppression: f64) -> MimoDmc {
        let element = |gain: f64, pole: f64| {
            DiscreteTf::new(vec![0.0, gain * (1.0 - pole)], vec![1.0, -pole], 1.0).unwrap()
        };
        let model = DiscreteTfm::new(vec![
            vec![element(1.0, 0.8), element(0.4, 0.7)],
            vec![element(-0.3, 0.6), element(1.2, 0.85)],
        ])
        .unwrap();
        MimoDmc::new(
            MimoDmcConfig {
                prediction_horizon: 12,
                control_horizon: 3,
                model_horizon: ModelHorizon::Fixed(60),
                settling_tolerance: 1e-3,
                cv_weights: vec![1.0, 1.0],
                move_suppressions: vec![move_suppression; 2],
                weight_convention: WeightConvention::Linear,
                estimator: MimoEstimator::Bias,
                constraints: None,
            },
            &model,
        )
        .unwrap()
    }

    /// The moves of one step of `dmc` on `state`, at sample k of a fixed record.
    fn step_at(dmc: &MimoDmc, state: &mut MimoDmcState, k: usize) -> Vec<f64> {
        let output = [0.1 * k as f64, -0.05 * (k * k) as f64];
        dmc.step(state, &output, &[1.0, -0.5]).unwrap().to_vec()
    }

    fn assert_close(a: &[f64], b: &[f64], k: usize) {
        for (a, b) in a.iter().zip(b) {
            assert!(
                (a - b).abs() <= 1e-14 * (1.0 + b.abs()),
                "step {k}: {a} against {b}"
            );
        }
    }

    /// The past-move term a step computes ahead serves only the next step of the same
    /// controller: a state stepped by another controller of the same shape (here after an
    /// odd number of steps, when the part ahead is kept) gets that controller's law, as a
    /// state without the part ahead does.
    #[test]
    fn the_part_ahead_is_for_its_own_controller() {
        let (first, second) = (controller(1.0), controller(0.2));
        let mut kept = first.new_state().unwrap();
        let mut cleared = first.new_state().unwrap();
        for k in 0..3 {
            assert_eq!(
                step_at(&first, &mut kept, k),
                step_at(&first, &mut cleared, k)
            );
        }
        assert!(kept.past_term_ahead.is_kept());
        cleared.past_term_ahead.clear();
        for k in 3..6 {
            let a = step_at(&second, &mut kept, k);
            assert_close(&a, &step_at(&second, &mut cleared, k), k);
        }
        // And the controller's own next step uses it: the same moves as computing afresh.
        let mut fresh = first.new_state().unwrap();
        let mut reference = first.new_state().unwrap();
        for k in 0..6 {
            let a = step_at(&first, &mut fresh, k);
            reference.past_term_ahead.clear();
            assert_close(&a, &step_at(&first, &mut reference, k), k);
        }
    }
}
