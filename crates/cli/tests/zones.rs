//! Zone (range) control: a 2 × 2 DMC keeps its first CV within a zone whose limits are
//! columns of the record (`[zones.CV]`), and its second at a set-point. The assessment
//! replays the DMC's zone law on G0 (`twin = "replay"`), reports the zone (time outside,
//! the violation's variance, the twin's), does not condemn a perfect model, finds a gain
//! error in the zone CV's channel, and refuses bad zones in one line each.

mod common;

use std::path::Path;

use common::*;
use nalgebra::DVector;
use nomsens_lti::{ContinuousTf, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{Bounds, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};
use serde_json::Value;

const N: usize = 8000;
/// The zone's half width around its centre.
const HALF_WIDTH: f64 = 0.05;

fn element(gain: f64, tau: f64, dead: f64) -> DiscreteTf {
    ContinuousTf::new(vec![gain], vec![tau, 1.0])
        .unwrap()
        .with_dead_time(dead)
        .unwrap()
        .zoh(1.0)
        .unwrap()
}

/// The 2 × 2 plant, its (0, 0) gain scaled by `scale`.
fn plant(scale: f64) -> DiscreteTfm {
    DiscreteTfm::new(vec![
        vec![element(2.0 * scale, 10.0, 2.0), element(0.5, 8.0, 1.0)],
        vec![element(-0.4, 12.0, 3.0), element(1.5, 6.0, 1.0)],
    ])
    .unwrap()
}

fn dmc() -> MimoDmc {
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-4,
            cv_weights: vec![1.0, 1.0],
            move_suppressions: vec![0.5, 0.5],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: None,
        },
        &plant(1.0),
    )
    .unwrap()
}

const CONFIG: &str = r#"sample_time = 1.0
time_unit = "min"
[data]
path = "run.csv"
time = "t"
r = "SP2"
u = ["MV1", "MV2"]
y = ["CV1", "CV2"]
[zones.CV1]
low = "CV1.LO"
high = "CV1.HI"
[model]
num = [[[2.0], [0.5]], [[-0.4], [1.5]]]
den = [[[10.0, 1.0], [8.0, 1.0]], [[12.0, 1.0], [6.0, 1.0]]]
dead_time = [[2.0, 1.0], [3.0, 1.0]]
u_offset = [30.0, 40.0]
y_offset = [60.0, 50.0]
[nominal]
source = "dmc"
[nominal.dmc]
prediction_horizon = 30
control_horizon = 5
settling_tolerance = 1e-4
cv_weight = 1.0
move_suppression = 0.5
weight_convention = "linear"
"#;

/// The zone loop on `plant` under `v` (rows samples): (u, y) per channel.
fn simulate(
    plant: &DiscreteTfm,
    centre: &[[f64; 2]],
    v: &[[f64; 2]],
) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let plant = plant.to_ss().unwrap();
    let controller = dmc();
    let mut state = controller.new_state().unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let (mut us, mut ys) = (Vec::with_capacity(N), Vec::with_capacity(N));
    for k in 0..N {
        let out = plant.c() * &x;
        let y = [out[0] + v[k][0], out[1] + v[k][1]];
        let zones = [
            Bounds::new(centre[k][0] - HALF_WIDTH, centre[k][0] + HALF_WIDTH),
            Bounds::new(centre[k][1], centre[k][1]),
        ];
        let u = controller
            .step_in_zones(&mut state, &y, &[], &zones)
            .unwrap();
        let u = [u[0], u[1]];
        x = plant.a() * &x + plant.b() * DVector::from_row_slice(&u);
        us.push(u);
        ys.push(y);
    }
    (us, ys)
}

/// The variance of CV `i`'s error: its zone violation for CV 0, y − r for CV 1.
fn error_variance(y: &[[f64; 2]], centre: &[[f64; 2]], i: usize) -> f64 {
    let errors: Vec<f64> = (0..N)
        .map(|k| {
            let (lo, hi) = match i {
                0 => (centre[k][0] - HALF_WIDTH, centre[k][0] + HALF_WIDTH),
                _ => (centre[k][1], centre[k][1]),
            };
            y[k][i] - y[k][i].clamp(lo, hi)
        })
        .collect();
    population_variance(&errors)
}

/// Writes the record of the loop on the plant with its (0, 0) gain ×`scale` under an
/// AR(1) disturbance (30 min) and noise, at the operating point; the zone's and the
/// set-point's centres step every 150–250 min. Returns the true index of the zone CV:
/// its violation's variance over the nominal twin's (the same DMC on the model's plant).
fn write_run(directory: &Path, scale: f64, seed: u64) -> f64 {
    let white = nomsens_mpc::gaussian_noise(2 * N, 1.0, seed).unwrap();
    let levels = nomsens_mpc::gaussian_noise(2 * (N / 150 + 1), 0.5, seed + 1).unwrap();
    let pole = (-1.0f64 / 30.0).exp();
    let mut slow = [0.0, 0.0];
    let v: Vec<[f64; 2]> = (0..N)
        .map(|k| {
            let mut out = [0.0; 2];
            for i in 0..2 {
                slow[i] = pole * slow[i] + 0.025 * white[2 * k + i];
                out[i] = slow[i] + 0.01 * white[(2 * k + i + 7919) % (2 * N)];
            }
            out
        })
        .collect();
    let mut centre = vec![[0.0; 2]; N];
    let (mut level, mut next) = ([0.0, 0.0], [60, 140]);
    for k in 0..N {
        for i in 0..2 {
            if k == next[i] {
                level[i] = levels[2 * (k / 150) + i].clamp(-1.0, 1.0);
                next[i] += 150 + (k * 37 + i * 53) % 100;
            }
        }
        centre[k] = level;
    }
    let (u, y) = simulate(&plant(scale), &centre, &v);
    let (_, y_nominal) = simulate(&plant(1.0), &centre, &v);
    let truth = error_variance(&y, &centre, 0) / error_variance(&y_nominal, &centre, 0);
    let mut text = String::from("t,SP2,CV1.LO,CV1.HI,MV1,MV2,CV1,CV2\n");
    for k in 0..N {
        text.push_str(&format!(
            "{k},{},{},{},{},{},{},{}\n",
            centre[k][1] + 50.0,
            centre[k][0] - HALF_WIDTH + 60.0,
            centre[k][0] + HALF_WIDTH + 60.0,
            u[k][0] + 30.0,
            u[k][1] + 40.0,
            y[k][0] + 60.0,
            y[k][1] + 50.0
        ));
    }
    std::fs::write(directory.join("run.csv"), text).unwrap();
    truth
}

fn assess(directory: &Path, config: &str) -> Value {
    std::fs::write(directory.join("loop.toml"), config).unwrap();
    let run = nomsens_in(directory, &["assess", "loop.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    report_json(&directory.join("out"))
}

#[test]
fn a_perfect_model_in_zone_control_is_not_condemned() {
    let directory = scratch("zones-perfect");
    let truth = write_run(&directory, 1.0, 11);
    assert_eq!(truth, 1.0);
    let report = assess(&directory, CONFIG);
    let cv = &report["cvs"][0];
    let zone = &cv["zone"];
    assert_eq!(zone["low"], "CV1.LO");
    assert_eq!(zone["high"], "CV1.HI");
    let outside = zone["time_outside"].as_f64().unwrap();
    assert!(
        (0.05..0.9).contains(&outside),
        "the zone CV is outside its zone on {outside} of the samples"
    );
    let twin_outside = zone["twin_time_outside"].as_f64().unwrap();
    assert!(
        (outside - twin_outside).abs() < 0.1,
        "{outside} vs the twin's {twin_outside}"
    );
    let matched = &cv["matched_ivar"];
    assert_eq!(matched["twin"], "replay");
    let (lower, upper) = (
        matched["lower"].as_f64().unwrap(),
        matched["upper"].as_f64().unwrap(),
    );
    assert!(lower <= 1.0 && 1.0 <= upper, "[{lower}, {upper}]");
    for i in 0..2 {
        let effect = report["cvs"][i]["effect"].as_str().unwrap();
        assert!(
            effect == "negligible" || effect == "inconclusive",
            "CV{}: {effect}",
            i + 1
        );
    }
    assert!(report["cvs"][1]["zone"].is_null());
    assert!(
        report["cvs"][0]["set_point"]
            .as_str()
            .unwrap()
            .starts_with("zone")
    );
    let fit = report["controller_replay"]["fit_percent"][0]
        .as_f64()
        .unwrap();
    assert!(fit > 99.9, "the zone DMC replays its own data: {fit}");
    // The HTML and Markdown reports show the zone.
    let markdown = std::fs::read_to_string(directory.join("out/report.md")).unwrap();
    assert!(markdown.contains("outside its zone"), "{markdown}");
}

#[test]
fn a_gain_error_in_the_zone_cvs_channel_degrades_it() {
    let directory = scratch("zones-gain");
    let truth = write_run(&directory, 2.6, 12);
    assert!(truth > 1.25, "the true index {truth}");
    let report = assess(&directory, CONFIG);
    let cv = &report["cvs"][0];
    let matched = &cv["matched_ivar"];
    let (index, lower, upper) = (
        matched["index"].as_f64().unwrap(),
        matched["lower"].as_f64().unwrap(),
        matched["upper"].as_f64().unwrap(),
    );
    assert!(
        lower <= truth && truth <= upper,
        "truth {truth} outside [{lower}, {upper}] ({index})"
    );
    assert_eq!(cv["effect"], "degrades");
    assert_eq!(report["channels"][0]["cv"], "CV1");
    assert_eq!(report["channels"][0]["mv"], "MV1");
}

#[test]
fn constant_limits_and_an_open_side_are_zones_too() {
    let directory = scratch("zones-constant");
    write_run(&directory, 1.0, 13);
    // A constant zone never moves: its CV gets no index (nothing excites it), and says so.
    let config = CONFIG.replace("low = \"CV1.LO\"\nhigh = \"CV1.HI\"", "high = 60.05");
    let report = assess(&directory, &config);
    let cv = &report["cvs"][0];
    assert_eq!(cv["zone"]["low"], "-inf");
    assert_eq!(cv["zone"]["high"], "60.05");
    assert_eq!(cv["effect"], "not_defined");
}

#[test]
fn bad_zones_are_refused_in_one_line() {
    let directory = scratch("zones-bad");
    write_run(&directory, 1.0, 14);
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "[zones.CV1]",
            "[zones.CV3]",
            &["zones.\"CV3\"", "not a CV", "CV1"],
        ),
        (
            "low = \"CV1.LO\"\nhigh = \"CV1.HI\"",
            "low = 1.0\nhigh = 0.0",
            &["zones.\"CV1\"", "low ≤ high"],
        ),
        (
            "low = \"CV1.LO\"\nhigh = \"CV1.HI\"",
            "",
            &["zones.\"CV1\"", "at least one limit"],
        ),
        ("low = \"CV1.LO\"", "low = \"CV1.LOW\"", &["CV1.LOW"]),
        ("low = \"CV1.LO\"", "low = \"MV1\"", &["MV1", "names too"]),
        (
            "r = \"SP2\"",
            "r = [\"SP2\", \"SP2b\"]",
            &["data.r", "without a zone"],
        ),
        ("high = \"CV1.HI\"", "high = \"CV1.HI\"\nmid = 3", &["mid"]),
        (
            "weight_convention = \"linear\"",
            "weight_convention = \"linear\"\npreview = true",
            &["zones.\"CV1\"", "preview"],
        ),
    ];
    for (from, to, fragments) in cases {
        let config = CONFIG.replace(from, to);
        assert_ne!(config, CONFIG, "{from}");
        std::fs::write(directory.join("bad.toml"), &config).unwrap();
        let run = nomsens_in(&directory, &["assess", "bad.toml", "-o", "bad-out"]);
        assert_user_error(&run, fragments);
        assert_no_output(&directory.join("bad-out"));
    }
    // A zone whose limits cross at a sample names the sample.
    let data = std::fs::read_to_string(directory.join("run.csv")).unwrap();
    let crossed: String = data
        .lines()
        .enumerate()
        .map(|(row, line)| {
            if row == 501 {
                let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
                cells.swap(2, 3);
                cells.join(",")
            } else {
                line.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(directory.join("crossed.csv"), crossed).unwrap();
    std::fs::write(
        directory.join("crossed.toml"),
        CONFIG.replace("run.csv", "crossed.csv"),
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess", "crossed.toml", "-o", "crossed-out"]);
    assert_user_error(&run, &["CV1", "low ≤ high", "sample 500"]);
    // Zones with a source other than the DMC (here a 1 × 1 loop's given S0).
    let given = "sample_time = 1.0\n[data]\npath = \"run.csv\"\nu = \"MV1\"\ny = \"CV1\"\n[zones.CV1]\nhigh = 61.0\n[model]\nnum = [2.0]\nden = [10.0, 1.0]\n[nominal]\nsource = \"given\"\n[nominal.given]\nkind = \"s0\"\nnum = [1.0, -0.9]\nden = [1.0, -0.5]\n";
    std::fs::write(directory.join("given.toml"), given).unwrap();
    let run = nomsens_in(&directory, &["assess", "given.toml", "-o", "given-out"]);
    assert_user_error(&run, &["zones.\"CV1\"", "\"dmc\""]);
}

/// An MV's lower limit above its operating point with moves too small to reach it in one
/// step: the twin (from rest at the operating point) meets an infeasible QP at its first
/// step, so no twin runs. The zone CV is then not judged, its
/// report finite (y0's violation variance stands for the twin's), with a warning.
#[test]
fn a_zone_loop_whose_twin_cannot_run_is_reported_finite() {
    let directory = scratch("zones-pinned");
    write_run(&directory, 1.0, 15);
    let config = CONFIG.replace(
        "weight_convention = \"linear\"",
        "weight_convention = \"linear\"\nu_min = [30.5, -inf]\nu_max = [inf, inf]\ndu_max = [0.001, inf]",
    );
    let report = assess(&directory, &config);
    let cv = &report["cvs"][0];
    assert!(
        cv["var_nominal_control_error"]
            .as_f64()
            .is_some_and(f64::is_finite)
    );
    assert!(cv["var_control_error"].as_f64().is_some_and(f64::is_finite));
    assert!(cv["zone"]["twin_time_outside"].is_null());
    assert!(cv["zone"]["twin_violation_variance"].is_null());
    assert_ne!(cv["effect"], "degrades");
    assert_ne!(cv["effect"], "helps");
    assert!(
        report["warnings"]
            .to_string()
            .contains("replay twin could not be run"),
        "{}",
        report["warnings"]
    );
}
