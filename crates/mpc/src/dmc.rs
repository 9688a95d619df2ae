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

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteTf, DiscreteTfm};
use pulp::Arch;

use crate::config::{DmcConfig, MimoDmcConfig, MimoEstimator};
use crate::dmc_checks::{
    check_measurement, effective_weights, first_moves_gain, is_zero, model_horizon, validate,
};
use crate::dmc_state::MimoDmcState;
use crate::feedforward::Feedforward;
use crate::qp::{QpProblem, QpSpec, add_free_response};
use crate::window_products::{CoefficientRows, ProductsAhead, Windows};
use crate::{Error, Result};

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
            error_gain,
            past_move_gain,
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
    /// s_ij(n) for n ≥ 0, held at s_ij(N) beyond N.
    pub(crate) fn step_at(&self, output: usize, input: usize, n: usize) -> f64 {
        let len = self.model_horizon + 1;
        self.step_response[(output * self.n_inputs + input) * len + n.min(self.model_horizon)]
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
        let stacked = if qp.is_some() { p * ny } else { 0 };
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
            setpoint,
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
            setpoint,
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
        self.step_with(state, (measured_output, None), setpoint, Law::Unconstrained)
    }

    #[inline]
    /// A step on y(k) and, with DVs, d(k) (`None`: every DV at zero).
    fn step_with<'s>(
        &self,
        state: &'s mut MimoDmcState,
        (measured_output, measured_disturbance): (&[f64], Option<&[f64]>),
        setpoint: &[f64],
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
        self.check_setpoint(setpoint, step_idx)?;
        if self.config.preview {
            self.fill_reference(&mut state.reference, setpoint);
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
        if constrained || self.filter_gains.is_some() {
            self.estimate(state, measured_output);
        }
        if constrained {
            self.constrained_moves(state, setpoint, always_solve)?;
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
                    *input_move = (reference - correction) - past;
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
                    *input_move = feedback - past;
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

    /// The constrained step's moves into `state.input_move`: the free response over the
    /// horizon (from the estimator's level), the target (r(k) held, or the preview), then
    /// the QP (module `qp`).
    fn constrained_moves(
        &self,
        state: &mut MimoDmcState,
        setpoint: &[f64],
        always_solve: bool,
    ) -> Result<()> {
        let (ny, nu) = (self.n_outputs, self.n_inputs);
        let len = self.model_horizon + 1;
        let preview = self.config.preview;
        for (row, (free, target)) in state
            .free_response
            .iter_mut()
            .zip(state.target.iter_mut())
            .enumerate()
        {
            *free = state.level[row % ny];
            *target = if preview {
                state.reference[row]
            } else {
                setpoint[row % ny]
            };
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
        if let Some(feedforward) = &self.feedforward {
            feedforward.add_to_free_response(&state.dv, &mut state.free_response);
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
}

/// Which law a step runs.
#[derive(Debug, Clone, Copy)]
enum Law {
    /// The configured one: the QP when constrained (`always_solve` skips the shortcuts).
    Configured { always_solve: bool },
    /// The unconstrained closed form, on a state without a QP.
    Unconstrained,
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
