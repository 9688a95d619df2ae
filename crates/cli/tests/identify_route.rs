//! The paper's recommended route: S0 = 1 − T0 with T0 identified (orders selected
//! automatically) from a noise-free nominal closed-loop simulation. Its Ivar must agree
//! with that of the exact S0 to 1e-6 (relative), on the paper's M2F loop and on a loop
//! with a fractional plant dead time and a coloured output disturbance.

mod common;

use common::*;
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};

/// Ivar of `config` in `directory`.
#[track_caller]
fn ivar(directory: &std::path::Path, config: &str) -> f64 {
    let out = format!("out-{config}");
    let run = nomsens_in(directory, &["assess", config, "--out", &out]);
    assert_eq!(run.status.code(), Some(0), "{config}: {}", stderr(&run));
    let text = std::fs::read_to_string(directory.join(&out).join("report.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["cvs"][0]["ivar"].as_f64().expect("a defined Ivar")
}

#[test]
fn m2f_with_orders_omitted_matches_the_exact_s0() {
    let directory = m2f_copy("identify_route_m2f");
    let config = directory.join("m2f-identify.toml");
    edit(&config, "max_order = 4", "");
    let identified = ivar(&directory, "m2f-identify.toml");
    let exact = ivar(&directory, "m2f.toml");
    assert!(
        (identified - exact).abs() <= 1e-6 * exact,
        "identified {identified}, exact {exact}"
    );
}

fn csv(columns: &[(&str, &[f64])]) -> String {
    let mut text = columns.iter().map(|c| c.0).collect::<Vec<_>>().join(",") + "\n";
    for k in 0..columns[0].1.len() {
        let row: Vec<String> = columns.iter().map(|c| format!("{:e}", c.1[k])).collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}

#[test]
fn fractional_dead_time_and_coloured_disturbance_match_the_exact_s0() {
    let ts = 15.0;
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .and_then(|g| g.with_dead_time(15.0))
        .and_then(|g| g.zoh(ts))
        .unwrap();
    // 1.5 samples of dead time: the plant's delay is fractional.
    let plant = ContinuousTf::new(vec![3.3], vec![70.0, 1.0])
        .and_then(|g| g.with_dead_time(22.5))
        .and_then(|g| g.zoh(ts))
        .unwrap();
    let tuning = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-12,
        cv_weight: 550.0,
        move_suppression: 50000.0,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    };
    let dmc = MimoDmc::siso(tuning, &model).unwrap();
    let n = 1500;
    let setpoint: Vec<f64> = (0..n)
        .map(|k| [0.0, 1.0, -0.5, 2.0, 0.5][(k / 300) % 5])
        .collect();
    // A coloured disturbance: white numbers from a fixed linear congruential generator,
    // through 1/(1 − 0.95 z⁻¹).
    let mut state = 12345u64;
    let mut level = 0.0;
    let disturbance: Vec<f64> = (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let white = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            level = 0.95 * level + 0.05 * white;
            level
        })
        .collect();
    let measured = simulate_closed_loop(
        &dmc,
        &plant,
        &ExternalSignals {
            setpoint: &setpoint,
            output_disturbance: Some(&disturbance),
            measurement_noise: None,
        },
    )
    .unwrap();
    let nominal =
        simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&setpoint)).unwrap();
    let directory = scratch("identify_route_fractional");
    std::fs::write(
        directory.join("data.csv"),
        csv(&[
            ("r", &setpoint),
            ("u", &measured.input),
            ("y", &measured.output),
        ]),
    )
    .unwrap();
    std::fs::write(
        directory.join("nominal.csv"),
        csv(&[("r", &setpoint), ("y", &nominal.output)]),
    )
    .unwrap();
    let common = "sample_time = 15.0\n[data]\npath = \"data.csv\"\n[model]\nnum = [3.04]\nden = [63.1, 1.0]\ndead_time = 15.0\n[assess]\nacf_lags = 40\n";
    std::fs::write(
        directory.join("exact.toml"),
        format!(
            "{common}[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 32\ncontrol_horizon = 8\n\
             settling_tolerance = 1e-12\ncv_weight = 550.0\nmove_suppression = 50000.0\nweight_convention = \"linear\"\n"
        ),
    )
    .unwrap();
    std::fs::write(
        directory.join("identify.toml"),
        format!(
            "{common}[nominal]\nsource = \"identify\"\n[nominal.identify]\npath = \"nominal.csv\"\n"
        ),
    )
    .unwrap();
    let exact = ivar(&directory, "exact.toml");
    let identified = ivar(&directory, "identify.toml");
    assert!(
        (identified - exact).abs() <= 1e-6 * exact,
        "identified {identified}, exact {exact}"
    );
}
