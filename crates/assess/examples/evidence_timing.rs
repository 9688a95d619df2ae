//! The Rust side of `benches/evidence_reference.py`: the bench's loop (tests/common's
//! `integral_loop`: the paper's model 3.04/(63.1 s + 1) at 15 s under integral control,
//! a plant with 40 % more gain, white measurement noise, a square-wave set-point) over `n`
//! samples, and `mismatch_evidence` on it, timed.
//!
//! ```text
//! evidence_timing <n> <runs> <product|default> [<data-prefix>]
//! ```
//!
//! `product` takes the product's settings (`EvidenceSettings::for_model` of the paper's
//! model), `default` the bench's (`EvidenceSettings::default()`). With a data prefix it
//! writes `<prefix>.f64` (r, u, y, ŷ, y0 one after the other, little-endian f64) and
//! `<prefix>.json` (n, S0's state-space matrices, the settings) for the numpy reference.
//! It prints one JSON line: the seconds of each run and the last run's evidence.
#![allow(clippy::print_stdout)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use nalgebra::DMatrix;
use nomsens_assess::{EvidenceSettings, NominalModel, RecordedLoop, mismatch_evidence};
use serde_json::json;

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "evidence_timing <n> <runs> <product|default> [<data-prefix>]";
    if args.len() < 3 {
        return Err(usage.into());
    }
    let n: usize = args[0].parse()?;
    let runs: usize = args[1].parse()?;
    let r: Vec<f64> = (0..n)
        .map(|k| if (k / 100) % 2 == 0 { 0.0 } else { 1.0 })
        .collect();
    let (u, y, model_output, y0, s0) = common::integral_loop(&r, 0.08, 1.4, 0.05, 5);
    let settings = match args[2].as_str() {
        "product" => {
            EvidenceSettings::for_model(&NominalModel::from_tf(&common::paper_model())?, n)?
        }
        "default" => EvidenceSettings::default(),
        _ => return Err(usage.into()),
    };
    if let Some(prefix) = args.get(3) {
        let bytes: Vec<u8> = [&r, &u, &y, &model_output, &y0]
            .iter()
            .flat_map(|s| s.iter().flat_map(|v| v.to_le_bytes()))
            .collect();
        std::fs::write(format!("{prefix}.f64"), bytes)?;
        let ss = s0.state_space().ok_or("S0 has no realisation")?;
        let meta = json!({
            "n": n,
            "s0": {"a": rows(ss.a()), "b": rows(ss.b()), "c": rows(ss.c()), "d": rows(ss.d())},
            "spectral_radius": s0.spectral_radius(),
            "settings": {
                "model_error_length": settings.model_error_length,
                "tail_functions": settings.tail_functions,
                "tail_pole": settings.tail_pole,
                "noise_order": settings.noise_order,
                "refinements": settings.refinements,
                "replicates": settings.replicates,
                "confidence": settings.confidence,
            },
        });
        std::fs::write(format!("{prefix}.json"), meta.to_string())?;
    }
    let record = RecordedLoop::new(&r, &u, &y, &model_output)?;
    let mut seconds = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs {
        let start = Instant::now();
        let evidence = mismatch_evidence(&record, &y0, &[n], &s0, &settings)?;
        seconds.push(start.elapsed().as_secs_f64());
        last = Some(evidence);
    }
    let evidence = last.ok_or("no run")?;
    println!(
        "{}",
        json!({
            "n": n,
            "seconds": seconds,
            "raw_index": evidence.raw_index(),
            "index": evidence.index(),
            "lower": evidence.lower(),
            "upper": evidence.upper(),
            "block_length": evidence.block_length(),
            "model_error_length": evidence.model_error_length(),
        })
    );
    Ok(())
}
