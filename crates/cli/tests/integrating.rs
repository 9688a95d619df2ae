//! An integrating CV (a level) through the command: the model 0.2/(s·(5 s + 1)) (minutes,
//! 1-min samples) under its DMC, a week of a square-wave set-point with an unmeasured
//! inflow (a ramping output disturbance) and measurement noise. The config is an ordinary
//! one; nomsens finds the integrator and judges the level on its rate. A perfect model is
//! not called `degrades` or `helps`; a plant with half the gain is called `degrades`, its
//! interval holding the truth (the same DMC on the model under the same disturbance). The
//! same level held in a zone is judged by its replay twin, whose interval holds the zone
//! violation's truth. A doubly integrating model is refused, naming the key.

mod common;

use common::*;
use nalgebra::DVector;
use nomsens_lti::{ContinuousTf, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{Bounds, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};

const N: usize = 10_080;

fn level(gain: f64) -> DiscreteTf {
    ContinuousTf::new(vec![0.2 * gain], vec![5.0, 1.0, 0.0])
        .unwrap()
        .zoh(1.0)
        .unwrap()
}

const CONFIG: &str = "sample_time = 1.0\n[data]\npath = \"data.csv\"\n\
     [model]\nnum = [0.2]\nden = [5.0, 1.0, 0.0]\n\
     [nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 30\ncontrol_horizon = 4\n\
     cv_weight = 1.0\nmove_suppression = 0.5\nweight_convention = \"linear\"\n";

fn dmc() -> MimoDmc {
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 4,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-6,
            cv_weights: vec![1.0],
            move_suppressions: vec![0.5],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: None,
        },
        &DiscreteTfm::from(level(1.0)),
    )
    .unwrap()
}

/// Half the width of the zone of the zone-controlled level, about its set-point's square
/// wave (the zone moves as a set-point would, which is what identifies the model).
const HALF_WIDTH: f64 = 0.15;

/// (r, u, y) of the loop on the plant of `gain`, and the truth.
fn record(gain: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    record_in(gain, false, 0.0)
}

/// (r, u, y) of the loop on the plant of `gain`, with the level at its set-point or in
/// [`ZONE`], and the truth (the zone violation's variances' ratio in a zone).
fn record_in(gain: f64, zoned: bool, phase: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let controller = dmc();
    // A deterministic inflow (a few slow sinusoids) integrated by the level, and noise.
    let inflow: Vec<f64> = (0..N)
        .map(|k| {
            let t = k as f64;
            0.01 * ((t / 97.0 + phase).sin() + 0.6 * (t / 211.0 + 1.0 + 2.0 * phase).sin())
        })
        .collect();
    let disturbance = DiscreteTfm::from(level(1.0)).to_ss().unwrap();
    let mut x = DVector::zeros(disturbance.n_states());
    let v: Vec<f64> = (0..N)
        .map(|k| {
            let out = (disturbance.c() * &x)[0];
            x = disturbance.a() * &x + disturbance.b() * DVector::from_element(1, inflow[k]);
            out + 0.02 * (((k as f64 + 1e4 * phase) * 12.9898).sin() * 43758.5453).fract()
        })
        .collect();
    let r: Vec<f64> = (0..N)
        .map(|k| if (k / 240) % 2 == 1 { 1.0 } else { 0.0 })
        .collect();
    let run = |plant: &nomsens_lti::DiscreteSs| {
        let mut state = controller.new_state().unwrap();
        let mut x = DVector::zeros(plant.n_states());
        let (mut u, mut y) = (vec![0.0; N], vec![0.0; N]);
        for k in 0..N {
            y[k] = (plant.c() * &x)[0] + v[k];
            let zone = [Bounds {
                min: r[k] - HALF_WIDTH,
                max: r[k] + HALF_WIDTH,
            }];
            u[k] = match zoned {
                true => controller.step_in_zones(&mut state, &[y[k]], &[], &zone),
                false => controller.step(&mut state, &[y[k]], &[r[k]]),
            }
            .unwrap()[0];
            x = plant.a() * &x + plant.b() * DVector::from_element(1, u[k]);
        }
        (u, y)
    };
    let (u, y) = run(&DiscreteTfm::from(level(gain)).to_ss().unwrap());
    let (_, y_nominal) = run(&DiscreteTfm::from(level(1.0)).to_ss().unwrap());
    let error = |y: &[f64]| -> Vec<f64> {
        match zoned {
            true => y
                .iter()
                .zip(&r)
                .map(|(&y, r)| y - y.clamp(r - HALF_WIDTH, r + HALF_WIDTH))
                .collect(),
            false => y.iter().zip(&r).map(|(y, r)| y - r).collect(),
        }
    };
    let truth = population_variance(&error(&y)) / population_variance(&error(&y_nominal));
    (r, u, y, truth)
}

fn assess(name: &str, gain: f64) -> (serde_json::Value, f64) {
    assess_in(name, gain, false, 0.0)
}

fn assess_in(name: &str, gain: f64, zoned: bool, phase: f64) -> (serde_json::Value, f64) {
    let directory = scratch(name);
    let (r, u, y, truth) = record_in(gain, zoned, phase);
    write_loop_csv(&directory, &r, &u, &y);
    let config = match zoned {
        true => {
            // The zone's limits as columns beside the record.
            let mut csv = String::from("r,u,y,low,high\n");
            for k in 0..N {
                csv.push_str(&format!(
                    "{},{},{},{},{}\n",
                    r[k],
                    u[k],
                    y[k],
                    r[k] - HALF_WIDTH,
                    r[k] + HALF_WIDTH
                ));
            }
            std::fs::write(directory.join("data.csv"), csv).unwrap();
            format!("{CONFIG}[zones.\"y\"]\nlow = \"low\"\nhigh = \"high\"\n")
        }
        false => CONFIG.to_string(),
    };
    std::fs::write(directory.join("level.toml"), config).unwrap();
    let run = nomsens_in(&directory, &["assess", "level.toml", "--out", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    (report_json(&directory.join("out")), truth)
}

#[test]
fn a_level_is_judged_on_its_rate() {
    let (json, truth) = assess("level_perfect", 1.0);
    assert!((truth - 1.0).abs() < 1e-12);
    let cv = &json["cvs"][0];
    let effect = cv["effect"].as_str().unwrap();
    assert!(
        effect == "negligible" || effect == "inconclusive",
        "a perfect model: {effect}, {}",
        cv["matched_ivar"]
    );
    let (json, truth) = assess("level_half_gain", 0.5);
    assert!(truth > 1.25, "the mismatch is too small to test: {truth}");
    let cv = &json["cvs"][0];
    assert_eq!(
        cv["effect"].as_str().unwrap(),
        "degrades",
        "{}",
        cv["matched_ivar"]
    );
    let matched = &cv["matched_ivar"];
    let (lower, upper) = (
        matched["lower"].as_f64().unwrap(),
        matched["upper"].as_f64().unwrap(),
    );
    assert!(
        lower <= truth && truth <= upper,
        "truth {truth} outside [{lower}, {upper}]"
    );
}

/// Four records (the inflow's phase and the noise differ) of each model: a perfect
/// model is never called `degrades` or `helps`, half the gain always `degrades`, and the
/// intervals hold their truth on at least six of the eight (the replay twin's coverage,
/// measured by the calibration study's `zone` class, is about 92 %).
#[test]
fn a_level_in_its_zone_is_judged_by_its_replay_twin() {
    let mut covered = 0;
    for phase in [0.0, 1.0, 2.0, 3.0] {
        for (name, gain) in [("level_zone_perfect", 1.0), ("level_zone_half_gain", 0.5)] {
            let (json, truth) = assess_in(name, gain, true, phase);
            let cv = &json["cvs"][0];
            let matched = &cv["matched_ivar"];
            assert_eq!(matched["twin"], "replay", "{}", json["warnings"]);
            assert!(!cv["zone"].is_null());
            let (lower, upper) = (
                matched["lower"].as_f64().unwrap(),
                matched["upper"].as_f64().unwrap(),
            );
            let effect = cv["effect"].as_str().unwrap();
            match gain == 1.0 {
                true => assert!(
                    effect == "negligible" || effect == "inconclusive",
                    "phase {phase}: a perfect model {effect}, [{lower}, {upper}]"
                ),
                false => assert_eq!(effect, "degrades", "phase {phase}: [{lower}, {upper}]"),
            }
            covered += usize::from(lower <= truth && truth <= upper);
        }
    }
    assert!(covered >= 6, "{covered} of 8 intervals hold their truth");
}

#[test]
fn a_double_integrator_is_refused() {
    let directory = scratch("level_double");
    let (r, u, y, _) = record(1.0);
    write_loop_csv(&directory, &r, &u, &y);
    std::fs::write(
        directory.join("level.toml"),
        CONFIG.replace("den = [5.0, 1.0, 0.0]", "den = [5.0, 1.0, 0.0, 0.0]"),
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess", "level.toml", "--out", "out"]);
    assert_user_error(&run, &["model", "integrates 2 times"]);
}
