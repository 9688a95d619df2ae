//! The unchecked configuration of a DMC: plain data, validated by [`crate::MimoDmc::new`].
//!
//! [`MimoDmcConfig`] configures the one DMC, with any number of CVs and MVs; [`DmcConfig`]
//! is its 1 × 1 spelling (scalar weights, one estimator gain, one set of bounds), turned
//! into the general form by `From` (see [`crate::MimoDmc::siso`]).

/// How the tuning weights enter the cost J (docs/method.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightConvention {
    /// Textbook DMC: q = CV weight, λ = move suppression.
    Linear,
    /// MATLAB's MPC Toolbox: q = (CV weight)², λ = (move suppression)².
    Squared,
}

/// The disturbance estimator that turns the measured output into the prediction offset d(k).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimator {
    /// The standard DMC output bias, d(k) = y(k) − ŷ(k), held over the horizon: a
    /// one-degree-of-freedom loop (u depends on r − y only, without preview).
    Bias,
    /// A filtered bias d(k) = d(k−1) + L·(y(k) − ŷ(k) − d(k−1)) with gain L in (0, 1].
    ///
    /// This is the steady-state Kalman filter (measurement update form) of a random-walk
    /// output disturbance over a deterministic model, MATLAB's default disturbance model in
    /// structure; [`kalman_bias_gain`] gives L from the noise ratio. L = 1 is [`Estimator::Bias`].
    FilteredBias {
        /// The filter gain L.
        gain: f64,
    },
}

/// The steady-state Kalman gain of a random-walk output disturbance d(k+1) = d(k) + w(k)
/// measured as y = ŷ + d + v, with `disturbance_to_noise_ratio` = var(w)/var(v) > 0.
///
/// The prior variance solves Π² − σΠ − σ = 0 (σ the ratio, var(v) = 1), so
/// Π = (σ + √(σ² + 4σ))/2 and L = Π/(Π + 1). A ratio of one (MATLAB's unit-variance
/// defaults) gives L = (√5 − 1)/2 ≈ 0.618.
pub fn kalman_bias_gain(disturbance_to_noise_ratio: f64) -> f64 {
    let sigma = disturbance_to_noise_ratio;
    let prior = 0.5 * (sigma + (sigma * sigma + 4.0 * sigma).sqrt());
    prior / (prior + 1.0)
}

/// How the model horizon N (the number of step coefficients) is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelHorizon {
    /// Exactly this many coefficients; validation fails when the step response has not
    /// settled (to the configured tolerance) by then.
    Fixed(usize),
    /// The smallest N from which on the step response stays within the settling tolerance.
    Settled,
}

/// A closed interval [min, max]; an infinite end means no bound on that side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower bound (may be −∞).
    pub min: f64,
    /// Upper bound (may be +∞).
    pub max: f64,
}

impl Bounds {
    /// No bound on either side.
    pub const UNBOUNDED: Bounds = Bounds {
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
    };

    /// The interval [min, max].
    pub fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// The symmetric interval [−half_width, half_width].
    pub fn symmetric(half_width: f64) -> Self {
        Self {
            min: -half_width,
            max: half_width,
        }
    }

    pub(crate) fn has_min(&self) -> bool {
        self.min.is_finite()
    }
    pub(crate) fn has_max(&self) -> bool {
        self.max.is_finite()
    }
    pub(crate) fn is_bounded(&self) -> bool {
        self.has_min() || self.has_max()
    }
    pub(crate) fn validate(&self, field: &'static str) -> crate::Result<()> {
        let valid = !self.min.is_nan()
            && !self.max.is_nan()
            && self.min <= self.max
            && self.min != f64::INFINITY
            && self.max != f64::NEG_INFINITY;
        if valid {
            Ok(())
        } else {
            Err(crate::Error::InvalidBounds {
                field,
                min: self.min,
                max: self.max,
            })
        }
    }
}

/// Constraints of the constrained DMC (our extension beyond the paper), applied to every
/// move of the control horizon and every predicted output of the prediction horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraints {
    /// Hard bounds on the input u(k+j), j = 0..M−1.
    pub input: Bounds,
    /// Hard bounds on the move Δu(k+j) = u(k+j) − u(k+j−1), j = 0..M−1.
    pub rate: Bounds,
    /// Soft bounds on the predicted output ŷ(k+i), i = 1..P, relaxed by one slack ε ≥ 0.
    pub output: Bounds,
    /// The weight ρ of the slack's cost ρ·ε² (used only when `output` is bounded).
    pub output_slack_weight: f64,
}

/// The unchecked configuration of a SISO DMC: the 1 × 1 spelling of [`MimoDmcConfig`]
/// (`From` converts it; [`crate::MimoDmc::siso`] validates it against a SISO model).
#[derive(Debug, Clone, PartialEq)]
pub struct DmcConfig {
    /// Prediction horizon P (samples), P ≥ 1.
    pub prediction_horizon: usize,
    /// Control horizon M (moves), 1 ≤ M ≤ P.
    pub control_horizon: usize,
    /// Model horizon N (number of step coefficients), fixed or derived from settling.
    pub model_horizon: ModelHorizon,
    /// Relative settling tolerance in (0, 1): the step response counts as settled from
    /// sample n on when |s_m − s_∞| ≤ tolerance·max|s| for every m ≥ n.
    pub settling_tolerance: f64,
    /// The CV (output error) weight, positive.
    pub cv_weight: f64,
    /// The move suppression, positive.
    pub move_suppression: f64,
    /// How the weights enter the cost.
    pub weight_convention: WeightConvention,
    /// The disturbance estimator.
    pub estimator: Estimator,
    /// Set-point preview: use the known future set-points r(k+1..k+P) instead of holding
    /// r(k) over the horizon.
    pub preview: bool,
    /// Constraints; `None` runs the unconstrained closed-form law.
    pub constraints: Option<Constraints>,
}

/// Constraints of a multivariable DMC (our extension beyond the paper), one bound pair per
/// channel, applied to every move of the control horizon and every predicted output of the
/// prediction horizon; an infinite end means no bound on that side.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoConstraints {
    /// Hard bounds on each input u_j(k+l), l = 0..M−1 (one per MV).
    pub input: Vec<Bounds>,
    /// Hard bounds on each move Δu_j(k+l) = u_j(k+l) − u_j(k+l−1), l = 0..M−1 (one per MV).
    pub rate: Vec<Bounds>,
    /// Soft bounds on each predicted output ŷ_i(k+t), t = 1..P (one per CV), relaxed by
    /// one slack ε ≥ 0 shared by all of them.
    pub output: Vec<Bounds>,
    /// The weight ρ of the slack's cost ρ·ε² (used only when an output is bounded).
    pub output_slack_weight: f64,
}

impl MimoConstraints {
    /// Input and rate bounds per MV, no output bound (`ny` unbounded outputs).
    pub fn inputs_only(input: Vec<Bounds>, rate: Vec<Bounds>, ny: usize) -> Self {
        Self {
            input,
            rate,
            output: vec![Bounds::UNBOUNDED; ny],
            output_slack_weight: 1.0,
        }
    }
}

/// The disturbance estimator of a multivariable DMC, per CV: the SISO [`Estimator`]
/// applied to each output.
#[derive(Debug, Clone, PartialEq)]
pub enum MimoEstimator {
    /// The output bias d_i(k) = y_i(k) − ŷ_i(k) per CV, held over the horizon: without
    /// preview the law depends on r − y only (one degree of freedom).
    Bias,
    /// A filtered bias per CV, d_i(k) = d_i(k−1) + L_i·(y_i(k) − ŷ_i(k) − d_i(k−1)), gains
    /// L_i in (0, 1] (one per CV; L_i = 1 is the plain bias); ŷ_i is the truncated
    /// step-response model's output. The law becomes two-degree-of-freedom.
    FilteredBias {
        /// The filter gains L_i, one per CV.
        gains: Vec<f64>,
    },
}

/// The unchecked configuration of a DMC with any number of CVs (ny) and MVs (nu): plain
/// data, validated by [`crate::MimoDmc::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct MimoDmcConfig {
    /// Prediction horizon P (samples).
    pub prediction_horizon: usize,
    /// Control horizon M (moves), at most P.
    pub control_horizon: usize,
    /// Model horizon N: fixed, or the smallest N by which every channel has settled.
    pub model_horizon: ModelHorizon,
    /// Relative settling tolerance in (0, 1) of each channel's step response: it counts as
    /// settled from sample n on when |s_m − s_∞| ≤ tolerance·max|s| for every m ≥ n.
    pub settling_tolerance: f64,
    /// One weight per CV (output), positive.
    pub cv_weights: Vec<f64>,
    /// One move suppression per MV (input), positive.
    pub move_suppressions: Vec<f64>,
    /// How the weights enter the cost (no default).
    pub weight_convention: WeightConvention,
    /// The disturbance estimator (output bias or filtered bias per CV).
    pub estimator: MimoEstimator,
    /// Set-point preview: use the known future set-points r(k+1..k+P) instead of holding
    /// r(k) over the horizon.
    pub preview: bool,
    /// Constraints; `None` runs the unconstrained closed-form law.
    pub constraints: Option<MimoConstraints>,
}

impl From<DmcConfig> for MimoDmcConfig {
    /// The 1 × 1 configuration: one CV weight, one move suppression, one estimator gain and
    /// one bound pair of each kind.
    fn from(config: DmcConfig) -> Self {
        Self {
            prediction_horizon: config.prediction_horizon,
            control_horizon: config.control_horizon,
            model_horizon: config.model_horizon,
            settling_tolerance: config.settling_tolerance,
            cv_weights: vec![config.cv_weight],
            move_suppressions: vec![config.move_suppression],
            weight_convention: config.weight_convention,
            estimator: match config.estimator {
                Estimator::Bias => MimoEstimator::Bias,
                Estimator::FilteredBias { gain } => {
                    MimoEstimator::FilteredBias { gains: vec![gain] }
                }
            },
            preview: config.preview,
            constraints: config.constraints.map(|c| MimoConstraints {
                input: vec![c.input],
                rate: vec![c.rate],
                output: vec![c.output],
                output_slack_weight: c.output_slack_weight,
            }),
        }
    }
}
