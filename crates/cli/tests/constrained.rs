//! A DMC that holds MV limits (`[nominal.dmc] u_min`, `u_max`: its QP) on data where the MV
//! sits at a limit for a good part of the record. The matched Ivar then compares the loop
//! with its replay twin, the configured controller run on G0 under the disturbance the
//! data show (`twin = "replay"` in the report): a perfect model is not condemned, where the
//! linear twin of the same data (the config without limits) is biased; a gain error
//! degrades; the controller replays its own data; with limits that never bind the replay
//! twin is the linear one.

mod common;

use std::path::Path;

use common::*;
use nalgebra::DVector;
use nomsens_lti::{ContinuousTf, DiscreteTfm};
use nomsens_mpc::{
    Bounds, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
};
use serde_json::Value;

const N: usize = 8000;

fn plant_tf(gain: f64) -> nomsens_lti::DiscreteTf {
    ContinuousTf::new(vec![gain], vec![10.0, 1.0])
        .unwrap()
        .with_dead_time(2.0)
        .unwrap()
        .zoh(1.0)
        .unwrap()
}

/// The DMC of the config below, with input bounds [`lo`, `hi`] in deviation variables.
fn dmc(lo: f64, hi: f64) -> MimoDmc {
    dmc_with_rate(lo, hi, f64::INFINITY)
}

/// As [`dmc`], with moves of at most `rate` per sample.
fn dmc_with_rate(lo: f64, hi: f64, rate: f64) -> MimoDmc {
    let model = DiscreteTfm::new(vec![vec![plant_tf(2.0)]]).unwrap();
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-4,
            cv_weights: vec![1.0],
            move_suppressions: vec![0.5],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: Some(MimoConstraints {
                input: vec![Bounds { min: lo, max: hi }],
                rate: vec![Bounds {
                    min: -rate,
                    max: rate,
                }],
                output: vec![Bounds::UNBOUNDED],
                output_slack_weight: 1e3,
            }),
        },
        &model,
    )
    .unwrap()
}

fn config(limits: bool) -> String {
    let limits = if limits {
        "u_min = 20.0\nu_max = 30.2\n"
    } else {
        ""
    };
    format!(
        "sample_time = 1.0\ntime_unit = \"min\"\n[data]\npath = \"run.csv\"\ntime = \"t\"\nr = \"SP\"\nu = \"MV\"\ny = \"CV\"\n[model]\nnum = [2.0]\nden = [10.0, 1.0]\ndead_time = 2.0\nu_offset = 30.0\ny_offset = 60.0\n[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 30\ncontrol_horizon = 5\nsettling_tolerance = 1e-4\ncv_weight = 1.0\nmove_suppression = 0.5\nweight_convention = \"linear\"\n{limits}"
    )
}

/// The loop of `controller` on a plant of gain `gain`: set-point steps to `levels` every
/// 150 min and the output disturbance `v`: (r, u, y).
fn simulate(
    controller: &MimoDmc,
    gain: f64,
    levels: &[f64],
    v: &[f64],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let plant = DiscreteTfm::new(vec![vec![plant_tf(gain)]])
        .unwrap()
        .to_ss()
        .unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let mut state = controller.new_state().unwrap();
    let (mut rs, mut us, mut ys) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    let mut r = 0.0;
    for k in 0..N {
        if k % 150 == 60 {
            r = levels[k / 150].clamp(-1.0, 1.0);
        }
        let y = (plant.c() * &x)[0] + v[k];
        let u = controller.step(&mut state, &[y], &[r]).unwrap()[0];
        x = plant.a() * &x + plant.b() * DVector::from_vec(vec![u]);
        (rs[k], us[k], ys[k]) = (r, u, y);
    }
    (rs, us, ys)
}

fn variance(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    let mean = x.clone().sum::<f64>() / n;
    x.map(|v| (v - mean).powi(2)).sum::<f64>() / n
}

/// A record of the loop on a plant of gain `gain` (the model's 2) under the DMC with the MV
/// between 20 and `30 + hi`: set-point steps in [−1, 1] every 150 min (the upper limit
/// cuts the upward ones), an AR(1) output disturbance of 30 min and white noise; written
/// at the operating point u = 30, y = 60. Returns the share of samples at the upper limit
/// and the true matched Ivar: the same DMC on the model's plant under the same set-points
/// and disturbance.
fn write_run(directory: &Path, gain: f64, hi: f64, seed: u64) -> (f64, f64) {
    write_run_with(directory, &dmc(-10.0, hi), (gain, hi), seed)
}

/// [`write_run`] of `controller`.
fn write_run_with(
    directory: &Path,
    controller: &MimoDmc,
    (gain, hi): (f64, f64),
    seed: u64,
) -> (f64, f64) {
    let white = nomsens_mpc::gaussian_noise(N, 1.0, seed).unwrap();
    let levels = nomsens_mpc::gaussian_noise(N / 150 + 1, 0.6, seed + 1).unwrap();
    let pole = (-1.0f64 / 30.0).exp();
    let mut slow = 0.0;
    let v: Vec<f64> = (0..N)
        .map(|k| {
            slow = pole * slow + 0.02 * white[k];
            slow + 0.01 * white[(k * 13 + 5) % N]
        })
        .collect();
    let (r, u, y) = simulate(controller, gain, &levels, &v);
    let (_, _, y_nominal) = simulate(controller, 2.0, &levels, &v);
    let truth =
        variance((0..N).map(|k| y[k] - r[k])) / variance((0..N).map(|k| y_nominal[k] - r[k]));
    let at_limit = u.iter().filter(|&&u| u >= hi - 1e-9).count();
    let mut text = String::from("t,SP,MV,CV\n");
    for k in 0..N {
        text.push_str(&format!(
            "{k},{},{},{}\n",
            r[k] + 60.0,
            u[k] + 30.0,
            y[k] + 60.0
        ));
    }
    std::fs::write(directory.join("run.csv"), text).unwrap();
    (at_limit as f64 / N as f64, truth)
}

fn assess(directory: &Path, limits: bool, out: &str) -> Value {
    std::fs::write(directory.join(format!("{out}.toml")), config(limits)).unwrap();
    let run = nomsens_in(directory, &["assess", &format!("{out}.toml"), "-o", out]);
    assert!(run.status.success(), "{}", stderr(&run));
    report_json(&directory.join(out))
}

fn matched(report: &Value) -> (f64, f64, f64, String) {
    let m = &report["cvs"][0]["matched_ivar"];
    (
        m["index"].as_f64().unwrap(),
        m["lower"].as_f64().unwrap(),
        m["upper"].as_f64().unwrap(),
        m["twin"].as_str().unwrap().to_string(),
    )
}

#[test]
fn a_perfect_model_at_its_limits_is_not_condemned() {
    let directory = scratch("constrained-perfect");
    let (share, truth) = write_run(&directory, 2.0, 0.2, 3);
    assert!(
        share > 0.1,
        "the MV sits at its limit on {share} of the samples"
    );
    assert_eq!(truth, 1.0);
    let twin = assess(&directory, true, "twin");
    let (index, lower, upper, kind) = matched(&twin);
    assert_eq!(kind, "replay");
    assert!(
        lower <= 1.0 && 1.0 <= upper,
        "[{lower}, {upper}] around {index}"
    );
    let effect = twin["cvs"][0]["effect"].as_str().unwrap();
    assert!(
        effect == "negligible" || effect == "inconclusive",
        "{effect}"
    );
    let fit = twin["controller_replay"]["fit_percent"][0]
        .as_f64()
        .unwrap();
    assert!(
        fit > 99.9,
        "the constrained DMC replays its own data: {fit}"
    );
    assert!(twin["warnings"].to_string().contains("replay twin"));
}

/// The plant's gain 1.6 times the model's, the MV at its limit: the replay twin's interval
/// holds the truth, and the verdict is on the truth's side.
#[test]
fn a_gain_error_at_the_limits_is_judged_against_the_truth() {
    let directory = scratch("constrained-gain");
    let (share, truth) = write_run(&directory, 3.2, 0.2, 5);
    assert!(share > 0.1, "{share}");
    let report = assess(&directory, true, "twin");
    let (index, lower, upper, _) = matched(&report);
    assert!(
        lower <= truth && truth <= upper,
        "truth {truth} outside [{lower}, {upper}] ({index})"
    );
    let effect = report["cvs"][0]["effect"].as_str().unwrap();
    let expected = if truth > 1.0 { "degrades" } else { "helps" };
    assert!(
        effect == expected || effect == "inconclusive" || effect == "negligible",
        "{effect} with truth {truth}"
    );
    // The linear twin of the same data (no limits configured) misses the truth: S0 is the
    // unconstrained law's, which the loop did not follow while the MV sat at its limit.
    let linear = assess(&directory, false, "linear");
    let (_, lower, upper, kind) = matched(&linear);
    assert_eq!(kind, "linear");
    assert!(
        !(lower <= truth && truth <= upper),
        "[{lower}, {upper}] holds {truth}"
    );
}

/// Limits the MV never reaches: the replay twin is the linear twin, so the two configs give
/// the same matched Ivar (over the same 200 replicates: the twin is re-simulated under at
/// most 200), to 1e-4 relative: the DMC's step responses are cut where they have settled
/// to 1e-4, and the twin runs the law itself where the linear twin filters with S0's
/// realisation.
#[test]
fn limits_that_never_bind_give_the_linear_twin() {
    let directory = scratch("constrained-loose");
    let (share, _) = write_run(&directory, 2.6, 50.0, 7);
    assert_eq!(share, 0.0);
    let replicates = "[assess]\nbootstrap_replicates = 200\n";
    let text = config(true).replace("u_max = 30.2", "u_max = 80.0") + replicates;
    std::fs::write(directory.join("loose.toml"), text).unwrap();
    let run = nomsens_in(&directory, &["assess", "loose.toml", "-o", "loose"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let loose = report_json(&directory.join("loose"));
    std::fs::write(directory.join("linear.toml"), config(false) + replicates).unwrap();
    let run = nomsens_in(&directory, &["assess", "linear.toml", "-o", "linear"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let linear = report_json(&directory.join("linear"));
    let (a, b) = (matched(&loose), matched(&linear));
    assert_eq!(a.3, "replay");
    for (x, y) in [(a.0, b.0), (a.1, b.1), (a.2, b.2)] {
        assert!((x - y).abs() <= 1e-4 * y.abs(), "{x} against {y}");
    }
}

/// A DMC whose moves are limited (`du_max`, 0.02 per minute: every set-point step is
/// ramped): the configured move limit is held by the QP, the controller replays its own
/// data, the matched Ivar is the replay twin's, and a perfect model's interval holds one.
#[test]
fn a_move_limit_is_held_and_replayed() {
    let directory = scratch("constrained-rate");
    let controller = dmc_with_rate(f64::NEG_INFINITY, f64::INFINITY, 0.02);
    write_run_with(&directory, &controller, (2.0, f64::INFINITY), 9);
    let text = config(false).replace(
        "weight_convention = \"linear\"\n",
        "weight_convention = \"linear\"\ndu_max = 0.02\n",
    );
    std::fs::write(directory.join("rate.toml"), text).unwrap();
    let run = nomsens_in(&directory, &["assess", "rate.toml", "-o", "rate"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let report = report_json(&directory.join("rate"));
    let fit = report["controller_replay"]["fit_percent"][0]
        .as_f64()
        .unwrap();
    assert!(fit > 99.9, "{fit}");
    let (index, lower, upper, kind) = matched(&report);
    assert_eq!(kind, "replay");
    assert!(
        lower <= 1.0 && 1.0 <= upper,
        "[{lower}, {upper}] around {index}"
    );
    // Without the move limit the configured DMC does not make these moves.
    let plain = assess(&directory, false, "plain");
    let fit = plain["controller_replay"]["fit_percent"][0]
        .as_f64()
        .unwrap();
    assert!(fit < 90.0, "{fit}");
    // A move limit that is not positive is refused, naming the key.
    let bad = config(false).replace(
        "weight_convention = \"linear\"\n",
        "weight_convention = \"linear\"\ndu_max = -1.0\n",
    );
    std::fs::write(directory.join("bad.toml"), bad).unwrap();
    let run = nomsens_in(&directory, &["assess", "bad.toml", "-o", "bad"]);
    assert_user_error(&run, &["nominal.dmc.du_max", "positive"]);
}

/// The offset-free LQ MPC clips u to its limits: the TCLab run `sp_cons_ml1` (heaters at
/// 0 or 100 % on 5 % of the samples) is assessed against its replay twin, the LQ MPC itself
/// run on G0, clipping included. The limits are the controller's: with them it replays its
/// moves to 99.99 %; without them (or with limits it never reaches) it does not make the
/// recorded moves of the heater that sat at 100 %, and the linear twin's matched Ivar of
/// T2 differs from the replay twin's.
#[test]
fn the_lq_mpc_is_compared_with_its_replay_twin() {
    let directory = scratch("constrained-lq");
    let source = examples_dir().join("tclab");
    std::fs::create_dir_all(directory.join("runs")).unwrap();
    std::fs::copy(
        source.join("runs/sp_cons_ml1.csv"),
        directory.join("runs/sp_cons_ml1.csv"),
    )
    .unwrap();
    let config = std::fs::read_to_string(source.join("sp_cons_ml1.toml")).unwrap();
    let wide = config
        .replace("u_min = [0.0, 0.0]", "u_min = [-1e6, -1e6]")
        .replace("u_max = [100.0, 100.0]", "u_max = [1e6, 1e6]");
    let plain = config
        .replace("u_min = [0.0, 0.0]\n", "")
        .replace("u_max = [100.0, 100.0]\n", "");
    let mut reports = Vec::new();
    for (name, text) in [("limits", &config), ("wide", &wide), ("plain", &plain)] {
        std::fs::write(directory.join(format!("{name}.toml")), text).unwrap();
        let run = nomsens_in(&directory, &["assess", &format!("{name}.toml"), "-o", name]);
        assert!(run.status.success(), "{name}: {}", stderr(&run));
        reports.push(report_json(&directory.join(name)));
    }
    let twins: Vec<&str> = reports
        .iter()
        .map(|r| r["cvs"][0]["matched_ivar"]["twin"].as_str().unwrap())
        .collect();
    assert_eq!(twins, ["replay", "replay", "linear"]);
    let fit = |r: &Value, j: usize| r["controller_replay"]["fit_percent"][j].as_f64().unwrap();
    assert!(fit(&reports[0], 0) > 99.9 && fit(&reports[0], 1) > 99.9);
    assert!(fit(&reports[1], 1) < 50.0 && fit(&reports[2], 1) < 50.0);
    let index = |r: &Value| r["cvs"][1]["matched_ivar"]["index"].as_f64().unwrap();
    let (replay, linear) = (index(&reports[0]), index(&reports[2]));
    assert!(
        (replay - linear).abs() > 0.01 * linear,
        "{replay} against {linear}"
    );
    assert_eq!(reports[0]["verdict"]["effect"], "degrades");
}
