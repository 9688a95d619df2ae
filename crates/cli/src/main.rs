//! The `nomsens` command: assess model–plant mismatch of an MPC loop from recorded data.
//!
//! A thin binary: it parses the command line with clap, calls `nomsens-files` (which reads
//! the files, runs `nomsens-pipeline` and writes the reports rendered by
//! `nomsens-report`), prints a summary, and maps every error to exit code 2 and one line
//! on stderr naming the file and the place; `--help` and `--version` exit with 0, and
//! `assess-batch` exits with 1 when the batch ran but some loops failed (their errors are
//! in `summary.csv`). Every config key is described in docs/config.md.
//!
//! ```text
//! nomsens init DATA.csv [-o CONFIG.toml] [--force] # a template config guessed from the CSV
//! nomsens assess CONFIG.toml [--out DIR]        # default DIR: ./nomsens-report
//! nomsens assess-batch MANIFEST.toml [--out DIR] # default DIR: ./nomsens-batch
//! nomsens discretize --num 3.04 --den 63.1 1 [--dead-time 30] --ts 15
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

/// Assess whether the model inside an MPC is still good enough for control, from the
/// loop's own closed-loop data (set-point r, input u, output y).
#[derive(Debug, Parser)]
#[command(
    name = "nomsens",
    version,
    about,
    long_about = None,
    propagate_version = true,
    after_help = "Start from your historian export: `nomsens init DATA.csv -o loop.toml` writes a commented config \
                  guessed from its header; fill in [model] and [nominal], then `nomsens assess loop.toml`. \
                  Every config key is described in docs/config.md."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Assess one loop from a TOML config; writes report.json, y0.csv, report.md, report.html.
    #[command(
        after_help = "Write a first config with `nomsens init DATA.csv -o CONFIG.toml`; the keys are described in docs/config.md."
    )]
    Assess {
        /// The assessment config (TOML); paths in it are relative to its directory.
        config: PathBuf,
        /// The output directory (created if needed).
        #[arg(long, short = 'o', default_value = "nomsens-report")]
        out: PathBuf,
    },
    /// Assess many loops in parallel from a manifest of loop tables (name, config).
    ///
    /// Exit code 0 when every loop was assessed, 1 when some failed (their errors are in
    /// the summary), 2 when the manifest itself is unusable.
    AssessBatch {
        /// The manifest (TOML): one "loop" table per loop, each with name and config.
        manifest: PathBuf,
        /// The output directory: one sub-directory per loop, plus summary.csv.
        #[arg(long, short = 'o', default_value = "nomsens-batch")]
        out: PathBuf,
    },
    /// Write a commented template config guessed from a CSV's header and first rows.
    ///
    /// The r, u, y, time and mode columns are guessed from their names (tags ending in
    /// .SP, .OP, .PV, MODE; every column of a role, so a multivariable export gives
    /// lists), the delimiter, decimal sign and a units row from the first rows, the sample
    /// time from the time column. The model and controller are left as placeholders to
    /// fill in; see docs/config.md.
    Init {
        /// The loop's CSV.
        data: PathBuf,
        /// Write the config to this file instead of stdout (never over an existing file
        /// without --force); the data path in it is relative to the file.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Replace the -o file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Print the ZOH discretisation of num(s)/den(s)·e^(−dead_time·s) as JSON.
    Discretize {
        /// Numerator coefficients, descending powers of s (space- or comma-separated).
        #[arg(long, required = true, num_args = 1.., value_delimiter = ',', allow_negative_numbers = true)]
        num: Vec<f64>,
        /// Denominator coefficients, descending powers of s (space- or comma-separated).
        #[arg(long, required = true, num_args = 1.., value_delimiter = ',', allow_negative_numbers = true)]
        den: Vec<f64>,
        /// Dead time in seconds.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        dead_time: f64,
        /// Sample time in seconds.
        #[arg(long, allow_negative_numbers = true)]
        ts: f64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(error) => {
            // One line: a person reads it, a script greps it. Our errors already include
            // their cause in their message, so the chain is not printed again.
            let message = format!("{error}").replace(['\n', '\r'], " ");
            #[allow(clippy::print_stderr)]
            {
                eprintln!("nomsens: error: {message}");
            }
            ExitCode::from(2)
        }
    }
}

/// Writes `text` to stdout. A closed pipe (`nomsens … | head`) ends the output quietly:
/// the reports are files, stdout is a summary for a person.
fn say(text: &str) -> Result<()> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(error) if error.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(error).context("cannot write to stdout")
        }
        _ => Ok(()),
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Discretize {
            num,
            den,
            dead_time,
            ts,
        } => {
            let discretized =
                nomsens_pipeline::discretize(&num, &den, dead_time, ts).map_err(|source| {
                    nomsens_files::Error::Pipeline {
                        path: "nomsens discretize".into(),
                        source,
                    }
                })?;
            let json = serde_json::to_string_pretty(&discretized)
                .context("cannot format the model as JSON")?;
            say(&format!("{json}\n"))?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Init {
            data,
            output,
            force,
        } => {
            let data_path = nomsens_files::init::data_path_for(&data, output.as_deref());
            let template = nomsens_files::init::guess(&data, &data_path)?.template();
            match output {
                Some(path) => {
                    nomsens_files::init::write_template(&path, &template, force)?;
                    say(&format!(
                        "wrote {}; fill in [model] and [nominal], then run nomsens assess {}\n",
                        path.display(),
                        path.display()
                    ))?;
                }
                None => say(&template)?,
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Assess { config, out } => {
            let written = nomsens_files::assess::assess_and_write(&config, &out)?;
            let mut text = nomsens_report::console_text(&written.report);
            text.push_str(&format!("wrote {}\n", out.join("report.html").display()));
            say(&text)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::AssessBatch { manifest, out } => {
            let n_loops = nomsens_files::load::read_manifest(&manifest)?.len();
            let bar = indicatif::ProgressBar::new(n_loops as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} loops, {elapsed} {msg}",
                )
                .context("progress bar template")?,
            );
            let outcomes = nomsens_files::batch::run_batch(&manifest, &out, &|name| {
                bar.set_message(name.to_string());
                bar.inc(1);
            })?;
            bar.finish_and_clear();
            let summary = nomsens_files::batch::summary_csv(&outcomes);
            nomsens_files::write::write_files(
                &out,
                &[(
                    "summary.csv",
                    nomsens_files::write::Contents::Bytes(&summary),
                )],
            )?;
            let n_failed = outcomes.iter().filter(|o| o.result.is_err()).count();
            say(&format!(
                "{}{} of {} loops assessed; summary in {}\n",
                nomsens_files::batch::summary_table(&outcomes),
                outcomes.len() - n_failed,
                outcomes.len(),
                out.join("summary.csv").display()
            ))?;
            // Some loops failed, the batch did not: a distinct code lets scripts tell.
            Ok(if n_failed == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
    }
}
