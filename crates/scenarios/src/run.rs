//! Running a scenario: the loop, the proposed nominal output with computed and with
//! identified S0, the indices, and the Badwe et al. estimate.

use nomsens_assess::{
    Autocorrelation, BadweSettings, Diagnosis, DiagnosisSettings, NominalModel, NominalSensitivity,
    RecordedLoop, SquaredResidual, badwe_nominal_output, complementary_from_set_point_experiment,
    control_error_acf, diagnose, mismatch_evidence, squared_residual, variance_index,
};
use nomsens_ident::ArxOrders;
use nomsens_lti::DiscreteTf;
use nomsens_mpc::{
    ClosedLoopRecord, DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon,
    WeightConvention, simulate_closed_loop,
};
use serde::Serialize;

use crate::paper::{
    CONTROL_HORIZON, CV_WEIGHT, Model, PREDICTION_HORIZON, SAMPLE_TIME, SCENARIOS, Scenario, Tuning,
};
use crate::setpoint::{SetpointSequence, identification_setpoint};
use crate::{Error, Result};

/// Relative settling tolerance that fixes the model horizon N from Model 1's step
/// response (N = 59 samples at 15 s: the response is within 1e-6 of its final value).
pub const SETTLING_TOLERANCE: f64 = 1e-6;

/// How Table 2's numbers become DMC weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Convention {
    /// Textbook DMC: q = 550, λ = move suppression, literally.
    Linear,
    /// MATLAB's MPC Toolbox: q = 550², λ = (move suppression)², literally.
    Squared,
    /// Linear weights with the move suppression of each tuning fitted to Table 4.
    Calibrated(Calibration),
}

/// The effective move suppression of each tuning (linear convention, q = 550).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Calibration {
    /// λ of the slow tuning.
    pub slow: f64,
    /// λ of the fast tuning.
    pub fast: f64,
    /// Root mean square of the four Ivar residuals against Table 4.
    pub rms: f64,
}

impl Calibration {
    /// λ of a tuning.
    pub fn move_suppression(&self, tuning: Tuning) -> f64 {
        match tuning {
            Tuning::Slow => self.slow,
            Tuning::Fast => self.fast,
        }
    }
}

impl Convention {
    /// "linear", "squared" or "calibrated".
    pub fn key(&self) -> &'static str {
        match self {
            Convention::Linear => "linear",
            Convention::Squared => "squared",
            Convention::Calibrated(_) => "calibrated",
        }
    }

    /// The DMC configuration of a tuning under this convention.
    pub fn dmc_config(&self, tuning: Tuning) -> DmcConfig {
        let (move_suppression, weight_convention) = match self {
            Convention::Linear => (tuning.literal_move_suppression(), WeightConvention::Linear),
            Convention::Squared => (tuning.literal_move_suppression(), WeightConvention::Squared),
            Convention::Calibrated(c) => (c.move_suppression(tuning), WeightConvention::Linear),
        };
        dmc_config(move_suppression, weight_convention)
    }
}

/// Table 2's DMC with the given move suppression: bias estimator, no preview, no
/// constraints (the paper's unconstrained MPC).
pub fn dmc_config(move_suppression: f64, weight_convention: WeightConvention) -> DmcConfig {
    DmcConfig {
        prediction_horizon: PREDICTION_HORIZON,
        control_horizon: CONTROL_HORIZON,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: SETTLING_TOLERANCE,
        cv_weight: CV_WEIGHT,
        move_suppression,
        weight_convention,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    }
}

/// What a run needs besides the scenario and the convention.
#[derive(Debug, Clone)]
pub struct Settings {
    /// The set-point sequence.
    pub setpoint: SetpointSequence,
    /// ACF lags 0..=acf_lags.
    pub acf_lags: usize,
    /// The nominal identification experiment.
    pub identification: IdentificationSettings,
    /// The Badwe et al. OE orders (third order by default).
    pub badwe: BadweSettings,
    /// Diagnosis thresholds.
    pub diagnosis: DiagnosisSettings,
}

/// The nominal closed-loop experiment from which T0 is identified (the paper's route).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IdentificationSettings {
    /// Samples of the experiment.
    pub n_samples: usize,
    /// Shortest hold of the random binary set-point.
    pub min_hold: usize,
    /// Seed of the set-point.
    pub seed: u64,
    /// ARX orders of T0 (r → y); nk = 1 as the plant's ZOH delays by one sample.
    pub na: usize,
    /// Numerator coefficients.
    pub nb: usize,
}

impl Settings {
    /// The reproduction's settings: the stored set-point sequence, 40 ACF lags, a
    /// 4000-sample identification experiment with ARX(4, 4, 1), third-order OE for Badwe.
    pub fn paper() -> Self {
        Self {
            setpoint: SetpointSequence::PAPER,
            acf_lags: 40,
            identification: IdentificationSettings {
                n_samples: 4000,
                min_hold: 10,
                seed: 20_101,
                na: 4,
                nb: 4,
            },
            badwe: BadweSettings::default(),
            diagnosis: DiagnosisSettings::default(),
        }
    }
}

/// The outcome of one scenario under one convention.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The scenario.
    pub scenario: Scenario,
    /// The closed-loop spectral radius of the unconstrained law with this plant.
    pub spectral_radius: f64,
    /// The loop's signals and indices; `None` when the loop is unstable.
    pub stable: Option<StableRun>,
}

/// The signals and indices of a stable loop.
#[derive(Debug, Clone)]
pub struct StableRun {
    /// r, u, y, ŷ, Δu.
    pub record: ClosedLoopRecord,
    /// y0 with S0 computed from the controller's linear realisation (exact).
    pub nominal_output: Vec<f64>,
    /// y0 with S0 = 1 − T0, T0 identified by ARX from the nominal experiment.
    pub nominal_output_identified: Vec<f64>,
    /// Ivar (eq. 14) with the computed S0.
    pub ivar: f64,
    /// Ivar with the identified S0.
    pub ivar_identified: f64,
    /// ACF of y − r.
    pub acf_y: Autocorrelation,
    /// ACF of y0 − r.
    pub acf_y0: Autocorrelation,
    /// The Badwe et al. (2010) estimate of y0 (eqs. 15–17), for the mismatch scenarios
    /// (in a base case y − ŷ is identically zero and the ΔG·C fit has nothing to fit).
    pub badwe_nominal_output: Option<Vec<f64>>,
    /// The diagnosis of Section 3.
    pub diagnosis: Diagnosis,
    /// Fit (NRMSE %) of the identified T0 on the experiment.
    pub identified_fit_percent: f64,
}

/// The controller model (Model 1) and the DMC of a tuning under a convention.
pub fn controller(convention: &Convention, tuning: Tuning) -> Result<(DiscreteTf, MimoDmc)> {
    let model = Model::One.discrete()?;
    let dmc = MimoDmc::siso(convention.dmc_config(tuning), &model)?;
    Ok((model, dmc))
}

/// Runs one scenario: pure and deterministic.
pub fn run(
    scenario: &Scenario,
    convention: &Convention,
    settings: &Settings,
) -> Result<ScenarioRun> {
    let (model, dmc) = controller(convention, scenario.tuning)?;
    let plant = scenario.plant.discrete()?;
    let spectral_radius = dmc.loop_spectral_radius(&plant.to_ss()?)?;
    if spectral_radius >= 1.0 {
        return Ok(ScenarioRun {
            scenario: *scenario,
            spectral_radius,
            stable: None,
        });
    }
    let r = settings.setpoint.signal();
    let record = simulate_closed_loop(&dmc, &plant, &ExternalSignals::setpoint_only(&r))?;
    let nominal_model = NominalModel::from_tf(&model)?;
    let data = RecordedLoop::with_model(
        &record.setpoint,
        &record.input,
        &record.output,
        &nominal_model,
    )?;

    let nominal_loop = dmc.nominal_loop()?;
    let sensitivity = NominalSensitivity::from_ss(nominal_loop.output_sensitivity().clone())?;
    let nominal_output = data.nominal_output(&sensitivity)?;
    let ivar = variance_index(&r, &record.output, &nominal_output)?;

    let (identified, identified_fit_percent) =
        identified_sensitivity(&dmc, &model, &settings.identification)?;
    let nominal_output_identified = data.nominal_output(&identified)?;
    let ivar_identified = variance_index(&r, &record.output, &nominal_output_identified)?;

    let acf_y = control_error_acf(&r, &record.output, settings.acf_lags)?;
    let acf_y0 = control_error_acf(&r, &nominal_output, settings.acf_lags)?;
    let badwe = if scenario.is_base() {
        None
    } else {
        Some(
            badwe_nominal_output(&data, SAMPLE_TIME, &settings.badwe)?
                .nominal_output()
                .to_vec(),
        )
    };
    // The paper's scenarios are noise-free: the matched Ivar equals eq. 14's up to the
    // model error's truncation, and the verdict rests on it as everywhere.
    let evidence = match mismatch_evidence(
        &data,
        &nominal_output,
        &[r.len()],
        &sensitivity,
        &settings.diagnosis.evidence,
    ) {
        Ok(evidence) => Some(evidence),
        Err(
            nomsens_assess::Error::ConstantSetPoint { .. }
            | nomsens_assess::Error::TooFewSamples { .. },
        ) => None,
        Err(e) => return Err(e.into()),
    };
    let diagnosis = diagnose(
        &r,
        &record.output,
        &nominal_output,
        evidence,
        &settings.diagnosis,
    )?;
    Ok(ScenarioRun {
        scenario: *scenario,
        spectral_radius,
        stable: Some(StableRun {
            record,
            nominal_output,
            nominal_output_identified,
            ivar,
            ivar_identified,
            acf_y,
            acf_y0,
            badwe_nominal_output: badwe,
            diagnosis,
            identified_fit_percent,
        }),
    })
}

/// S0 = 1 − T0 with T0 identified by ARX from a nominal closed-loop simulation driven by a
/// random binary set-point, as the paper recommends; and the fit % of that T0.
pub fn identified_sensitivity(
    dmc: &MimoDmc,
    model: &DiscreteTf,
    settings: &IdentificationSettings,
) -> Result<(NominalSensitivity, f64)> {
    let r = identification_setpoint(settings.n_samples, settings.min_hold, settings.seed);
    let nominal = simulate_closed_loop(dmc, model, &ExternalSignals::setpoint_only(&r))?;
    let orders = ArxOrders {
        na: settings.na,
        nb: settings.nb,
        nk: 1,
    };
    let identified =
        complementary_from_set_point_experiment(&r, &nominal.output, SAMPLE_TIME, orders)?;
    let fit = identified.fit().diagnostics().fit_percent;
    Ok((identified.into_sensitivity(), fit))
}

/// Ivar alone, with the computed S0; `None` when the loop is unstable. The calibration's
/// objective, so it skips identification and Badwe et al.
pub fn ivar_only(
    scenario: &Scenario,
    move_suppression: f64,
    setpoint: &[f64],
) -> Result<Option<f64>> {
    let model = Model::One.discrete()?;
    let dmc = MimoDmc::siso(
        dmc_config(move_suppression, WeightConvention::Linear),
        &model,
    )?;
    let plant = scenario.plant.discrete()?;
    if dmc.loop_spectral_radius(&plant.to_ss()?)? >= 1.0 {
        return Ok(None);
    }
    let record = simulate_closed_loop(&dmc, &plant, &ExternalSignals::setpoint_only(setpoint))?;
    let nominal_model = NominalModel::from_tf(&model)?;
    let data = RecordedLoop::with_model(
        &record.setpoint,
        &record.input,
        &record.output,
        &nominal_model,
    )?;
    let sensitivity =
        NominalSensitivity::from_ss(dmc.nominal_loop()?.output_sensitivity().clone())?;
    let y0 = data.nominal_output(&sensitivity)?;
    Ok(Some(variance_index(setpoint, &record.output, &y0)?))
}

/// The whole grid of Table 3 under one convention, with SQR against the base cases.
#[derive(Debug, Clone)]
pub struct GridRun {
    /// The convention.
    pub convention: Convention,
    /// The six runs, in Table 3's order.
    pub runs: Vec<ScenarioRun>,
    /// SQR of the proposed y0 and of Badwe's against the base case's output, for each
    /// stable mismatch scenario: (id, proposed, Badwe).
    pub sqr: Vec<(&'static str, SquaredResidual, SquaredResidual)>,
}

impl GridRun {
    /// The run of a scenario id.
    pub fn get(&self, id: &str) -> Option<&ScenarioRun> {
        self.runs.iter().find(|r| r.scenario.id == id)
    }
}

/// Runs all six scenarios under `convention`.
pub fn run_grid(convention: &Convention, settings: &Settings) -> Result<GridRun> {
    let runs = SCENARIOS
        .iter()
        .map(|s| run(s, convention, settings))
        .collect::<Result<Vec<_>>>()?;
    let mut sqr = Vec::new();
    for run in &runs {
        let scenario = run.scenario;
        if scenario.is_base() {
            continue;
        }
        let base = runs
            .iter()
            .find(|r| r.scenario == scenario.base())
            .expect("the grid holds both base cases");
        let Some(base_run) = &base.stable else {
            return Err(Error::UnstableBase {
                id: base.scenario.id,
                spectral_radius: base.spectral_radius,
                convention: convention.key(),
            });
        };
        if let Some(stable) = &run.stable {
            let base_output = &base_run.record.output;
            let badwe = stable
                .badwe_nominal_output
                .as_ref()
                .expect("mismatch scenarios carry the Badwe estimate");
            sqr.push((
                scenario.id,
                squared_residual(&stable.nominal_output, base_output)?,
                squared_residual(badwe, base_output)?,
            ));
        }
    }
    Ok(GridRun {
        convention: *convention,
        runs,
        sqr,
    })
}
