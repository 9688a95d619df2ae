//! The validated controller [`Dmc`] and its mutable run-time state [`DmcState`].

use nalgebra::DMatrix;
use nomsens_lti::DiscreteTf;

use crate::config::{DmcConfig, Estimator, ModelHorizon, WeightConvention};
use crate::qp::{QpProblem, QpSpec, add_free_response};
use crate::{Error, Result};

/// The largest model horizon N, given ([`ModelHorizon::Fixed`]) or derived
/// ([`ModelHorizon::Settled`]).
///
/// The controller keeps N step coefficients and N − 1 past moves, and the nominal loop's
/// stability test works on its characteristic polynomial of degree about N in O(N²) per
/// test; at this limit `Dmc::new` plus the loop's verdict take about a second.
pub const MAX_MODEL_HORIZON: usize = 10_000;

/// The largest prediction horizon P: the dynamic matrix is P×M and each step's free
/// response P long, and forming the Hessian costs O(P·M²).
pub const MAX_PREDICTION_HORIZON: usize = 2_000;

/// The largest control horizon M: the Hessian (M×M) is factored once, and a constrained
/// step solves a QP in M (or M + 1) unknowns.
pub const MAX_CONTROL_HORIZON: usize = 200;

/// A validated DMC: the configuration, the model's step coefficients and the gains, all
/// computed once.
///
/// The prediction of the model output i samples ahead, with the moves Δu(k..k+M−1) still to
/// be chosen, is (s_n = 0 for n ≤ 0, s_n = s_N for n ≥ N)
///
/// ŷ(k+i) = ŷ_N(k) + d(k) + Σ_{n=1}^{N−1} (s_{min(n+i,N)} − s_n)·Δu(k−n) + Σ_{j=0}^{M−1} s_{i−j}·Δu(k+j),
///
/// where ŷ_N(k) = s_N·u(k−1) + Σ_{n=1}^{N−1} (s_n − s_N)·Δu(k−n) is the output of the
/// truncated step-response model and d(k) the estimator's offset. With the dynamic matrix
/// A[i, j] = s_{i−j+1} (P×M) and the cost J = Σ q·e(k+i)² + Σ λ·Δu(k+j)² (docs/method.md §4), the
/// unconstrained first move is Δu(k) = K·(r − free response), K the first row of
/// (q AᵀA + λ I)⁻¹ q Aᵀ. For the closed form used per step this is rearranged into
///
/// Δu(k) = Σ_i K_i r(k+i) − (Σ_i K_i)·(ŷ_N(k) + d(k)) − Σ_{n=1}^{N−1} g_n Δu(k−n),
/// g_n = Σ_i K_i (s_{min(n+i,N)} − s_n),
///
/// and with the plain bias ŷ_N(k) + d(k) = y(k): O(N + P) work per step, no allocation.
#[derive(Debug, Clone)]
pub struct Dmc {
    config: DmcConfig,
    model: DiscreteTf,
    /// s_0 = 0, s_1, …, s_N: index n holds s_n.
    step_response: Vec<f64>,
    cv_weight_effective: f64,
    move_weight_effective: f64,
    dynamic_matrix: DMatrix<f64>,
    gain: Vec<f64>,
    gain_sum: f64,
    past_move_gain: Vec<f64>,
    model_output_weights: Vec<f64>,
}

impl Dmc {
    /// Validates `config` against the controller's `model` (a stable, strictly proper
    /// discrete SISO model, dead time included) and computes the step coefficients and gains.
    pub fn new(config: DmcConfig, model: &DiscreteTf) -> Result<Self> {
        validate_scalars(&config)?;
        let n = model_horizon(&config, model)?;
        let p = config.prediction_horizon;
        let m = config.control_horizon;
        // The filter runs the model from zero state: step[0] = s_0 = 0 for a strictly proper model.
        let step_response = model.step(n + 1);
        let s = |idx: usize| step_response[idx.min(n)];
        // The dead time was checked from the coefficients; this also catches a step
        // response that is zero over P for any other reason.
        if (1..=p).all(|i| s(i) == 0.0) {
            return Err(Error::DeadTimeCoversHorizon {
                prediction_horizon: p,
                dead_time: p,
            });
        }
        let (cv_weight_effective, move_weight_effective) = match config.weight_convention {
            WeightConvention::Linear => (config.cv_weight, config.move_suppression),
            WeightConvention::Squared => (
                config.cv_weight * config.cv_weight,
                config.move_suppression * config.move_suppression,
            ),
        };
        // A[i−1, j] = s_{i−j} for predictions i = 1..P and moves j = 0..M−1.
        let dynamic_matrix = DMatrix::from_fn(
            p,
            m,
            |row, j| if row + 1 > j { s(row + 1 - j) } else { 0.0 },
        );
        let gain = first_move_gain(&dynamic_matrix, cv_weight_effective, move_weight_effective)?;
        let gain_sum = gain.iter().sum();
        let s_n = s(n);
        let past_move_gain = (1..n)
            .map(|lag| {
                (1..=p)
                    .map(|i| gain[i - 1] * (s(lag + i) - s(lag)))
                    .sum::<f64>()
            })
            .collect();
        let model_output_weights = (1..n).map(|lag| s(lag) - s_n).collect();
        Ok(Self {
            config,
            model: model.clone(),
            step_response,
            cv_weight_effective,
            move_weight_effective,
            dynamic_matrix,
            gain,
            gain_sum,
            past_move_gain,
            model_output_weights,
        })
    }

    /// The configuration this controller was built from.
    pub fn config(&self) -> &DmcConfig {
        &self.config
    }
    /// The controller's model (as given, exact: the recorded ŷ uses it).
    pub fn model(&self) -> &DiscreteTf {
        &self.model
    }
    /// Prediction horizon P.
    pub fn prediction_horizon(&self) -> usize {
        self.config.prediction_horizon
    }
    /// Control horizon M.
    pub fn control_horizon(&self) -> usize {
        self.config.control_horizon
    }
    /// Model horizon N (given or derived).
    pub fn model_horizon(&self) -> usize {
        self.step_response.len() - 1
    }
    /// The step coefficients s_1..s_N.
    pub fn step_coefficients(&self) -> &[f64] {
        &self.step_response[1..]
    }
    /// The weight q on the squared output error, after the weight convention.
    pub fn cv_weight_effective(&self) -> f64 {
        self.cv_weight_effective
    }
    /// The weight λ on the squared move, after the weight convention.
    pub fn move_weight_effective(&self) -> f64 {
        self.move_weight_effective
    }
    /// The dynamic matrix A (P×M), A[i, j] = s_{i−j+1} with 0-based i, j.
    pub fn dynamic_matrix(&self) -> &DMatrix<f64> {
        &self.dynamic_matrix
    }
    /// The unconstrained gain K (length P): the first row of (q AᵀA + λI)⁻¹ q Aᵀ.
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }
    /// The coefficients g_n (n = 1..N−1) of the past moves in the closed-form law.
    pub fn past_move_gain(&self) -> &[f64] {
        &self.past_move_gain
    }
    /// True when constraints are configured (each step then solves a QP).
    pub fn is_constrained(&self) -> bool {
        self.config.constraints.is_some()
    }

    pub(crate) fn gain_sum(&self) -> f64 {
        self.gain_sum
    }
    pub(crate) fn model_output_weights(&self) -> &[f64] {
        &self.model_output_weights
    }
    pub(crate) fn settled_step(&self) -> f64 {
        self.step_response[self.model_horizon()]
    }
    /// s_n with s_n = s_N beyond N.
    pub(crate) fn step_at(&self, idx: usize) -> f64 {
        self.step_response[idx.min(self.model_horizon())]
    }
    pub(crate) fn estimator_gain(&self) -> Option<f64> {
        match self.config.estimator {
            Estimator::Bias => None,
            Estimator::FilteredBias { gain } => Some(gain),
        }
    }

    /// A fresh run-time state: zero past moves, zero input, zero disturbance estimate.
    ///
    /// For a constrained controller this sets up the QP solver once.
    pub fn new_state(&self) -> Result<DmcState> {
        let mut state = self.new_unconstrained_state();
        if let Some(constraints) = &self.config.constraints {
            state.qp = Some(QpProblem::new(&QpSpec {
                dynamic_matrix: &self.dynamic_matrix,
                cv_weights: &[self.cv_weight_effective],
                move_weights: &[self.move_weight_effective],
                input: &[constraints.input],
                rate: &[constraints.rate],
                output: &[constraints.output],
                output_slack_weight: constraints.output_slack_weight,
            })?);
        }
        Ok(state)
    }

    /// One control step: y(k) has been measured, u(k) is computed and returned (then held).
    ///
    /// `setpoint` holds r(k), r(k+1), …: without preview only r(k) = `setpoint[0]` is used
    /// and held over the horizon; with preview r(k+i), i = 1..P, is `setpoint[i]`, the last
    /// given value held when the slice is shorter. The unconstrained step allocates nothing.
    ///
    /// A constrained controller first forms the unconstrained plan over all M moves; when it
    /// satisfies every bound it is the QP's solution and is applied without a solve (so the
    /// law equals the unconstrained one exactly where no constraint is active). Otherwise the
    /// QP is updated in place; the previous step's active set is tried first (its
    /// equality-constrained optimum, accepted only when it satisfies every bound with
    /// non-negative multipliers, which proves it the QP's minimiser), and clarabel solves
    /// the QP when it fails, its status checked.
    pub fn step(
        &self,
        state: &mut DmcState,
        measured_output: f64,
        setpoint: &[f64],
    ) -> Result<f64> {
        self.step_with(state, measured_output, setpoint, false)
    }

    /// As [`Dmc::step`], but a constrained controller always solves the QP with clarabel,
    /// even when the unconstrained plan or the last active set would do: for checking the
    /// QP against the closed form and for timing solves. For an unconstrained controller
    /// it is [`Dmc::step`].
    pub fn step_solving_qp(
        &self,
        state: &mut DmcState,
        measured_output: f64,
        setpoint: &[f64],
    ) -> Result<f64> {
        self.step_with(state, measured_output, setpoint, true)
    }

    fn step_with(
        &self,
        state: &mut DmcState,
        measured_output: f64,
        setpoint: &[f64],
        always_solve: bool,
    ) -> Result<f64> {
        let (offset_level, disturbance) = self.estimate(state, measured_output, setpoint)?;
        let input_move = match state.qp.as_mut() {
            None => self.closed_form_move(state, offset_level, setpoint)?,
            Some(qp) => {
                let p = self.config.prediction_horizon;
                for i in 1..=p {
                    let r = self.setpoint_ahead(setpoint, i);
                    if !r.is_finite() {
                        return Err(first_non_finite(setpoint, state.step_idx));
                    }
                    state.target[i - 1] = r;
                }
                let n_moves = self.model_horizon() - 1;
                let window = &state.past_moves[state.head..state.head + n_moves];
                state.free_response.fill(offset_level);
                add_free_response(&self.step_response, window, &mut state.free_response, 1);
                let previous_input = std::slice::from_ref(&state.previous_input);
                let shortcut = !always_solve
                    && qp.feasible_unconstrained_move(
                        &state.target,
                        &state.free_response,
                        previous_input,
                    );
                if !shortcut {
                    qp.solve(
                        &state.target,
                        &state.free_response,
                        previous_input,
                        state.step_idx,
                        !always_solve,
                    )?;
                }
                qp.first_moves()[0]
            }
        };
        Ok(state.apply_move(input_move, disturbance))
    }

    /// One step of the unconstrained closed-form law, whatever the configuration: what the
    /// linear loop runs to obtain its impulse responses (a constrained controller follows
    /// this law while no constraint is active).
    pub(crate) fn step_unconstrained(
        &self,
        state: &mut DmcState,
        measured_output: f64,
        setpoint: &[f64],
    ) -> Result<f64> {
        let (offset_level, disturbance) = self.estimate(state, measured_output, setpoint)?;
        let input_move = self.closed_form_move(state, offset_level, setpoint)?;
        Ok(state.apply_move(input_move, disturbance))
    }

    /// A fresh state without a QP, for [`Dmc::step_unconstrained`].
    pub(crate) fn new_unconstrained_state(&self) -> DmcState {
        let n_moves = self.model_horizon() - 1;
        let p = self.prediction_horizon();
        DmcState {
            past_moves: vec![0.0; 2 * n_moves],
            head: 0,
            previous_input: 0.0,
            previous_disturbance: 0.0,
            step_idx: 0,
            qp: None,
            free_response: vec![0.0; p],
            target: vec![0.0; p],
        }
    }

    /// The move Δu(k) the unconstrained closed-form law would make from `state`, without
    /// changing it: what a constrained controller does while no constraint is active.
    pub fn unconstrained_move(
        &self,
        state: &DmcState,
        measured_output: f64,
        setpoint: &[f64],
    ) -> Result<f64> {
        let (offset_level, _) = self.estimate(state, measured_output, setpoint)?;
        self.closed_form_move(state, offset_level, setpoint)
    }

    /// r(k+i) as the law sees it: `setpoint[i]` (last value held) with preview, r(k) without.
    #[inline]
    fn setpoint_ahead(&self, setpoint: &[f64], i: usize) -> f64 {
        if self.config.preview {
            setpoint[i.min(setpoint.len() - 1)]
        } else {
            setpoint[0]
        }
    }

    /// Checks the inputs and returns ŷ_N(k) + d(k), the level the prediction starts from,
    /// and the new disturbance estimate d(k) (zero for the plain bias, which keeps none).
    #[inline]
    fn estimate(
        &self,
        state: &DmcState,
        measured_output: f64,
        setpoint: &[f64],
    ) -> Result<(f64, f64)> {
        if state.past_moves.len() != 2 * (self.model_horizon() - 1) {
            return Err(Error::ForeignState {
                expected: self.model_horizon() - 1,
                found: state.past_moves.len() / 2,
            });
        }
        if !measured_output.is_finite() {
            return Err(Error::NonFiniteSample {
                field: "measured_output",
                sample_idx: state.step_idx,
                value: measured_output,
            });
        }
        if setpoint.is_empty() {
            return Err(Error::LengthMismatch {
                field: "setpoint",
                expected: 1,
                found: 0,
            });
        }
        Ok(match self.estimator_gain() {
            None => (measured_output, 0.0),
            Some(filter_gain) => {
                let model_output = self.settled_step() * state.previous_input
                    + dot(self.model_output_weights(), state.window());
                let disturbance = state.previous_disturbance
                    + filter_gain * (measured_output - model_output - state.previous_disturbance);
                (model_output + disturbance, disturbance)
            }
        })
    }

    /// Δu(k) = Σ_i K_i r(k+i) − (Σ_i K_i)·(ŷ_N(k) + d(k)) − Σ_n g_n Δu(k−n).
    #[inline]
    fn closed_form_move(
        &self,
        state: &DmcState,
        offset_level: f64,
        setpoint: &[f64],
    ) -> Result<f64> {
        let reference_term = if self.config.preview {
            let mut acc = 0.0;
            for (i, k) in self.gain.iter().enumerate() {
                acc += k * self.setpoint_ahead(setpoint, i + 1);
            }
            acc
        } else {
            self.gain_sum * setpoint[0]
        };
        if !reference_term.is_finite() {
            return Err(first_non_finite(setpoint, state.step_idx));
        }
        Ok(reference_term
            - self.gain_sum * offset_level
            - dot(&self.past_move_gain, state.window()))
    }
}

fn first_non_finite(setpoint: &[f64], step_idx: usize) -> Error {
    let value = setpoint
        .iter()
        .copied()
        .find(|v| !v.is_finite())
        .unwrap_or(f64::NAN);
    Error::NonFiniteSample {
        field: "setpoint",
        sample_idx: step_idx,
        value,
    }
}

/// The mutable part of a running DMC: past moves, the held input, the disturbance estimate
/// and, for a constrained controller, the QP solver. Made by [`Dmc::new_state`].
#[derive(Debug)]
pub struct DmcState {
    /// A doubled ring buffer of the N−1 past moves: `past_moves[head..head + N − 1]` is
    /// Δu(k−1), Δu(k−2), …, contiguous so that the dot product needs no wrap-around.
    past_moves: Vec<f64>,
    head: usize,
    previous_input: f64,
    previous_disturbance: f64,
    step_idx: usize,
    qp: Option<QpProblem>,
    free_response: Vec<f64>,
    target: Vec<f64>,
}

impl DmcState {
    /// The input u(k−1) held from the previous step.
    pub fn previous_input(&self) -> f64 {
        self.previous_input
    }
    /// The number of control steps taken.
    pub fn n_steps(&self) -> usize {
        self.step_idx
    }
    /// The filtered-bias estimate d(k−1) (zero for the plain bias, which keeps no estimate).
    pub fn disturbance_estimate(&self) -> f64 {
        self.previous_disturbance
    }

    /// The interior-point iterations of the last step's QP solve: zero when no solve was
    /// needed (the unconstrained plan was feasible, or the last active set was certified
    /// optimal), `None` for an unconstrained controller or before the first step.
    pub fn qp_iterations(&self) -> Option<u32> {
        self.qp
            .as_ref()
            .filter(|_| self.step_idx > 0)
            .map(|qp| qp.iterations())
    }

    /// Applies the move Δu(k) and the new estimate d(k), and returns u(k).
    fn apply_move(&mut self, input_move: f64, disturbance: f64) -> f64 {
        let input = self.previous_input + input_move;
        self.push_move(input_move);
        self.previous_input = input;
        self.previous_disturbance = disturbance;
        self.step_idx += 1;
        input
    }

    /// Replaces the input the last step applied by the recorded one: u(k) = `recorded`
    /// and Δu(k) = `recorded − recorded_previous` (the recorded u(k−1)), so that the next
    /// step starts from the memory of the recorded inputs (controller replay).
    ///
    /// When `recorded` equals the computed u(k) the state is left as it is: the move the
    /// step stored is kept bit for bit, which is what makes a replay of the controller's
    /// own data exact rather than exact to rounding.
    pub(crate) fn overwrite_last_input(&mut self, recorded_previous: f64, recorded: f64) {
        if recorded == self.previous_input {
            return;
        }
        let input_move = recorded - recorded_previous;
        let len = self.past_moves.len() / 2;
        if len > 0 {
            self.past_moves[self.head] = input_move;
            self.past_moves[self.head + len] = input_move;
        }
        self.previous_input = recorded;
    }

    /// Δu(k−1), Δu(k−2), …, Δu(k−N+1).
    #[inline]
    fn window(&self) -> &[f64] {
        let n_moves = self.past_moves.len() / 2;
        &self.past_moves[self.head..self.head + n_moves]
    }

    fn push_move(&mut self, input_move: f64) {
        let len = self.past_moves.len() / 2;
        if len == 0 {
            return;
        }
        self.head = if self.head == 0 {
            len - 1
        } else {
            self.head - 1
        };
        self.past_moves[self.head] = input_move;
        self.past_moves[self.head + len] = input_move;
    }
}

/// A dot product with four accumulators, so the additions can overlap.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 4];
    let chunks = a.len() / 4;
    for c in 0..chunks {
        let i = 4 * c;
        acc[0] += a[i] * b[i];
        acc[1] += a[i + 1] * b[i + 1];
        acc[2] += a[i + 2] * b[i + 2];
        acc[3] += a[i + 3] * b[i + 3];
    }
    let mut tail = 0.0;
    for i in 4 * chunks..a.len() {
        tail += a[i] * b[i];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// H = q AᵀA + λ I, the QP's Hessian (half of the cost's second derivative).
fn hessian(dynamic_matrix: &DMatrix<f64>, q: f64, lambda: f64) -> DMatrix<f64> {
    let m = dynamic_matrix.ncols();
    dynamic_matrix.transpose() * dynamic_matrix * q + DMatrix::identity(m, m) * lambda
}

pub(crate) fn positive_weight(field: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidWeight { field, value })
    }
}

/// The horizon checks every DMC shares, in this order: none is zero, each (and each of the
/// `extra` sizes, as (field, value, limit)) is within its bound, and M ≤ P.
pub(crate) fn check_horizons(
    prediction_horizon: usize,
    control_horizon: usize,
    model_horizon: ModelHorizon,
    extra: &[(&'static str, usize, usize)],
) -> Result<()> {
    for (field, value) in [
        ("prediction_horizon", prediction_horizon),
        ("control_horizon", control_horizon),
    ] {
        if value == 0 {
            return Err(Error::ZeroHorizon { field });
        }
    }
    if model_horizon == ModelHorizon::Fixed(0) {
        return Err(Error::ZeroHorizon {
            field: "model_horizon",
        });
    }
    let fixed_model_horizon = match model_horizon {
        ModelHorizon::Fixed(n) => n,
        ModelHorizon::Settled => 0,
    };
    let bounds = [
        (
            "prediction_horizon",
            prediction_horizon,
            MAX_PREDICTION_HORIZON,
        ),
        ("control_horizon", control_horizon, MAX_CONTROL_HORIZON),
        ("model_horizon", fixed_model_horizon, MAX_MODEL_HORIZON),
    ];
    for &(field, value, limit) in bounds.iter().chain(extra) {
        if value > limit {
            return Err(Error::HorizonTooLarge {
                field,
                value,
                limit,
            });
        }
    }
    if control_horizon > prediction_horizon {
        return Err(Error::ControlHorizonExceedsPrediction {
            control_horizon,
            prediction_horizon,
        });
    }
    Ok(())
}

fn validate_scalars(config: &DmcConfig) -> Result<()> {
    check_horizons(
        config.prediction_horizon,
        config.control_horizon,
        config.model_horizon,
        &[],
    )?;
    positive_weight("cv_weight", config.cv_weight)?;
    positive_weight("move_suppression", config.move_suppression)?;
    let tolerance = config.settling_tolerance;
    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
        return Err(Error::InvalidSettlingTolerance { value: tolerance });
    }
    if let Estimator::FilteredBias { gain } = config.estimator
        && !(gain.is_finite() && gain > 0.0 && gain <= 1.0)
    {
        return Err(Error::InvalidEstimatorGain { value: gain });
    }
    if let Some(constraints) = &config.constraints {
        constraints.input.validate("input")?;
        constraints.rate.validate("rate")?;
        constraints.output.validate("output")?;
        if constraints.output.is_bounded() {
            positive_weight(
                "constraints.output_slack_weight",
                constraints.output_slack_weight,
            )?;
        }
    }
    Ok(())
}

/// Checks the model (strictly proper, dead time below P, no integrator, stable) and
/// returns the model horizon N: the given one when it covers the settling, else the
/// settled one.
fn model_horizon(config: &DmcConfig, model: &DiscreteTf) -> Result<usize> {
    if !model.is_strictly_proper() {
        return Err(Error::ModelNotStrictlyProper);
    }
    // Both checks come before anything sized by the model's dynamics is computed: a dead
    // time beyond P or an integrator would otherwise first show as a huge (or endless)
    // settling computation.
    check_dead_time(model, config.prediction_horizon)?;
    let n_integrators = poles_at_one(model.den());
    if n_integrators > 0 {
        return Err(Error::IntegratingModel { n_integrators });
    }
    let spectral_radius = model.spectral_radius()?;
    if spectral_radius.is_nan() || spectral_radius >= 1.0 {
        return Err(Error::UnstableModel { spectral_radius });
    }
    let tolerance = config.settling_tolerance;
    let required = settling_horizon(model, spectral_radius, tolerance)?;
    match config.model_horizon {
        ModelHorizon::Fixed(0) => Err(Error::ZeroHorizon {
            field: "model_horizon",
        }),
        ModelHorizon::Fixed(n) if n < required => Err(Error::ModelHorizonTooShort {
            model_horizon: n,
            required,
            tolerance,
        }),
        ModelHorizon::Fixed(n) => Ok(n),
        ModelHorizon::Settled => Ok(required),
    }
}

/// K, the first row of (q AᵀA + λI)⁻¹ q Aᵀ, by a Cholesky solve.
fn first_move_gain(dynamic_matrix: &DMatrix<f64>, q: f64, lambda: f64) -> Result<Vec<f64>> {
    let out_of_range = || Error::WeightsOutOfRange {
        cv_weight_effective: q,
        move_suppression_effective: lambda,
    };
    // Validated weights are positive and finite, but squaring (or q·AᵀA) can overflow to
    // infinity or underflow to zero.
    if !(q.is_finite() && q > 0.0 && lambda.is_finite() && lambda > 0.0) {
        return Err(out_of_range());
    }
    let hessian = hessian(dynamic_matrix, q, lambda);
    if hessian.iter().any(|v| !v.is_finite()) {
        return Err(out_of_range());
    }
    // The Hessian is q AᵀA + λI with λ > 0, so it is symmetric positive definite in exact
    // arithmetic; in floating point λ can vanish against q·AᵀA.
    let cholesky = hessian.cholesky().ok_or_else(out_of_range)?;
    let full_gain = cholesky.solve(&(dynamic_matrix.transpose() * q));
    Ok(full_gain.row(0).iter().copied().collect())
}

/// Refuses a model whose first non-zero Markov parameter comes after sample P: its step
/// response is zero over the whole prediction horizon. Works on the coefficients alone, so
/// a dead time of any length costs nothing.
pub(crate) fn check_dead_time(model: &DiscreteTf, prediction_horizon: usize) -> Result<()> {
    // With a monic denominator the first non-zero impulse sample is at the index of the
    // first non-zero coefficient of the delayed numerator, and has that coefficient's value.
    let first = model
        .num()
        .iter()
        .position(|&c| c != 0.0)
        .map(|lead| lead.saturating_add(model.delay()));
    match first {
        Some(first) if first <= prediction_horizon => Ok(()),
        _ => Err(Error::DeadTimeCoversHorizon {
            prediction_horizon,
            dead_time: first.map_or(usize::MAX, |f| f - 1),
        }),
    }
}

/// How many times (1 − z⁻¹) divides the monic denominator `den` (ascending powers of z⁻¹),
/// each root at one accepted when the polynomial's value at z = 1 is within rounding
/// (64 ε times the sum of the coefficients' moduli, the error bound of that sum).
pub(crate) fn poles_at_one(den: &[f64]) -> usize {
    let mut poly = den.to_vec();
    let mut count = 0;
    while poly.len() > 1 {
        let value: f64 = poly.iter().sum();
        let size: f64 = poly.iter().map(|c| c.abs()).sum();
        if value.abs() > 64.0 * f64::EPSILON * size {
            break;
        }
        // Synthetic division by (1 − q): quotient coefficients are the partial sums.
        let mut acc = 0.0;
        let quotient: Vec<f64> = poly[..poly.len() - 1]
            .iter()
            .map(|c| {
                acc += c;
                acc
            })
            .collect();
        poly = quotient;
        count += 1;
    }
    count
}

/// The smallest N from which on |s_m − s_∞| ≤ tolerance·max|s| for all m.
///
/// The residual s_∞ − s_m of a stable model decays like ρ^m (times a polynomial in m for
/// repeated poles), so the step response is computed far enough that ρ^m has fallen a
/// further factor of 10⁻³ below the tolerance, and twice that for margin against the
/// polynomial factor; beyond that the residual cannot climb back above the tolerance.
pub(crate) fn settling_horizon(
    model: &DiscreteTf,
    spectral_radius: f64,
    tolerance: f64,
) -> Result<usize> {
    let transient = model.order() + model.delay() + 1;
    let decay = if spectral_radius > 0.0 {
        2.0 * ((tolerance * 1e-3).ln() / spectral_radius.ln()).ceil()
    } else {
        0.0
    };
    let horizon = transient as f64 + decay;
    if horizon > MAX_MODEL_HORIZON as f64 {
        return Err(Error::ModelTooSlow {
            limit: MAX_MODEL_HORIZON,
            tolerance,
        });
    }
    let horizon = horizon as usize;
    let step = model.step(horizon + 1);
    let final_value = model.dc_gain();
    let scale = step
        .iter()
        .fold(final_value.abs(), |acc, v| acc.max(v.abs()));
    let threshold = tolerance * scale;
    let last_unsettled = step
        .iter()
        .rposition(|&s| (s - final_value).abs() > threshold);
    let required = match last_unsettled {
        Some(idx) => idx + 1,
        None => 1,
    };
    Ok(required.max(1))
}
