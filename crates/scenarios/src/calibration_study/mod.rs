//! The calibration study of the verdict: simulated loops whose truth is exact, assessed
//! by the product path, and the error rates of what the assessment says.
//!
//! Each case runs one of the study's loops ([`StudyLoop`]) on a plant with at most one
//! mismatched element ([`Mismatch`]) under a disturbance of one class
//! ([`DisturbanceClass`]) for a week of samples, with set-points that step on every CV at
//! random times (about 30 moves a week each). The **true matched Ivar** of CV i is
//! var(y_i − r_i)/var(y_nom,i − r_i), y_nom the same controller run on the model's plant
//! under the same set-points and the same disturbance and noise realisation: exactly what
//! the matched Ivar estimates. The record (r, u, y) is then assessed as the product does
//! (S0 from the controller's realisation, y0, the matched Ivar and its interval, the
//! verdict against the default thresholds, localisation), and the study counts, per class
//! and loop ([`CalibrationRow`]):
//! - **coverage**: CVs whose interval contains the true matched Ivar, of those with an
//!   interval;
//! - **false verdicts**: perfect-model CVs called `degrades` or `helps`;
//! - **power**: CVs of true matched Ivar ≥ [`POWER_THRESHOLD`] called `degrades`;
//! - **wrong direction**: confident verdicts whose direction the truth contradicts
//!   (`degrades` with a true matched Ivar below one, `helps` above);
//! - **localisation**: mismatched cases whose largest true matched Ivar is at least
//!   [`POWER_THRESHOLD`] with the mismatched channel ranked first;
//! - **inconclusive**: CVs called `inconclusive` (or given no interval), of all.
//!
//! The class `dv` ([`DisturbanceClass::Measured`]) runs the DMC loops with a measured
//! disturbance through the plant's disturbance path: the DMC's model holds that path and
//! predicts with it (feedforward), the twin faces the same measured disturbance, the record
//! carries it, and its channels are mismatched too (the case's input equal to the number
//! of MVs).
//!
//! Every random quantity comes from the settings' seed and the case, so the same commit
//! gives the same table on any number of cores.

mod disturbance;
mod loops;
mod repair;
mod twins;

pub(crate) use loops::simulate_lq;
use twins::{TWIN_REPLICATES, Zones, replay_twin, zone_twin};

use nalgebra::DMatrix;
use nomsens_assess::{
    DiagnosisSettings, Evidence, EvidenceSettings, MismatchEffect, NominalModel,
    NominalSensitivity, RecordedLoop, localise_mismatch, mismatch_evidence_channels,
    propose_channels,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

pub use disturbance::{
    DISTURBANCE_SIZE, DisturbanceClass, MEASUREMENT_NOISE, ZONE_HALF_WIDTH, disturbance,
    measured_disturbance,
};
pub use loops::{
    Controller, Mismatch, StudyLoop, disturbance_model, joint, model, plant, rate_model,
};
pub use repair::{
    DEAD_TIME_TOLERANCE, GAIN_TOLERANCE, RepairCounts, RepairOutcome, TIME_CONSTANT_TOLERANCE,
    recovers, true_terms,
};

use crate::error::Result;

/// The true matched Ivar from which a CV counts towards the power and a case towards
/// localisation.
pub const POWER_THRESHOLD: f64 = 1.25;

/// The average number of set-point moves per CV in a week.
pub const MOVES_PER_WEEK: usize = 30;

/// How much of the study to run.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSettings {
    /// Perfect-model cases per class and loop.
    pub perfect_runs: usize,
    /// Cases per class, loop and mismatch of [`Mismatch::GRID`].
    pub mismatch_runs: usize,
    /// The classes run.
    pub classes: Vec<DisturbanceClass>,
    /// The loops run.
    pub loops: Vec<StudyLoop>,
    /// The seed every case's seed derives from.
    pub seed: u64,
}

impl CalibrationSettings {
    /// The full study: every class and loop, 20 perfect-model cases per cell and 4 per
    /// mismatch.
    pub fn full() -> Self {
        Self {
            perfect_runs: 20,
            mismatch_runs: 4,
            classes: DisturbanceClass::ALL.to_vec(),
            loops: StudyLoop::ALL.to_vec(),
            seed: 20_261_223,
        }
    }

    /// The quick form `cargo test` runs: two classes (white and the slowest
    /// autoregressive), the SISO DMC and the 2 × 2 DMC, 4 perfect-model cases and one per
    /// mismatch.
    pub fn quick() -> Self {
        Self {
            perfect_runs: 4,
            mismatch_runs: 1,
            classes: vec![DisturbanceClass::White, DisturbanceClass::Ar1(10)],
            loops: vec![StudyLoop::SisoDmc, StudyLoop::WoodBerryDmc],
            ..Self::full()
        }
    }
}

/// One case of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationCase {
    /// The disturbance class.
    pub class: DisturbanceClass,
    /// The loop.
    pub study_loop: StudyLoop,
    /// The mismatch.
    pub mismatch: Mismatch,
    /// The mismatched channel (CV, input); (0, 0) for a perfect model. The input is an
    /// MV, or with a measured disturbance ([`DisturbanceClass::Measured`]) the DV when it
    /// equals the number of MVs.
    pub channel: (usize, usize),
    /// The case's seed.
    pub seed: u64,
}

/// What the assessment said of one CV, beside the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CvOutcome {
    /// The true matched Ivar.
    pub truth: f64,
    /// The estimated matched Ivar and its interval, when one was formed.
    pub estimate: Option<(f64, f64, f64)>,
    /// The verdict.
    pub effect: MismatchEffect,
    /// The estimate before its bias correction, when one was formed.
    pub raw: Option<f64>,
    /// The bootstrap's block length in samples, when an estimate was formed.
    pub block: Option<usize>,
}

/// One case and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseOutcome {
    /// The case.
    pub case: CalibrationCase,
    /// The real loop's spectral radius when it is unstable (the case is then not
    /// assessed).
    pub unstable: Option<f64>,
    /// Per CV; empty when the real loop is unstable.
    pub cvs: Vec<CvOutcome>,
    /// The channel ranked first, when localised.
    pub first_channel: Option<(usize, usize)>,
    /// What the proposal says, when one was formed.
    pub repair: Option<RepairOutcome>,
    /// Why no evidence was formed, when it was not.
    pub failure: Option<String>,
}

/// Every case of `settings`, in a fixed order.
pub fn calibration_cases(settings: &CalibrationSettings) -> Vec<CalibrationCase> {
    let mut cases = Vec::new();
    // Each case's seed depends on its class, loop, mismatch and run, not on which others
    // run, so a part of the study reproduces the same cases.
    for &class in &settings.classes {
        let c = DisturbanceClass::ALL
            .iter()
            .position(|&k| k == class)
            .unwrap_or(0);
        for &study_loop in &settings.loops {
            if !class.runs_on(study_loop) {
                continue;
            }
            let l = StudyLoop::ALL
                .iter()
                .position(|&k| k == study_loop)
                .unwrap_or(0);
            let (p, m) = study_loop.shape();
            // With a measured disturbance its channels are mismatched too (input m).
            let inputs = if class == DisturbanceClass::Measured {
                m + 1
            } else {
                m
            };
            let mut push = |mismatch, channel, run: usize, kind: usize| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    settings.seed
                        ^ ((c as u64) << 48 | (l as u64) << 40 | (kind as u64) << 32)
                        ^ run as u64,
                );
                cases.push(CalibrationCase {
                    class,
                    study_loop,
                    mismatch,
                    channel,
                    seed: rng.random(),
                });
            };
            for run in 0..settings.perfect_runs {
                push(Mismatch::None, (0, 0), run, 0);
            }
            for (kind, &mismatch) in Mismatch::GRID.iter().enumerate() {
                for run in 0..settings.mismatch_runs {
                    let index = (run + kind) % (p * inputs);
                    push(mismatch, (index / inputs, index % inputs), run, kind + 1);
                }
            }
        }
    }
    cases
}

/// Set-points stepping on every CV at random times (gaps uniform in 0.6–1.4 times the
/// week's mean gap for [`MOVES_PER_WEEK`] moves, the first after a tenth of a gap), to
/// levels uniform in [−1, 1].
fn set_points(n: usize, p: usize, week: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let gap = week as f64 / MOVES_PER_WEEK as f64;
    let mut r = DMatrix::zeros(n, p);
    for i in 0..p {
        let mut next = (gap * rng.random_range(0.1..0.5)) as usize;
        let mut level = 0.0;
        for k in 0..n {
            if k == next {
                level = rng.random_range(-1.0..1.0);
                next += (gap * rng.random_range(0.6..1.4)).round().max(1.0) as usize;
            }
            r[(k, i)] = level;
        }
    }
    r
}

/// The nominal loop's settling time in samples: the last sample at which any CV's
/// response to a unit step on its own set-point lies outside 2 % of its final value.
fn settling_time(nominal: &nomsens_mpc::NominalLoop, n: usize) -> Result<usize> {
    let t_r = nominal.setpoint_response();
    let p = t_r.n_outputs();
    let mut settling = 1;
    for i in 0..p {
        let mut u = DMatrix::zeros(n, t_r.n_inputs());
        u.column_mut(i).fill(1.0);
        let y = t_r.simulate_mimo(&u, &vec![0.0; t_r.n_states()])?;
        let last = y[(n - 1, i)];
        if let Some(k) = (0..n)
            .rev()
            .find(|&k| (y[(k, i)] - last).abs() > 0.02 * last.abs())
        {
            settling = settling.max(k + 1);
        }
    }
    Ok(settling)
}

fn columns(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.ncols())
        .map(|c| m.column(c).iter().copied().collect())
        .collect()
}

fn refs(channels: &[Vec<f64>]) -> Vec<&[f64]> {
    channels.iter().map(Vec::as_slice).collect()
}

fn population_variance(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    let mean = x.clone().sum::<f64>() / n;
    x.map(|v| (v - mean).powi(2)).sum::<f64>() / n
}

/// What a loop needs for every case: its controller, model, nominal loop and settling.
struct Prepared {
    controller: Controller,
    /// The DMC with the measured disturbance's feedforward (DMC loops only).
    feedforward: Option<Controller>,
    /// The controller holding MV limits where the loop's own MVs sit at them for about a
    /// fifth of a week (the DMC loops and the LQ MPC's).
    constrained: Option<Controller>,
    model: nomsens_lti::DiscreteTfm,
    s0: nomsens_lti::DiscreteSs,
    settling: usize,
}

fn prepare(study_loop: StudyLoop) -> Result<Prepared> {
    let controller = Controller::build(study_loop)?;
    let model = model(study_loop)?;
    let nominal = controller.nominal_loop(&model)?;
    let s0 = nominal.output_sensitivity().clone();
    let settling = settling_time(&nominal, study_loop.week().min(20_000))?;
    let constrained = constrained_controller(study_loop, &controller, &model, settling)?;
    Ok(Prepared {
        controller,
        constrained,
        feedforward: Controller::build_feedforward(study_loop)?,
        model,
        s0,
        settling,
    })
}

/// One case's record beside its truth: r, u, y (rows samples), the measured
/// disturbance (none for the other classes), and the true matched Ivar per CV; `Err` with
/// the spectral radius when the real loop is unstable.
struct Simulated {
    r: DMatrix<f64>,
    u: DMatrix<f64>,
    y: DMatrix<f64>,
    d: Option<Vec<f64>>,
    /// The zones (low, high; a set-point CV's both r) and which CVs are zoned, for the
    /// class [`DisturbanceClass::Zone`].
    zones: Option<Zones>,
    truth: Vec<f64>,
}

/// The true matched Ivar per CV: var(y − r)/var(y_nom − r).
fn truth_of(r: &DMatrix<f64>, y: &DMatrix<f64>, y_nominal: &DMatrix<f64>) -> Vec<f64> {
    let n = r.nrows();
    (0..r.ncols())
        .map(|i| {
            let error = (0..n).map(|k| y[(k, i)] - r[(k, i)]);
            let nominal = (0..n).map(|k| y_nominal[(k, i)] - r[(k, i)]);
            population_variance(error) / population_variance(nominal)
        })
        .collect()
}

/// Simulates one case: the real loop and its nominal twin under the same set-points,
/// disturbances and noise.
fn simulate(
    case: &CalibrationCase,
    prepared: &Prepared,
) -> Result<std::result::Result<Simulated, f64>> {
    let study_loop = case.study_loop;
    let n = study_loop.week();
    let (p, m) = study_loop.shape();
    let mut rng = ChaCha8Rng::seed_from_u64(case.seed);
    let r = set_points(n, p, n, &mut rng);
    let v = disturbance(case.class, study_loop, n, prepared.settling, rng.random())?;
    let unstable = |result: Result<(DMatrix<f64>, DMatrix<f64>)>| match result {
        Ok(run) => Ok(Ok(run)),
        Err(crate::Error::Mpc(nomsens_mpc::Error::UnstableLoop { spectral_radius })) => {
            Ok(Err(spectral_radius))
        }
        Err(error) => Err(error),
    };
    if case.class == DisturbanceClass::Measured {
        let controller = prepared
            .feedforward
            .as_ref()
            .expect("the class runs on DMC loops only");
        let d = measured_disturbance(study_loop, n, prepared.settling, rng.random());
        // The mismatch is in an MV's channel, or in the DV's (input m).
        let (mv_channel, dv_channel) = if case.channel.1 < m {
            (case.channel, None)
        } else {
            ((usize::MAX, usize::MAX), Some(case.channel.0))
        };
        let real = joint(
            &plant(study_loop, mv_channel, case.mismatch)?,
            &disturbance_model(study_loop, dv_channel, case.mismatch)?,
        )?
        .to_ss()?;
        let (u, y) = match unstable(controller.simulate_measured(&real, &r, &d, &v))? {
            Ok(run) => run,
            Err(radius) => return Ok(Err(radius)),
        };
        let model = joint(
            &prepared.model,
            &disturbance_model(study_loop, None, Mismatch::None)?,
        )?
        .to_ss()?;
        let (_, y_nominal) = controller.simulate_measured(&model, &r, &d, &v)?;
        let truth = truth_of(&r, &y, &y_nominal);
        return Ok(Ok(Simulated {
            r,
            u,
            y,
            d: Some(d),
            zones: None,
            truth,
        }));
    }
    if case.class == DisturbanceClass::Zone {
        let zones = Zones::around(&r);
        let real = plant(study_loop, case.channel, case.mismatch)?.to_ss()?;
        let limits = (&zones.low, &zones.high);
        let (u, y) = match unstable(prepared.controller.simulate_in_zones(&real, limits, &v))? {
            Ok(run) => run,
            Err(radius) => return Ok(Err(radius)),
        };
        let (_, y_nominal) =
            prepared
                .controller
                .simulate_in_zones(&prepared.model.to_ss()?, limits, &v)?;
        let truth = zones
            .variances(&y)
            .iter()
            .zip(zones.variances(&y_nominal))
            .map(|(real, nominal)| real / nominal)
            .collect();
        return Ok(Ok(Simulated {
            r,
            u,
            y,
            d: None,
            zones: Some(zones),
            truth,
        }));
    }
    let controller = match case.class {
        DisturbanceClass::Constrained => prepared
            .constrained
            .as_ref()
            .expect("the class runs on loops with limits only"),
        _ => &prepared.controller,
    };
    let real = plant(study_loop, case.channel, case.mismatch)?.to_ss()?;
    // An unstable real loop is reported, not simulated.
    let (u, y) = match unstable(controller.simulate(&real, &r, &v))? {
        Ok(run) => run,
        Err(radius) => return Ok(Err(radius)),
    };
    let (_, y_nominal) = controller.simulate(&prepared.model.to_ss()?, &r, &v)?;
    let truth = truth_of(&r, &y, &y_nominal);
    Ok(Ok(Simulated {
        r,
        u,
        y,
        d: None,
        zones: None,
        truth,
    }))
}

/// The share of a week at which the constrained class's MVs sit at their upper limits.
const AT_LIMIT: f64 = 0.2;

/// The loop's controller with an upper limit on each MV at the level its own MV exceeds for
/// [`AT_LIMIT`] of a pilot week (the model's plant, set-points and the constrained
/// class's disturbance from a fixed seed); `None` for the loop under a given linear
/// controller.
fn constrained_controller(
    study_loop: StudyLoop,
    controller: &Controller,
    model: &nomsens_lti::DiscreteTfm,
    settling: usize,
) -> Result<Option<Controller>> {
    if !DisturbanceClass::Constrained.runs_on(study_loop) {
        return Ok(None);
    }
    let n = study_loop.week();
    let (p, m) = study_loop.shape();
    let mut rng = ChaCha8Rng::seed_from_u64(0x11_517);
    let r = set_points(n, p, n, &mut rng);
    let v = disturbance(
        DisturbanceClass::Constrained,
        study_loop,
        n,
        settling,
        rng.random(),
    )?;
    let (u, _) = controller.simulate(&model.to_ss()?, &r, &v)?;
    let bounds = (0..m)
        .map(|j| {
            let mut column: Vec<f64> = u.column(j).iter().copied().collect();
            column.sort_by(f64::total_cmp);
            let at = ((1.0 - AT_LIMIT) * (n - 1) as f64).round() as usize;
            nomsens_mpc::Bounds {
                min: f64::NEG_INFINITY,
                max: column[at],
            }
        })
        .collect();
    Controller::constrained(study_loop, bounds)
}

/// Runs one case.
fn run_case(case: &CalibrationCase, prepared: &Prepared) -> Result<CaseOutcome> {
    let study_loop = case.study_loop;
    let n = study_loop.week();
    let (p, _) = study_loop.shape();
    let mut outcome = CaseOutcome {
        case: *case,
        unstable: None,
        cvs: Vec::new(),
        first_channel: None,
        repair: None,
        failure: None,
    };
    let Simulated {
        r,
        u,
        y,
        d,
        zones,
        truth,
    } = match simulate(case, prepared)? {
        Ok(simulated) => simulated,
        Err(spectral_radius) => {
            outcome.unstable = Some(spectral_radius);
            return Ok(outcome);
        }
    };
    let (rc, uc, yc) = (columns(&r), columns(&u), columns(&y));
    // A level is judged on its rate (nomsens-assess's module `integrating`), against the
    // model's rates.
    let s0 = NominalSensitivity::from_ss(prepared.s0.clone())?
        .with_integrating_outputs(&study_loop.integrating_rows())?;

    let (record, nominal_model) = match &d {
        None => {
            let model = NominalModel::from_ss(prepared.model.to_ss()?)?;
            let record = RecordedLoop::multivariable(&refs(&rc), &refs(&uc), &refs(&yc), &model)?;
            (record, model)
        }
        Some(d) => {
            let path = disturbance_model(study_loop, None, Mismatch::None)?;
            let model = NominalModel::from_ss(joint(&prepared.model, &path)?.to_ss()?)?;
            let record = RecordedLoop::multivariable_with_disturbances(
                &refs(&rc),
                &refs(&uc),
                &[d],
                &refs(&yc),
                &model,
            )?;
            (record, model)
        }
    };
    let rates = match study_loop.has_integrating() {
        true => Some(NominalModel::from_tfm(&rate_model(study_loop)?)?),
        false => None,
    };
    let estimated = rates.as_ref().unwrap_or(&nominal_model);
    let y0 = record.nominal_outputs(&s0)?;
    let constrained = case.class == DisturbanceClass::Constrained;
    let evidence_settings = EvidenceSettings {
        seed: case.seed,
        // The proposal's intervals need them, as the replay twin does.
        kept_replicates: TWIN_REPLICATES,
        ..EvidenceSettings::for_model(estimated, n)?
    };
    let diagnosis = DiagnosisSettings::default();
    let result = mismatch_evidence_channels(&record, &refs(&y0), &[n], &s0, &evidence_settings);
    match result {
        Ok(evidence) => {
            let per_cv: Vec<Option<Evidence>> = if let Some(zones) = &zones {
                zone_twin(
                    &prepared.controller,
                    prepared,
                    &evidence,
                    (zones, &u, &y),
                    record.model_outputs(),
                )?
            } else if constrained {
                let controller = prepared.constrained.as_ref().expect("a loop with limits");
                replay_twin(
                    controller,
                    prepared,
                    &evidence,
                    (&r, &u, &y),
                    record.model_outputs(),
                )?
            } else {
                evidence.evidence().to_vec()
            };
            let localisation = localise_mismatch(evidence.model_error(), estimated, p)?;
            let first = localisation.first();
            outcome.first_channel = Some((first.output, first.input));
            // The product proposes changes only where a CV degrades.
            let degrades = per_cv.iter().flatten().any(|e| {
                e.effect(diagnosis.ivar_lower, diagnosis.ivar_upper) == MismatchEffect::Degrades
            });
            outcome.repair = propose_channels(evidence.model_error(), estimated, 0.95)
                .ok()
                .map(|p| if degrades { p } else { p.without_harm() })
                .map(|proposal| RepairOutcome::of(&proposal, case.channel));
            outcome.cvs = per_cv
                .iter()
                .zip(&truth)
                .map(|(e, &truth)| CvOutcome {
                    truth,
                    estimate: e.map(|e| (e.index(), e.lower(), e.upper())),
                    raw: e.map(|e| e.raw_index()),
                    block: e.map(|e| e.block_length()),
                    effect: e.map_or(MismatchEffect::Inconclusive, |e| {
                        e.effect(diagnosis.ivar_lower, diagnosis.ivar_upper)
                    }),
                })
                .collect();
        }
        Err(error) => {
            outcome.failure = Some(error.to_string());
            outcome.cvs = truth
                .iter()
                .map(|&truth| CvOutcome {
                    truth,
                    estimate: None,
                    raw: None,
                    block: None,
                    effect: MismatchEffect::Inconclusive,
                })
                .collect();
        }
    }
    Ok(outcome)
}

/// Runs every case of `settings` (in parallel; the outcomes in the cases' order).
pub fn run_calibration(settings: &CalibrationSettings) -> Result<Vec<CaseOutcome>> {
    let prepared: Vec<(StudyLoop, Prepared)> = settings
        .loops
        .iter()
        .map(|&l| Ok((l, prepare(l)?)))
        .collect::<Result<_>>()?;
    let cases = calibration_cases(settings);
    cases
        .par_iter()
        .map(|case| {
            let (_, prepared) = prepared
                .iter()
                .find(|(l, _)| *l == case.study_loop)
                .expect("every case's loop is prepared");
            run_case(case, prepared)
        })
        .collect()
}

/// The error rates of one class on one loop (rates as fractions; `None` where no CV or
/// case counts towards a rate).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CalibrationRow {
    /// The disturbance class ([`DisturbanceClass::name`]).
    pub class: String,
    /// The loop ([`StudyLoop::name`]), or `"all"` for a class's rows together.
    #[serde(rename = "loop")]
    pub loop_name: String,
    /// The CVs assessed (stable real loops).
    pub cvs: usize,
    /// Intervals that contain the true matched Ivar, of the CVs with an interval.
    pub coverage: Option<f64>,
    /// Perfect-model CVs called `degrades` or `helps`.
    pub false_verdict_rate: Option<f64>,
    /// CVs of true matched Ivar ≥ [`POWER_THRESHOLD`] called `degrades`.
    pub power: Option<f64>,
    /// Confident verdicts on mismatched loops whose direction the truth contradicts.
    pub wrong_direction_rate: Option<f64>,
    /// Mismatched cases (largest true matched Ivar ≥ [`POWER_THRESHOLD`]) whose
    /// mismatched channel is ranked first.
    pub localisation: Option<f64>,
    /// CVs called `inconclusive`, of all.
    pub inconclusive_rate: Option<f64>,
    /// Mismatched cases (largest true matched Ivar ≥ [`POWER_THRESHOLD`]) whose
    /// mismatched channel's proposed terms recover the truth within [`GAIN_TOLERANCE`],
    /// [`DEAD_TIME_TOLERANCE`] and [`TIME_CONSTANT_TOLERANCE`].
    pub repair_recovery: Option<f64>,
    /// Perfect-model cases with a channel proposed for change.
    pub false_proposal_rate: Option<f64>,
    /// Mismatched cases (largest true matched Ivar ≥ [`POWER_THRESHOLD`]) with a channel
    /// other than the mismatched one proposed for change.
    pub other_proposal_rate: Option<f64>,
}

/// A count and its total as a fraction (`None` without a total).
fn rate(count: usize, total: usize) -> Option<f64> {
    (total > 0).then(|| count as f64 / total as f64)
}

/// The rates of `outcomes` (one class and loop, or any group) under `label`.
pub fn summarise<'a>(
    class: String,
    loop_name: String,
    outcomes: impl Iterator<Item = &'a CaseOutcome> + Clone,
) -> CalibrationRow {
    let cvs = || {
        outcomes
            .clone()
            .flat_map(|o| o.cvs.iter().map(move |cv| (o, cv)))
    };
    let perfect = || cvs().filter(|(o, _)| o.case.mismatch == Mismatch::None);
    let mismatched = || cvs().filter(|(o, _)| o.case.mismatch != Mismatch::None);
    let with_interval = cvs().filter(|(_, cv)| cv.estimate.is_some()).count();
    let covered = cvs()
        .filter(|(_, cv)| {
            cv.estimate
                .is_some_and(|(_, lo, hi)| lo <= cv.truth && cv.truth <= hi)
        })
        .count();
    let confident =
        |cv: &CvOutcome| matches!(cv.effect, MismatchEffect::Degrades | MismatchEffect::Helps);
    let false_verdicts = perfect().filter(|(_, cv)| confident(cv)).count();
    let strong = || mismatched().filter(|(_, cv)| cv.truth >= POWER_THRESHOLD);
    let detected = strong()
        .filter(|(_, cv)| cv.effect == MismatchEffect::Degrades)
        .count();
    let confident_mismatched = mismatched().filter(|(_, cv)| confident(cv)).count();
    let wrong = mismatched()
        .filter(|(_, cv)| {
            (cv.effect == MismatchEffect::Degrades && cv.truth < 1.0)
                || (cv.effect == MismatchEffect::Helps && cv.truth > 1.0)
        })
        .count();
    let localisable: Vec<&CaseOutcome> = outcomes
        .clone()
        .filter(|o| {
            o.case.mismatch != Mismatch::None && o.cvs.iter().any(|cv| cv.truth >= POWER_THRESHOLD)
        })
        .collect();
    let named = localisable
        .iter()
        .filter(|o| o.first_channel == Some(o.case.channel))
        .count();
    let inconclusive = cvs()
        .filter(|(_, cv)| cv.effect == MismatchEffect::Inconclusive)
        .count();
    let total = cvs().count();
    let repair = repair::repair_counts(outcomes.clone());
    CalibrationRow {
        class,
        loop_name,
        cvs: total,
        coverage: rate(covered, with_interval),
        false_verdict_rate: rate(false_verdicts, perfect().count()),
        power: rate(detected, strong().count()),
        wrong_direction_rate: rate(wrong, confident_mismatched),
        localisation: rate(named, localisable.len()),
        inconclusive_rate: rate(inconclusive, total),
        repair_recovery: rate(repair.recovered, repair.strong),
        false_proposal_rate: rate(repair.proposed, repair.perfect),
        other_proposal_rate: rate(repair.other_proposed, repair.strong),
    }
}

/// The rows of a study: per class and loop, in the settings' order (a class that does not
/// run on a loop has no row for it).
pub fn calibration_rows(
    settings: &CalibrationSettings,
    outcomes: &[CaseOutcome],
) -> Vec<CalibrationRow> {
    let mut rows = Vec::new();
    for &class in &settings.classes {
        for &study_loop in &settings.loops {
            if !class.runs_on(study_loop) {
                continue;
            }
            let group = outcomes
                .iter()
                .filter(|o| o.case.class == class && o.case.study_loop == study_loop);
            rows.push(summarise(
                class.name(),
                study_loop.name().to_string(),
                group,
            ));
        }
    }
    rows
}

/// The rows of a study per class, every loop together.
pub fn class_rows(settings: &CalibrationSettings, outcomes: &[CaseOutcome]) -> Vec<CalibrationRow> {
    settings
        .classes
        .iter()
        .map(|&class| {
            let group = outcomes.iter().filter(|o| o.case.class == class);
            summarise(class.name(), "all".to_string(), group)
        })
        .collect()
}
