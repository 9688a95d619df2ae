//! Model orders, options, the fitted model and its diagnostics.

use nomsens_lti::DiscreteTf;

use crate::{Error, Result};

/// FIR orders: y(t) = b1 u(t−nk) + … + b_L u(t−nk−L+1) + e(t).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FirOrders {
    /// Number of impulse-response coefficients L (at least 1).
    pub length: usize,
    /// Input delay in samples (0 allows direct feedthrough).
    pub nk: usize,
}

/// ARX orders: A(q) y(t) = B(q) u(t−nk) + e(t), with na coefficients a1..a_na in
/// A(q) = 1 + a1 q⁻¹ + … and nb coefficients b1..b_nb in B(q) = b1 + b2 q⁻¹ + … (MATLAB's
/// convention).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ArxOrders {
    /// Number of denominator coefficients (0 makes the model FIR).
    pub na: usize,
    /// Number of numerator coefficients (at least 1).
    pub nb: usize,
    /// Input delay in samples (0 allows direct feedthrough).
    pub nk: usize,
}

/// Output-error orders: y(t) = B(q)/F(q) u(t−nk) + e(t), nb coefficients in B, nf in
/// F(q) = 1 + f1 q⁻¹ + …; nk = 0 gives direct feedthrough.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct OeOrders {
    /// Number of numerator coefficients (at least 1).
    pub nb: usize,
    /// Number of denominator coefficients.
    pub nf: usize,
    /// Input delay in samples.
    pub nk: usize,
}

/// Settings of the output-error iteration (Levenberg–Marquardt on the simulation error).
#[derive(Debug, Clone, PartialEq)]
pub struct OeOptions {
    /// Largest number of Jacobian evaluations (outer iterations).
    pub max_iterations: usize,
    /// Relative tolerance: the iteration stops when a Gauss–Newton-like step (damping ≤ 1)
    /// lowers the cost by less than `tolerance` relatively, or when the step is shorter
    /// than `tolerance·(‖θ‖ + tolerance)`.
    pub tolerance: f64,
    /// Initial Levenberg–Marquardt damping λ, relative to the Marquardt scaling by the
    /// Jacobian column norms.
    pub initial_damping: f64,
}

impl Default for OeOptions {
    /// 100 iterations, tolerance 1e-10, initial damping 1e-3.
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-10,
            initial_damping: 1e-3,
        }
    }
}

impl OeOptions {
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::InvalidOption {
                field: "tolerance",
                value: self.tolerance,
                reason: "must lie in (0, 1)",
            });
        }
        // The damping loop gives up at 1e16: a start above it would stop before any step
        // and report convergence.
        if !(self.initial_damping.is_finite()
            && self.initial_damping > 0.0
            && self.initial_damping < 1e16)
        {
            return Err(Error::InvalidOption {
                field: "initial_damping",
                value: self.initial_damping,
                reason: "must be positive and below 1e16",
            });
        }
        if self.max_iterations == 0 {
            return Err(Error::InvalidOption {
                field: "max_iterations",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// The model structure a [`Fit`] was estimated with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelStructure {
    /// Finite impulse response.
    Fir(FirOrders),
    /// Equation error (autoregressive with exogenous input).
    Arx(ArxOrders),
    /// Output error.
    Oe(OeOrders),
}

/// Why an estimation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum StopReason {
    /// A linear least-squares problem, solved directly (FIR, ARX).
    Direct,
    /// The residual is at the rounding level of the data: nothing is left to fit.
    ResidualAtRoundingLevel,
    /// The relative cost decrease of an undamped-like step fell below the tolerance.
    CostTolerance,
    /// The step fell below the tolerance.
    StepTolerance,
    /// The residual is orthogonal to the Jacobian columns to the tolerance (first-order
    /// optimality).
    GradientTolerance,
    /// No step lowered the cost, however damped (λ up to 1e16): a minimum to working
    /// precision, counted as converged.
    DampingLimit,
    /// The iteration limit was reached.
    MaxIterations,
}

/// How a linear least-squares problem is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum LstsqSolver {
    /// Structured refinement for long regressions with many columns (N·p² ≥ 1e9, p ≥ 16)
    /// when its accuracy argument holds (κ ≤ 1e5), streaming Householder QR otherwise.
    #[default]
    Auto,
    /// Always the streaming Householder QR with a column-pivoted QR of its factor.
    HouseholderQr,
    /// Structured refinement whenever it applies, whatever the size; QR when it declines.
    StructuredRefinement,
}

/// The algorithm that produced a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SolveMethod {
    /// Streaming Householder QR of [Φ | y], then a column-pivoted QR of the factor.
    HouseholderQr,
    /// Gram matrix by the shift recursion, Cholesky, and iterative refinement on residuals
    /// computed from the data (corrected semi-normal equations).
    StructuredRefinement,
    /// Levenberg–Marquardt with QR-solved steps (OE).
    LevenbergMarquardt,
}

/// What the estimation says about itself.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Diagnostics {
    /// Residual variance ‖e‖²/(N − p), N the rows used and p the parameters (unbiased).
    pub residual_variance: f64,
    /// Mean squared residual ‖e‖²/N (MATLAB's loss function).
    pub loss: f64,
    /// Numerical rank of the regressor (or final Jacobian), relative tolerance ε·max(N, p)
    /// on the diagonal of the column-pivoted R.
    pub rank: usize,
    /// Number of estimated parameters p.
    pub n_parameters: usize,
    /// Rows of the regression N (samples minus those without a full regressor for FIR and
    /// ARX; all samples for OE).
    pub n_rows: usize,
    /// 2-norm condition number of the regressor (OE: the final Jacobian), from the
    /// singular values of its triangular factor.
    pub condition_estimate: f64,
    /// Simulation fit 100·(1 − ‖y − ŷ‖/‖y − mean(y)‖) in percent, ŷ the model's response
    /// to u from zero initial state (MATLAB's `compare` with zero initial conditions).
    pub fit_percent: f64,
    /// Akaike's criterion N·ln(loss) + 2p.
    pub aic: f64,
    /// The Bayesian (Schwarz) criterion N·ln(loss) + p·ln N.
    pub bic: f64,
    /// Outer iterations (Jacobian evaluations) of OE; 0 for FIR and ARX.
    pub iterations: usize,
    /// True when a stopping rule other than the iteration limit ended the estimation.
    pub converged: bool,
    /// Which rule ended it.
    pub stop_reason: StopReason,
    /// The algorithm used.
    pub method: SolveMethod,
    /// The estimated parameter vector: FIR [b1, …], ARX [a1, …, a_na, b1, …, b_nb],
    /// OE [b1, …, b_nb, f1, …, f_nf].
    pub parameters: Vec<f64>,
}

/// An identified model with its diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub(crate) model: DiscreteTf,
    pub(crate) structure: ModelStructure,
    pub(crate) diagnostics: Diagnostics,
}

impl Fit {
    /// The model: `num` = [b1, …], `den` = [1, a1, …] or [1, f1, …], `delay()` = nk, the
    /// data's sample time.
    pub fn model(&self) -> &DiscreteTf {
        &self.model
    }

    /// Diagnostics of the estimation.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The structure and orders estimated.
    pub fn structure(&self) -> ModelStructure {
        self.structure
    }
}

/// Builds the diagnostics common to all structures.
pub(crate) struct DiagnosticsInput {
    pub residual_sum_of_squares: f64,
    pub rank: usize,
    pub n_parameters: usize,
    pub n_rows: usize,
    pub condition_estimate: f64,
    pub fit_percent: f64,
    pub iterations: usize,
    pub converged: bool,
    pub stop_reason: StopReason,
    pub method: SolveMethod,
    pub parameters: Vec<f64>,
}

impl DiagnosticsInput {
    pub fn finish(self) -> Diagnostics {
        let n = self.n_rows as f64;
        let p = self.n_parameters as f64;
        let loss = self.residual_sum_of_squares / n;
        Diagnostics {
            residual_variance: self.residual_sum_of_squares / (n - p),
            loss,
            rank: self.rank,
            n_parameters: self.n_parameters,
            n_rows: self.n_rows,
            condition_estimate: self.condition_estimate,
            fit_percent: self.fit_percent,
            aic: n * loss.ln() + 2.0 * p,
            bic: n * loss.ln() + p * n.ln(),
            iterations: self.iterations,
            converged: self.converged,
            stop_reason: self.stop_reason,
            method: self.method,
            parameters: self.parameters,
        }
    }
}
