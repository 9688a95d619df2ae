//! Writes the shipped M2F example's data (`examples/m2f/` at the workspace root): the
//! recorded loop and a simulation of the nominal loop.
//!
//! ```sh
//! cargo run -p nomsens-cli --example m2f_data -- examples/m2f
//! ```
//!
//! Scenario M2F of the paper: plant 3.04/(960 s² + 33 s + 1), controller model
//! 3.04/(63.1 s + 1), ts = 15 s, DMC with P = 32, M = 8, CV weight 550 (linear weights),
//! output bias, no preview. The paper's fast tuning (move suppression 100) makes this loop
//! unstable under either weight convention (docs/method.md §6), so the example uses the fast
//! tuning's move suppression as `cargo xtask reproduce-paper` calibrates it to Table 4,
//! read from `crates/scenarios/golden/summary.json`, and the reproduction's stored
//! set-point sequence (nomsens-scenarios `SetpointSequence::PAPER`). The recorded loop is
//! then the one the reproduction assesses, and the report's Ivar is the reproduction's.
//! Everything is deterministic: no random signal is used.
//!
//! With `--samples N` the set-point pattern repeats until N samples, for timing long
//! records (the 1e7-sample run is in the README's performance section).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};

const SAMPLE_TIME: f64 = 15.0;
const PAPER_MOVE_SUPPRESSION: f64 = 100.0;
/// nomsens-scenarios `SetpointSequence::PAPER`: 20 samples at zero, then each level held
/// for 200 samples.
const LEAD_IN: usize = 20;
const LEVELS: [f64; 6] = [1.0, -1.0, 0.5, 2.0, 0.0, 1.0];
const HOLD: usize = 200;

fn config(move_suppression: f64) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    }
}

/// The calibrated move suppression of the fast tuning, from the reproduction's golden file.
fn calibrated_fast_move_suppression() -> Result<f64, Box<dyn std::error::Error>> {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/golden/summary.json");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&golden)?)?;
    summary["calibration"]["fast"]
        .as_f64()
        .ok_or_else(|| format!("{} has no calibration.fast", golden.display()).into())
}

/// The set-point: the stored sequence, repeated (after the lead-in) up to `n_samples`.
fn setpoint(n_samples: usize) -> Vec<f64> {
    (0..n_samples)
        .map(|k| {
            if k < LEAD_IN {
                0.0
            } else {
                LEVELS[((k - LEAD_IN) / HOLD) % LEVELS.len()]
            }
        })
        .collect()
}

fn csv(columns: &[(&str, &[f64])]) -> Vec<u8> {
    let mut text = String::new();
    let names: Vec<&str> = columns.iter().map(|c| c.0).collect();
    let _ = writeln!(text, "{}", names.join(","));
    let mut bytes = text.into_bytes();
    let mut cell = String::new();
    for k in 0..columns[0].1.len() {
        for (index, column) in columns.iter().enumerate() {
            if index > 0 {
                bytes.push(b',');
            }
            // Rust's shortest round-trip form ("0", "1.5", "-0.6"): the data read back is
            // exactly the simulated data.
            cell.clear();
            let _ = write!(cell, "{}", column.1[k]);
            bytes.extend_from_slice(cell.as_bytes());
        }
        bytes.push(b'\n');
    }
    bytes
}

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut directory = PathBuf::from("examples/m2f");
    let mut n_samples = LEAD_IN + LEVELS.len() * HOLD;
    while let Some(arg) = args.next() {
        if arg == "--samples" {
            n_samples = args.next().ok_or("--samples needs a number")?.parse()?;
        } else {
            directory = PathBuf::from(arg);
        }
    }
    std::fs::create_dir_all(&directory)?;
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?.zoh(SAMPLE_TIME)?;
    let plant = ContinuousTf::new(vec![3.04], vec![960.0, 33.0, 1.0])?.zoh(SAMPLE_TIME)?;

    let literal = MimoDmc::siso(config(PAPER_MOVE_SUPPRESSION), &model)?;
    let literal_radius = literal.loop_spectral_radius(&plant.to_ss()?)?;
    let move_suppression = calibrated_fast_move_suppression()?;
    let dmc = MimoDmc::siso(config(move_suppression), &model)?;
    let radius = dmc.loop_spectral_radius(&plant.to_ss()?)?;
    println!(
        "move suppression {PAPER_MOVE_SUPPRESSION}: closed-loop spectral radius {literal_radius:.4}"
    );
    println!("move suppression {move_suppression}: closed-loop spectral radius {radius:.4}");

    let setpoint = setpoint(n_samples);
    let time: Vec<f64> = (0..setpoint.len())
        .map(|k| k as f64 * SAMPLE_TIME)
        .collect();
    let signals = ExternalSignals::setpoint_only(&setpoint);
    let measured = simulate_closed_loop(&dmc, &plant, &signals)?;
    let nominal = simulate_closed_loop(&dmc, &model, &signals)?;
    std::fs::write(
        directory.join("data.csv"),
        csv(&[
            ("t", &time),
            ("r", &setpoint),
            ("u", &measured.input),
            ("y", &measured.output),
        ]),
    )?;
    std::fs::write(
        directory.join("nominal.csv"),
        csv(&[
            ("t", &time),
            ("r", &setpoint),
            ("u", &nominal.input),
            ("y", &nominal.output),
        ]),
    )?;
    println!(
        "wrote {} samples to {}",
        setpoint.len(),
        directory.display()
    );
    Ok(())
}
