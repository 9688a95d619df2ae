//! Measured disturbances (`[data] d`): a loop of one CV, one MV and one DV (a feed flow)
//! under a DMC with feedforward, assessed from its CSV. A wrong DV channel degrades the
//! loop and is named first; a perfect model in engineering units, its DV offset given or
//! found from a settled start, is not condemned; the DMC with feedforward replays its own
//! data, and the same data assessed without the DV do not replay; a step-response table
//! with a `CV:DV` column gives the transfer model's report; a DV that holds still is
//! said to; bad configs get one line naming the key.

mod common;

use std::path::Path;

use common::*;
use nalgebra::DVector;
use nomsens_lti::{ContinuousTf, DiscreteTfm};
use nomsens_mpc::{MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention};
use serde_json::Value;

const N: usize = 5000;

fn fopdt(k: f64, tau: f64, dead: f64) -> nomsens_lti::DiscreteTf {
    ContinuousTf::new(vec![k], vec![tau, 1.0])
        .unwrap()
        .with_dead_time(dead)
        .unwrap()
        .zoh(1.0)
        .unwrap()
}

fn dmc_config() -> MimoDmcConfig {
    MimoDmcConfig {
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
    }
}

/// The config: TI100 ← FC100 (2, 10 min, 1 min), TI100 ← FI200 (1.5, 15 min, 2 min),
/// the DMC of `dmc_config`, with `extra` lines in `[model]`.
fn config(data: &str, dv: bool, extra: &str) -> String {
    let (d, num, den, dead) = if dv {
        (
            "d = \"FI200\"\n",
            "[[[2.0], [1.5]]]",
            "[[[10.0, 1.0], [15.0, 1.0]]]",
            "[[1.0, 2.0]]",
        )
    } else {
        ("", "[[[2.0]]]", "[[[10.0, 1.0]]]", "[[1.0]]")
    };
    format!(
        "sample_time = 1.0\ntime_unit = \"min\"\n[data]\npath = \"{data}\"\ntime = \"t\"\nr = \"SP100\"\nu = \"FC100\"\ny = \"TI100\"\n{d}[model]\nnum = {num}\nden = {den}\ndead_time = {dead}\n{extra}[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 30\ncontrol_horizon = 5\nsettling_tolerance = 1e-4\ncv_weight = 1.0\nmove_suppression = 1.0\nweight_convention = \"linear\"\n"
    )
}

/// A record of the loop on a plant whose DV gain is `dv_gain` times the model's: set-point
/// steps every 200 min, DV steps every 150 min (none when `dv_still`), an AR(1) output
/// disturbance of 20 min and white noise; written with the operating point `levels`
/// (r and y, u, d) added.
fn write_data(path: &Path, dv_gain: f64, levels: (f64, f64, f64), dv_still: bool, seed: u64) {
    let g = DiscreteTfm::new(vec![vec![fopdt(2.0, 10.0, 1.0)]]).unwrap();
    let gd = DiscreteTfm::new(vec![vec![fopdt(1.5, 15.0, 2.0)]]).unwrap();
    let dmc = MimoDmc::with_measured_disturbances(dmc_config(), &g, &gd).unwrap();
    let plant = DiscreteTfm::new(vec![vec![
        fopdt(2.0, 10.0, 1.0),
        fopdt(1.5 * dv_gain, 15.0, 2.0),
    ]])
    .unwrap()
    .to_ss()
    .unwrap();
    let white = nomsens_mpc::gaussian_noise(N, 1.0, seed).unwrap();
    let steps = nomsens_mpc::gaussian_noise(N, 0.6, seed + 1000).unwrap();
    let pole = (-1.0f64 / 20.0).exp();
    let mut slow = 0.0;
    let (mut r, mut d) = (0.0, 0.0);
    let mut x = DVector::zeros(plant.n_states());
    let mut state = dmc.new_state().unwrap();
    let mut text = String::from("t,SP100,FC100,TI100,FI200\n");
    for k in 0..N {
        if k % 200 == 100 {
            r = steps[k];
        }
        if !dv_still && k % 150 == 40 {
            d = steps[(k + 77) % N] * 1.5;
        }
        slow = pole * slow + 0.03 * white[k];
        let y = (plant.c() * &x)[0] + slow + 0.02 * white[(k * 7 + 3) % N];
        let u = dmc.step_measured(&mut state, &[y], &[d], &[r]).unwrap()[0];
        x = plant.a() * &x + plant.b() * DVector::from_vec(vec![u, d]);
        text.push_str(&format!(
            "{k},{},{},{},{}\n",
            r + levels.0,
            u + levels.1,
            y + levels.0,
            d + levels.2
        ));
    }
    std::fs::write(path, text).unwrap();
}

fn assess(directory: &Path, toml: &str, out: &str) -> Value {
    let run = nomsens_in(directory, &["assess", toml, "-o", out]);
    assert!(run.status.success(), "{toml}: {}", stderr(&run));
    report_json(&directory.join(out))
}

fn replay_fit(report: &Value) -> f64 {
    report["controller_replay"]["fit_percent"][0]
        .as_f64()
        .unwrap()
}

#[test]
fn a_wrong_dv_channel_degrades_and_is_named() {
    let directory = scratch("dv-wrong-channel");
    write_data(&directory.join("run.csv"), 2.0, (0.0, 0.0, 0.0), false, 3);
    std::fs::write(directory.join("loop.toml"), config("run.csv", true, "")).unwrap();
    let report = assess(&directory, "loop.toml", "out");
    assert_eq!(report["verdict"]["effect"], "degrades", "{report:#}");
    let top = &report["channels"][0];
    assert_eq!(
        (top["mv"].as_str(), top["kind"].as_str()),
        (Some("FI200"), Some("dv"))
    );
    assert_eq!(report["channels"][1]["kind"], "mv");
    assert_eq!(report["dvs"][0]["name"], "FI200");
    assert_eq!(report["dvs"][0]["moving"], true);
    assert!(replay_fit(&report) > 99.9, "{}", replay_fit(&report));
    let markdown = std::fs::read_to_string(directory.join("out/report.md")).unwrap();
    assert!(markdown.contains("FI200"), "{markdown}");

    // The same data without the DV: the configured DMC has no feedforward, so it does not
    // make the recorded moves, and the replay says so.
    std::fs::write(directory.join("plain.toml"), config("run.csv", false, "")).unwrap();
    let plain = assess(&directory, "plain.toml", "plain");
    assert!(replay_fit(&plain) < 90.0, "{}", replay_fit(&plain));
    let warnings = plain["warnings"].to_string();
    assert!(warnings.contains("controller replay"), "{warnings}");
}

/// A perfect model in engineering units: the DV offset given, or found from the settled
/// start (with a warning; the means of a noisy start, so u's and y's levels a little off),
/// gives no confident verdict, and nearly the same index either way.
#[test]
fn a_perfect_model_in_engineering_units_is_not_condemned() {
    let directory = scratch("dv-perfect");
    write_data(
        &directory.join("run.csv"),
        1.0,
        (70.0, 30.0, 50.0),
        false,
        5,
    );
    let offsets = "u_offset = 30.0\ny_offset = 70.0\nd_offset = 50.0\n";
    std::fs::write(
        directory.join("given.toml"),
        config("run.csv", true, offsets),
    )
    .unwrap();
    std::fs::write(directory.join("found.toml"), config("run.csv", true, "")).unwrap();
    let given = assess(&directory, "given.toml", "given");
    let found = assess(&directory, "found.toml", "found");
    for report in [&given, &found] {
        let effect = report["cvs"][0]["effect"].as_str().unwrap();
        assert!(
            effect == "negligible" || effect == "inconclusive",
            "{effect}: {:#}",
            report["cvs"][0]["matched_ivar"]
        );
        assert!(replay_fit(report) > 95.0, "{}", replay_fit(report));
    }
    assert!(replay_fit(&given) > 99.9);
    assert_eq!(given["data_quality"]["d_offset"][0], 50.0);
    assert_eq!(found["data_quality"]["d_offset"][0], 50.0);
    assert_eq!(found["data_quality"]["operating_point"], "estimated");
    assert!(found["warnings"].to_string().contains("FI200 = 50.000000"));
    let index = |r: &Value| r["cvs"][0]["matched_ivar"]["index"].as_f64().unwrap();
    assert!((index(&given) - index(&found)).abs() < 0.01);
}

/// A step-response table with the DV's column `TI100:FI200` is G0 with its DV channel.
#[test]
fn a_table_with_a_dv_column_gives_the_transfer_models_report() {
    let directory = scratch("dv-table");
    write_data(&directory.join("run.csv"), 2.0, (0.0, 0.0, 0.0), false, 3);
    std::fs::write(directory.join("loop.toml"), config("run.csv", true, "")).unwrap();
    let mut text = String::from("TI100:FC100,TI100:FI200\n");
    let (s, sd) = (
        fopdt(2.0, 10.0, 1.0).step(301),
        fopdt(1.5, 15.0, 2.0).step(301),
    );
    for k in 1..=300 {
        text.push_str(&format!("{:e},{:e}\n", s[k], sd[k]));
    }
    std::fs::write(directory.join("steps.csv"), text).unwrap();
    let table = config("run.csv", true, "")
        .lines()
        .filter(|l| !["num", "den", "dead_time"].iter().any(|k| l.starts_with(k)))
        .map(|l| {
            if l == "[model]" {
                "[model]\nstep_response = \"steps.csv\"\n".to_string()
            } else {
                format!("{l}\n")
            }
        })
        .collect::<String>();
    std::fs::write(directory.join("table.toml"), table).unwrap();
    let (a, b) = (
        assess(&directory, "loop.toml", "transfer"),
        assess(&directory, "table.toml", "table"),
    );
    assert_eq!(a["verdict"]["effect"], b["verdict"]["effect"]);
    for key in ["index", "lower", "upper"] {
        let (x, y) = (
            a["cvs"][0]["matched_ivar"][key].as_f64().unwrap(),
            b["cvs"][0]["matched_ivar"][key].as_f64().unwrap(),
        );
        assert!((x - y).abs() <= 1e-4 * x.abs(), "{key}: {x} against {y}");
    }
    assert_eq!(a["channels"][0]["mv"], b["channels"][0]["mv"]);
}

#[test]
fn a_dv_that_holds_still_is_said_to() {
    let directory = scratch("dv-still");
    write_data(&directory.join("run.csv"), 1.0, (0.0, 0.0, 0.0), true, 7);
    std::fs::write(directory.join("loop.toml"), config("run.csv", true, "")).unwrap();
    let report = assess(&directory, "loop.toml", "out");
    assert_eq!(report["dvs"][0]["moving"], false);
    assert!(
        report["warnings"]
            .to_string()
            .contains("FI200 does not move within any segment"),
        "{:#}",
        report["warnings"]
    );
    let channels = report["channels"].as_array().unwrap();
    assert!(channels.iter().all(|c| c["kind"] == "mv"), "{channels:?}");
}

#[test]
fn bad_dv_configs_name_the_key() {
    let directory = scratch("dv-bad");
    write_data(&directory.join("run.csv"), 1.0, (0.0, 0.0, 0.0), false, 9);
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            config("run.csv", true, "").replace("d = \"FI200\"", "d = \"FI201\""),
            vec!["FI201", "[data] d"],
        ),
        (
            config("run.csv", false, "d_offset = 1.0\n"),
            vec!["model.d_offset", "data.d"],
        ),
        (
            config("run.csv", true, "d_offset = [1.0, 2.0]\n"),
            vec!["model.d_offset", "one per DV"],
        ),
        (
            config("run.csv", false, "")
                .replace("y = \"TI100\"\n", "y = \"TI100\"\nd = \"FI200\"\n"),
            vec!["model.num", "1 MVs from data.u, then 1 DVs from data.d"],
        ),
        (
            config("run.csv", true, "").replace("d = \"FI200\"", "d = \"FC100\""),
            vec!["data.d", "FC100"],
        ),
    ];
    for (index, (text, fragments)) in cases.iter().enumerate() {
        let name = format!("bad{index}.toml");
        std::fs::write(directory.join(&name), text).unwrap();
        let out = format!("out{index}");
        let run = nomsens_in(&directory, &["assess", &name, "-o", &out]);
        assert_user_error(&run, fragments);
        assert_no_output(&directory.join(&out));
    }
}

/// Hostile DV inputs: each is one line naming what is wrong, or a whole assessment;
/// never a crash, and nothing written on an error.
#[test]
fn hostile_dv_inputs_get_one_line_or_an_assessment() {
    let directory = scratch("dv-hostile");
    write_data(&directory.join("run.csv"), 1.0, (0.0, 0.0, 0.0), false, 11);
    let text = std::fs::read_to_string(directory.join("run.csv")).unwrap();
    // The DV's column with a text cell, with a huge value, and constant at 1e300.
    let edit_dv = |row: usize, value: &str| -> String {
        text.lines()
            .enumerate()
            .map(|(k, line)| {
                if k == row {
                    let mut cells: Vec<&str> = line.split(',').collect();
                    cells[4] = value;
                    cells.join(",") + "\n"
                } else {
                    format!("{line}\n")
                }
            })
            .collect()
    };
    std::fs::write(directory.join("text.csv"), edit_dv(300, "open")).unwrap();
    std::fs::write(directory.join("huge.csv"), edit_dv(300, "1e200")).unwrap();
    let cases: Vec<(String, &[&str])> = vec![
        (config("text.csv", true, ""), &["FI200", "301"]),
        (config("huge.csv", true, ""), &["FI200"]),
        (
            config("run.csv", true, "").replace("d = \"FI200\"", "d = []"),
            &["model.num"],
        ),
        (
            config("run.csv", true, "d_offset = nan\n"),
            &["model.d_offset"],
        ),
        (
            config("run.csv", true, "d_offset = \"high\"\n"),
            &["d_offset"],
        ),
        (
            config("run.csv", true, "").replace("d = \"FI200\"", "d = \"TI100\""),
            &["data.d", "TI100"],
        ),
        (
            config("run.csv", true, "").replace("d = \"FI200\"", "d = 5"),
            &["data"],
        ),
    ];
    for (index, (text, fragments)) in cases.iter().enumerate() {
        let name = format!("hostile{index}.toml");
        std::fs::write(directory.join(&name), text).unwrap();
        let out = format!("out{index}");
        let run = nomsens_guarded(&directory, &["assess", &name, "-o", &out], 60);
        let code = assert_contract(&run, Some(&directory.join(&out)));
        if code != 0 {
            assert_user_error(&run, fragments);
            assert_no_output(&directory.join(&out));
        }
    }
}

/// A DMC with preview and a DV: S0 is taken from the DMC without preview at the same N
/// (the longest settling over the MV's and the DV's channels), so the nominal loop's S0
/// is the one of the DMC without preview (its order and spectral radius), and the replay
/// of the previewing DMC runs on the data.
#[test]
fn preview_with_a_dv_keeps_the_nominal_loop() {
    let directory = scratch("dv-preview");
    write_data(&directory.join("run.csv"), 1.0, (0.0, 0.0, 0.0), false, 13);
    let plain = config("run.csv", true, "");
    let preview = plain.replace(
        "weight_convention = \"linear\"\n",
        "weight_convention = \"linear\"\npreview = true\n",
    );
    std::fs::write(directory.join("plain.toml"), &plain).unwrap();
    std::fs::write(directory.join("preview.toml"), &preview).unwrap();
    let a = assess(&directory, "plain.toml", "plain");
    let b = assess(&directory, "preview.toml", "preview");
    assert_eq!(a["nominal"]["s0_order"], b["nominal"]["s0_order"]);
    let (ra, rb) = (
        a["nominal"]["spectral_radius"].as_f64().unwrap(),
        b["nominal"]["spectral_radius"].as_f64().unwrap(),
    );
    assert!((ra - rb).abs() <= 1e-9, "{ra} against {rb}");
    assert!(b["controller_replay"]["fit_percent"][0].is_number());
}
