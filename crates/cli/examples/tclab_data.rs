//! Writes a long 2 × 2 record for timing the multivariable path end to end: the TCLab run
//! `sp_cons_ml1`'s offset-free LQ MPC (from `examples/tclab/runs/sp_cons_ml1.controller.json`)
//! on a plant whose input matrix is 20 % stronger than the model's, set-point steps on both
//! temperatures repeated up to N samples, a deterministic measurement noise, limits as
//! recorded. The config is the shipped one with the path changed.
//!
//! ```sh
//! cargo build --release -p nomsens-cli --bin nomsens --example tclab_data
//! target/release/examples/tclab_data --samples 10000000 /tmp/nomsens-tclab-1e7
//! target/release/nomsens assess /tmp/nomsens-tclab-1e7/loop.toml --out /tmp/nomsens-tclab-1e7/out
//! ```

use std::io::Write as _;
use std::path::PathBuf;

use nalgebra::{DMatrix, DVector};
use nomsens_mpc::{KalmanGain, LqMpc, LqMpcConfig};

fn matrix(value: &serde_json::Value) -> Result<DMatrix<f64>, Box<dyn std::error::Error>> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(value.clone())?;
    Ok(DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| {
        rows[i][j]
    }))
}

fn vector(value: &serde_json::Value) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    Ok(serde_json::from_value(value.clone())?)
}

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut directory = PathBuf::from("/tmp/nomsens-tclab");
    let mut n_samples = 100_000usize;
    while let Some(arg) = args.next() {
        if arg == "--samples" {
            n_samples = args.next().ok_or("--samples needs a number")?.parse()?;
        } else {
            directory = PathBuf::from(arg);
        }
    }
    std::fs::create_dir_all(&directory)?;
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/tclab");
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(
        examples.join("runs/sp_cons_ml1.controller.json"),
    )?)?;
    let (a, b, cc) = (matrix(&c["a"])?, matrix(&c["b"])?, matrix(&c["c"])?);
    let (u_offset, y_offset) = (vector(&c["u_offset"])?, vector(&c["y_offset"])?);
    let mpc = LqMpc::new(LqMpcConfig {
        a: a.clone(),
        b: b.clone(),
        c: cc.clone(),
        bd: matrix(&c["bd"])?,
        cd: matrix(&c["cd"])?,
        kalman_gain: KalmanGain::Given(matrix(&c["kalman_gain"])?),
        output_weight: matrix(&c["output_weight"])?,
        input_weight: matrix(&c["input_weight"])?,
        u_offset: u_offset.clone(),
        y_offset: y_offset.clone(),
        u_min: vector(&c["u_min"])?,
        u_max: vector(&c["u_max"])?,
        sample_time: 1.0,
    })?;
    let plant_b = &b * 1.2;
    let mut state = mpc.new_state();
    let mut x = DVector::zeros(a.nrows());
    let (mut u, mut y, mut r) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let levels = [
        [0.0, 0.0],
        [4.0, 0.0],
        [4.0, 3.0],
        [-2.0, 3.0],
        [-2.0, -3.0],
        [0.0, 1.0],
    ];
    let hold = 600;
    let mut noise_state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut noise = || {
        noise_state ^= noise_state << 13;
        noise_state ^= noise_state >> 7;
        noise_state ^= noise_state << 17;
        0.05 * ((noise_state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    };
    let file = std::fs::File::create(directory.join("run.csv"))?;
    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
    writeln!(out, "t,T1_sp,T2_sp,Q1,Q2,T1,T2")?;
    for k in 0..n_samples {
        let level = levels[(k / hold) % levels.len()];
        let measured = &cc * &x;
        for i in 0..2 {
            r[i] = y_offset[i] + level[i];
            y[i] = measured[i] + y_offset[i] + noise();
        }
        mpc.step(&state, &r, &mut u)?;
        mpc.update(&mut state, &u, &y)?;
        writeln!(
            out,
            "{k},{},{},{},{},{},{}",
            r[0], r[1], u[0], u[1], y[0], y[1]
        )?;
        let du = DVector::from_column_slice(&[u[0] - u_offset[0], u[1] - u_offset[1]]);
        x = &a * &x + &plant_b * du;
    }
    out.flush()?;
    let config = std::fs::read_to_string(examples.join("sp_cons_ml1.toml"))?
        .replace("runs/sp_cons_ml1.csv", "run.csv");
    std::fs::write(directory.join("loop.toml"), config)?;
    println!("wrote {} samples to {}", n_samples, directory.display());
    Ok(())
}
