//! Integrating CVs: the matched Ivar of a level. A level 0.03·z⁻¹/((1 − 0.7 z⁻¹)(1 − z⁻¹))
//! under a DMC (plain bias) follows a square-wave set-point for a week of 1-min samples,
//! disturbed by an unmeasured inflow (first-order autoregressive, integrated by the level:
//! an output disturbance that ramps) and white measurement noise. The truth is exact: the
//! same DMC on the model's plant under the same output disturbance. The estimate works on the level's rate
//! (`NominalSensitivity::with_integrating_outputs`): for a perfect model its interval holds
//! one and the truth, for a plant with 60 % more gain it holds the truth and lies above
//! one; the rate form's S0 agrees with S0 on every signal ((1 − z⁻¹)⁻¹ then S0′ is S0).
//! Without the rate form, a gain error is misjudged.

use nalgebra::{DMatrix, DVector};
use nomsens_assess::{
    EvidenceSettings, NominalModel, NominalSensitivity, RecordedLoop, mismatch_evidence_channels,
};
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const N: usize = 10_080;

fn level(gain: f64) -> DiscreteTf {
    DiscreteTf::new(vec![0.0, 0.03 * gain], vec![1.0, -1.7, 0.7], 1.0).unwrap()
}

fn dmc(model: &DiscreteTf) -> MimoDmc {
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 4,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-6,
            cv_weights: vec![1.0],
            move_suppressions: vec![0.05],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: None,
        },
        &DiscreteTfm::from(model.clone()),
    )
    .unwrap()
}

/// The loop of `dmc` on `plant` under the output disturbance `v` (measured with the
/// output): (u, y).
fn run(dmc: &MimoDmc, plant: &DiscreteSs, r: &[f64], v: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut state = dmc.new_state().unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let (mut u, mut y) = (vec![0.0; N], vec![0.0; N]);
    for k in 0..N {
        y[k] = (plant.c() * &x)[0] + v[k];
        u[k] = dmc.step(&mut state, &[y[k]], &[r[k]]).unwrap()[0];
        x = plant.a() * &x + plant.b() * DVector::from_element(1, u[k]);
    }
    (u, y)
}

fn variance(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64
}

/// One case: (the truth, the estimate and its interval), with and without the rate form.
fn case(gain: f64, seed: u64, rate_form: bool) -> (f64, f64, f64, f64) {
    let model = level(1.0);
    let controller = dmc(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a: f64 = (-1.0 / 60.0f64).exp();
    let shock = Normal::new(0.0, 0.1 * (1.0 - a * a).sqrt()).unwrap();
    let mut inflow = vec![0.0; N];
    for k in 1..N {
        inflow[k] = a * inflow[k - 1] + shock.sample(&mut rng);
    }
    let white = Normal::new(0.0, 0.03).unwrap();
    // The inflow's effect on the level, the same in the loop and in its nominal twin: an
    // output disturbance that ramps while the inflow lasts.
    let level_of_inflow = NominalModel::from_tf(&model)
        .unwrap()
        .simulate(&inflow)
        .unwrap();
    let v: Vec<f64> = level_of_inflow
        .iter()
        .map(|d| d + white.sample(&mut rng))
        .collect();
    let r: Vec<f64> = (0..N)
        .map(|k| if (k / 240) % 2 == 1 { 1.0 } else { 0.0 })
        .collect();
    let plant = DiscreteTfm::from(level(gain)).to_ss().unwrap();
    let nominal_plant = DiscreteTfm::from(model.clone()).to_ss().unwrap();
    let (u, y) = run(&controller, &plant, &r, &v);
    let (_, y_nominal) = run(&controller, &nominal_plant, &r, &v);
    let error = |y: &[f64]| -> Vec<f64> { y.iter().zip(&r).map(|(y, r)| y - r).collect() };
    let truth = variance(&error(&y)) / variance(&error(&y_nominal));
    let g0 = NominalModel::from_tf(&model).unwrap();
    let y_hat = g0.simulate(&u).unwrap();
    let s0 = controller
        .nominal_loop()
        .unwrap()
        .output_sensitivity()
        .clone();
    let mut sensitivity = NominalSensitivity::from_ss(s0).unwrap();
    if rate_form {
        sensitivity = sensitivity.with_integrating_outputs(&[true]).unwrap();
    }
    let record = RecordedLoop::new(&r, &u, &y, &y_hat).unwrap();
    let y0 = record.nominal_output(&sensitivity).unwrap();
    // The model's memory is the rate's: the level's own never ends.
    let rate =
        NominalModel::from_tf(&DiscreteTf::new(vec![0.0, 0.03], vec![1.0, -0.7], 1.0).unwrap())
            .unwrap();
    let settings = EvidenceSettings::for_model(&rate, N).unwrap();
    let evidence =
        mismatch_evidence_channels(&record, &[&y0], &[N], &sensitivity, &settings).unwrap();
    let e = evidence.evidence()[0].as_ref().unwrap();
    (truth, e.index(), e.lower(), e.upper())
}

#[test]
fn the_matched_ivar_of_a_level_covers_its_truth() {
    let mut covered = 0;
    let mut cases = 0;
    for (gain, seeds) in [(1.0, 0..5u64), (0.5, 10..15u64), (1.6, 20..25u64)] {
        for seed in seeds {
            let (truth, index, lower, upper) = case(gain, seed, true);
            cases += 1;
            covered += usize::from(lower <= truth && truth <= upper);
            if gain == 1.0 {
                assert!(
                    (index - 1.0).abs() < 0.02,
                    "a perfect model judged: {index} [{lower}, {upper}]"
                );
            } else {
                assert!(
                    (truth - 1.0).abs() > 0.2,
                    "the mismatch is too small to test: {truth}"
                );
                assert!(
                    (lower - 1.0) * (upper - 1.0) > 0.0 && (index - 1.0) * (truth - 1.0) > 0.0,
                    "a gain error missed: truth {truth}, {index} [{lower}, {upper}]"
                );
            }
        }
    }
    assert!(
        covered + 1 >= cases,
        "{covered} of {cases} intervals hold their truth"
    );
}

/// S0′ = S0·(1 − z⁻¹)⁻¹ on a signal's rate is S0 on the signal: the estimate's filter of an
/// integrating CV's column applied to x′ = (1 − z⁻¹)·x from rest gives S0·x (to 1e-9 of
/// its size), so the rate form changes what is estimated, not the nominal loop.
#[test]
fn the_rate_form_is_s0_on_the_rate() {
    let controller = dmc(&level(1.0));
    let s0 = controller
        .nominal_loop()
        .unwrap()
        .output_sensitivity()
        .clone();
    let plain = NominalSensitivity::from_ss(s0.clone()).unwrap();
    let rate = NominalSensitivity::from_ss(s0)
        .unwrap()
        .with_integrating_outputs(&[true])
        .unwrap();
    assert_eq!(rate.integrating_outputs(), vec![true]);
    let x: Vec<f64> = (0..2000)
        .map(|k| (k as f64 * 0.05).sin() + 0.3 * (k as f64 * 0.011).cos() + 1.0)
        .collect();
    let dx: Vec<f64> = (0..x.len())
        .map(|k| x[k] - if k > 0 { x[k - 1] } else { 0.0 })
        .collect();
    let want = plain.filter_channels(&[&x]).unwrap().remove(0);
    let got = rate.filter_rates(&[&dx]).unwrap().remove(0);
    let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    for (k, (a, b)) in got.iter().zip(&want).enumerate() {
        assert!((a - b).abs() <= 1e-9 * scale, "sample {k}: {a} against {b}");
    }
    // A loop without integral action at the CV is refused.
    let no_zero = DiscreteSs::new(
        DMatrix::from_element(1, 1, 0.5),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, 0.1),
        DMatrix::from_element(1, 1, 1.0),
        nomsens_lti::Discrete::new(1.0).unwrap(),
    )
    .unwrap();
    assert!(matches!(
        NominalSensitivity::from_ss(no_zero)
            .unwrap()
            .with_integrating_outputs(&[true]),
        Err(nomsens_assess::Error::NoIntegralAction { channel: 0, .. })
    ));
}

/// Why the rate form: on the level's own equation the FIR-and-tail form cannot hold an
/// integrating model error, and a plant with half the gain (truth about 1.8) is judged
/// near 1.27, its interval far from the truth; the rate form's holds it.
#[test]
fn without_the_rate_form_a_gain_error_is_misjudged() {
    let (truth, _, lower, upper) = case(0.5, 10, false);
    assert!(upper < truth - 0.2, "truth {truth}: [{lower}, {upper}]");
    let (truth, _, lower, upper) = case(0.5, 10, true);
    assert!(
        lower <= truth && truth <= upper,
        "truth {truth}: [{lower}, {upper}]"
    );
}
