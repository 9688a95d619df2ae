//! The matched Ivar against noise: a perfect model under measurement noise and a
//! coloured output disturbance is never called degrading, over 20 seeds; a plant with two
//! samples more dead time, under the same noise, is called degrading in at least 19 of 20.
//! And the identities: without noise and mismatch the index is 1 to rounding; the interval
//! is reproducible from its seed and covers 1 for the perfect model on at least 17 of 20.

use nomsens_assess::{
    Evidence, EvidenceSettings, NominalModel, NominalSensitivity, RecordedLoop, mismatch_evidence,
};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const TS: f64 = 15.0;
const N: usize = 3000;

fn first_order(gain: f64, tau: f64, dead_time: f64) -> DiscreteTf {
    ContinuousTf::new(vec![gain], vec![tau, 1.0])
        .and_then(|g| g.with_dead_time(dead_time))
        .and_then(|g| g.zoh(TS))
        .unwrap()
}

fn dmc(model: &DiscreteTf) -> MimoDmc {
    let tuning = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-9,
        cv_weight: 1.0,
        move_suppression: 0.05,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    };
    MimoDmc::siso(tuning, model).unwrap()
}

fn set_point() -> Vec<f64> {
    (0..N)
        .map(|k| [0.0, 1.0, -0.5, 1.5, 0.5][(k / 150) % 5])
        .collect()
}

/// White measurement noise (σ = 0.05) and a coloured output disturbance (white σ = 0.01
/// through 1/(1 − 0.97 z⁻¹), stationary σ ≈ 0.04), from `seed`.
fn noise(seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let white = Normal::new(0.0, 1.0).unwrap();
    let measurement: Vec<f64> = (0..N).map(|_| 0.05 * white.sample(&mut rng)).collect();
    let mut level = 0.0;
    let disturbance: Vec<f64> = (0..N)
        .map(|_| {
            level = 0.97 * level + 0.01 * white.sample(&mut rng);
            level
        })
        .collect();
    (measurement, disturbance)
}

/// The record of `plant` under the DMC of `model`, with noise from `seed`.
fn record(
    model: &DiscreteTf,
    plant: &DiscreteTf,
    seed: Option<u64>,
) -> (Vec<f64>, nomsens_mpc::ClosedLoopRecord) {
    let controller = dmc(model);
    let r = set_point();
    let (measurement, disturbance) = seed.map(noise).unwrap_or_default();
    let signals = ExternalSignals {
        setpoint: &r,
        output_disturbance: seed.map(|_| disturbance.as_slice()),
        measurement_noise: seed.map(|_| measurement.as_slice()),
    };
    (
        r.clone(),
        simulate_closed_loop(&controller, plant, &signals).unwrap(),
    )
}

/// The evidence of a record, with its S0 and ŷ.
fn evidence_of(
    model: &DiscreteTf,
    r: &[f64],
    run: &nomsens_mpc::ClosedLoopRecord,
    settings: &EvidenceSettings,
) -> (f64, nomsens_assess::Result<Evidence>) {
    let controller = dmc(model);
    let nominal = controller.nominal_loop().unwrap();
    let s0 = NominalSensitivity::from_ss(nominal.output_sensitivity().clone()).unwrap();
    let g0 = NominalModel::from_tf(model).unwrap();
    let data = RecordedLoop::with_model(r, &run.input, &run.output, &g0).unwrap();
    let y0 = data.nominal_output(&s0).unwrap();
    let ivar = nomsens_assess::variance_index(r, &run.output, &y0).unwrap();
    let evidence = mismatch_evidence(&data, &y0, &[r.len()], &s0, settings);
    (ivar, evidence)
}

/// (Ivar of eq. 14, [lower, matched Ivar, upper]) for `plant` under the DMC of `model`.
fn assess(model: &DiscreteTf, plant: &DiscreteTf, seed: Option<u64>) -> (f64, [f64; 3]) {
    let (r, run) = record(model, plant, seed);
    let (ivar, e) = evidence_of(model, &r, &run, &EvidenceSettings::default());
    let e = e.unwrap();
    (ivar, [e.lower(), e.index(), e.upper()])
}

#[test]
fn noise_alone_is_never_called_degrading() {
    let model = first_order(3.04, 63.1, 15.0);
    let mut called = Vec::new();
    let mut covered = 0;
    for seed in 0..20 {
        let (ivar, [lower, index, upper]) = assess(&model, &model, Some(seed));
        covered += usize::from(lower <= 1.0 && 1.0 <= upper);
        assert!(lower <= index && index <= upper);
        // Eq. 14 itself calls every one of these degrading (about 1.2).
        assert!(ivar > 1.1, "seed {seed}: Ivar {ivar}");
        called.push((lower > 1.05).then(|| format!("seed {seed}: {index} [{lower}, {upper}]")));
    }
    let wrong: Vec<_> = called.into_iter().flatten().collect();
    assert!(wrong.is_empty(), "called degrading: {wrong:?}");
    // A 95 % interval should contain the truth, 1, on about 19 of 20 seeds.
    assert!(
        covered >= 17,
        "the interval contains 1 on {covered} of 20 seeds"
    );
}

#[test]
fn two_samples_of_dead_time_error_are_called_degrading() {
    let model = first_order(3.04, 63.1, 15.0);
    let plant = first_order(3.04, 63.1, 45.0);
    let mut called = 0;
    for seed in 0..20 {
        let (ivar, [lower, index, upper]) = assess(&model, &plant, Some(seed));
        assert!(lower <= index && index <= upper && ivar > 1.05);
        called += usize::from(lower > 1.05);
    }
    assert!(called >= 19, "degrading in {called} of 20 seeds");
}

#[test]
fn without_noise_or_mismatch_the_index_is_one() {
    let model = first_order(3.04, 63.1, 15.0);
    let (_, [lower, index, upper]) = assess(&model, &model, None);
    // y = y0 to rounding, so d is rounding noise: 1e-9 is far above it.
    for v in [lower, index, upper] {
        assert!((v - 1.0).abs() <= 1e-9, "{lower} {index} {upper}");
    }
}

#[test]
fn the_interval_is_reproducible_from_its_seed_and_moves_with_it() {
    let model = first_order(3.04, 63.1, 15.0);
    let (r, run) = record(&model, &model, Some(3));
    let settings = EvidenceSettings::default();
    let a = evidence_of(&model, &r, &run, &settings).1.unwrap();
    let b = evidence_of(&model, &r, &run, &settings).1.unwrap();
    assert_eq!(a, b);
    let other = EvidenceSettings {
        seed: 7,
        ..settings
    };
    let c = evidence_of(&model, &r, &run, &other).1.unwrap();
    assert_ne!(a.lower(), c.lower());
    assert_eq!(a.raw_index(), c.raw_index());
    assert_eq!(a.replicates(), settings.replicates);
    assert_eq!(a.model_error_length(), 30);
}

#[test]
fn bad_input_is_an_error() {
    let model = first_order(3.04, 63.1, 15.0);
    let (r, run) = record(&model, &model, Some(1));
    let s0 = NominalSensitivity::from_coefficients(vec![1.0, -0.5], vec![1.0, -0.2], TS).unwrap();
    let settings = EvidenceSettings::default();
    let (u, y) = (&run.input, &run.output);
    let data = RecordedLoop::new(&r, u, y, y).unwrap();
    assert!(matches!(
        mismatch_evidence(&data, &y[..N - 1], &[N], &s0, &settings),
        Err(nomsens_assess::Error::LengthMismatch { .. })
    ));
    let mut nan = y.clone();
    nan[5] = f64::NAN;
    assert!(matches!(
        mismatch_evidence(&data, &nan, &[N], &s0, &settings),
        Err(nomsens_assess::Error::NonFinite { .. })
    ));
    let flat = vec![1.0; N];
    let flat_data = RecordedLoop::new(&flat, u, y, y).unwrap();
    assert!(matches!(
        mismatch_evidence(&flat_data, y, &[N], &s0, &settings),
        Err(nomsens_assess::Error::ConstantSetPoint { .. })
    ));
    let few = EvidenceSettings {
        replicates: 10,
        ..settings
    };
    assert!(matches!(
        mismatch_evidence(&data, y, &[N], &s0, &few),
        Err(nomsens_assess::Error::InvalidSetting { .. })
    ));
    // 40 samples across a set-point step: fewer than 10 per instrument.
    let short = RecordedLoop::new(&r[130..170], &u[130..170], &y[130..170], &y[130..170]).unwrap();
    assert!(matches!(
        mismatch_evidence(&short, &y[130..170], &[40], &s0, &settings),
        Err(nomsens_assess::Error::TooFewSamples { .. })
    ));
}

#[test]
fn segments_keep_their_lags_to_themselves() {
    let model = first_order(3.04, 63.1, 15.0);
    let plant = first_order(3.04, 63.1, 45.0);
    let (r, run) = record(&model, &plant, Some(4));
    let controller = dmc(&model);
    let nominal = controller.nominal_loop().unwrap();
    let s0 = NominalSensitivity::from_ss(nominal.output_sensitivity().clone()).unwrap();
    let g0 = NominalModel::from_tf(&model).unwrap();
    // Two segments, each filtered from its own start.
    let cut = N / 2;
    let mut model_output = Vec::new();
    let mut y0 = Vec::new();
    for range in [0..cut, cut..N] {
        let data = RecordedLoop::with_model(
            &r[range.clone()],
            &run.input[range.clone()],
            &run.output[range],
            &g0,
        )
        .unwrap();
        y0.extend(data.nominal_output(&s0).unwrap());
        model_output.extend_from_slice(data.model_output());
    }
    let settings = EvidenceSettings::default();
    let pooled = RecordedLoop::new(&r, &run.input, &run.output, &model_output).unwrap();
    let split = mismatch_evidence(&pooled, &y0, &[cut, N - cut], &s0, &settings).unwrap();
    assert!(split.lower() > 1.05, "{split:?}");
    let whole = evidence_of(&model, &r, &run, &settings).1.unwrap();
    assert!(
        (split.raw_index() - whole.raw_index()).abs() < 0.1 * whole.raw_index(),
        "{split:?} vs {whole:?}"
    );
    // Lengths that do not add up are an error.
    assert!(matches!(
        mismatch_evidence(&pooled, &y0, &[cut], &s0, &settings),
        Err(nomsens_assess::Error::LengthMismatch { .. })
    ));
}
