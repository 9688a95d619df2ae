//! Measured disturbances (DVs) in the model-error estimate: a loop of one CV, one MV and
//! one DV under a DMC with feedforward, the DV's moves in the record, an AR(1) output
//! disturbance and white measurement noise. The truth is exact: the same DMC simulated on
//! the model's plant [G0 G0d] under the same set-points, DV moves and disturbance
//! realisation. A wrong DV channel is found and named; a perfect model is not condemned;
//! a DV that holds still is left out of the estimate.

use nalgebra::DVector;
use nomsens_assess::{
    EvidenceSettings, MismatchEffect, NominalModel, NominalSensitivity, RecordedLoop,
    localise_mismatch, mismatch_evidence_channels,
};
use nomsens_lti::{ContinuousTf, DiscreteSs, DiscreteTfm};
use nomsens_mpc::{MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};

const N: usize = 6000;

fn fopdt(k: f64, tau: f64, dead: f64) -> nomsens_lti::DiscreteTf {
    ContinuousTf::new(vec![k], vec![tau, 1.0])
        .unwrap()
        .with_dead_time(dead)
        .unwrap()
        .zoh(1.0)
        .unwrap()
}

/// The MV channel and the DV channel, with the DV channel's gain scaled by `dv_gain`.
fn channels(dv_gain: f64) -> (DiscreteTfm, DiscreteTfm) {
    (
        DiscreteTfm::new(vec![vec![fopdt(2.0, 10.0, 1.0)]]).unwrap(),
        DiscreteTfm::new(vec![vec![fopdt(1.5 * dv_gain, 15.0, 2.0)]]).unwrap(),
    )
}

fn joint(g: &DiscreteTfm, gd: &DiscreteTfm) -> DiscreteSs {
    DiscreteTfm::new(vec![vec![
        g.element(0, 0).clone(),
        gd.element(0, 0).clone(),
    ]])
    .unwrap()
    .to_ss()
    .unwrap()
}

fn dmc(g0: &DiscreteTfm, g0d: &DiscreteTfm) -> MimoDmc {
    let config = MimoDmcConfig {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-4,
        cv_weights: vec![1.0],
        move_suppressions: vec![1.0],
        weight_convention: WeightConvention::Linear,
        estimator: MimoEstimator::Bias,
        preview: false,
        constraints: None,
    };
    MimoDmc::with_measured_disturbances(config, g0, g0d).unwrap()
}

/// A xorshift generator: uniform in [0, 1).
struct Uniform(u64);

impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.next().max(1e-300), self.next());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// r: steps every 200 samples; d: steps every 150 (or none); v: an AR(1) of correlation
/// 20 samples plus white noise.
fn signals(seed: u64, dv_moves: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = Uniform(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let (mut r, mut d, mut v) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    let (mut level, mut dv, mut slow) = (0.0, 0.0, 0.0);
    let pole = (-1.0f64 / 20.0).exp();
    for k in 0..N {
        if k % 200 == 100 {
            level = 2.0 * rng.next() - 1.0;
        }
        if dv_moves && k % 150 == 40 {
            dv = 2.0 * rng.next() - 1.0;
        }
        slow = pole * slow + 0.03 * rng.normal();
        r[k] = level;
        d[k] = dv;
        v[k] = slow + 0.02 * rng.normal();
    }
    (r, d, v)
}

/// The loop of `controller` on `plant` under r, d and v: (u, y).
fn run(
    controller: &MimoDmc,
    plant: &DiscreteSs,
    r: &[f64],
    d: &[f64],
    v: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let mut x = DVector::zeros(plant.n_states());
    let mut state = controller.new_state().unwrap();
    let (mut u, mut y) = (vec![0.0; N], vec![0.0; N]);
    for k in 0..N {
        y[k] = (plant.c() * &x)[0] + v[k];
        u[k] = controller
            .step_measured(&mut state, &[y[k]], &[d[k]], &[r[k]])
            .unwrap()[0];
        x = plant.a() * &x + plant.b() * DVector::from_vec(vec![u[k], d[k]]);
    }
    (u, y)
}

fn variance(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64
}

struct Assessed {
    truth: f64,
    effect: MismatchEffect,
    lower: f64,
    upper: f64,
    /// The top channel's input (0 the MV, 1 the DV) and the DV channel's impulse sum.
    top_input: usize,
    dv_gain_error: f64,
}

/// The loop on a plant whose DV gain is `dv_gain` times the model's.
fn assess(dv_gain: f64, seed: u64, dv_moves: bool) -> Assessed {
    let (g0, g0d) = channels(1.0);
    let (g, gd) = channels(dv_gain);
    let controller = dmc(&g0, &g0d);
    let (r, d, v) = signals(seed, dv_moves);
    let (u, y) = run(&controller, &joint(&g, &gd), &r, &d, &v);
    let (_, y_nominal) = run(&controller, &joint(&g0, &g0d), &r, &d, &v);
    let error = |y: &[f64]| -> Vec<f64> { y.iter().zip(&r).map(|(y, r)| y - r).collect() };
    let truth = variance(&error(&y)) / variance(&error(&y_nominal));

    let model = NominalModel::from_tfm(
        &DiscreteTfm::new(vec![vec![
            g0.element(0, 0).clone(),
            g0d.element(0, 0).clone(),
        ]])
        .unwrap(),
    )
    .unwrap();
    let s0 = NominalSensitivity::from_ss(
        controller
            .nominal_loop()
            .unwrap()
            .output_sensitivity()
            .clone(),
    )
    .unwrap();
    let record =
        RecordedLoop::multivariable_with_disturbances(&[&r], &[&u], &[&d], &[&y], &model).unwrap();
    assert_eq!(record.n_disturbances(), 1);
    let y0 = record.nominal_outputs(&s0).unwrap();
    let settings = EvidenceSettings::for_model(&model, N).unwrap();
    let evidence = mismatch_evidence_channels(&record, &[&y0[0]], &[N], &s0, &settings).unwrap();
    let estimate = evidence.model_error();
    assert_eq!((estimate.n_inputs(), estimate.n_disturbances()), (2, 1));
    let e = evidence.evidence()[0].unwrap();
    let localisation = localise_mismatch(estimate, &model, 1).unwrap();
    Assessed {
        truth,
        effect: e.effect(0.95, 1.05),
        lower: e.lower(),
        upper: e.upper(),
        top_input: localisation.channels()[0].input,
        dv_gain_error: estimate.impulse(0, 1).iter().sum(),
    }
}

/// The DV channel's gain half the plant's: the feedforward cancels half the DV's effect,
/// the loop does worse than its nominal twin, the verdict says so, the DV channel is
/// named, and its gain error (1.5·(2 − 1) = 1.5, the channel's step) is found.
#[test]
fn a_wrong_dv_channel_is_found_and_named() {
    for seed in 1..=3 {
        let a = assess(2.0, seed, true);
        assert!(a.truth > 1.25, "seed {seed}: truth {}", a.truth);
        assert_eq!(
            a.effect,
            MismatchEffect::Degrades,
            "seed {seed}: [{}, {}]",
            a.lower,
            a.upper
        );
        assert!(
            a.lower <= a.truth && a.truth <= a.upper,
            "seed {seed}: truth {} outside [{}, {}]",
            a.truth,
            a.lower,
            a.upper
        );
        assert_eq!(a.top_input, 1, "seed {seed}");
        assert!(
            (a.dv_gain_error - 1.5).abs() < 0.2,
            "seed {seed}: gain error {}",
            a.dv_gain_error
        );
    }
}

/// A perfect model, the DV moving: no confident verdict against it, and the interval
/// holds the truth (exactly one) on at least two of three seeds (on seeds 100–129 of
/// this loop it held it on 27 of 30, and no verdict was `degrades` or `helps`).
#[test]
fn a_perfect_model_with_a_moving_dv_is_not_condemned() {
    let mut covered = 0;
    for seed in 11..=13 {
        let a = assess(1.0, seed, true);
        assert!(
            !matches!(a.effect, MismatchEffect::Degrades | MismatchEffect::Helps),
            "seed {seed}: {:?} [{}, {}]",
            a.effect,
            a.lower,
            a.upper
        );
        covered += usize::from(a.lower <= a.truth && a.truth <= a.upper);
        assert!(
            a.dv_gain_error.abs() < 0.2,
            "seed {seed}: {}",
            a.dv_gain_error
        );
    }
    assert!(
        covered >= 2,
        "the interval held the truth on {covered} of 3 seeds"
    );
}

/// A DV that never moves carries no information on its channel: it is left out, its
/// channel reported as no error, and the MV's channel is still estimated.
#[test]
fn a_dv_that_holds_still_is_left_out() {
    let a = assess(2.0, 5, false);
    assert_eq!(a.dv_gain_error, 0.0);
    assert_eq!(a.top_input, 0);
    assert!(
        (a.truth - 1.0).abs() < 1e-12,
        "a still DV does no harm: {}",
        a.truth
    );
}

/// A record's DVs must be as long as the record and finite.
#[test]
fn bad_disturbances_are_errors() {
    let (g0, g0d) = channels(1.0);
    let model = NominalModel::from_tfm(
        &DiscreteTfm::new(vec![vec![
            g0.element(0, 0).clone(),
            g0d.element(0, 0).clone(),
        ]])
        .unwrap(),
    )
    .unwrap();
    let x = vec![0.0; 50];
    let short = vec![0.0; 49];
    let mut bad = vec![0.0; 50];
    bad[7] = f64::NAN;
    assert!(matches!(
        RecordedLoop::multivariable_with_disturbances(&[&x], &[&x], &[&short], &[&x], &model),
        Err(nomsens_assess::Error::ChannelLength {
            signal: "disturbances",
            ..
        })
    ));
    assert!(matches!(
        RecordedLoop::multivariable_with_disturbances(&[&x], &[&x], &[&bad], &[&x], &model),
        Err(nomsens_assess::Error::NonFinite { .. })
            | Err(nomsens_assess::Error::NonFiniteChannel { .. })
    ));
    assert!(matches!(
        RecordedLoop::multivariable_with_disturbances(&[&x], &[&x], &[], &[&x], &model),
        Err(nomsens_assess::Error::ChannelCount { .. })
    ));
}
