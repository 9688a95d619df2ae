//! The DMC: [`MimoDmcConfig`] validated against a [`DiscreteTfm`] into [`MimoDmc`], and
//! its control step on a run-time [`MimoDmcState`]. Any number of CVs and MVs; the SISO
//! DMC is the 1 × 1 case ([`MimoDmc::siso`] builds it from the scalar [`DmcConfig`]). With
//! [`crate::MimoConstraints`] (bounds per MV on the inputs and their moves, soft bounds per CV on
//! the predicted outputs) a step solves the QP of module `qp`, after the unconstrained plan
//! and the active-set certificate.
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
//! s_ij(t−l). The cost Σ_t Σ_i q_i·e_i(k+t)² + Σ_l Σ_j λ_j·Δu_j(k+l)² (docs/method.md §4) is
//! minimised by the moves (AᵀQA + Λ)⁻¹AᵀQ·(r − f), f the free response; the first nu rows
//! K of that gain give Δu(k). Rearranged for the per-step closed form,
//!
//! Δu(k) = Σ_t K_t·r(k+t) − K_r·y(k) − Σ_j Σ_{n=1}^{N−1} g_j(n)·Δu_j(k−n),
//! K_t = K[·, (t−1)·ny .. t·ny],  K_r = Σ_t K_t,
//! g_j(n)[a] = Σ_t Σ_i K[a, (t−1)·ny + i]·(s_ij(n+t) − s_ij(n)),
//!
//! with r(k+t) = r(k) without preview (the set-point held over the horizon, so the first
//! term is K_r·r(k)) and the known future set-points with it: O(nu·ny + nu²·N) work per
//! step (O(nu·ny·P) more with preview), no allocation. With the plain bias and no preview
//! the law depends on r − y only (one degree of freedom), so S0 = 1 − T0 on the nominal
//! loop.
//!
//! With the filtered bias ([`MimoEstimator::FilteredBias`]), y(k) above is replaced by the
//! level ŷ(k) + d(k), ŷ the truncated step-response model's output and
//! d_i(k) = d_i(k−1) + L_i·(y_i(k) − ŷ_i(k) − d_i(k−1)): O(ny·nu·N) more work per step, a
//! two-degree-of-freedom law (S0 ≠ 1 − T0), as preview makes it too.
//!
//! **Integrating channels** (a level: one pole at z = 1, DMC's ramp CVs; MV channels only,
//! plain bias only): the step response ramps beyond N at its last slope,
//! s_ij(N + m) = s_ij(N) + m·c_ij, c_ij = s_ij(N) − s_ij(N − 1), N chosen where the
//! channel's impulse response has settled to c_ij. The moves older than N then still move
//! the prediction t samples ahead by t·c_ij·u_j(k−N), and with
//! u_j(k−N) = u_j(k−1) − Σ_(n<N) Δu_j(k−n) the law gains a term in the held inputs,
//! −Σ_j h_j·u_j(k−1), h_j[a] = Σ_t Σ_i K[a, (t−1)·ny + i]·t·c_ij, while each g_j(n) uses
//! s_ij(n+t) − s_ij(n) − t·c_ij. u is in deviation from the operating point, where a level
//! is at rest only with its inputs balanced. Under a constant inflow the plain bias leaves
//! the level off its set-point (K_r·(r − y) = h·u at rest); DMC products add a ramp
//! correction against that, which is not built here.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteTf, DiscreteTfm};
use pulp::Arch;

use crate::config::{DmcConfig, MimoConstraints, MimoDmcConfig, MimoEstimator};
use crate::dmc_checks::{effective_weights, first_moves_gain, model_horizon, step_table, validate};
use crate::dmc_state::MimoDmcState;
use crate::feedforward::Feedforward;
use crate::qp::{QpProblem, QpSpec};
use crate::window_products::{CoefficientRows, ProductsAhead};
use crate::{Error, Result};

mod step;

/// The largest model horizon N, given ([`crate::ModelHorizon::Fixed`]) or derived
/// ([`crate::ModelHorizon::Settled`]).
///
/// The controller keeps N step coefficients and N − 1 past moves, and the nominal loop's
/// stability test works on its characteristic polynomial of degree about N in O(N²) per
/// test; at this limit `MimoDmc::new` plus the loop's verdict take about a second.
pub const MAX_MODEL_HORIZON: usize = 10_000;

/// The largest prediction horizon P: the dynamic matrix is P×M and each step's free
/// response P long, and forming the Hessian costs O(P·M²).
pub const MAX_PREDICTION_HORIZON: usize = 2_000;

/// The largest control horizon M: the Hessian (M×M) is factored once, and a constrained
/// step solves a QP in M (or M + 1) unknowns.
pub const MAX_CONTROL_HORIZON: usize = 200;

/// The largest number of outputs or of inputs of a [`MimoDmc`]'s model: the stacked
/// dynamic matrix is P·ny × M·nu and the Hessian M·nu square.
pub const MAX_MIMO_CHANNELS: usize = 32;

/// A validated DMC of any shape (module documentation: the unconstrained law; with
/// constraints, [`MimoDmc::step`]); the SISO DMC is its 1 × 1 case ([`MimoDmc::siso`]).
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
///     preview: false,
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
    /// The ramp's slope c_ij = s_ij(N) − s_ij(N − 1) of each integrating channel (at
    /// `i·nu + j`), zero for one that settles: beyond N, s_ij(N + m) = s_ij(N) + m·c_ij.
    slopes: Vec<f64>,
    dynamic_matrix: DMatrix<f64>,
    gain: DMatrix<f64>,
    /// K_r (nu × ny), row-major: `a·ny + i`.
    error_gain: Vec<f64>,
    /// g_j(n)[a] as row a of input j, lag n − 1: the rows of one input together, so that
    /// one pass over its past moves serves every output move.
    past_move_gain: CoefficientRows,
    /// With integrating channels, h_j[a] = Σ_t Σ_i K[a, (t−1)·ny + i]·t·c_ij at `a·nu + j`:
    /// how the held input u_j(k−1) enters MV a's move (the ramp the model predicts from
    /// the moves older than N); empty without.
    held_input_gain: Vec<f64>,
    /// With the filtered bias, s_ij(n) − s_ij(N) as row i of input j, lag n − 1: the
    /// truncated model's output in the same layout (`None` for the plain bias).
    model_output_gain: Option<CoefficientRows>,
    /// The weights after the convention: q per CV, λ per MV.
    cv_weights_effective: Vec<f64>,
    move_weights_effective: Vec<f64>,
    /// The filtered bias's gains L_i (`None` for the plain bias).
    filter_gains: Option<Vec<f64>>,
    /// With preview, K row by row (nu rows of P·ny, row-major `a·P·ny + (t−1)·ny + i`),
    /// for Σ_t K_t·r(k+t); empty without.
    preview_gain: Vec<f64>,
    /// The instruction set the per-step products run on, detected once.
    arch: Arch,
    /// The measured disturbances' channels and feedforward (module `feedforward`);
    /// `None` without DVs.
    feedforward: Option<Feedforward>,
    /// The DV channels of the model (ny × nd); `None` without DVs.
    disturbance_model: Option<DiscreteTfm>,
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
        Self::build(config, model, None)
    }

    /// A DMC with measured disturbances (DVs, feedforward): `model` holds the MV channels
    /// (ny × nu) and `disturbance_model` the DV channels (ny × nd, the same checks on every
    /// element; a DV need not act within the prediction horizon). The DVs' measured moves
    /// enter the prediction as the MVs' past moves do (module `feedforward`), so the law
    /// is u(k) = C(r, y, d); its feedback part, and with it the nominal loop, is that of
    /// [`MimoDmc::new`] on `model`. Step it with [`MimoDmc::step_measured`]. With the model
    /// horizon [`crate::ModelHorizon::Settled`], N is the longest settling over both.
    ///
    /// # Errors
    /// As [`MimoDmc::new`]; [`Error::ShapeMismatch`] (`"disturbance_model"`) when its
    /// outputs are not the model's or it has no column, and [`Error::MimoChannel`] with the
    /// DV's column counted after the MVs' for a DV element that fails a check.
    pub fn with_measured_disturbances(
        config: MimoDmcConfig,
        model: &DiscreteTfm,
        disturbance_model: &DiscreteTfm,
    ) -> Result<Self> {
        let (ny, nd) = disturbance_model.shape();
        if ny != model.shape().0 || nd == 0 {
            return Err(Error::ShapeMismatch {
                field: "disturbance_model",
                expected: (model.shape().0, nd.max(1)),
                found: (ny, nd),
            });
        }
        Self::build(config, model, Some(disturbance_model))
    }

    fn build(
        config: MimoDmcConfig,
        model: &DiscreteTfm,
        disturbance_model: Option<&DiscreteTfm>,
    ) -> Result<Self> {
        let (ny, nu) = model.shape();
        validate(&config, ny, nu)?;
        let n = match disturbance_model {
            None => model_horizon(&config, model, nu)?,
            Some(dv) => {
                let columns: Vec<Vec<DiscreteTf>> = (0..ny)
                    .map(|i| {
                        (0..nu)
                            .map(|j| model.element(i, j).clone())
                            .chain((0..dv.shape().1).map(|v| dv.element(i, v).clone()))
                            .collect()
                    })
                    .collect();
                model_horizon(&config, &DiscreteTfm::new(columns)?, nu)?
            }
        };
        let p = config.prediction_horizon;
        let m = config.control_horizon;
        let step_response = step_table(model, n);
        // An integrating channel's step response ramps beyond N at its last slope.
        let slopes: Vec<f64> = (0..ny * nu)
            .map(|c| match model.element(c / nu, c % nu).rate() {
                Some(_) => step_response[c * (n + 1) + n] - step_response[c * (n + 1) + n - 1],
                None => 0.0,
            })
            .collect();
        let s = |i: usize, j: usize, idx: usize| {
            let c = i * nu + j;
            step_response[c * (n + 1) + idx.min(n)] + idx.saturating_sub(n) as f64 * slopes[c]
        };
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
        // With a ramp, the moves older than N still move the prediction t samples ahead
        // by t·c (c the slope): Σ_(n ≥ N) t·c·Δu(k−n) = t·c·u(k−N), and
        // u(k−N) = u(k−1) − Σ_(n < N) Δu(k−n), so each past move's coefficient loses t·c
        // and the held input gains it.
        let past_move_gain = CoefficientRows::new(nu, nu, n - 1, |j, a, lag| {
            let lag = lag + 1;
            let mut acc = 0.0;
            for t in 1..=p {
                for i in 0..ny {
                    let ramp = t as f64 * slopes[i * nu + j];
                    acc += gain[(a, (t - 1) * ny + i)] * (s(i, j, lag + t) - s(i, j, lag) - ramp);
                }
            }
            acc
        });
        let held_input_gain = if slopes.iter().any(|&c| c != 0.0) {
            let mut h = vec![0.0; nu * nu];
            for a in 0..nu {
                for j in 0..nu {
                    for t in 1..=p {
                        for i in 0..ny {
                            h[a * nu + j] +=
                                gain[(a, (t - 1) * ny + i)] * t as f64 * slopes[i * nu + j];
                        }
                    }
                }
            }
            h
        } else {
            Vec::new()
        };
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
            slopes,
            dynamic_matrix,
            error_gain,
            past_move_gain,
            held_input_gain,
            model_output_gain,
            cv_weights_effective: q,
            move_weights_effective: lambda,
            filter_gains: match &config.estimator {
                MimoEstimator::Bias => None,
                MimoEstimator::FilteredBias { gains } => Some(gains.clone()),
            },
            preview_gain: if config.preview {
                (0..nu)
                    .flat_map(|a| (0..p * ny).map(move |col| (a, col)))
                    .map(|(a, col)| gain[(a, col)])
                    .collect()
            } else {
                Vec::new()
            },
            feedforward: disturbance_model
                .map(|dv| Feedforward::new(dv, n, config.prediction_horizon, &gain)),
            disturbance_model: disturbance_model.cloned(),
            gain,
            arch: Arch::new(),
            config,
        })
    }

    /// The SISO DMC, the 1 × 1 case: `config` in its scalar spelling (converted by
    /// `From<DmcConfig>`) on the SISO `model`.
    ///
    /// # Errors
    /// As [`MimoDmc::new`], named as the scalar config names its fields: an error of the
    /// model's one channel as it is (not wrapped in [`Error::MimoChannel`]), a bad weight
    /// as [`Error::InvalidWeight`] (`"cv_weight"`, `"move_suppression"`), bad bounds as
    /// [`Error::InvalidBounds`] (`"input"`, `"rate"`, `"output"`).
    pub fn siso(config: DmcConfig, model: &DiscreteTf) -> Result<Self> {
        Self::new(config.into(), &DiscreteTfm::from(model.clone())).map_err(|e| match e {
            Error::MimoChannel { source, .. } => *source,
            Error::InvalidChannelWeight { field, value, .. } => Error::InvalidWeight {
                field: field.strip_suffix('s').unwrap_or(field),
                value,
            },
            Error::InvalidChannelBounds {
                field, min, max, ..
            } => Error::InvalidBounds {
                field: field.strip_prefix("constraints.").unwrap_or(field),
                min,
                max,
            },
            other => other,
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

    /// The same controller with `constraints` instead of its own (`None`: unconstrained),
    /// for example its MV bounds moved to another operating point: the law is unchanged,
    /// only the QP's bounds are.
    ///
    /// # Errors
    /// As [`MimoDmc::new`] for the constraints: [`Error::ShapeMismatch`] when there is not
    /// one pair per MV or CV, [`Error::InvalidChannelBounds`], [`Error::InvalidChannelWeight`].
    pub fn with_constraints(&self, constraints: Option<MimoConstraints>) -> Result<Self> {
        let mut config = self.config.clone();
        config.constraints = constraints;
        validate(&config, self.n_outputs, self.n_inputs)?;
        Ok(Self {
            config,
            ..self.clone()
        })
    }

    /// True when constraints are configured (a step then goes through the QP).
    pub fn is_constrained(&self) -> bool {
        self.config.constraints.is_some()
    }

    /// The effective weights after the convention: q per CV.
    pub fn cv_weights_effective(&self) -> &[f64] {
        &self.cv_weights_effective
    }
    /// The effective weights after the convention: λ per MV.
    pub fn move_weights_effective(&self) -> &[f64] {
        &self.move_weights_effective
    }
    /// K_r = Σ_t K_t (nu × ny, row-major `a·ny + i`): the gain on r(k) − y(k) of the law
    /// without preview.
    pub fn error_gain(&self) -> &[f64] {
        &self.error_gain
    }
    /// The past-move coefficient g_j(n) of MV `output_move` (n = `lag` in 1..N−1, j =
    /// `input`) in the closed-form law: how the move Δu_j(k−n) enters that MV's move.
    ///
    /// # Panics
    /// When an index is out of range (a bug in the caller).
    #[track_caller]
    pub fn past_move_gain(&self, input: usize, output_move: usize, lag: usize) -> f64 {
        assert!(
            input < self.n_inputs
                && output_move < self.n_inputs
                && (1..self.model_horizon).contains(&lag)
        );
        self.past_move_gain.get(input, output_move, lag - 1)
    }
    /// s_ij(n) for n ≥ 0, held at s_ij(N) beyond N (ramping at the slope c_ij for an
    /// integrating channel).
    pub(crate) fn step_at(&self, output: usize, input: usize, n: usize) -> f64 {
        let len = self.model_horizon + 1;
        let c = output * self.n_inputs + input;
        self.step_response[c * len + n.min(self.model_horizon)]
            + n.saturating_sub(self.model_horizon) as f64 * self.slopes[c]
    }
    /// The ramp's slope c_ij of the channel from input `input` to output `output` (its
    /// step response beyond N is s_ij(N) + m·c_ij): zero unless the channel integrates.
    ///
    /// # Panics
    /// When `output` or `input` is out of range (a bug in the caller).
    #[track_caller]
    pub fn ramp_slope(&self, output: usize, input: usize) -> f64 {
        assert!(output < self.n_outputs && input < self.n_inputs);
        self.slopes[output * self.n_inputs + input]
    }
    /// True when some channel integrates (a ramp CV).
    pub fn is_integrating(&self) -> bool {
        !self.held_input_gain.is_empty()
    }
    /// h_j\[a\], how the held input u_j(k−1) enters MV a's move in the closed-form law
    /// (zero without integrating channels).
    pub fn held_input_gain(&self, input: usize, output_move: usize) -> f64 {
        match self.held_input_gain.is_empty() {
            true => 0.0,
            false => self.held_input_gain[output_move * self.n_inputs + input],
        }
    }
    /// The filtered bias's gains (`None` for the plain bias).
    pub(crate) fn filter_gains(&self) -> Option<&[f64]> {
        self.filter_gains.as_deref()
    }

    /// A fresh run-time state: zero past moves, zero held inputs, zero estimates.
    ///
    /// For a constrained controller this sets up the QP solver once.
    ///
    /// # Errors
    /// [`Error::QpSetup`] when clarabel refuses the QP's data (not expected for a validated
    /// controller).
    pub fn new_state(&self) -> Result<MimoDmcState> {
        let qp = match &self.config.constraints {
            None => None,
            Some(constraints) => Some(QpProblem::new(&QpSpec {
                dynamic_matrix: &self.dynamic_matrix,
                cv_weights: &self.cv_weights_effective,
                move_weights: &self.move_weights_effective,
                input: &constraints.input,
                rate: &constraints.rate,
                output: &constraints.output,
                output_slack_weight: constraints.output_slack_weight,
            })?),
        };
        Ok(self.state_with(qp))
    }

    /// A fresh state without a QP, for [`MimoDmc::step_unconstrained`].
    pub(crate) fn new_unconstrained_state(&self) -> MimoDmcState {
        self.state_with(None)
    }

    fn state_with(&self, qp: Option<QpProblem>) -> MimoDmcState {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let p = self.config.prediction_horizon;
        // The free response and target: the QP's, and a zone step's.
        let stacked = p * ny;
        let reference = if self.config.preview { p * ny } else { 0 };
        MimoDmcState::new(
            nu,
            ny,
            self.model_horizon - 1,
            ProductsAhead::new(nu),
            ProductsAhead::new(if self.model_output_gain.is_some() {
                ny
            } else {
                0
            }),
            qp,
            stacked,
            reference,
        )
        .with_disturbances(
            self.feedforward
                .as_ref()
                .map(Feedforward::new_memory)
                .unwrap_or_default(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ModelHorizon, WeightConvention};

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
                preview: false,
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
