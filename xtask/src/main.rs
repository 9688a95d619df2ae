//! Project automation: `cargo xtask <command>`.
//!
//! - `reproduce-paper [--out DIR] [--check] [--bless]`: the paper's tables and figures
//!   from scratch (see `reproduce.rs`).
//! - `golden [--check]`: run every reference-vector generator `crates/*/tests/data/gen_*.py`
//!   (Python with numpy, scipy, python-control and mpmath). Without `--check` it rewrites
//!   the committed vectors; with `--check` it runs each generator in a scratch copy of its
//!   folder and fails when any output differs from the committed file.
//! - `calibrate [--quick] [--class NAME] [--loop NAME] [--check] [--out DIR]`: the
//!   calibration study of the verdict (see `calibrate.rs`).
//! - `mimo-study [--quick] [--plant wood-berry|shell] [--controller dmc|lq] [--out DIR]`: the multivariable case
//!   study (see `mimo_study.rs`), or one plant's part of it;
//!   fails when localisation misses a mismatched channel.
//! - `soak [--loops N] [--files F] [--singles K]`: `nomsens assess-batch` over N generated
//!   loops in one process, its memory sampled (see `soak.rs` and docs/fuzzing.md).
//! - `tidy`: what ARCHITECTURE.md says about the workspace, checked (the crate graph, no
//!   file system in the library crates, file lengths, no figures in doc comments, every
//!   example config parses); `cargo test` runs it (see `tidy.rs`).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

mod calibrate;
mod figures;
mod golden;
mod mimo_study;
mod reproduce;
mod soak;
mod tidy;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root()?;
    match args.first().map(String::as_str) {
        Some("calibrate") => calibrate::run(&calibrate::Options::parse(&root, &args[1..])?),
        Some("golden") => golden::run(&root, args.iter().any(|a| a == "--check")),
        Some("mimo-study") => {
            let options = mimo_study::Options::parse(&root, &args[1..])?;
            mimo_study::run(&options)
        }
        Some("reproduce-paper") => {
            let options = reproduce::Options::parse(&root, &args[1..])?;
            reproduce::run(&root, &options)
        }
        Some("soak") => soak::run(&root, &soak::Options::parse(&args[1..])?),
        Some("tidy") => tidy::run(&root),
        Some("--help") | Some("-h") | None => {
            print_help();
            Ok(())
        }
        Some(other) => {
            print_help();
            bail!("unknown xtask command {other:?}")
        }
    }
}

#[allow(clippy::print_stdout)]
fn print_help() {
    println!(
        "cargo xtask <command>\n\n\
         commands:\n  \
         reproduce-paper [--out DIR] [--check] [--bless]\n      \
             the paper's tables and figures from scratch (default DIR: target/paper);\n      \
             --check fails when the numbers drift from crates/scenarios/golden/summary.json,\n      \
             --bless rewrites that record\n  \
         calibrate [--quick] [--class NAME] [--loop NAME] [--check] [--out DIR]\n      \
             the calibration study of the verdict: coverage, false verdicts, power,\n      \
             localisation per disturbance class and loop (default DIR: target/calibration)\n  \
         golden [--check]   regenerate (or check) the committed reference vectors\n  \
         mimo-study [--quick] [--plant wood-berry|shell] [--controller dmc|lq] [--out DIR]\n      \
             single-channel mismatches of Wood–Berry and the Shell 3 × 3 under MIMO DMC and\n      \
             offset-free LQ: per-CV Ivar and localisation (default DIR: target/mimo-study)\n  \
         soak [--loops N] [--files F] [--singles K]\n      \
             assess-batch over N generated loops (default 10000) in one process,\n      \
             failing on RSS growth or on results that differ from single runs\n  \
         tidy               check what ARCHITECTURE.md says (cargo test runs it)"
    );
}

fn workspace_root() -> Result<PathBuf> {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    manifest
        .parent()
        .map(Path::to_path_buf)
        .context("xtask lives one level below the workspace root")
}

/// Runs a command, failing with its name when it cannot start or exits non-zero.
pub(crate) fn run_checked(cmd: &mut Command) -> Result<()> {
    let status = cmd
        .status()
        .with_context(|| format!("cannot run {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}
