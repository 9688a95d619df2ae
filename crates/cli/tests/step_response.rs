//! `[model] step_response`: a DMC's step-response table (one column per `CV:MV` channel)
//! as G0. A table of the model's own step response, long enough to have settled, gives
//! the report of the transfer matrix it was taken from (the DMC's step coefficients, S0,
//! ŷ, y0, the indices and the verdicts); a table that has not settled is said to; and a
//! bad table gets one line naming the file and its column or line.

mod common;

use std::path::Path;

use common::*;
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use serde_json::Value;

/// Writes `steps.csv`: an index column `k` from `first` (0 or 1) and one column per
/// channel of `model`'s step response over `n` samples, headed `cvs[i]:mvs[j]`.
fn write_table(
    path: &Path,
    model: &DiscreteTfm,
    (cvs, mvs): (&[&str], &[&str]),
    n: usize,
    first: usize,
) {
    let (p, m) = model.shape();
    let mut columns = Vec::new();
    let mut header = vec!["k".to_string()];
    for i in 0..p {
        for j in 0..m {
            // s(0..n): the step at sample 0, its response from sample 1 on.
            columns.push(model.element(i, j).step(n + 1));
            header.push(format!("{}:{}", cvs[i], mvs[j]));
        }
    }
    let mut text = header.join(",") + "\n";
    for k in first..=n {
        let row: Vec<String> = std::iter::once(k.to_string())
            .chain(columns.iter().map(|s| format!("{:e}", s[k])))
            .collect();
        text.push_str(&(row.join(",") + "\n"));
    }
    std::fs::write(path, text).unwrap();
}

/// `config` with its `[model]` table's model keys replaced by `step_response = "steps.csv"`.
fn with_table(config: &str) -> String {
    let mut out = String::new();
    let mut in_model = false;
    for line in config.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        if line.trim_start().starts_with('[') {
            in_model = line.trim_start().starts_with("[model]");
            out.push_str(line);
            out.push('\n');
            if in_model {
                out.push_str("step_response = \"steps.csv\"\n");
            }
            continue;
        }
        if in_model && ["num", "den", "dead_time", "domain"].contains(&key) {
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn report(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// `a` and `b` equal within `tol` relative to `scale`, with `what` in the message.
fn close(a: &Value, b: &Value, tol: f64, what: &str) {
    let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
    let scale = a.abs().max(b.abs()).max(1e-300);
    assert!((a - b).abs() <= tol * scale, "{what}: {a} against {b}");
}

/// The two reports agree: every CV's indices and verdict, the loop's verdict, the
/// channels' order, the nominal loop and the warnings; and y0.csv's ŷ and y0.
fn same_assessment(transfer: &Path, table: &Path) {
    let (a, b) = (report(transfer), report(table));
    assert_eq!(a["verdict"]["effect"], b["verdict"]["effect"]);
    for (x, y) in a["cvs"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["cvs"].as_array().unwrap())
    {
        let cv = x["name"].as_str().unwrap();
        close(&x["ivar"], &y["ivar"], 1e-7, &format!("{cv} ivar"));
        for key in ["index", "lower", "upper"] {
            close(
                &x["matched_ivar"][key],
                &y["matched_ivar"][key],
                1e-6,
                &format!("{cv} matched Ivar {key}"),
            );
        }
        assert_eq!(x["effect"], y["effect"], "{cv}");
    }
    let channels = |r: &Value| -> Vec<(String, String)> {
        r["channels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c["cv"].to_string(), c["mv"].to_string()))
            .collect()
    };
    assert_eq!(channels(&a), channels(&b));
    assert_eq!(a["nominal"]["description"], b["nominal"]["description"]);
    assert_eq!(a["nominal"]["s0_order"], b["nominal"]["s0_order"]);
    assert_eq!(a["warnings"], b["warnings"]);
    let (ya, yb) = (
        read_csv(&transfer.join("y0.csv")),
        read_csv(&table.join("y0.csv")),
    );
    assert_eq!(ya.0, yb.0);
    for (name, (x, y)) in ya.0.iter().zip(ya.1.iter().zip(&yb.1)) {
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
        let worst = x
            .iter()
            .zip(y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            worst <= 1e-8 * scale,
            "y0.csv {name}: off by {worst} of {scale}"
        );
    }
}

/// The M2F example (SISO, S0 from its DMC): its model's step response over 200 samples of
/// 15 s (the time constant is 4.2 samples), rows s(1), s(2), … without an index column.
#[test]
fn a_siso_table_gives_the_transfer_functions_report() {
    let directory = m2f_copy("step-response-siso");
    let model = DiscreteTfm::from(
        ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
            .unwrap()
            .zoh(15.0)
            .unwrap(),
    );
    write_table(
        &directory.join("steps.csv"),
        &model,
        (&["y"], &["u"]),
        200,
        1,
    );
    // Without the index column: the rows are s(1), s(2), ….
    let text = std::fs::read_to_string(directory.join("steps.csv")).unwrap();
    let without: String = text
        .lines()
        .map(|line| line.split_once(',').unwrap().1.to_string() + "\n")
        .collect();
    std::fs::write(directory.join("steps.csv"), without).unwrap();
    let config = std::fs::read_to_string(directory.join("m2f.toml")).unwrap();
    std::fs::write(directory.join("table.toml"), with_table(&config)).unwrap();
    for (toml, out) in [("m2f.toml", "transfer"), ("table.toml", "table")] {
        let run = nomsens_in(&directory, &["assess", toml, "-o", out]);
        assert!(run.status.success(), "{toml}: {}", stderr(&run));
    }
    same_assessment(&directory.join("transfer"), &directory.join("table"));
}

/// The Wood–Berry column under a 2 × 2 DMC on a plant with 40 % less gain in y1 ← u2:
/// the table of the model's step responses (600 samples of 1 min, index from 0) gives
/// the transfer matrix's report; the table cut at 20 samples is said not to have settled.
#[test]
fn a_multivariable_table_gives_the_transfer_matrixs_report() {
    let directory = scratch("step-response-mimo");
    let fopdt = |k: f64, tau: f64, dead: f64| {
        ContinuousTf::new(vec![k], vec![tau, 1.0])
            .unwrap()
            .with_dead_time(dead)
            .unwrap()
    };
    let wood_berry = |gain: f64| {
        ContinuousTfm::new(vec![
            vec![fopdt(12.8, 16.7, 1.0), fopdt(-18.9 * gain, 21.0, 3.0)],
            vec![fopdt(6.6, 10.9, 7.0), fopdt(-19.4, 14.4, 3.0)],
        ])
        .unwrap()
        .zoh(1.0)
        .unwrap()
    };
    let model = wood_berry(1.0);
    let dmc = nomsens_mpc::MimoDmc::new(wood_berry_dmc_config(), &model).unwrap();
    let n = 3000;
    let r = nalgebra::DMatrix::from_fn(n, 2, |k, c| match c {
        0 => [0.0, 1.0, -0.5, 0.5, -1.0, 0.2, 0.8, -0.3][(k / 375).min(7)],
        _ => [0.0, 0.0, 1.0, -0.5, 0.3, -0.8, 0.6, 0.0, -0.4, 1.0][(k / 300).min(9)],
    });
    let mut noise = nalgebra::DMatrix::zeros(n, 2);
    for c in 0..2 {
        let column = nomsens_mpc::gaussian_noise(n, 0.01, 11 + c as u64).unwrap();
        noise.column_mut(c).copy_from_slice(&column);
    }
    let plant = wood_berry(0.6).to_ss().unwrap();
    let run = nomsens_mpc::simulate_mimo_closed_loop(&dmc, &plant, &r, Some(&noise)).unwrap();
    let mut text = String::from("t,r1,r2,u1,u2,y1,y2\n");
    for k in 0..n {
        text.push_str(&format!(
            "{k},{},{},{},{},{},{}\n",
            r[(k, 0)],
            r[(k, 1)],
            run.input[(k, 0)],
            run.input[(k, 1)],
            run.output[(k, 0)],
            run.output[(k, 1)]
        ));
    }
    std::fs::write(directory.join("run.csv"), text).unwrap();
    let config = "sample_time = 1.0\ntime_unit = \"min\"\n[data]\npath = \"run.csv\"\ntime = \"t\"\nr = [\"r1\", \"r2\"]\nu = [\"u1\", \"u2\"]\ny = [\"y1\", \"y2\"]\n[model]\nnum = [[[12.8], [-18.9]], [[6.6], [-19.4]]]\nden = [[[16.7, 1.0], [21.0, 1.0]], [[10.9, 1.0], [14.4, 1.0]]]\ndead_time = [[1.0, 3.0], [7.0, 3.0]]\n[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 30\ncontrol_horizon = 5\nsettling_tolerance = 1e-3\ncv_weight = [1.0, 2.0]\nmove_suppression = [2.0, 3.0]\nweight_convention = \"linear\"\n";
    std::fs::write(directory.join("loop.toml"), config).unwrap();
    std::fs::write(directory.join("table.toml"), with_table(config)).unwrap();
    let names: (&[&str], &[&str]) = (&["y1", "y2"], &["u1", "u2"]);
    write_table(&directory.join("steps.csv"), &model, names, 600, 0);
    for (toml, out) in [("loop.toml", "transfer"), ("table.toml", "table")] {
        let run = nomsens_in(&directory, &["assess", toml, "-o", out]);
        assert!(run.status.success(), "{toml}: {}", stderr(&run));
    }
    same_assessment(&directory.join("transfer"), &directory.join("table"));
    let json = report(&directory.join("table"));
    assert_eq!(json["verdict"]["effect"], "degrades", "{}", json["verdict"]);
    // The table's channels as reported: 600 coefficients, s(N) the gain, the response
    // moving after the dead time (y1 ← u2: 3 min, so s(1..=3) = 0).
    let step = &json["g0"]["step_response"][0][1];
    assert_eq!(step["coefficients"], 600);
    assert_eq!(step["dead_time"], 3);
    assert!(
        (step["gain"].as_f64().unwrap() + 18.9).abs() < 1e-9,
        "{step}"
    );
    let markdown = std::fs::read_to_string(directory.join("table/report.md")).unwrap();
    assert!(
        markdown.contains(
            "G0 y1 ← u2 (controller's model): step-response table of 600 coefficients, s(N) = -18.9"
        ),
        "{markdown}"
    );
    // S0 of the DMC on the table is of the transfer matrix's low order (the compact
    // realisation), not a state per coefficient.
    let order = json["nominal"]["s0_order"].as_u64().unwrap();
    assert!(order < 40, "S0 has {order} states");

    // Cut at 20 minutes: the slow channels have not settled, which the report says.
    write_table(&directory.join("steps.csv"), &model, names, 20, 0);
    let run = nomsens_in(&directory, &["assess", "table.toml", "-o", "short"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let warnings = report(&directory.join("short"))["warnings"].to_string();
    assert!(
        warnings.contains("The step response of G0's channel y1 ← u2 still moves by"),
        "{warnings}"
    );
}

/// Each bad table gets one line naming the table and the column or line at fault.
#[test]
fn bad_tables_are_named_with_their_column_or_line() {
    let directory = m2f_copy("step-response-bad");
    let config = std::fs::read_to_string(directory.join("m2f.toml")).unwrap();
    std::fs::write(directory.join("table.toml"), with_table(&config)).unwrap();
    let cases: [(&str, &str, &[&str]); 7] = [
        (
            "k,y:v\n1,0.1\n2,0.2\n",
            "an MV not in the data",
            &["steps.csv", "column \"y:v\"", "no MV \"v\""],
        ),
        (
            "k,x:u\n1,0.1\n",
            "a CV not in the data",
            &["steps.csv", "no CV \"x\""],
        ),
        (
            "y:u,y:u\n0.1,0.1\n",
            "a channel twice",
            &["steps.csv", "columns 1 and 2", "y:u"],
        ),
        (
            "k,y:u\n1,0.1\n2,oops\n",
            "a cell that is not a number",
            &["steps.csv", "line 3", "y:u"],
        ),
        (
            "k,y:u\n2,0.1\n3,0.2\n",
            "an index from 2",
            &["steps.csv", "starts at 2"],
        ),
        (
            "k,y:u\n0,0.5\n1,0.7\n",
            "a nonzero s(0)",
            &["steps.csv", "sample 0", "strictly proper"],
        ),
        (
            "k,t,y:u\n1,1,0.1\n",
            "two index columns",
            &["steps.csv", "only one index column"],
        ),
    ];
    for (table, what, fragments) in cases {
        std::fs::write(directory.join("steps.csv"), table).unwrap();
        let run = nomsens_in(&directory, &["assess", "table.toml", "-o", "out"]);
        let message = assert_user_error(&run, fragments);
        assert!(
            !directory.join("out/report.json").exists(),
            "{what}: {message}"
        );
    }
    // A model given twice, and a missing table.
    let both = with_table(&config).replace("step_response", "num = [3.04]\nstep_response");
    std::fs::write(directory.join("both.toml"), both).unwrap();
    let run = nomsens_in(&directory, &["assess", "both.toml", "-o", "out"]);
    assert_user_error(&run, &["both.toml", "step_response", "give one"]);
    // `integrating` names CVs of a table only.
    for (line, fragments) in [
        (
            "integrating = \"x\"",
            &["model.integrating", "\"x\"", "not a CV"][..],
        ),
        (
            "integrating = [\"y\", \"y\"]",
            &["model.integrating", "twice"][..],
        ),
    ] {
        let config =
            with_table(&config).replace("step_response", &format!("{line}\nstep_response"));
        std::fs::write(directory.join("levels.toml"), config).unwrap();
        let run = nomsens_in(&directory, &["assess", "levels.toml", "-o", "out"]);
        assert_user_error(&run, fragments);
    }
    let transfer = config.replace("[model]", "[model]\nintegrating = \"y\"");
    std::fs::write(directory.join("levels.toml"), transfer).unwrap();
    let run = nomsens_in(&directory, &["assess", "levels.toml", "-o", "out"]);
    assert_user_error(&run, &["model.integrating", "poles"]);
    std::fs::remove_file(directory.join("steps.csv")).unwrap();
    let run = nomsens_in(&directory, &["assess", "table.toml", "-o", "out"]);
    assert_user_error(&run, &["steps.csv"]);
}

/// The shipped column example (`examples/column/`, written by `cargo run -p nomsens-cli
/// --example column_data -- examples/column`): a 3 × 3 DMC on its step-response table,
/// headed by the CVs' and MVs' tags (`TI205` for the data's `TI205.PV`), with a channel
/// left out. The plant's gain in TI205 ← FC102 is 2.5 times the table's: that CV degrades,
/// the channel is named first, and the CV without a mismatch in its row is negligible.
#[test]
fn the_column_example_names_its_mismatched_channel() {
    let directory = scratch("step-response-column");
    for name in ["column.toml", "model.csv", "run.csv"] {
        std::fs::copy(
            examples_dir().join("column").join(name),
            directory.join(name),
        )
        .unwrap();
    }
    let table = std::fs::read_to_string(directory.join("model.csv")).unwrap();
    assert!(table.starts_with("k,AI301:FC101,AI301:FC102,AI301:TC104,TI205:FC101,"));
    assert!(!table.lines().next().unwrap().contains("PDI110:FC101"));
    let run = nomsens_in(&directory, &["assess", "column.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let json = report(&directory.join("out"));
    let effect = |cv: usize| json["cvs"][cv]["effect"].as_str().unwrap().to_string();
    assert_eq!(effect(0), "negligible");
    assert_eq!(effect(1), "degrades");
    let first = &json["channels"][0];
    assert_eq!(
        (first["cv"].as_str(), first["mv"].as_str()),
        (Some("TI205.PV"), Some("FC102.OP"))
    );
    assert_eq!(json["n_samples"], 10_080);
}

/// Tags that hold a `:` themselves (`AREA1:TI101`): the channel's header is split where
/// both sides are the loop's names.
#[test]
fn tags_with_colons_are_split_where_both_sides_are_names() {
    let directory = m2f_copy("step-response-colons");
    edit(
        &directory.join("data.csv"),
        "t,r,u,y",
        "t,r,AREA1:FC101,AREA1:TI101",
    );
    let config = std::fs::read_to_string(directory.join("m2f.toml")).unwrap();
    let config = with_table(&config).replace(
        "path = \"data.csv\"",
        "path = \"data.csv\"\nu = \"AREA1:FC101\"\ny = \"AREA1:TI101\"",
    );
    std::fs::write(directory.join("table.toml"), config).unwrap();
    let model = DiscreteTfm::from(
        ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
            .unwrap()
            .zoh(15.0)
            .unwrap(),
    );
    let names: (&[&str], &[&str]) = (&["AREA1:TI101"], &["AREA1:FC101"]);
    write_table(&directory.join("steps.csv"), &model, names, 200, 0);
    let run = nomsens_in(&directory, &["assess", "table.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert_eq!(
        report(&directory.join("out"))["verdict"]["effect"],
        "degrades"
    );
}
