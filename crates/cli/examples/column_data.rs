//! Writes the step-response example (`examples/column/` at the workspace root): a column
//! section of 3 CVs and 3 MVs under a multivariable DMC whose model is a step-response
//! table, as DMC-type products export it.
//!
//! ```sh
//! cargo run -p nomsens-cli --example column_data -- examples/column
//! ```
//!
//! The model: first-order-plus-dead-time channels in minutes, sampled every minute; the
//! table `model.csv` holds their step responses over N = 90 samples (index `k` from 0),
//! one column per channel headed `CV:MV`, the CVs and MVs by their tags (`TI205` for the
//! data's `TI205.PV`), a channel without effect left out (the slowest channel, τ = 30
//! min, is cut at 95 % of its gain, as the controller holds it). The plant differs from the model
//! in one channel: the gain of `TI205:FC102` is 2.5 times the model's. A week of 1-min
//! data (10 080 samples): set-point steps on each CV every 6–9 hours, an output
//! disturbance per CV (AR(1) with a 60-min correlation time, σ 0.05) and white
//! measurement noise (σ 0.02), from stored seeds. Everything is deterministic.

mod support;

use std::fmt::Write as _;
use std::path::PathBuf;

use nalgebra::DMatrix;
use nomsens_mpc::{
    MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
    simulate_mimo_closed_loop,
};
use support::{Normal, fopdt_matrix, step_table};

const CVS: [&str; 3] = ["AI301", "TI205", "PDI110"];
const MVS: [&str; 3] = ["FC101", "FC102", "TC104"];
const N_SAMPLES: usize = 10_080;
const N_COEFFICIENTS: usize = 90;
/// (gain, time constant in min, dead time in min) per channel, rows CVs.
const CHANNELS: [[(f64, f64, f64); 3]; 3] = [
    [(0.8, 12.0, 2.0), (-0.5, 18.0, 4.0), (0.3, 8.0, 1.0)],
    [(0.4, 20.0, 3.0), (1.2, 30.0, 1.0), (-0.6, 10.0, 2.0)],
    [(0.0, 1.0, 0.0), (0.3, 6.0, 0.0), (0.9, 25.0, 3.0)],
];
/// The planted mismatch: the plant's gain in (CV, MV) is this many times the model's.
const MISMATCH: ((usize, usize), f64) = ((1, 1), 2.5);
const SEED: u64 = 0x636f_6c75_6d6e; // "column"

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let directory = PathBuf::from(std::env::args().nth(1).unwrap_or("examples/column".into()));
    std::fs::create_dir_all(&directory)?;
    let g0 = fopdt_matrix(&CHANNELS, &[], (0, 0), 1.0)?;
    // The table: s(0) = 0, then s(1..=N); a channel without effect has no column. The
    // controller runs on the table as the config reads it.
    let (table, table_model) = step_table(
        &g0,
        (&CVS, &MVS),
        N_COEFFICIENTS,
        |i, j| CHANNELS[i][j].0 != 0.0,
        &[],
    )?;
    std::fs::write(directory.join("model.csv"), &table)?;
    let dmc = MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 40,
            control_horizon: 6,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-3,
            cv_weights: vec![1.0, 2.0, 1.0],
            move_suppressions: vec![0.1, 0.1, 0.1],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: None,
        },
        &table_model,
    )?;
    let plant = fopdt_matrix(&CHANNELS, &[], MISMATCH.0, MISMATCH.1)?.to_ss()?;
    let mut normal = Normal(SEED);
    // Set-point steps every 6 to 9 hours per CV, levels within ±1.
    let mut r = DMatrix::zeros(N_SAMPLES, 3);
    for c in 0..3 {
        let (mut k, mut level) = (60 + 97 * c, 0.0);
        while k < N_SAMPLES {
            let hold = 360 + (normal.uniform() * 180.0) as usize;
            let next = ((normal.uniform() * 8.0).round() / 4.0 - 1.0).clamp(-1.0, 1.0);
            level = if next == level { -level } else { next };
            for t in k..(k + hold).min(N_SAMPLES) {
                r[(t, c)] = level;
            }
            k += hold;
        }
    }
    let phi = (-1.0f64 / 60.0).exp();
    let mut v = DMatrix::zeros(N_SAMPLES, 3);
    for c in 0..3 {
        let mut d = 0.0;
        for t in 0..N_SAMPLES {
            d = phi * d + 0.05 * (1.0 - phi * phi).sqrt() * normal.sample();
            v[(t, c)] = d + 0.02 * normal.sample();
        }
    }
    let run = simulate_mimo_closed_loop(&dmc, &plant, &r, Some(&v))?;
    let mut text = String::from("time");
    for cv in CVS {
        write!(text, ",{cv}.SP")?;
    }
    for mv in MVS {
        write!(text, ",{mv}.OP")?;
    }
    for cv in CVS {
        write!(text, ",{cv}.PV")?;
    }
    text.push('\n');
    for t in 0..N_SAMPLES {
        write!(text, "{t}")?;
        for c in 0..3 {
            write!(text, ",{}", r[(t, c)])?;
        }
        for j in 0..3 {
            write!(text, ",{:.6}", run.input[(t, j)])?;
        }
        for c in 0..3 {
            write!(text, ",{:.6}", run.output[(t, c)])?;
        }
        text.push('\n');
    }
    std::fs::write(directory.join("run.csv"), text)?;
    println!("wrote {}", directory.display());
    Ok(())
}
