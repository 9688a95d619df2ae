//! Writes the industrial-shaped example (`examples/unit/` at the workspace root): a column
//! section of 5 CVs (one of them a level), 3 MVs and one measured disturbance under a
//! multivariable DMC with feedforward, two CVs in zone control, MV limits that bind, its
//! model a step-response table, exported as a historian would (ISO time stamps, a units
//! row, engineering units).
//!
//! ```sh
//! cargo run -p nomsens-cli --example unit_data -- examples/unit
//! ```
//!
//! The loop (1-min samples, a week, 10 080 rows): CVs `AI301.PV` and `AI302.PV` (top and
//! bottoms compositions, at their set-points `AI301.SP`, `AI302.SP`), `TI205.PV` (a tray
//! temperature) and `PDI110.PV` (the column's pressure drop), both kept within zones whose
//! limits (`TI205.LO`/`.HI`, `PDI110.LO`/`.HI`) the operators move every 3–5 hours; MVs
//! `FC101.OP` (reflux), `FC102.OP` (reboiler steam) and `TC104.OP` (feed preheat); the DV
//! `FI200.PV` (feed flow), which steps about eight times a week. The steam's and the
//! reflux's upper limits (`u_max`) bind for part of the week. The model, `model.csv`, holds each
//! channel's step response over N = 90 samples, the DV's channels headed `CV:FI200` beside
//! the MVs'. The plant differs from the model in one channel: the gain of `TI205:FC102` is
//! 2 times the model's. Disturbances: an AR(1) per CV (60-min correlation) and white
//! measurement noise, from a stored seed. Everything is deterministic.
//!
//! The fifth CV, `LI120.PV`, is the reflux drum's level: it integrates (the steam's vapour
//! fills the drum, the reflux drains it), its set-point `LI120.SP` moves every 3–5 hours,
//! its disturbance is an unmeasured inflow that ramps it, and the table's level channels
//! ramp beyond N at their last slope (`[model] integrating`).

mod support;

use std::fmt::Write as _;
use std::path::PathBuf;

use nalgebra::{DMatrix, DVector};
use nomsens_lti::DiscreteTfm;
use nomsens_mpc::{
    Bounds, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
};
use support::{Normal, fopdt_matrix, step_table};

const CVS: [&str; 5] = ["AI301", "TI205", "PDI110", "AI302", "LI120"];
/// Which CVs integrate: the drum level.
const INTEGRATING: [bool; 5] = [false, false, false, false, true];
const MVS: [&str; 3] = ["FC101", "FC102", "TC104"];
const DV: &str = "FI200";
const N_SAMPLES: usize = 10_080;
const N_COEFFICIENTS: usize = 90;
/// (gain, time constant in min, dead time in min) per channel, rows CVs, columns the MVs
/// and then the DV; the level's gains per minute (it integrates).
const CHANNELS: [[(f64, f64, f64); 4]; 5] = [
    [
        (0.8, 12.0, 2.0),
        (-0.5, 18.0, 4.0),
        (0.0, 1.0, 0.0),
        (0.4, 15.0, 3.0),
    ],
    [
        (-0.4, 20.0, 3.0),
        (1.2, 25.0, 1.0),
        (0.6, 10.0, 2.0),
        (-0.5, 20.0, 2.0),
    ],
    [
        (0.3, 6.0, 0.0),
        (0.9, 15.0, 1.0),
        (0.0, 1.0, 0.0),
        (0.6, 10.0, 1.0),
    ],
    [
        (-0.6, 15.0, 2.0),
        (0.7, 20.0, 3.0),
        (0.0, 1.0, 0.0),
        (0.3, 18.0, 2.0),
    ],
    [
        (-0.04, 3.0, 1.0),
        (0.05, 5.0, 1.0),
        (0.0, 1.0, 0.0),
        (0.0, 1.0, 0.0),
    ],
];
/// The operating point: the MVs', the CVs' and the DV's.
const U_OFFSET: [f64; 3] = [42.0, 54.0, 30.0];
const Y_OFFSET: [f64; 5] = [96.5, 181.0, 0.45, 2.5, 50.0];
const D_OFFSET: f64 = 120.0;
/// The MVs' upper limits, in their units (the reflux's and the steam's bind for part of
/// the week).
const U_MAX: [f64; 3] = [42.6, 54.6, f64::INFINITY];
/// The planted mismatch: the plant's gain in (CV, MV) is this many times the model's.
const MISMATCH: ((usize, usize), f64) = ((1, 1), 2.0);
const SEED: u64 = 0x756e_6974; // "unit"

/// Columns `from..to` of `tfm`.
fn columns(tfm: &DiscreteTfm, from: usize, to: usize) -> Result<DiscreteTfm, nomsens_lti::Error> {
    DiscreteTfm::new(
        (0..tfm.shape().0)
            .map(|i| (from..to).map(|j| tfm.element(i, j).clone()).collect())
            .collect(),
    )
}

/// A level that steps every `hold.0`–`hold.1` samples to a level in `range`, from `first`.
fn steps(normal: &mut Normal, first: usize, hold: (usize, usize), range: (f64, f64)) -> Vec<f64> {
    let mut out = vec![0.0; N_SAMPLES];
    let (mut k, mut level) = (first, 0.0);
    while k < N_SAMPLES {
        let length = hold.0 + (normal.uniform() * (hold.1 - hold.0) as f64) as usize;
        level = range.0 + normal.uniform() * (range.1 - range.0);
        for slot in out.iter_mut().take((k + length).min(N_SAMPLES)).skip(k) {
            *slot = level;
        }
        k += length;
    }
    let _ = level;
    out
}

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let directory = PathBuf::from(std::env::args().nth(1).unwrap_or("examples/unit".into()));
    std::fs::create_dir_all(&directory)?;
    let g0 = fopdt_matrix(&CHANNELS, &INTEGRATING, (0, 0), 1.0)?;
    // The table: s(0) = 0, then s(1..=N); a channel without effect has no column.
    let inputs: Vec<&str> = MVS.iter().copied().chain([DV]).collect();
    let (table, table_model) = step_table(
        &g0,
        (&CVS, &inputs),
        N_COEFFICIENTS,
        |i, j| CHANNELS[i][j].0 != 0.0,
        &INTEGRATING,
    )?;
    let p = CVS.len();
    std::fs::write(directory.join("model.csv"), &table)?;
    let m = MVS.len();
    let constraints = MimoConstraints::inputs_only(
        (0..m)
            .map(|j| Bounds::new(f64::NEG_INFINITY, U_MAX[j] - U_OFFSET[j]))
            .collect(),
        vec![Bounds::UNBOUNDED; m],
        p,
    );
    let dmc = MimoDmc::with_measured_disturbances(
        MimoDmcConfig {
            prediction_horizon: 40,
            control_horizon: 6,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-3,
            cv_weights: vec![1.0, 2.0, 1.0, 1.0, 1.0],
            move_suppressions: vec![0.2, 0.2, 0.2],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: Some(constraints),
        },
        &columns(&table_model, 0, m)?,
        &columns(&table_model, m, m + 1)?,
    )?;
    let plant = fopdt_matrix(&CHANNELS, &INTEGRATING, MISMATCH.0, MISMATCH.1)?.to_ss()?;
    let mut normal = Normal(SEED);
    // The compositions' set-points and the zones' centres step every 3–5 hours, the
    // zones' half widths 0.1 °C and 0.02 bar; the feed steps about eight times a
    // week.
    let set_point = steps(&mut normal, 60, (180, 300), (-1.0, 1.0));
    let temperature = steps(&mut normal, 200, (180, 300), (-1.0, 1.0));
    let pressure = steps(&mut normal, 330, (180, 300), (-0.08, 0.08));
    let bottoms = steps(&mut normal, 130, (180, 300), (-0.5, 0.5));
    let feed = steps(&mut normal, 500, (900, 1500), (-1.5, 1.5));
    let level = steps(&mut normal, 90, (180, 300), (-3.0, 3.0));
    let half_width = [0.0, 0.1, 0.02, 0.0, 0.0];
    let centre = |k: usize| {
        [
            set_point[k],
            temperature[k],
            pressure[k],
            bottoms[k],
            level[k],
        ]
    };
    let phi = (-1.0f64 / 60.0).exp();
    let size = [0.03, 0.1, 0.01, 0.02, 0.003];
    let mut v = DMatrix::zeros(N_SAMPLES, p);
    for c in 0..p {
        // An AR(1) per CV; the level's is an inflow, which it integrates (from rest).
        let (mut d, mut integrated) = (0.0, 0.0);
        for t in 0..N_SAMPLES {
            d = phi * d + size[c] * (1.0 - phi * phi).sqrt() * normal.sample();
            let disturbance = match INTEGRATING[c] {
                true => {
                    let before = integrated;
                    integrated += d;
                    before
                }
                false => d,
            };
            v[(t, c)] = disturbance + 0.2 * size[c].max(0.02) * normal.sample();
        }
    }
    // The loop on the plant, and on the table's own plant (the truth's nominal twin).
    let run = |plant: &nomsens_lti::DiscreteSs| -> Result<(DMatrix<f64>, DMatrix<f64>), Box<dyn std::error::Error>> {
        let mut state = dmc.new_state()?;
        let mut x = DVector::zeros(plant.n_states());
        let (mut u, mut y) = (DMatrix::zeros(N_SAMPLES, m), DMatrix::zeros(N_SAMPLES, p));
        let mut inputs_now = DVector::zeros(m + 1);
        for k in 0..N_SAMPLES {
            let measured = plant.c() * &x;
            let yk: Vec<f64> = (0..p).map(|i| measured[i] + v[(k, i)]).collect();
            let zones: Vec<Bounds> = (0..p)
                .map(|i| Bounds::new(centre(k)[i] - half_width[i], centre(k)[i] + half_width[i]))
                .collect();
            let uk = dmc.step_in_zones(&mut state, &yk, &[feed[k]], &zones)?;
            for j in 0..m {
                u[(k, j)] = uk[j];
                inputs_now[j] = uk[j];
            }
            inputs_now[m] = feed[k];
            for i in 0..p {
                y[(k, i)] = yk[i];
            }
            x = plant.a() * &x + plant.b() * &inputs_now;
        }
        Ok((u, y))
    };
    let (u, y) = run(&plant)?;
    let (_, y_nominal) = run(&table_model.compact_ss(1e-9)?)?;
    let error = |y: &DMatrix<f64>, i: usize| -> Vec<f64> {
        (0..N_SAMPLES)
            .map(|k| {
                let (lo, hi) = (centre(k)[i] - half_width[i], centre(k)[i] + half_width[i]);
                y[(k, i)] - y[(k, i)].clamp(lo, hi)
            })
            .collect()
    };
    let variance = |e: &[f64]| {
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64
    };
    let truth: Vec<f64> = (0..p)
        .map(|i| variance(&error(&y, i)) / variance(&error(&y_nominal, i)))
        .collect();
    let at_limit = (0..N_SAMPLES)
        .filter(|&k| (0..m).any(|j| u[(k, j)] >= U_MAX[j] - U_OFFSET[j] - 1e-6))
        .count() as f64
        / N_SAMPLES as f64;
    let mut text = String::from(
        "Timestamp,AI301.SP,AI302.SP,LI120.SP,TI205.LO,TI205.HI,PDI110.LO,PDI110.HI,FC101.OP,FC102.OP,TC104.OP,FI200.PV,AI301.PV,TI205.PV,PDI110.PV,AI302.PV,LI120.PV\n",
    );
    text.push_str(",mol%,mol%,%,degC,degC,bar,bar,%,%,%,t/h,mol%,degC,bar,mol%,%\n");
    for k in 0..N_SAMPLES {
        let (day, minute) = (2 + k / 1440, k % 1440);
        write!(
            text,
            "2026-11-{day:02}T{:02}:{:02}:00",
            minute / 60,
            minute % 60
        )?;
        write!(text, ",{:.4}", set_point[k] + Y_OFFSET[0])?;
        write!(text, ",{:.4}", bottoms[k] + Y_OFFSET[3])?;
        write!(text, ",{:.4}", level[k] + Y_OFFSET[4])?;
        for i in 1..3 {
            let c = centre(k)[i] + Y_OFFSET[i];
            write!(text, ",{:.4},{:.4}", c - half_width[i], c + half_width[i])?;
        }
        for j in 0..m {
            write!(text, ",{:.4}", u[(k, j)] + U_OFFSET[j])?;
        }
        write!(text, ",{:.4}", feed[k] + D_OFFSET)?;
        for i in 0..p {
            write!(text, ",{:.5}", y[(k, i)] + Y_OFFSET[i])?;
        }
        text.push('\n');
    }
    std::fs::write(directory.join("unit.csv"), text)?;
    println!(
        "wrote {} (an MV at its limit on {:.1} % of the samples; the true index per CV {truth:.3?})",
        directory.display(),
        100.0 * at_limit
    );
    Ok(())
}
