//! The multivariable config forms: a continuous transfer matrix with dead times under a
//! given linear controller (a decentralised PI), the MIMO DMC with per-CV and per-MV
//! lists, batches mixing them with SISO loops, and bad input in the new forms.

mod common;

use std::path::Path;

use common::*;
use nalgebra::DMatrix;
use nomsens_lti::{ContinuousTf, ContinuousTfm};
use serde_json::Value;

/// The Wood–Berry column in minutes, gains of channel `channel` scaled by `gain`.
fn wood_berry(channel: (usize, usize), gain: f64) -> ContinuousTfm {
    let mut k = [[12.8, -18.9], [6.6, -19.4]];
    k[channel.0][channel.1] *= gain;
    let fopdt = |k: f64, tau: f64, dead: f64| {
        ContinuousTf::new(vec![k], vec![tau, 1.0])
            .unwrap()
            .with_dead_time(dead)
            .unwrap()
    };
    ContinuousTfm::new(vec![
        vec![fopdt(k[0][0], 16.7, 1.0), fopdt(k[0][1], 21.0, 3.0)],
        vec![fopdt(k[1][0], 10.9, 7.0), fopdt(k[1][1], 14.4, 3.0)],
    ])
    .unwrap()
}

const N: usize = 3000;

/// Set-point steps on both CVs at different times.
fn set_points() -> DMatrix<f64> {
    DMatrix::from_fn(N, 2, |k, c| match c {
        0 => [0.0, 1.0, -0.5, 0.5, -1.0, 0.2, 0.8, -0.3][(k / 375).min(7)],
        _ => [0.0, 0.0, 1.0, -0.5, 0.3, -0.8, 0.6, 0.0, -0.4, 1.0][(k / 300).min(9)],
    })
}

/// Luyben's BLT tuning of the decentralised PI loops (u1 from e1, u2 from e2), discretised
/// at 1 min: xc(k+1) = xc + ts·(r − y), u = Kc/τI·xc + Kc·(r − y).
const KC: [f64; 2] = [0.375, -0.075];
const TAU_I: [f64; 2] = [8.29, 23.6];

/// White measurement noise of standard deviation `sigma` on both CVs, seeded.
fn noise(sigma: f64) -> DMatrix<f64> {
    let mut v = DMatrix::zeros(N, 2);
    for c in 0..2 {
        let column = nomsens_mpc::gaussian_noise(N, sigma, 7 + c as u64).unwrap();
        v.column_mut(c).copy_from_slice(&column);
    }
    v
}

/// The PI loop on the plant, from rest, with measurement noise `sigma`: (r, u, y), one
/// column per channel.
fn pi_loop(plant: &ContinuousTfm, sigma: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let v = noise(sigma);
    let ss = plant.zoh(1.0).unwrap().to_ss().unwrap();
    let r = set_points();
    let mut x = nalgebra::DVector::zeros(ss.n_states());
    let mut xc = [0.0; 2];
    let (mut u, mut y) = (DMatrix::zeros(N, 2), DMatrix::zeros(N, 2));
    for k in 0..N {
        let yk = ss.c() * &x + v.row(k).transpose();
        let mut uk = nalgebra::DVector::zeros(2);
        for i in 0..2 {
            let e = r[(k, i)] - yk[i];
            uk[i] = KC[i] / TAU_I[i] * xc[i] + KC[i] * e;
            xc[i] += e;
            y[(k, i)] = yk[i];
            u[(k, i)] = uk[i];
        }
        x = ss.a() * &x + ss.b() * &uk;
    }
    (r, u, y)
}

fn write_csv(path: &Path, r: &DMatrix<f64>, u: &DMatrix<f64>, y: &DMatrix<f64>) {
    let mut text = String::from("t,r1,r2,u1,u2,y1,y2\n");
    for k in 0..r.nrows() {
        text.push_str(&format!(
            "{k},{},{},{},{},{},{}\n",
            r[(k, 0)],
            r[(k, 1)],
            u[(k, 0)],
            u[(k, 1)],
            y[(k, 0)],
            y[(k, 1)]
        ));
    }
    std::fs::write(path, text).unwrap();
}

const HEADER: &str = "sample_time = 1.0\ntime_unit = \"min\"\n[data]\npath = \"run.csv\"\ntime = \"t\"\nr = [\"r1\", \"r2\"]\nu = [\"u1\", \"u2\"]\ny = [\"y1\", \"y2\"]\n";

const WOOD_BERRY_MODEL: &str = "[model]\nnum = [[[12.8], [-18.9]], [[6.6], [-19.4]]]\nden = [[[16.7, 1.0], [21.0, 1.0]], [[10.9, 1.0], [14.4, 1.0]]]\ndead_time = [[1.0, 3.0], [7.0, 3.0]]\n";

fn pi_controller() -> String {
    format!(
        "[nominal]\nsource = \"controller\"\n[nominal.controller]\na = [[1.0, 0.0], [0.0, 1.0]]\nb_r = [[1.0, 0.0], [0.0, 1.0]]\nb_y = [[-1.0, 0.0], [0.0, -1.0]]\nc = [[{}, 0.0], [0.0, {}]]\nd_r = [[{}, 0.0], [0.0, {}]]\nd_y = [[{}, 0.0], [0.0, {}]]\n",
        KC[0] / TAU_I[0],
        KC[1] / TAU_I[1],
        KC[0],
        KC[1],
        -KC[0],
        -KC[1]
    )
}

fn report(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// A scratch folder with `run.csv` of the PI loop on a plant and `loop.toml`.
fn pi_case(name: &str, channel: (usize, usize), gain: f64, sigma: f64) -> std::path::PathBuf {
    let directory = scratch(name);
    let (r, u, y) = pi_loop(&wood_berry(channel, gain), sigma);
    write_csv(&directory.join("run.csv"), &r, &u, &y);
    std::fs::write(
        directory.join("loop.toml"),
        format!("{HEADER}{WOOD_BERRY_MODEL}{}", pi_controller()),
    )
    .unwrap();
    directory
}

#[test]
fn transfer_matrix_and_given_controller() {
    // Plant = model, no noise: y0 = y exactly, Ivar = 1 on both CVs.
    let directory = pi_case("mimo-pi-perfect", (0, 0), 1.0, 0.0);
    let out = directory.join("out");
    let run = nomsens_in(&directory, &["assess", "loop.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let json = report(&out);
    for i in 0..2 {
        let ivar = json["cvs"][i]["ivar"].as_f64().unwrap();
        assert!((ivar - 1.0).abs() < 1e-9, "CV {i}: {ivar}");
    }
    assert_eq!(json["cvs"][0]["name"], "y1");
    assert_eq!(json["cvs"][1]["name"], "y2");
    let table = read_csv(&out.join("y0.csv"));
    for cv in ["y1", "y2"] {
        let (y, y0) = (column(&table, cv), column(&table, &format!("y0_{cv}")));
        let worst = y
            .iter()
            .zip(y0)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst < 1e-9, "{cv}: {worst}");
        assert!(table.0.contains(&format!("yhat_{cv}")));
    }
    // Mismatch in G21, with measurement noise: the channel is named first.
    let directory = pi_case("mimo-pi-g21", (1, 0), 1.8, 0.01);
    let run = nomsens_in(&directory, &["assess", "loop.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let json = report(&directory.join("out"));
    let first = &json["channels"][0];
    assert_eq!(
        (first["cv"].as_str(), first["mv"].as_str()),
        (Some("y2"), Some("u1")),
        "{json:#}"
    );
    // Ranked by harm: the matched Ivar a channel's error alone gives, furthest from one.
    let harms: Vec<f64> = json["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["harm"].as_f64().unwrap().ln().abs())
        .collect();
    assert!(harms.windows(2).all(|w| w[0] >= w[1]), "sorted: {harms:?}");
}

#[test]
fn mimo_dmc_with_lists() {
    let directory = scratch("mimo-dmc");
    let model = wood_berry((0, 0), 1.0).zoh(1.0).unwrap();
    let dmc = nomsens_mpc::MimoDmc::new(wood_berry_dmc_config(), &model).unwrap();
    let plant = wood_berry((0, 1), 0.6).zoh(1.0).unwrap().to_ss().unwrap();
    let r = set_points();
    let record =
        nomsens_mpc::simulate_mimo_closed_loop(&dmc, &plant, &r, Some(&noise(0.01))).unwrap();
    write_csv(
        &directory.join("run.csv"),
        &r,
        &record.input,
        &record.output,
    );
    let nominal = "[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 30\ncontrol_horizon = 5\nsettling_tolerance = 1e-3\ncv_weight = [1.0, 2.0]\nmove_suppression = [2.0, 3.0]\nweight_convention = \"linear\"\nu_min = [-10.0, -10.0]\nu_max = [10.0, 10.0]\n";
    std::fs::write(
        directory.join("loop.toml"),
        format!("{HEADER}{WOOD_BERRY_MODEL}{nominal}"),
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess", "loop.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let json = report(&directory.join("out"));
    let first = &json["channels"][0];
    assert_eq!(
        (first["cv"].as_str(), first["mv"].as_str()),
        (Some("y1"), Some("u2"))
    );
    assert_eq!(json["nominal"]["source"], "dmc");
    assert_eq!(json["data_quality"]["saturated_fraction"], 0.0);
    assert_eq!(json["data_quality"]["saturation_source"], "limits");
    // A batch of this loop, the TCLab run and the SISO example.
    let tclab = examples_dir().join("tclab");
    std::fs::copy(
        tclab.join("sp_cons_ml1.toml"),
        directory.join("sp_cons_ml1.toml"),
    )
    .unwrap();
    std::fs::create_dir_all(directory.join("runs")).unwrap();
    std::fs::copy(
        tclab.join("runs/sp_cons_ml1.csv"),
        directory.join("runs/sp_cons_ml1.csv"),
    )
    .unwrap();
    let m2f = examples_dir().join("m2f");
    for file in ["m2f.toml", "data.csv", "nominal.csv"] {
        std::fs::copy(m2f.join(file), directory.join(file)).unwrap();
    }
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"dmc\"\nconfig = \"loop.toml\"\n[[loop]]\nname = \"tclab\"\nconfig = \"sp_cons_ml1.toml\"\n[[loop]]\nname = \"siso\"\nconfig = \"m2f.toml\"\n",
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "-o", "batch"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let summary = std::fs::read_to_string(directory.join("batch/summary.csv")).unwrap();
    assert_eq!(summary.matches(",ok,").count(), 3, "{summary}");
    assert!(directory.join("batch/tclab/report.json").is_file());
}

/// Runs `loop.toml` with `from` replaced by `to` and expects exit 2 naming every fragment.
fn refuse(directory: &Path, from: &str, to: &str, fragments: &[&str]) {
    let good = std::fs::read_to_string(directory.join("loop.toml")).unwrap();
    assert!(good.contains(from), "{from}");
    std::fs::write(directory.join("bad.toml"), good.replacen(from, to, 1)).unwrap();
    let run = nomsens_in(directory, &["assess", "bad.toml", "-o", "bad-out"]);
    assert_user_error(&run, fragments);
    assert!(!directory.join("bad-out/report.json").exists());
}

#[test]
fn bad_input_in_the_new_forms() {
    let directory = pi_case("mimo-bad", (0, 0), 1.0, 0.0);
    // Shapes: the key and the expected shape.
    let good = std::fs::read_to_string(directory.join("loop.toml")).unwrap();
    let c_line = good.lines().find(|l| l.starts_with("c = ")).unwrap();
    refuse(
        &directory,
        c_line,
        "c = [[0.1, 0.0, 1.0], [0.0, 0.1, 1.0]]",
        &["nominal.controller.c", "2 × 2", "got 2 × 3"],
    );
    refuse(
        &directory,
        "b_r = [[1.0, 0.0], [0.0, 1.0]]",
        "b_r = [[1.0, 0.0], [0.0]]",
        &["nominal.controller.b_r", "ragged", "row 2"],
    );
    refuse(
        &directory,
        "r = [\"r1\", \"r2\"]",
        "r = [\"r1\"]",
        &["data.r", "1 set-point", "2 outputs"],
    );
    refuse(
        &directory,
        "dead_time = [[1.0, 3.0], [7.0, 3.0]]",
        "dead_time = [[1.0, 3.0]]",
        &["model.dead_time", "2 × 2"],
    );
    refuse(
        &directory,
        "num = [[[12.8], [-18.9]], [[6.6], [-19.4]]]",
        "num = [[[12.8], [-18.9]]]",
        &["model.num", "2 × 2"],
    );
    refuse(
        &directory,
        "d_y = [",
        "u_min = [0.0, 5.0]\nu_max = [1.0, 1.0]\nd_y = [",
        &["nominal.controller.u_min", "above u_max", "MV 2"],
    );
    refuse(
        &directory,
        "dead_time = [[1.0, 3.0], [7.0, 3.0]]",
        "dead_time = [[1.0, 3.0], [-7.0, 3.0]]",
        &["model.dead_time[2][1]", "non-negative"],
    );
    refuse(
        &directory,
        "u = [\"u1\", \"u2\"]",
        "u = [\"u1\", \"u3\"]",
        &["u3"],
    );
    // A controller that does not stabilise the model: unstable, with the radius.
    refuse(
        &directory,
        "d_y = [[-0.375, 0.0], [0.0, 0.075]]",
        "d_y = [[-40.0, 0.0], [0.0, 0.075]]",
        &["unstable", "spectral radius"],
    );
}
