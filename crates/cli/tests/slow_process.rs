//! Ordinary loops that used to take minutes: a slow process (τ = 2000 s at 15 s, so a
//! settled model horizon near 1850 samples) and a long fixed model horizon. Each must be
//! assessed within the guard's time and address-space limits.

mod common;

use common::*;

/// A 1220-sample record of the first-order plant 3.04/(2000 s + 1) at 15 s, driven by a
/// deterministic input, with set-point steps; and its config.
fn slow_loop(name: &str, dmc_extra: &str) -> std::path::PathBuf {
    let directory = scratch(name);
    let a = (-15.0f64 / 2000.0).exp();
    let b = 3.04 * (1.0 - a);
    let mut csv = String::from("t,r,u,y\n");
    let (mut y, mut u_previous) = (0.0f64, 0.0f64);
    for k in 0..1220 {
        y = a * y + b * u_previous;
        let r = if (k / 300) % 2 == 1 { 1.0 } else { 0.0 };
        let u = r / 3.04 * 1.5 + 0.05 * ((k as f64) * 0.37).sin();
        csv.push_str(&format!("{},{r},{u},{y}\n", 15 * k));
        u_previous = u;
    }
    std::fs::write(directory.join("data.csv"), csv).unwrap();
    std::fs::write(
        directory.join("slow.toml"),
        format!(
            "sample_time = 15.0\n[data]\npath = \"data.csv\"\n[model]\nnum = [3.04]\nden = [2000.0, 1.0]\n\
             [nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 32\ncontrol_horizon = 8\n\
             cv_weight = 550.0\nmove_suppression = 100.0\nweight_convention = \"linear\"\n{dmc_extra}\n"
        ),
    )
    .unwrap();
    directory
}

/// The exact S0 of this loop (settled horizon near 1850 samples at tolerance 1e-6) has no
/// low-order realisation: it must reach the filter in polynomial form, not be refused.
/// The record is the DMC (the config's tuning) against a mismatched plant
/// 3.5/(1600 s + 1), without disturbances, so the theorem says y0 is exactly the nominal
/// loop's output for the same set-point: checked to 1e-8 of the set-point's scale.
#[test]
fn a_slow_process_is_assessed_and_its_y0_is_the_nominal_response() {
    use nomsens_lti::ContinuousTf;
    use nomsens_mpc::{
        DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
        simulate_closed_loop,
    };
    let directory = slow_loop("slow_process", "");
    let zoh = |gain: f64, tau: f64| {
        ContinuousTf::new(vec![gain], vec![tau, 1.0])
            .and_then(|g| g.zoh(15.0))
            .unwrap()
    };
    let tuning = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 100.0,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    };
    let dmc = MimoDmc::siso(tuning, &zoh(3.04, 2000.0)).unwrap();
    let setpoint: Vec<f64> = (0..1220)
        .map(|k| [0.0, 1.0, -0.5, 2.0][(k / 300) % 4])
        .collect();
    let signals = ExternalSignals::setpoint_only(&setpoint);
    let plant = simulate_closed_loop(&dmc, &zoh(3.5, 1600.0), &signals).unwrap();
    let nominal = simulate_closed_loop(&dmc, dmc.model().element(0, 0), &signals).unwrap();
    let mut csv = String::from("t,r,u,y\n");
    for k in 0..setpoint.len() {
        csv.push_str(&format!(
            "{},{:e},{:e},{:e}\n",
            15 * k,
            setpoint[k],
            plant.input[k],
            plant.output[k]
        ));
    }
    std::fs::write(directory.join("data.csv"), csv).unwrap();

    let run = nomsens_guarded(&directory, &["assess", "slow.toml", "--out", "out"], 60);
    assert_eq!(assert_contract(&run, Some(&directory.join("out"))), 0);
    let table = read_csv(&directory.join("out/y0.csv"));
    let y0 = column(&table, "y0");
    let err = y0
        .iter()
        .zip(&nominal.output)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        err <= 1e-8 * 2.0,
        "y0 misses the nominal response by {err:e}"
    );
    // The mismatch is real: the recorded output is not the nominal one.
    let gap = plant
        .output
        .iter()
        .zip(&nominal.output)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        gap > 1e-2,
        "the plant's output differs from the nominal by {gap:e}"
    );
}

#[test]
fn a_long_fixed_model_horizon_is_assessed() {
    let directory = slow_loop("model_horizon_5000", "model_horizon = 5000");
    let run = nomsens_guarded(&directory, &["assess", "slow.toml", "--out", "out"], 60);
    assert_eq!(assert_contract(&run, Some(&directory.join("out"))), 0);
}

#[test]
fn a_dead_time_beyond_the_prediction_horizon_is_refused_at_once() {
    let directory = slow_loop("dead_time_beyond_p", "");
    edit(
        &directory.join("slow.toml"),
        "den = [2000.0, 1.0]",
        "den = [2000.0, 1.0]\ndead_time = 45000.0",
    );
    let run = nomsens_guarded(&directory, &["assess", "slow.toml", "--out", "out"], 20);
    assert_user_error(&run, &["prediction_horizon"]);
}

/// One integrator is a level (tests/integrating.rs); two are refused by name.
#[test]
fn a_doubly_integrating_model_is_named() {
    let directory = slow_loop("integrator", "");
    edit(
        &directory.join("slow.toml"),
        "den = [2000.0, 1.0]",
        "den = [2000.0, 1.0, 0.0, 0.0]",
    );
    let run = nomsens_guarded(&directory, &["assess", "slow.toml", "--out", "out"], 20);
    assert_user_error(&run, &["integrat"]);
}
