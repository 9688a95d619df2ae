//! The multivariable case study: single-channel mismatches of the Wood–Berry column and of
//! the Shell heavy-oil fractionator's top 3 × 3, under the MIMO DMC and the offset-free LQ
//! MPC at two tunings each, assessed per CV (Ivar, matched Ivar) and localised by channel.
//!
//! Every case runs the product path: the controller's realisation gives S0
//! (`nomsens-mpc`), y0, the evidence and the localisation come from `nomsens-assess`. The
//! set-points step independently on every CV (seeded), and a white measurement noise of
//! 1 % of the set-point range is added; a mismatch that destabilises the real loop is
//! reported as such and not assessed. One more case per plant and controller moves only
//! the first set-point: there the data cannot separate the channels, and the study checks
//! that the assessment says so.

use nalgebra::DMatrix;
use nomsens_assess::{
    EvidenceSettings, Localisation, NominalModel, NominalSensitivity, RecordedLoop,
    localise_mismatch, mismatch_evidence_channels, variance_index,
};
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use nomsens_mpc::{
    KalmanGain, LqMpc, LqMpcConfig, MimoDmc, MimoDmcConfig, ModelHorizon, NominalLoop,
    WeightConvention, gaussian_noise, simulate_mimo_closed_loop,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::calibration_study::simulate_lq;
use crate::error::Result;

/// A plant of the study: first-order-plus-dead-time elements (gain, time constant, dead
/// time in minutes), rows CVs, columns MVs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyPlant {
    /// Wood and Berry's distillation column (1973), sampled every minute.
    WoodBerry,
    /// The Shell heavy-oil fractionator's top 3 × 3 (Prett and García, 1988), sampled every
    /// 4 minutes.
    Shell,
}

impl StudyPlant {
    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::WoodBerry => "Wood–Berry",
            Self::Shell => "Shell 3 × 3",
        }
    }

    /// The sample time in minutes.
    pub fn sample_time(self) -> f64 {
        match self {
            Self::WoodBerry => 1.0,
            Self::Shell => 4.0,
        }
    }

    /// (gain, time constant, dead time) per element, minutes.
    pub fn elements(self) -> Vec<Vec<(f64, f64, f64)>> {
        match self {
            Self::WoodBerry => vec![
                vec![(12.8, 16.7, 1.0), (-18.9, 21.0, 3.0)],
                vec![(6.6, 10.9, 7.0), (-19.4, 14.4, 3.0)],
            ],
            Self::Shell => vec![
                vec![(4.05, 50.0, 27.0), (1.77, 60.0, 28.0), (5.88, 50.0, 27.0)],
                vec![(5.39, 50.0, 18.0), (5.72, 60.0, 14.0), (6.90, 40.0, 15.0)],
                vec![(4.38, 33.0, 20.0), (4.42, 44.0, 22.0), (7.20, 19.0, 0.0)],
            ],
        }
    }

    /// Samples each set-point holds a level (about two settling times of the slowest
    /// channel).
    fn hold(self) -> usize {
        match self {
            Self::WoodBerry => 120,
            Self::Shell => 60,
        }
    }
}

/// The controller of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyController {
    /// The unconstrained MIMO DMC (P = 30, M = 5, N settled to 1e-3, unit CV weights).
    Dmc,
    /// The offset-free LQ MPC with output disturbances (Bd = 0, Cd = I), its Kalman gain
    /// from covariances, Qs = I.
    OffsetFreeLq,
}

impl StudyController {
    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dmc => "DMC",
            Self::OffsetFreeLq => "offset-free LQ",
        }
    }
}

/// A single-channel mismatch: the plant's element differs from the model's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyMismatch {
    /// The gain times 0.5.
    GainHalf,
    /// The gain times 1.6.
    GainUp,
    /// The time constant times 2.
    SlowerTwice,
    /// The dead time plus 2 minutes.
    LongerDeadTime,
}

impl StudyMismatch {
    /// Every mismatch of the grid.
    pub const ALL: [Self; 4] = [
        Self::GainHalf,
        Self::GainUp,
        Self::SlowerTwice,
        Self::LongerDeadTime,
    ];

    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::GainHalf => "gain ×0.5",
            Self::GainUp => "gain ×1.6",
            Self::SlowerTwice => "τ ×2",
            Self::LongerDeadTime => "dead time +2 min",
        }
    }

    fn apply(self, (k, tau, dead): (f64, f64, f64)) -> (f64, f64, f64) {
        match self {
            Self::GainHalf => (0.5 * k, tau, dead),
            Self::GainUp => (1.6 * k, tau, dead),
            Self::SlowerTwice => (k, 2.0 * tau, dead),
            Self::LongerDeadTime => (k, tau, dead + 2.0),
        }
    }
}

/// One case of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyCase {
    /// The plant.
    pub plant: StudyPlant,
    /// The controller.
    pub controller: StudyController,
    /// 0: the fast tuning, 1: the slow one (ten times the move suppression or input weight).
    pub tuning: usize,
    /// The mismatched channel (CV, MV).
    pub channel: (usize, usize),
    /// The mismatch.
    pub mismatch: StudyMismatch,
    /// Whether every set-point moves (else only the first).
    pub all_set_points: bool,
}

/// What the assessment of one case found.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessed {
    /// Ivar (eq. 14) per CV.
    pub ivar: Vec<f64>,
    /// The matched Ivar per CV, where estimated.
    pub matched_ivar: Vec<Option<f64>>,
    /// The localisation.
    pub localisation: Localisation,
}

impl Assessed {
    /// The channel ranked first.
    pub fn first(&self) -> (usize, usize) {
        let c = self.localisation.first();
        (c.output, c.input)
    }
}

/// One case and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// The case.
    pub case: StudyCase,
    /// The real loop's spectral radius.
    pub spectral_radius: f64,
    /// The assessment; `None` when the real loop is unstable or the model error could
    /// not be estimated.
    pub assessed: Option<Assessed>,
    /// Why the model error could not be estimated, when it could not.
    pub failure: Option<String>,
}

impl CaseResult {
    /// Whether the mismatched channel is ranked first.
    pub fn named_first(&self) -> Option<bool> {
        self.assessed
            .as_ref()
            .map(|a| a.first() == self.case.channel)
    }
}

/// How much of the study to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudySettings {
    /// The quick form (for CI): Wood–Berry only, the fast tuning, two mismatches.
    pub quick: bool,
    /// Samples per case.
    pub n_samples: usize,
    /// The seed of the set-points and the noise.
    pub seed: u64,
    /// Only this plant's cases, when given (to rerun a part of the study).
    pub plant: Option<StudyPlant>,
    /// Only this controller's cases, when given.
    pub controller: Option<StudyController>,
}

impl StudySettings {
    /// The full study.
    pub fn full() -> Self {
        Self {
            quick: false,
            n_samples: 6000,
            seed: 20_261_215,
            plant: None,
            controller: None,
        }
    }

    /// The quick form.
    pub fn quick() -> Self {
        Self {
            quick: true,
            n_samples: 3000,
            ..Self::full()
        }
    }
}

fn tfm(plant: StudyPlant, change: Option<((usize, usize), StudyMismatch)>) -> Result<DiscreteTfm> {
    let elements = plant.elements();
    let mut rows = Vec::with_capacity(elements.len());
    for (i, row) in elements.iter().enumerate() {
        let mut out = Vec::with_capacity(row.len());
        for (j, &element) in row.iter().enumerate() {
            let (k, tau, dead) = match change {
                Some((channel, mismatch)) if channel == (i, j) => mismatch.apply(element),
                _ => element,
            };
            out.push(ContinuousTf::new(vec![k], vec![tau, 1.0])?.with_dead_time(dead)?);
        }
        rows.push(out);
    }
    Ok(ContinuousTfm::new(rows)?.zoh(plant.sample_time())?)
}

/// A controller of the study, built once per plant and tuning.
enum Built {
    Dmc(Box<MimoDmc>),
    Lq(Box<LqMpc>),
}

fn build(
    plant: StudyPlant,
    controller: StudyController,
    tuning: usize,
) -> Result<(Built, NominalLoop)> {
    let model = tfm(plant, None)?;
    let (p, m) = model.shape();
    let slow = if tuning == 0 { 1.0 } else { 10.0 };
    Ok(match controller {
        StudyController::Dmc => {
            let lambda = match plant {
                StudyPlant::WoodBerry => 2.0,
                StudyPlant::Shell => 1.0,
            } * slow;
            let dmc = MimoDmc::new(
                MimoDmcConfig {
                    prediction_horizon: 30,
                    control_horizon: 5,
                    model_horizon: ModelHorizon::Settled,
                    settling_tolerance: 1e-3,
                    cv_weights: vec![1.0; p],
                    move_suppressions: vec![lambda; m],
                    weight_convention: WeightConvention::Linear,
                    estimator: nomsens_mpc::MimoEstimator::Bias,
                    preview: false,
                    constraints: None,
                },
                &model,
            )?;
            let nominal = dmc.nominal_loop()?;
            (Built::Dmc(Box::new(dmc)), nominal)
        }
        StudyController::OffsetFreeLq => {
            let ss = model.to_ss()?;
            let n = ss.n_states();
            let rs = match plant {
                StudyPlant::WoodBerry => 1.0,
                StudyPlant::Shell => 0.5,
            } * slow;
            let mut process = DMatrix::zeros(n + p, n + p);
            for i in 0..n {
                process[(i, i)] = 1e-6;
            }
            for i in n..n + p {
                process[(i, i)] = 1e-2;
            }
            let mpc = LqMpc::new(LqMpcConfig {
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
                input_weight: DMatrix::identity(m, m) * rs,
                u_offset: vec![0.0; m],
                y_offset: vec![0.0; p],
                u_min: vec![f64::NEG_INFINITY; m],
                u_max: vec![f64::INFINITY; m],
                sample_time: plant.sample_time(),
            })?;
            let nominal = mpc.nominal_loop()?;
            (Built::Lq(Box::new(mpc)), nominal)
        }
    })
}

/// Independent step sequences, one per CV (only the first when `all` is false), levels in
/// [−1, 1]; CV i holds each level `hold`·(1 + 0.4·i) samples, so that the CVs' steps
/// rarely coincide, and starts at `hold`·(1 + i)/4.
fn set_points(n: usize, p: usize, hold: usize, all: bool, seed: u64) -> DMatrix<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = DMatrix::zeros(n, p);
    for i in 0..p {
        if i > 0 && !all {
            continue;
        }
        let own_hold = (hold as f64 * (1.0 + 0.4 * i as f64)).round() as usize;
        let start = hold * (1 + i) / 4;
        let mut level = 0.0;
        for k in 0..n {
            if k >= start && (k - start) % own_hold == 0 {
                level = rng.random_range(-1.0..1.0);
            }
            r[(k, i)] = level;
        }
    }
    r
}

fn refs(channels: &[Vec<f64>]) -> Vec<&[f64]> {
    channels.iter().map(Vec::as_slice).collect()
}

fn columns(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.ncols())
        .map(|c| m.column(c).iter().copied().collect())
        .collect()
}

/// Every case of the study in `settings`' form (only the plant's and the controller's when
/// they are given), in a fixed order.
pub fn study_cases(settings: &StudySettings) -> Vec<StudyCase> {
    let plants: &[StudyPlant] = if settings.quick {
        &[StudyPlant::WoodBerry]
    } else {
        &[StudyPlant::WoodBerry, StudyPlant::Shell]
    };
    let tunings: &[usize] = if settings.quick { &[0] } else { &[0, 1] };
    let mismatches: &[StudyMismatch] = if settings.quick {
        &[StudyMismatch::GainUp, StudyMismatch::LongerDeadTime]
    } else {
        &StudyMismatch::ALL
    };
    let mut cases = Vec::new();
    for &plant in plants {
        let (p, m) = (plant.elements().len(), plant.elements()[0].len());
        for controller in [StudyController::Dmc, StudyController::OffsetFreeLq] {
            for &tuning in tunings {
                for i in 0..p {
                    for j in 0..m {
                        for &mismatch in mismatches {
                            cases.push(StudyCase {
                                plant,
                                controller,
                                tuning,
                                channel: (i, j),
                                mismatch,
                                all_set_points: true,
                            });
                        }
                    }
                }
            }
            // The data cannot separate channels when one set-point moves.
            cases.push(StudyCase {
                plant,
                controller,
                tuning: 0,
                channel: (0, 1),
                mismatch: StudyMismatch::GainUp,
                all_set_points: false,
            });
        }
    }
    cases.retain(|c| {
        settings.plant.is_none_or(|p| p == c.plant)
            && settings.controller.is_none_or(|k| k == c.controller)
    });
    cases
}

/// Runs every case of `settings`' form.
pub fn run_study(settings: &StudySettings) -> Result<Vec<CaseResult>> {
    let cases = study_cases(settings);
    let mut results = Vec::with_capacity(cases.len());
    let mut built: Option<(StudyPlant, StudyController, usize, Built, NominalLoop)> = None;
    for case in cases {
        let key = (case.plant, case.controller, case.tuning);
        if built.as_ref().is_none_or(|b| (b.0, b.1, b.2) != key) {
            let (controller, nominal) = build(case.plant, case.controller, case.tuning)?;
            built = Some((
                case.plant,
                case.controller,
                case.tuning,
                controller,
                nominal,
            ));
        }
        let (_, _, _, controller, nominal) = built.as_ref().expect("built above");
        results.push(run_case(&case, controller, nominal, settings)?);
    }
    Ok(results)
}

fn run_case(
    case: &StudyCase,
    controller: &Built,
    nominal: &NominalLoop,
    settings: &StudySettings,
) -> Result<CaseResult> {
    let model = tfm(case.plant, None)?;
    let p = model.n_outputs();
    let plant = tfm(case.plant, Some((case.channel, case.mismatch)))?.to_ss()?;
    let n = settings.n_samples;
    let r = set_points(n, p, case.plant.hold(), case.all_set_points, settings.seed);
    let mut v = DMatrix::zeros(n, p);
    for i in 0..p {
        let noise = gaussian_noise(n, 0.01, settings.seed + 1 + i as u64)?;
        v.column_mut(i).copy_from_slice(&noise);
    }
    let law = match controller {
        Built::Dmc(dmc) => dmc.linear_controller()?,
        Built::Lq(mpc) => mpc.linear_controller().clone(),
    };
    let spectral_radius = law.nominal_spectral_radius(&plant)?;
    if spectral_radius.is_nan() || spectral_radius >= 1.0 {
        return Ok(CaseResult {
            case: *case,
            spectral_radius,
            assessed: None,
            failure: None,
        });
    }
    let (u, y) = match controller {
        Built::Dmc(dmc) => {
            let record = simulate_mimo_closed_loop(dmc, &plant, &r, Some(&v))?;
            (record.input, record.output)
        }
        Built::Lq(mpc) => simulate_lq(mpc, &plant, &r, &v)?,
    };
    let (rc, uc, yc) = (columns(&r), columns(&u), columns(&y));
    let model_ss = model.to_ss()?;
    let nominal_model = NominalModel::from_ss(model_ss)?;
    let s0 = NominalSensitivity::from_ss(nominal.output_sensitivity().clone())?;
    let record = RecordedLoop::multivariable(&refs(&rc), &refs(&uc), &refs(&yc), &nominal_model)?;
    let y0 = record.nominal_outputs(&s0)?;
    let mut ivar = Vec::with_capacity(p);
    for i in 0..p {
        ivar.push(variance_index(&rc[i], &yc[i], &y0[i]).unwrap_or(f64::NAN));
    }
    // The product's rule (`nomsens-assess`): L_g from the model's memory, every channel's
    // delay within the instruments' lead (docs/method.md §7).
    let evidence_settings = EvidenceSettings {
        seed: settings.seed,
        ..EvidenceSettings::for_model(&nominal_model, n)?
    };
    let evidence =
        match mismatch_evidence_channels(&record, &refs(&y0), &[n], &s0, &evidence_settings) {
            Ok(evidence) => evidence,
            // Recorded, not fatal: the study reports the case as not estimable.
            Err(error) => {
                return Ok(CaseResult {
                    case: *case,
                    spectral_radius,
                    assessed: None,
                    failure: Some(error.to_string()),
                });
            }
        };
    let moving = if case.all_set_points { p } else { 1 };
    let localisation = localise_mismatch(evidence.model_error(), &nominal_model, moving)?;
    Ok(CaseResult {
        case: *case,
        spectral_radius,
        failure: None,
        assessed: Some(Assessed {
            ivar,
            matched_ivar: evidence
                .evidence()
                .iter()
                .map(|e| e.map(|e| e.index()))
                .collect(),
            localisation,
        }),
    })
}
