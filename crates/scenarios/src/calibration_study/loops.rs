//! The loops of the calibration study: plants as first-order-plus-dead-time elements, the
//! controller each runs, and their closed-loop simulation under an additive output
//! disturbance.

use nalgebra::{DMatrix, DVector};
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteSs, DiscreteTfm};
use nomsens_mpc::{
    KalmanGain, LinearController, LqMpc, LqMpcConfig, MimoDmc, MimoDmcConfig, MimoEstimator,
    ModelHorizon, NominalLoop, WeightConvention, simulate_mimo_closed_loop,
};

use crate::error::Result;

/// A loop of the study: a plant, its sample time and the controller that runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StudyLoop {
    /// The paper's process 3.04/(63.1 s + 1) at 15 s under its DMC (P = 32, M = 8,
    /// q = 550, the calibrated fast move suppression 1.58e4, linear weights).
    SisoDmc,
    /// Wood and Berry's column (minutes, sampled every minute) under the MIMO DMC
    /// (P = 30, M = 5, λ = 2).
    WoodBerryDmc,
    /// The Shell heavy-oil fractionator's top 3 × 3 (4-minute samples) under the MIMO DMC
    /// (P = 30, M = 5, λ = 1).
    ShellDmc,
    /// Wood and Berry's column under the offset-free LQ MPC (output disturbance model,
    /// Kalman predictor, unit input weight).
    WoodBerryLq,
    /// A temperature loop 2·e^(−3s)/(10 s + 1) (minutes, 1-minute samples) under a PI
    /// controller with set-point weight 0.5, given as a linear controller (two degrees
    /// of freedom, so S0 ≠ 1 − T0).
    SisoPi,
    /// A surge drum's level 0.2·e^(−s)/(s·(5 s + 1)) (minutes, 1-minute samples: it
    /// integrates its inflow) under a DMC (P = 30, M = 4, λ = 0.5): an integrating CV.
    SisoLevelDmc,
    /// A 2 × 2 with a level: CV 1 a drum level filled by MV 1 and drained by MV 2
    /// (0.2·e^(−s)/(s·(5 s + 1)), −0.15·e^(−2s)/(s·(8 s + 1))), CV 2 a temperature that
    /// settles (0.5·e^(−3s)/(10 s + 1), e^(−2s)/(14 s + 1)); minutes, under the MIMO DMC
    /// (P = 30, M = 5, λ = 2).
    LevelDmc,
}

impl StudyLoop {
    /// Every loop, in table order.
    pub const ALL: [Self; 7] = [
        Self::SisoDmc,
        Self::WoodBerryDmc,
        Self::ShellDmc,
        Self::WoodBerryLq,
        Self::SisoPi,
        Self::SisoLevelDmc,
        Self::LevelDmc,
    ];

    /// The name in tables and in `calibration.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::SisoDmc => "siso-dmc",
            Self::WoodBerryDmc => "2x2-dmc",
            Self::ShellDmc => "3x3-dmc",
            Self::WoodBerryLq => "2x2-lq",
            Self::SisoPi => "siso-pi",
            Self::SisoLevelDmc => "siso-level-dmc",
            Self::LevelDmc => "2x2-level-dmc",
        }
    }

    /// Per CV, whether it integrates (a level: its elements are
    /// gain·e^(−θs)/(s·(τ s + 1)), the triple's gain per time unit).
    pub fn integrating_rows(self) -> Vec<bool> {
        match self {
            Self::SisoLevelDmc => vec![true],
            Self::LevelDmc => vec![true, false],
            _ => vec![false; self.shape().0],
        }
    }

    /// Whether a CV of the loop integrates.
    pub fn has_integrating(self) -> bool {
        self.integrating_rows().iter().any(|&b| b)
    }

    /// The loop named `name` ([`StudyLoop::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.name() == name)
    }

    /// The sample time, in the plant's time unit.
    pub fn sample_time(self) -> f64 {
        match self {
            Self::SisoDmc => 15.0,
            Self::WoodBerryDmc
            | Self::WoodBerryLq
            | Self::SisoPi
            | Self::SisoLevelDmc
            | Self::LevelDmc => 1.0,
            Self::ShellDmc => 4.0,
        }
    }

    /// The samples in one week.
    pub fn week(self) -> usize {
        let week = match self {
            // Seconds.
            Self::SisoDmc => 7.0 * 86_400.0,
            // Minutes.
            _ => 7.0 * 1440.0,
        };
        (week / self.sample_time()).round() as usize
    }

    /// (gain, time constant, dead time) per element, rows CVs, columns MVs.
    pub fn elements(self) -> Vec<Vec<(f64, f64, f64)>> {
        match self {
            Self::SisoDmc => vec![vec![(3.04, 63.1, 0.0)]],
            Self::WoodBerryDmc | Self::WoodBerryLq => vec![
                vec![(12.8, 16.7, 1.0), (-18.9, 21.0, 3.0)],
                vec![(6.6, 10.9, 7.0), (-19.4, 14.4, 3.0)],
            ],
            Self::ShellDmc => vec![
                vec![(4.05, 50.0, 27.0), (1.77, 60.0, 28.0), (5.88, 50.0, 27.0)],
                vec![(5.39, 50.0, 18.0), (5.72, 60.0, 14.0), (6.90, 40.0, 15.0)],
                vec![(4.38, 33.0, 20.0), (4.42, 44.0, 22.0), (7.20, 19.0, 0.0)],
            ],
            Self::SisoPi => vec![vec![(2.0, 10.0, 3.0)]],
            Self::SisoLevelDmc => vec![vec![(0.2, 5.0, 1.0)]],
            Self::LevelDmc => vec![
                vec![(0.2, 5.0, 1.0), (-0.15, 8.0, 2.0)],
                vec![(0.5, 10.0, 3.0), (1.0, 14.0, 2.0)],
            ],
        }
    }

    /// (CVs, MVs).
    pub fn shape(self) -> (usize, usize) {
        let elements = self.elements();
        (elements.len(), elements[0].len())
    }

    /// The unmeasured disturbance's path to the outputs, (gain, time constant, dead
    /// time) per CV: the feed-flow disturbance of Wood and Berry's column; elsewhere a
    /// load at the first MV's input (the plant's first column).
    pub fn disturbance_path(self) -> Vec<(f64, f64, f64)> {
        match self {
            Self::WoodBerryDmc | Self::WoodBerryLq => vec![(3.8, 14.9, 8.1), (4.9, 13.2, 3.4)],
            _ => self.elements().iter().map(|row| row[0]).collect(),
        }
    }
}

/// A change of one element of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mismatch {
    /// The plant is the model.
    None,
    /// The element's gain times the factor.
    Gain(f64),
    /// The element's dead time longer by this many samples.
    DeadTime(usize),
    /// The element's time constant times the factor.
    TimeConstant(f64),
}

impl Mismatch {
    /// The mismatches of the study's grid, besides [`Mismatch::None`].
    pub const GRID: [Self; 5] = [
        Self::Gain(0.6),
        Self::Gain(1.5),
        Self::DeadTime(1),
        Self::DeadTime(2),
        Self::TimeConstant(2.0),
    ];

    /// The name in tables.
    pub fn name(self) -> String {
        match self {
            Self::None => "none".to_string(),
            Self::Gain(f) => format!("gain ×{f}"),
            Self::DeadTime(d) => format!("dead time +{d}"),
            Self::TimeConstant(f) => format!("τ ×{f}"),
        }
    }

    fn apply(self, (k, tau, dead): (f64, f64, f64), sample_time: f64) -> (f64, f64, f64) {
        match self {
            Self::None => (k, tau, dead),
            Self::Gain(f) => (f * k, tau, dead),
            Self::DeadTime(d) => (k, tau, dead + d as f64 * sample_time),
            Self::TimeConstant(f) => (k, f * tau, dead),
        }
    }
}

/// The loop's plant with `mismatch` in `channel` (CV, MV), sampled.
pub fn plant(
    study_loop: StudyLoop,
    channel: (usize, usize),
    mismatch: Mismatch,
) -> Result<DiscreteTfm> {
    let ts = study_loop.sample_time();
    let integrating = study_loop.integrating_rows();
    let mut rows = Vec::new();
    for (i, row) in study_loop.elements().iter().enumerate() {
        let mut out = Vec::new();
        for (j, &element) in row.iter().enumerate() {
            let (k, tau, dead) = if (i, j) == channel {
                mismatch.apply(element, ts)
            } else {
                element
            };
            let den = match integrating[i] {
                true => vec![tau, 1.0, 0.0],
                false => vec![tau, 1.0],
            };
            out.push(ContinuousTf::new(vec![k], den)?.with_dead_time(dead)?);
        }
        rows.push(out);
    }
    Ok(ContinuousTfm::new(rows)?.zoh(ts)?)
}

/// G0 as the matched Ivar's estimate sees it: each integrating CV's elements replaced by
/// their rates (1 − z⁻¹)·G0_ij (`nomsens_lti::DiscreteTf::rate`); G0 itself without
/// integrating CVs.
pub fn rate_model(study_loop: StudyLoop) -> Result<DiscreteTfm> {
    Ok(model(study_loop)?.with_rates(&study_loop.integrating_rows()))
}

/// The loop's disturbance path as a p × 1 transfer matrix (the channels of a measured
/// disturbance), with `mismatch` in CV `channel`'s element (`None`: as it is), sampled.
pub fn disturbance_model(
    study_loop: StudyLoop,
    channel: Option<usize>,
    mismatch: Mismatch,
) -> Result<DiscreteTfm> {
    let ts = study_loop.sample_time();
    let rows = study_loop
        .disturbance_path()
        .iter()
        .enumerate()
        .map(|(i, &element)| {
            let (k, tau, dead) = if Some(i) == channel {
                mismatch.apply(element, ts)
            } else {
                element
            };
            Ok(vec![
                ContinuousTf::new(vec![k], vec![tau, 1.0])?.with_dead_time(dead)?,
            ])
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(ContinuousTfm::new(rows)?.zoh(ts)?)
}

/// G0 and its DV channels side by side, p × (m + 1), the MVs' columns first.
pub fn joint(model: &DiscreteTfm, disturbance: &DiscreteTfm) -> Result<DiscreteTfm> {
    let (p, m) = model.shape();
    Ok(DiscreteTfm::new(
        (0..p)
            .map(|i| {
                (0..m)
                    .map(|j| model.element(i, j).clone())
                    .chain(std::iter::once(disturbance.element(i, 0).clone()))
                    .collect()
            })
            .collect(),
    )?)
}

/// The controller's model G0: the plant without mismatch.
pub fn model(study_loop: StudyLoop) -> Result<DiscreteTfm> {
    plant(study_loop, (0, 0), Mismatch::None)
}

/// A built controller of a loop.
#[derive(Debug, Clone)]
pub enum Controller {
    /// A DMC (any shape).
    Dmc(Box<MimoDmc>),
    /// The offset-free LQ MPC.
    Lq(Box<LqMpc>),
    /// A linear controller given by its realisation.
    Linear(Box<LinearController>),
}

impl Controller {
    /// The loop's controller, built on its model.
    pub fn build(study_loop: StudyLoop) -> Result<Self> {
        Self::build_with(study_loop, false, None)
    }

    /// The loop's DMC with a measured disturbance through the loop's disturbance path,
    /// which its model holds (feedforward); `None` for a loop without a DMC.
    pub fn build_feedforward(study_loop: StudyLoop) -> Result<Option<Self>> {
        matches!(
            study_loop,
            StudyLoop::SisoDmc | StudyLoop::WoodBerryDmc | StudyLoop::ShellDmc
        )
        .then(|| Self::build_with(study_loop, true, None))
        .transpose()
    }

    /// The loop's DMC holding the MV bounds `bounds` in its QP (no bound on the moves or
    /// the outputs), or its offset-free LQ MPC clipping u to them; `None` for the loop
    /// under a given linear controller.
    pub fn constrained(
        study_loop: StudyLoop,
        bounds: Vec<nomsens_mpc::Bounds>,
    ) -> Result<Option<Self>> {
        let dmc = match Self::build(study_loop)? {
            Self::Dmc(dmc) => dmc,
            Self::Lq(_) => return Self::build_with(study_loop, false, Some(&bounds)).map(Some),
            Self::Linear(_) => return Ok(None),
        };
        let (p, m) = (dmc.n_outputs(), dmc.n_inputs());
        let constraints = nomsens_mpc::MimoConstraints {
            input: bounds,
            rate: vec![nomsens_mpc::Bounds::UNBOUNDED; m],
            output: vec![nomsens_mpc::Bounds::UNBOUNDED; p],
            output_slack_weight: 1e3,
        };
        Ok(Some(Self::Dmc(Box::new(
            dmc.with_constraints(Some(constraints))?,
        ))))
    }

    fn build_with(
        study_loop: StudyLoop,
        feedforward: bool,
        bounds: Option<&[nomsens_mpc::Bounds]>,
    ) -> Result<Self> {
        let model = model(study_loop)?;
        let (p, m) = model.shape();
        Ok(match study_loop {
            StudyLoop::SisoDmc
            | StudyLoop::WoodBerryDmc
            | StudyLoop::ShellDmc
            | StudyLoop::SisoLevelDmc
            | StudyLoop::LevelDmc => {
                let (horizons, weight, lambda) = match study_loop {
                    StudyLoop::SisoDmc => ((32, 8), 550.0, 1.58e4),
                    StudyLoop::WoodBerryDmc => ((30, 5), 1.0, 2.0),
                    StudyLoop::SisoLevelDmc => ((30, 4), 1.0, 0.5),
                    StudyLoop::LevelDmc => ((30, 5), 1.0, 2.0),
                    _ => ((30, 5), 1.0, 1.0),
                };
                let config = MimoDmcConfig {
                    prediction_horizon: horizons.0,
                    control_horizon: horizons.1,
                    model_horizon: ModelHorizon::Settled,
                    settling_tolerance: 1e-3,
                    cv_weights: vec![weight; p],
                    move_suppressions: vec![lambda; m],
                    weight_convention: WeightConvention::Linear,
                    estimator: MimoEstimator::Bias,
                    preview: false,
                    constraints: None,
                };
                let dmc = if feedforward {
                    let path = disturbance_model(study_loop, None, Mismatch::None)?;
                    MimoDmc::with_measured_disturbances(config, &model, &path)?
                } else {
                    MimoDmc::new(config, &model)?
                };
                Self::Dmc(Box::new(dmc))
            }
            StudyLoop::WoodBerryLq => {
                let ss = model.to_ss()?;
                let n = ss.n_states();
                let mut process = DMatrix::zeros(n + p, n + p);
                for i in 0..n {
                    process[(i, i)] = 1e-6;
                }
                for i in n..n + p {
                    process[(i, i)] = 1e-2;
                }
                Self::Lq(Box::new(LqMpc::new(LqMpcConfig {
                    a: ss.a().clone(),
                    b: ss.b().clone(),
                    c: ss.c().clone(),
                    bd: DMatrix::zeros(n, p),
                    cd: DMatrix::identity(p, p),
                    kalman_gain: KalmanGain::FromCovariances {
                        process,
                        measurement: DMatrix::identity(p, p) * 1e-2,
                    },
                    output_weight: DMatrix::identity(p, p),
                    input_weight: DMatrix::identity(m, m),
                    u_offset: vec![0.0; m],
                    y_offset: vec![0.0; p],
                    u_min: bounds.map_or_else(
                        || vec![f64::NEG_INFINITY; m],
                        |b| b.iter().map(|b| b.min).collect(),
                    ),
                    u_max: bounds.map_or_else(
                        || vec![f64::INFINITY; m],
                        |b| b.iter().map(|b| b.max).collect(),
                    ),
                    sample_time: study_loop.sample_time(),
                })?))
            }
            StudyLoop::SisoPi => {
                // SIMC: Kc = τ/(K·(τc + θ)) with τc = θ, τI = min(τ, 4(τc + θ)); the
                // integral state I(k+1) = I(k) + Kc·ts/τI·(r − y), u = I + Kc·(b·r − y).
                let (k, tau, dead) = study_loop.elements()[0][0];
                let gain = tau / (k * 2.0 * dead);
                let ti = tau.min(8.0 * dead);
                let ki = gain * study_loop.sample_time() / ti;
                let b = 0.5;
                let one = |v: f64| DMatrix::from_element(1, 1, v);
                Self::Linear(Box::new(LinearController::new(
                    one(1.0),
                    one(ki),
                    one(-ki),
                    one(1.0),
                    one(gain * b + ki),
                    one(-gain - ki),
                )?))
            }
        })
    }

    /// The controller's linear realisation.
    pub fn linear_controller(&self) -> Result<LinearController> {
        Ok(match self {
            Self::Dmc(dmc) => dmc.linear_controller()?,
            Self::Lq(mpc) => mpc.linear_controller().clone(),
            Self::Linear(law) => (**law).clone(),
        })
    }

    /// The nominal loop on the controller's model.
    pub fn nominal_loop(&self, model: &DiscreteTfm) -> Result<NominalLoop> {
        Ok(match self {
            Self::Dmc(dmc) => dmc.nominal_loop()?,
            Self::Lq(mpc) => mpc.nominal_loop()?,
            Self::Linear(law) => law.nominal_loop(&model.to_ss()?)?,
        })
    }

    /// The closed loop on `plant` from rest for the set-points `r` (samples × CVs), the
    /// additive output disturbance `v` (same shape) measured with y: (u, y).
    ///
    /// # Errors
    /// `nomsens_mpc::Error::UnstableLoop` (wrapped) when the loop on `plant` is unstable:
    /// it is refused before it is simulated.
    pub fn simulate(
        &self,
        plant: &DiscreteSs,
        r: &DMatrix<f64>,
        v: &DMatrix<f64>,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        if !matches!(self, Self::Dmc(_)) {
            // The DMC's simulation checks this itself.
            let spectral_radius = self.linear_controller()?.nominal_spectral_radius(plant)?;
            if spectral_radius.is_nan() || spectral_radius >= 1.0 {
                return Err(nomsens_mpc::Error::UnstableLoop { spectral_radius }.into());
            }
        }
        match self {
            Self::Dmc(dmc) => {
                let record = simulate_mimo_closed_loop(dmc, plant, r, Some(v))?;
                Ok((record.input, record.output))
            }
            Self::Lq(mpc) => simulate_lq(mpc, plant, r, v),
            Self::Linear(law) => simulate_linear(law, plant, r, v),
        }
    }
}

impl Controller {
    /// The closed loop of a DMC with a measured disturbance on `plant` (p × (m + 1), the
    /// DV's channels last) from rest: set-points `r`, the DV `d` (measured, fed to the
    /// controller), the additive output disturbance `v` measured with y: (u, y).
    ///
    /// # Errors
    /// `nomsens_mpc::Error::UnstableLoop` (wrapped) when the feedback loop on the plant's
    /// MV part is unstable (checked first); a controller without DVs is refused by its
    /// step.
    pub fn simulate_measured(
        &self,
        plant: &DiscreteSs,
        r: &DMatrix<f64>,
        d: &[f64],
        v: &DMatrix<f64>,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        let Self::Dmc(dmc) = self else {
            return Err(nomsens_mpc::Error::LengthMismatch {
                field: "measured_disturbance",
                expected: 0,
                found: 1,
            }
            .into());
        };
        let (n, p, m) = (r.nrows(), plant.n_outputs(), dmc.n_inputs());
        let mut inputs_only = DMatrix::zeros(plant.n_states(), m);
        inputs_only.copy_from(&plant.b().columns(0, m));
        let feedback = DiscreteSs::new(
            plant.a().clone(),
            inputs_only,
            plant.c().clone(),
            DMatrix::zeros(p, m),
            plant.domain(),
        )?;
        let spectral_radius = dmc
            .linear_controller()?
            .nominal_spectral_radius(&feedback)?;
        if spectral_radius.is_nan() || spectral_radius >= 1.0 {
            return Err(nomsens_mpc::Error::UnstableLoop { spectral_radius }.into());
        }
        let mut state = dmc.new_state()?;
        let mut x = DVector::zeros(plant.n_states());
        let mut next = DVector::zeros(plant.n_states());
        let (mut u, mut y) = (DMatrix::zeros(n, m), DMatrix::zeros(n, p));
        let (mut yk, mut rk) = (vec![0.0; p], vec![0.0; p]);
        let mut inputs = DVector::zeros(m + 1);
        let mut measured = DVector::zeros(p);
        for k in 0..n {
            measured.gemv(1.0, plant.c(), &x, 0.0);
            for i in 0..p {
                yk[i] = measured[i] + v[(k, i)];
                rk[i] = r[(k, i)];
                y[(k, i)] = yk[i];
            }
            let uk = dmc.step_measured(&mut state, &yk, &[d[k]], &rk)?;
            for (j, &value) in uk.iter().enumerate() {
                u[(k, j)] = value;
                inputs[j] = value;
            }
            inputs[m] = d[k];
            next.gemv(1.0, plant.a(), &x, 0.0);
            next.gemv(1.0, plant.b(), &inputs, 1.0);
            std::mem::swap(&mut x, &mut next);
        }
        Ok((u, y))
    }
}

impl Controller {
    /// The closed loop of a DMC in zone control on `plant` from rest: each CV kept within
    /// [low, high] (samples × CVs; a set-point CV's both its set-point), the additive
    /// output disturbance `v` measured with y: (u, y).
    ///
    /// # Errors
    /// `nomsens_mpc::Error::UnstableLoop` (wrapped) when the unconstrained loop on `plant`
    /// is unstable (checked first: a zone CV at a limit is that loop); a controller other
    /// than a DMC is refused.
    pub fn simulate_in_zones(
        &self,
        plant: &DiscreteSs,
        (low, high): (&DMatrix<f64>, &DMatrix<f64>),
        v: &DMatrix<f64>,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        let Self::Dmc(dmc) = self else {
            return Err(nomsens_mpc::Error::ZonesWithPreview.into());
        };
        let spectral_radius = dmc.linear_controller()?.nominal_spectral_radius(plant)?;
        if spectral_radius.is_nan() || spectral_radius >= 1.0 {
            return Err(nomsens_mpc::Error::UnstableLoop { spectral_radius }.into());
        }
        let (n, p, m) = (v.nrows(), plant.n_outputs(), dmc.n_inputs());
        let mut state = dmc.new_state()?;
        let mut x = DVector::zeros(plant.n_states());
        let mut next = DVector::zeros(plant.n_states());
        let (mut u, mut y) = (DMatrix::zeros(n, m), DMatrix::zeros(n, p));
        let mut yk = vec![0.0; p];
        let mut zones = vec![nomsens_mpc::Bounds::UNBOUNDED; p];
        let mut inputs = DVector::zeros(m);
        let mut measured = DVector::zeros(p);
        for k in 0..n {
            measured.gemv(1.0, plant.c(), &x, 0.0);
            for i in 0..p {
                yk[i] = measured[i] + v[(k, i)];
                y[(k, i)] = yk[i];
                zones[i] = nomsens_mpc::Bounds::new(low[(k, i)], high[(k, i)]);
            }
            let uk = dmc.step_in_zones(&mut state, &yk, &[], &zones)?;
            for (j, &value) in uk.iter().enumerate() {
                u[(k, j)] = value;
                inputs[j] = value;
            }
            next.gemv(1.0, plant.a(), &x, 0.0);
            next.gemv(1.0, plant.b(), &inputs, 1.0);
            std::mem::swap(&mut x, &mut next);
        }
        Ok((u, y))
    }
}

/// The LQ MPC's closed loop on `plant` from rest (its own step and update), measurement
/// noise `v` added to y: (u, y), one row per sample.
pub(crate) fn simulate_lq(
    mpc: &LqMpc,
    plant: &DiscreteSs,
    r: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let (n, p, m) = (r.nrows(), plant.n_outputs(), plant.n_inputs());
    let mut state = mpc.new_state();
    let mut x = DVector::zeros(plant.n_states());
    let (mut u, mut y) = (DMatrix::zeros(n, m), DMatrix::zeros(n, p));
    let (mut uk, mut yk, mut rk) = (vec![0.0; m], vec![0.0; p], vec![0.0; p]);
    let mut next = DVector::zeros(plant.n_states());
    for k in 0..n {
        let measured = plant.c() * &x;
        for i in 0..p {
            yk[i] = measured[i] + v[(k, i)];
            rk[i] = r[(k, i)];
            y[(k, i)] = yk[i];
        }
        mpc.step(&state, &rk, &mut uk)?;
        mpc.update(&mut state, &uk, &yk)?;
        for j in 0..m {
            u[(k, j)] = uk[j];
        }
        next.gemv(1.0, plant.a(), &x, 0.0);
        next.gemv(1.0, plant.b(), &DVector::from_column_slice(&uk), 1.0);
        std::mem::swap(&mut x, &mut next);
    }
    Ok((u, y))
}

/// A linear controller's closed loop: u(k) = c·xc + d_r·r(k) + d_y·y(k),
/// xc(k+1) = a·xc + b_r·r(k) + b_y·y(k).
fn simulate_linear(
    law: &LinearController,
    plant: &DiscreteSs,
    r: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let (n, p, m) = (r.nrows(), plant.n_outputs(), plant.n_inputs());
    let mut x = DVector::zeros(plant.n_states());
    let mut xc = DVector::zeros(law.n_states());
    let (mut u, mut y) = (DMatrix::zeros(n, m), DMatrix::zeros(n, p));
    for k in 0..n {
        let yk = plant.c() * &x + v.row(k).transpose();
        let rk = r.row(k).transpose();
        let uk = law.c() * &xc + law.d_r() * &rk + law.d_y() * &yk;
        xc = law.a() * &xc + law.b_r() * &rk + law.b_y() * &yk;
        x = plant.a() * &x + plant.b() * &uk;
        y.row_mut(k).copy_from(&yk.transpose());
        u.row_mut(k).copy_from(&uk.transpose());
    }
    Ok((u, y))
}
