//! The controller: the one place where the pipeline reaches `nomsens-mpc`. A
//! [`ControllerSpec`] (plain data) is built against the model G0 into a [`Controller`],
//! which gives the nominal loop (S0, T_r, its spectral radius and orders), the
//! innovations filter of its estimator, and its replay on a record.

use std::borrow::Cow;

use nalgebra::DMatrix;
use nomsens_assess::NominalSensitivity;
use nomsens_lti::DiscreteSs;
use nomsens_mpc::{
    Bounds, DmcConfig, Estimator, KalmanGain, LinearController, LqMpc, LqMpcConfig,
    MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, Replay, WeightConvention,
};

use crate::error::{Error, Place, Result, invalid};
use crate::model::{Model, TfReport};
use crate::nominal::{Nominal, NominalReport};
use crate::twin_plant::{TwinPlant, TwinSignals, lq_twin_run, twin_run};

/// Signals one slice per channel.
pub(crate) type Channels<'a> = &'a [&'a [f64]];

/// MV limits in absolute units (±∞ for none).
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Lower limits, one per MV.
    pub u_min: Vec<f64>,
    /// Upper limits, one per MV.
    pub u_max: Vec<f64>,
}

/// The DMC's disturbance estimator.
#[derive(Debug, Clone, PartialEq)]
pub enum DmcEstimator {
    /// The output bias of textbook DMC (a random-walk output disturbance).
    Bias,
    /// A first-order filtered bias, one gain in (0, 1] per CV.
    FilteredBias {
        /// The filter gains L, one per CV.
        gains: Vec<f64>,
    },
}

/// An unconstrained DMC's tuning (per-CV weights, per-MV move suppression).
#[derive(Debug, Clone, PartialEq)]
pub struct DmcSpec {
    /// P.
    pub prediction_horizon: usize,
    /// M.
    pub control_horizon: usize,
    /// N, or until the step responses settle.
    pub model_horizon: ModelHorizon,
    /// The relative settling tolerance that derives N.
    pub settling_tolerance: f64,
    /// One weight per CV.
    pub cv_weights: Vec<f64>,
    /// One move suppression per MV.
    pub move_suppressions: Vec<f64>,
    /// How the weights enter the cost.
    pub weight_convention: WeightConvention,
    /// The disturbance estimator.
    pub estimator: DmcEstimator,
    /// Whether the controller sees the future set-points.
    pub preview: bool,
    /// The largest move |Δu| per sample of each MV that the DMC's QP allows (`None`:
    /// unbounded).
    pub du_max: Option<Vec<f64>>,
}

/// The offset-free LQ MPC (Kalman predictor on the disturbance-augmented model,
/// steady-state target, LQR); its model is G0's state space, its limits clip u.
#[derive(Debug, Clone, PartialEq)]
pub struct LqSpec {
    /// Bd (n × nd).
    pub bd: DMatrix<f64>,
    /// Cd (p × nd).
    pub cd: DMatrix<f64>,
    /// The predictor-form Kalman gain ((n + nd) × p), given or from noise covariances.
    pub kalman_gain: KalmanGain,
    /// Qs (p × p).
    pub output_weight: DMatrix<f64>,
    /// Rs (m × m).
    pub input_weight: DMatrix<f64>,
}

/// A linear controller xc(k+1) = a·xc + b_r·r + b_y·y, u(k) = c·xc + d_r·r + d_y·y in
/// deviation variables, signs as written.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSpec {
    /// nc × nc.
    pub a: DMatrix<f64>,
    /// nc × p.
    pub b_r: DMatrix<f64>,
    /// nc × p.
    pub b_y: DMatrix<f64>,
    /// m × nc.
    pub c: DMatrix<f64>,
    /// m × p.
    pub d_r: DMatrix<f64>,
    /// m × p.
    pub d_y: DMatrix<f64>,
}

/// The controller that made the data, as described.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerSpec {
    /// An unconstrained DMC on G0's transfer matrix.
    Dmc(DmcSpec),
    /// The offset-free LQ MPC on G0's state space.
    OffsetFreeLq(LqSpec),
    /// A given linear controller.
    Linear(LinearSpec),
}

impl ControllerSpec {
    /// The name a config gives the source: `dmc`, `offset_free_lq` or `controller`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Dmc(_) => "dmc",
            Self::OffsetFreeLq(_) => "offset_free_lq",
            Self::Linear(_) => "controller",
        }
    }
}

/// A controller built against its model.
#[derive(Debug, Clone)]
pub struct Controller {
    law: Law,
}

#[derive(Debug, Clone)]
enum Law {
    /// A DMC of any shape as configured (preview included), and the MV limits in absolute
    /// units and move limits that its QP holds (`None`: unconstrained).
    Dmc(Box<MimoDmc>, Option<Box<Held>>),
    /// The offset-free LQ MPC, which runs in absolute units, its operating point
    /// (u_offset, y_offset) for the replay of deviation variables, and whether it clips u
    /// to a finite limit.
    Lq(Box<LqMpc>, Box<(Vec<f64>, Vec<f64>)>, bool),
    /// A given linear controller, and the model it is closed around.
    Linear(Box<LinearController>, Box<DiscreteSs>),
}

impl Controller {
    /// Builds `spec` against `model`, with the loop's operating point (`u_offset`,
    /// `y_offset`, zero where `None`) and MV limits (for the LQ MPC, which clips to them).
    ///
    /// Fails when the tuning does not fit the model (shapes, horizons), the controller
    /// does not stabilise its model, or the form of G0 does not suit the controller (DMC
    /// needs a transfer matrix).
    pub fn new(
        spec: &ControllerSpec,
        model: &Model,
        offsets: (Option<&[f64]>, Option<&[f64]>),
        limits: Option<&Limits>,
    ) -> Result<Self> {
        let (p, m, q) = (
            model.n_outputs(),
            model.n_manipulated(),
            model.n_disturbances(),
        );
        if q > 0 && !matches!(spec, ControllerSpec::Dmc(_)) {
            return Err(invalid(
                "data.d",
                format!(
                    "lists {q} measured disturbances, but source = \"{}\" has no feedforward from them yet; use source = \"dmc\", \"identify\" or \"given\", or leave data.d out",
                    spec.name()
                ),
            ));
        }
        let what = format!("[nominal.{}]", spec.name());
        let mpc = |source| mpc_error(spec.name(), &what, source);
        let law = match spec {
            ControllerSpec::Dmc(dmc) => {
                let spec_rate = &dmc.du_max;
                let Some(tfm) = model.transfer() else {
                    return Err(invalid(
                        "nominal.source",
                        "= \"dmc\" needs the model as a transfer matrix (num, den, dead_time): DMC's step-response model comes from it",
                    ));
                };
                check_dmc_lengths(dmc, p, m)?;
                // The 1 × 1 spelling reports its errors as the SISO DMC's (scalar keys).
                let dmc = if q > 0 {
                    let columns = |range| model.transfer_columns(range).expect("a transfer matrix");
                    MimoDmc::with_measured_disturbances(
                        mimo_dmc_config(dmc),
                        &columns(0..m),
                        &columns(m..m + q),
                    )
                } else if (p, m) == (1, 1) {
                    MimoDmc::siso(siso_dmc_config(dmc), tfm.element(0, 0))
                } else {
                    MimoDmc::new(mimo_dmc_config(dmc), tfm)
                };
                let rate = spec_rate.clone();
                let dmc = dmc.map_err(mpc)?;
                // MV limits and move limits make the DMC's QP hold them, at the loop's
                // operating point.
                if limits.is_none() && rate.is_none() {
                    Law::Dmc(Box::new(dmc), None)
                } else {
                    let limits = Limits {
                        u_min: limits
                            .map_or_else(|| vec![f64::NEG_INFINITY; m], |l| l.u_min.clone()),
                        u_max: limits.map_or_else(|| vec![f64::INFINITY; m], |l| l.u_max.clone()),
                    };
                    let held = Held { limits, rate };
                    let u_offset = offsets.0.map_or_else(|| vec![0.0; m], <[f64]>::to_vec);
                    let dmc = dmc
                        .with_constraints(Some(held.bounds(&u_offset, p)))
                        .map_err(mpc)?;
                    Law::Dmc(Box::new(dmc), Some(Box::new(held)))
                }
            }
            ControllerSpec::OffsetFreeLq(lq) => {
                let ss = model.state_space()?;
                if model.transfer().is_some() {
                    return Err(invalid(
                        "nominal.source",
                        "= \"offset_free_lq\" needs the model in state space (model.a, b, c, domain = \"discrete\"): the controller's states are the model's",
                    ));
                }
                let (u_min, u_max) = match limits {
                    Some(l) => (l.u_min.clone(), l.u_max.clone()),
                    None => (vec![f64::NEG_INFINITY; m], vec![f64::INFINITY; m]),
                };
                let clipped = u_min.iter().chain(&u_max).any(|v| v.is_finite());
                let u_offset = offsets.0.map_or_else(|| vec![0.0; m], <[f64]>::to_vec);
                let y_offset = offsets.1.map_or_else(|| vec![0.0; p], <[f64]>::to_vec);
                let config = LqMpcConfig {
                    a: ss.a().clone(),
                    b: ss.b().clone(),
                    c: ss.c().clone(),
                    bd: lq.bd.clone(),
                    cd: lq.cd.clone(),
                    kalman_gain: lq.kalman_gain.clone(),
                    output_weight: lq.output_weight.clone(),
                    input_weight: lq.input_weight.clone(),
                    u_offset: u_offset.clone(),
                    y_offset: y_offset.clone(),
                    u_min,
                    u_max,
                    sample_time: model.sample_time(),
                };
                Law::Lq(
                    Box::new(LqMpc::new(config).map_err(mpc)?),
                    Box::new((u_offset, y_offset)),
                    clipped,
                )
            }
            ControllerSpec::Linear(law) => {
                let controller = LinearController::new(
                    law.a.clone(),
                    law.b_r.clone(),
                    law.b_y.clone(),
                    law.c.clone(),
                    law.d_r.clone(),
                    law.d_y.clone(),
                )
                .map_err(mpc)?;
                Law::Linear(Box::new(controller), Box::new(model.state_space()?))
            }
        };
        Ok(Self { law })
    }

    /// The source's name: `dmc`, `offset_free_lq` or `controller`.
    pub fn name(&self) -> &'static str {
        match self.law {
            Law::Dmc(..) => "dmc",
            Law::Lq(..) => "offset_free_lq",
            Law::Linear(..) => "controller",
        }
    }

    /// A DMC's model horizon N (its step coefficients per channel); `None` for the other
    /// controllers.
    pub fn model_horizon(&self) -> Option<usize> {
        match &self.law {
            Law::Dmc(dmc, _) => Some(dmc.model_horizon()),
            Law::Lq(..) | Law::Linear(..) => None,
        }
    }

    /// The nominal loop: the controller around its own model, with S0 ready for
    /// filtering, the estimator's innovations filter, and this controller for the replay.
    ///
    /// Fails with [`Error::UnstableNominalLoop`] when the controller does not stabilise
    /// its model.
    pub fn nominal(&self) -> Result<Nominal> {
        let name = self.name();
        let what = format!("[nominal.{name}]");
        let mpc = |source| mpc_error(name, &what, source);
        let s0_error = |source| Error::Assess {
            place: Place::Config,
            what: format!("S0 of [nominal.{name}] (the nominal loop of this tuning)"),
            source,
        };
        let (sensitivity, tf, realisations, report, innovation_filter) = match &self.law {
            Law::Dmc(dmc, _) => {
                // S0 = (I + G0·C_y)⁻¹ depends only on how u responds to y; preview changes
                // only how future set-points enter (C_r), so the loop without preview has
                // the same S0, and a smaller realisation (without the P future set-points).
                // T_r is that of the loop as configured (with preview, the set-point as the
                // realisation takes it, advanced by P samples).
                let preview = dmc.config().preview;
                let nominal = if preview {
                    // The same N (a DMC with DVs settles N over their channels too).
                    let config = MimoDmcConfig {
                        preview: false,
                        model_horizon: ModelHorizon::Fixed(dmc.model_horizon()),
                        constraints: None,
                        ..dmc.config().clone()
                    };
                    MimoDmc::new(config, dmc.model())
                        .and_then(|d| d.nominal_loop())
                        .map_err(mpc)?
                } else {
                    dmc.nominal_loop().map_err(mpc)?
                };
                let description = format!(
                    "dmc: exact, from the controller's linear realisation (P = {}, M = {}, N = {}{})",
                    dmc.config().prediction_horizon,
                    dmc.config().control_horizon,
                    dmc.model_horizon(),
                    if preview {
                        "; set-point preview does not change S0"
                    } else {
                        ""
                    }
                );
                let (s, tf, mut r) = loop_sensitivity(name, description, &nominal, s0_error)?;
                let mut realisations = realised(&nominal);
                if preview {
                    let configured = dmc.nominal_loop().map_err(mpc)?;
                    let t_r = configured.setpoint_response().clone();
                    r.t_r_order = Some(t_r.n_states());
                    realisations = Some((nominal.output_sensitivity().clone(), t_r));
                }
                (s, tf, realisations, r, None)
            }
            Law::Lq(lq, ..) => {
                let nominal = lq.nominal_loop().map_err(mpc)?;
                let description = "offset_free_lq: exact, from the controller's linear realisation (Kalman predictor, target and LQR gain)".to_string();
                let (s, tf, r) = loop_sensitivity(name, description, &nominal, s0_error)?;
                (
                    s,
                    tf,
                    realised(&nominal),
                    r,
                    Some(lq.innovation_filter().map_err(mpc)?),
                )
            }
            Law::Linear(law, model) => {
                let nominal = law.nominal_loop(model).map_err(mpc)?;
                let description = format!(
                    "controller: exact, from the given linear controller ({} states)",
                    law.n_states()
                );
                let (s, tf, r) = loop_sensitivity(name, description, &nominal, s0_error)?;
                (s, tf, realised(&nominal), r, None)
            }
        };
        Ok(Nominal {
            sensitivity,
            tf,
            realisations,
            report,
            innovation_filter,
            controller: Some(self.clone()),
        })
    }

    /// Whether the controller can keep CVs in zones: a DMC without preview.
    pub fn takes_zones(&self) -> bool {
        matches!(&self.law, Law::Dmc(dmc, _) if !dmc.config().preview)
    }

    /// Whether the controller's law holds MV limits of its own (a DMC with limits: its
    /// QP), so that it is not the linear law S0 describes while a limit binds.
    pub fn is_constrained(&self) -> bool {
        matches!(self.law, Law::Dmc(_, Some(_)) | Law::Lq(_, _, true))
    }

    /// The DMC with its limits moved to the operating point `u_offset` (deviation
    /// variables there); `None` for another controller or an unconstrained DMC.
    fn dmc_at(&self, u_offset: &[f64]) -> Option<std::result::Result<MimoDmc, nomsens_mpc::Error>> {
        match &self.law {
            Law::Dmc(dmc, Some(held)) => {
                Some(dmc.with_constraints(Some(held.bounds(u_offset, dmc.n_outputs()))))
            }
            _ => None,
        }
    }

    /// The moves this controller would have made on a segment in deviation variables (the
    /// recorded r, y, u and d, one slice per channel, the controller at rest at the start;
    /// see [`nomsens_mpc::Replay`]) whose MVs' operating point is `u_offset`: a constrained
    /// DMC's bounds are moved there.
    pub(crate) fn replay_at(
        &self,
        u_offset: &[f64],
        zones: Option<(Channels<'_>, Channels<'_>)>,
        signals: (Channels<'_>, Channels<'_>, Channels<'_>, Channels<'_>),
    ) -> std::result::Result<Vec<Vec<f64>>, nomsens_mpc::Error> {
        match self.dmc_at(u_offset) {
            Some(dmc) => self.replay_in(Some(&dmc?), zones, signals),
            None => self.replay_in(None, zones, signals),
        }
    }

    /// The nominal twin's outputs of a segment: the configured controller (a constrained
    /// DMC, its bounds at the segment's operating point `u_offset`; a zone-controlled DMC
    /// with or without bounds; the clipping LQ MPC) in closed loop on G0 (`model`, in
    /// state space: the MVs' columns, then the DVs') from rest, under the set-points
    /// `set_points` or, with `zones`, each CV's zone (low, high; a set-point CV's both its
    /// set-point), the DVs `disturbances` and the output disturbance `shown` (all in
    /// deviation variables, one slice per channel). `None` for a controller without a
    /// twin (one that holds no limits, without zones).
    pub(crate) fn twin_at(
        &self,
        u_offset: &[f64],
        plant: &TwinPlant,
        (set_points, zones, disturbances, shown): TwinSignals<'_>,
    ) -> Option<std::result::Result<Vec<Vec<f64>>, nomsens_mpc::Error>> {
        if let Law::Lq(lq, offsets, true) = &self.law
            && zones.is_none()
        {
            return Some(lq_twin_run(lq, offsets, plant, (set_points, shown)));
        }
        let dmc = match (self.dmc_at(u_offset), &self.law) {
            (Some(Ok(dmc)), _) => Cow::Owned(dmc),
            (Some(Err(error)), _) => return Some(Err(error)),
            (None, Law::Dmc(dmc, None)) if zones.is_some() => Cow::Borrowed(dmc.as_ref()),
            (None, _) => return None,
        };
        Some(twin_run(
            &dmc,
            plant,
            (set_points, zones, disturbances, shown),
        ))
    }

    fn replay_in(
        &self,
        moved: Option<&MimoDmc>,
        zones: Option<(Channels<'_>, Channels<'_>)>,
        (set_points, outputs, inputs, disturbances): (
            Channels<'_>,
            Channels<'_>,
            Channels<'_>,
            Channels<'_>,
        ),
    ) -> std::result::Result<Vec<Vec<f64>>, nomsens_mpc::Error> {
        let n = set_points.first().map_or(0, |c| c.len());
        let matrix =
            |channels: &[&[f64]]| DMatrix::from_fn(n, channels.len(), |k, j| channels[j][k]);
        let columns = |matrix: DMatrix<f64>| {
            (0..matrix.ncols())
                .map(|j| matrix.column(j).iter().copied().collect())
                .collect()
        };
        let replayed = match &self.law {
            Law::Dmc(dmc, _) => match zones {
                Some((low, high)) => moved.unwrap_or(dmc).replay_in_zones(
                    (&matrix(low), &matrix(high)),
                    &matrix(outputs),
                    &matrix(inputs),
                    &matrix(disturbances),
                ),
                None => moved.unwrap_or(dmc).replay_measured(
                    &matrix(set_points),
                    &matrix(outputs),
                    &matrix(inputs),
                    &matrix(disturbances),
                ),
            },
            Law::Linear(law, _) => {
                law.replay(&matrix(set_points), &matrix(outputs), &matrix(inputs))
            }
            Law::Lq(lq, offsets, _) => {
                // The LQ MPC runs in absolute units: the deviation record is shifted back
                // by the operating point, and its inputs into deviations again.
                let (u_offset, y_offset) = offsets.as_ref();
                let shifted = |channels: &[&[f64]], offset: &[f64]| {
                    let mut m = matrix(channels);
                    for (j, o) in offset.iter().enumerate() {
                        m.column_mut(j).add_scalar_mut(*o);
                    }
                    m
                };
                lq.replay(
                    &shifted(set_points, y_offset),
                    &shifted(outputs, y_offset),
                    &shifted(inputs, u_offset),
                )
                .map(|mut u| {
                    for (j, o) in u_offset.iter().enumerate() {
                        u.column_mut(j).add_scalar_mut(-*o);
                    }
                    u
                })
            }
        };
        replayed.map(columns)
    }

    /// The estimator whose innovations the regulation check tests, as the report names
    /// it.
    pub(crate) fn estimator(&self) -> Estimation {
        match &self.law {
            Law::Dmc(dmc, _) => match &dmc.config().estimator {
                MimoEstimator::FilteredBias { gains } => Estimation::FilteredBias(gains.clone()),
                _ => Estimation::Bias,
            },
            Law::Lq(..) => Estimation::Kalman,
            Law::Linear(..) => Estimation::Bias,
        }
    }
}

/// How a controller estimates the disturbance, which decides its innovations.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Estimation {
    /// The output bias: the prediction of y(k) is ŷ(k) + e(k − 1).
    Bias,
    /// A filtered bias with one gain per CV.
    FilteredBias(Vec<f64>),
    /// A Kalman predictor (its innovations filter is the nominal loop's).
    Kalman,
}

/// A DMC's per-channel lists checked against the model's shape.
fn check_dmc_lengths(dmc: &DmcSpec, p: usize, m: usize) -> Result<()> {
    let checks = [
        (
            "nominal.dmc.cv_weight",
            dmc.cv_weights.len(),
            p,
            "one per CV",
        ),
        (
            "nominal.dmc.move_suppression",
            dmc.move_suppressions.len(),
            m,
            "one per MV",
        ),
    ];
    for (key, found, expected, meaning) in checks {
        if found != expected {
            return Err(invalid(
                key,
                format!("must list {expected} values ({meaning}), got {found}"),
            ));
        }
    }
    if let Some(rate) = &dmc.du_max {
        if rate.len() != m {
            return Err(invalid(
                "nominal.dmc.du_max",
                format!("must list {m} values (one per MV), got {}", rate.len()),
            ));
        }
        if let Some(&v) = rate.iter().find(|&&v| v.is_nan() || v <= 0.0) {
            return Err(invalid(
                "nominal.dmc.du_max",
                format!(
                    "must be a positive move per sample (inf for none), got {}",
                    nomsens_lti::number_text(v)
                ),
            ));
        }
    }
    if let DmcEstimator::FilteredBias { gains } = &dmc.estimator
        && gains.len() != p
    {
        return Err(invalid(
            "nominal.dmc.bias_gain",
            format!("must give {p} gains (one per CV), got {}", gains.len()),
        ));
    }
    Ok(())
}

/// The 1 × 1 DMC's configuration.
fn siso_dmc_config(dmc: &DmcSpec) -> DmcConfig {
    DmcConfig {
        prediction_horizon: dmc.prediction_horizon,
        control_horizon: dmc.control_horizon,
        model_horizon: dmc.model_horizon,
        settling_tolerance: dmc.settling_tolerance,
        cv_weight: dmc.cv_weights[0],
        move_suppression: dmc.move_suppressions[0],
        weight_convention: dmc.weight_convention,
        estimator: match &dmc.estimator {
            DmcEstimator::Bias => Estimator::Bias,
            DmcEstimator::FilteredBias { gains } => Estimator::FilteredBias { gain: gains[0] },
        },
        preview: dmc.preview,
        constraints: None,
    }
}

/// What a DMC's QP holds: MV limits in absolute units (±∞ for none) and, when given, the
/// largest move per sample of each MV.
#[derive(Debug, Clone)]
struct Held {
    limits: Limits,
    rate: Option<Vec<f64>>,
}

impl Held {
    /// The QP's bounds at the operating point `u_offset` (deviation variables), no bound
    /// on the outputs of a DMC of `p` CVs.
    fn bounds(&self, u_offset: &[f64], p: usize) -> MimoConstraints {
        let m = u_offset.len();
        MimoConstraints {
            input: (0..m)
                .map(|j| Bounds {
                    min: self.limits.u_min[j] - u_offset[j],
                    max: self.limits.u_max[j] - u_offset[j],
                })
                .collect(),
            rate: (0..m)
                .map(|j| match &self.rate {
                    Some(rate) => Bounds {
                        min: -rate[j],
                        max: rate[j],
                    },
                    None => Bounds::UNBOUNDED,
                })
                .collect(),
            output: vec![Bounds::UNBOUNDED; p],
            output_slack_weight: 1e3,
        }
    }
}

/// The p × m DMC's configuration.
fn mimo_dmc_config(dmc: &DmcSpec) -> MimoDmcConfig {
    MimoDmcConfig {
        prediction_horizon: dmc.prediction_horizon,
        control_horizon: dmc.control_horizon,
        model_horizon: dmc.model_horizon,
        settling_tolerance: dmc.settling_tolerance,
        cv_weights: dmc.cv_weights.clone(),
        move_suppressions: dmc.move_suppressions.clone(),
        weight_convention: dmc.weight_convention,
        estimator: match &dmc.estimator {
            DmcEstimator::Bias => MimoEstimator::Bias,
            DmcEstimator::FilteredBias { gains } => MimoEstimator::FilteredBias {
                gains: gains.clone(),
            },
        },
        preview: dmc.preview,
        constraints: None,
    }
}

/// S0 and T_r of a nominal loop from `LinearController::nominal_loop`.
fn realised(nominal: &nomsens_mpc::NominalLoop) -> Option<(DiscreteSs, DiscreteSs)> {
    Some((
        nominal.output_sensitivity().clone(),
        nominal.setpoint_response().clone(),
    ))
}

/// S0, its transfer function (1 × 1) and the report of a nominal loop from
/// `LinearController::nominal_loop`.
fn loop_sensitivity(
    name: &str,
    description: String,
    nominal: &nomsens_mpc::NominalLoop,
    s0_error: impl FnOnce(nomsens_assess::Error) -> Error,
) -> Result<(
    NominalSensitivity,
    Option<nomsens_lti::DiscreteTf>,
    NominalReport,
)> {
    let s0 = nominal.output_sensitivity();
    let sensitivity = NominalSensitivity::from_ss(s0.clone()).map_err(s0_error)?;
    let tf = (s0.n_inputs() == 1 && s0.n_outputs() == 1)
        .then(|| s0.to_tf().ok())
        .flatten();
    Ok((
        sensitivity,
        tf.clone(),
        NominalReport {
            source: name.to_string(),
            description,
            spectral_radius: nominal.spectral_radius(),
            s0_order: s0.n_states(),
            t_r_order: Some(nominal.setpoint_response().n_states()),
            full_order: Some(nominal.full_order()),
            s0: tf.as_ref().map(TfReport::from_tf_trimmed),
        },
    ))
}

/// An `nomsens-mpc` error of the controller `name`: an unstable nominal loop as such.
fn mpc_error(name: &str, what: &str, source: nomsens_mpc::Error) -> Error {
    match source {
        nomsens_mpc::Error::UnstableLoop { spectral_radius } => Error::UnstableNominalLoop {
            source_name: name.to_string(),
            spectral_radius,
        },
        source => Error::Mpc {
            place: Place::Config,
            what: what.to_string(),
            source,
        },
    }
}
