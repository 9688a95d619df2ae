//! Verdicts on records the way plants keep them: engineering units (an input near 30 %, an
//! output near 60), measurement noise and a coloured disturbance. The generator is this
//! file: a DMC (the config's tuning) on a plant, simulated in deviation variables by
//! `nomsens-mpc`, the operating point added, written as CSV.
//!
//! - a perfect model with its offsets given: Ivar = 1 to 1e-9;
//! - without offsets, from a settled start: the operating point is estimated and stated,
//!   and Ivar = 1 to 1e-9; from a moving start: a warning and no verdict;
//! - a perfect model under noise, 20 seeds: never `degrades` (eq. 14 alone would say so);
//! - two samples of dead-time error under the same noise: `degrades` in at least 19 of 20.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const TS: f64 = 15.0;
const N: usize = 2400;
const U0: f64 = 30.0;
const Y0: f64 = 60.0;

fn plant(dead_time: f64) -> DiscreteTf {
    ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .and_then(|g| g.with_dead_time(dead_time))
        .and_then(|g| g.zoh(TS))
        .unwrap()
}

const DMC_TABLE: &str = "[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 32\n\
    control_horizon = 8\ncv_weight = 1.0\nmove_suppression = 0.05\nweight_convention = \"linear\"\n\
    settling_tolerance = 1e-9\n";

fn controller() -> MimoDmc {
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
    MimoDmc::siso(tuning, &plant(15.0)).unwrap()
}

/// The set-point in deviation variables: at rest for `rest` samples, then steps.
fn set_point(rest: usize) -> Vec<f64> {
    (0..N)
        .map(|k| {
            if k < rest {
                0.0
            } else {
                [2.0, -1.0, 3.0, 1.0, 0.0][((k - rest) / 150) % 5]
            }
        })
        .collect()
}

/// Writes the loop of `plant` under the config's DMC into `directory`/data.csv, in
/// engineering units (u + 30, y + 60, r + 60); with noise from `seed` (white σ = 0.1 on
/// the measurement and a disturbance of white σ = 0.02 through 1/(1 − 0.97 z⁻¹)).
fn write_record(directory: &Path, plant: &DiscreteTf, rest: usize, seed: Option<u64>) {
    let r = set_point(rest);
    let (mut measurement, mut disturbance) = (vec![0.0; N], vec![0.0; N]);
    if let Some(seed) = seed {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let white = Normal::new(0.0, 1.0).unwrap();
        let mut level = 0.0;
        for k in 0..N {
            measurement[k] = 0.1 * white.sample(&mut rng);
            level = 0.97 * level + 0.02 * white.sample(&mut rng);
            disturbance[k] = level;
        }
    }
    let signals = ExternalSignals {
        setpoint: &r,
        output_disturbance: Some(&disturbance),
        measurement_noise: Some(&measurement),
    };
    let run = simulate_closed_loop(&controller(), plant, &signals).unwrap();
    let mut csv = String::from("time,FIC101.SP,FIC101.OP,FIC101.PV\n");
    for k in 0..N {
        csv.push_str(&format!(
            "{},{:e},{:e},{:e}\n",
            TS * k as f64,
            r[k] + Y0,
            run.input[k] + U0,
            run.output[k] + Y0
        ));
    }
    std::fs::write(directory.join("data.csv"), csv).unwrap();
}

fn write_config(directory: &Path, offsets: bool) {
    let offsets = if offsets {
        format!("u_offset = {U0}\ny_offset = {Y0}\n")
    } else {
        String::new()
    };
    std::fs::write(
        directory.join("loop.toml"),
        format!(
            "sample_time = {TS}\n[data]\npath = \"data.csv\"\ntime = \"time\"\nr = \"FIC101.SP\"\n\
             u = \"FIC101.OP\"\ny = \"FIC101.PV\"\n[model]\nnum = [3.04]\nden = [63.1, 1.0]\n\
             dead_time = 15.0\n{offsets}{DMC_TABLE}"
        ),
    )
    .unwrap();
}

/// Runs `nomsens assess` and returns report.json.
#[track_caller]
fn report(directory: &Path) -> serde_json::Value {
    let run = nomsens_in(directory, &["assess", "loop.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let text = std::fs::read_to_string(directory.join("out/report.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn loop_dir(
    name: &str,
    plant: &DiscreteTf,
    rest: usize,
    seed: Option<u64>,
    offsets: bool,
) -> PathBuf {
    let directory = scratch(name);
    write_record(&directory, plant, rest, seed);
    write_config(&directory, offsets);
    directory
}

#[test]
fn a_perfect_model_with_its_offsets_gives_ivar_one() {
    let directory = loop_dir("historian_offsets", &plant(15.0), 0, None, true);
    let json = report(&directory);
    let ivar = json["cvs"][0]["ivar"].as_f64().unwrap();
    assert!((ivar - 1.0).abs() <= 1e-9, "Ivar = {ivar}");
    assert_eq!(json["data_quality"]["operating_point"], "given");
    assert_eq!(json["data_quality"]["starts_at_rest"], true);
    assert_eq!(json["verdict"]["effect"], "negligible");
    assert_eq!(
        json["warnings"].as_array().unwrap().len(),
        0,
        "{}",
        json["warnings"]
    );
}

#[test]
fn without_offsets_a_settled_start_gives_the_operating_point() {
    let directory = loop_dir("historian_settled", &plant(15.0), 100, None, false);
    let json = report(&directory);
    let ivar = json["cvs"][0]["ivar"].as_f64().unwrap();
    assert!((ivar - 1.0).abs() <= 1e-9, "Ivar = {ivar}");
    let quality = &json["data_quality"];
    assert_eq!(quality["operating_point"], "estimated");
    assert!((quality["u_offset"][0].as_f64().unwrap() - U0).abs() <= 1e-9);
    assert!((quality["y_offset"][0].as_f64().unwrap() - Y0).abs() <= 1e-9);
    let warnings = json["warnings"].to_string();
    assert!(warnings.contains("u_offset"), "{warnings}");
    assert!(!warnings.contains("controller"), "{warnings}");
    assert_eq!(json["verdict"]["effect"], "negligible");
}

#[test]
fn without_offsets_a_moving_start_gets_no_verdict() {
    // The first step at sample 0, in engineering units: the record starts in a transient
    // away from zero.
    let directory = loop_dir("historian_moving", &plant(15.0), 0, None, false);
    let json = report(&directory);
    assert_eq!(json["verdict"]["effect"], "inconclusive");
    assert_eq!(json["data_quality"]["starts_at_rest"], false);
    let warnings = json["warnings"].to_string();
    assert!(warnings.contains("does not start at rest"), "{warnings}");
    let md = std::fs::read_to_string(directory.join("out/report.md")).unwrap();
    assert!(md.contains("**Warning:**"), "{md}");
    assert!(md.find("## Data quality").unwrap() < md.find("## Verdict").unwrap());
}

#[test]
fn noise_alone_is_never_called_degrading() {
    let mut eq14_degrades = 0;
    for seed in 0..20 {
        let directory = loop_dir(
            &format!("historian_noise_{seed}"),
            &plant(15.0),
            0,
            Some(seed),
            true,
        );
        let json = report(&directory);
        let effect = json["verdict"]["effect"].as_str().unwrap().to_string();
        assert_ne!(
            effect, "degrades",
            "seed {seed}: {}",
            json["cvs"][0]["matched_ivar"]
        );
        eq14_degrades += usize::from(json["cvs"][0]["ivar"].as_f64().unwrap() > 1.05);
    }
    // The noise is large enough that eq. 14 alone would have called most of them degrading.
    assert!(
        eq14_degrades >= 15,
        "eq. 14 above 1.05 in {eq14_degrades} of 20"
    );
}

#[test]
fn two_samples_of_dead_time_error_are_called_degrading() {
    let mut degrades = 0;
    for seed in 0..20 {
        let directory = loop_dir(
            &format!("historian_dead_time_{seed}"),
            &plant(45.0),
            0,
            Some(seed),
            true,
        );
        let json = report(&directory);
        degrades += usize::from(json["verdict"]["effect"] == "degrades");
    }
    assert!(degrades >= 19, "degrades in {degrades} of 20 seeds");
}
