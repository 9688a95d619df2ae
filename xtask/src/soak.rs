//! `cargo xtask soak [--loops N] [--files F] [--singles K]`: `nomsens assess-batch` (the
//! release binary) over N generated SISO loops in one process, watching its memory.
//!
//! F distinct records (default 60, 1e4–1e5 samples each, deterministic; three of them with
//! bad data) and four config variants per record are written under `target/soak/`; the
//! manifest's N loops (default 10 000) share them, so many loops have identical inputs.
//! While the batch runs, its resident set (`VmRSS` of `/proc/<pid>/status`) is sampled
//! every half second, and each loop's finished output directory is deleted (a loop's
//! `y0.csv` repeats its record, so 10 000 of them would fill the disk). The soak fails when
//! - the largest RSS of the last (or the middle) tenth of the samples exceeds that of the
//!   first tenth by more than [`MAX_RSS_GROWTH`]: memory grows with the number of loops;
//! - a loop on good data failed, or a loop on bad data did not, or `summary.csv` does not
//!   list every loop;
//! - loops with the same config disagree in any summary field;
//! - for K loops (default 20, some on bad data), `nomsens assess` run on its own gives
//!   other numbers (n_samples, Ivar, effect; bit for bit) or another error than the batch.
//!
//! It prints the RSS curve (first, middle, last tenth) and the total time.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail, ensure};
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};

use crate::run_checked;

/// The largest growth of the peak RSS from the first tenth of the run to the middle or the
/// last tenth (20 %).
const MAX_RSS_GROWTH: f64 = 0.20;

/// The RSS samples a verdict on growth needs (a minute at two per second).
const MIN_RSS_SAMPLES: usize = 120;

/// How often the RSS is sampled.
const SAMPLE_PERIOD: Duration = Duration::from_millis(500);

/// The config variants written for each record.
const VARIANTS: usize = 4;

/// The sample time of every generated loop, in seconds.
const SAMPLE_TIME: f64 = 15.0;

/// The outputs of a finished loop; its directory is deleted once all four exist.
const OUTPUT_FILES: [&str; 4] = ["y0.csv", "report.md", "report.html", "report.json"];

/// The soak's settings.
#[derive(Debug)]
pub(crate) struct Options {
    loops: usize,
    files: usize,
    singles: usize,
}

impl Options {
    pub(crate) fn parse(args: &[String]) -> Result<Self> {
        let mut options = Self {
            loops: 10_000,
            files: 60,
            singles: 20,
        };
        let mut args = args.iter();
        while let Some(arg) = args.next() {
            let mut value = |name: &str| -> Result<usize> {
                args.next()
                    .with_context(|| format!("{name} needs a number"))?
                    .parse()
                    .with_context(|| format!("{name} needs a whole number"))
            };
            match arg.as_str() {
                "--loops" => options.loops = value("--loops")?,
                "--files" => options.files = value("--files")?,
                "--singles" => options.singles = value("--singles")?,
                other => bail!("unknown soak option {other:?}"),
            }
        }
        ensure!(options.loops > 0, "--loops must be at least 1");
        ensure!(
            options.files > BAD_KINDS.len(),
            "--files must be more than {}",
            BAD_KINDS.len()
        );
        Ok(options)
    }
}

/// A deterministic stream of pseudo-random numbers (SplitMix64), so the records and the
/// manifest are the same on every run without a dependency.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// What is wrong with a bad record, written over the last files.
#[derive(Debug, Clone, Copy, PartialEq)]
enum BadKind {
    /// A cell that is not a number, in the middle: an error (`bad_values = "error"`).
    TextCell,
    /// No column `y`: an error.
    MissingColumn,
    /// NaN cells in the middle, read with `bad_values = "drop_segment"`: two segments,
    /// assessed.
    NanCells,
}

const BAD_KINDS: [BadKind; 3] = [BadKind::TextCell, BadKind::MissingColumn, BadKind::NanCells];

impl BadKind {
    fn fails(self) -> bool {
        !matches!(self, Self::NanCells)
    }
}

/// One generated record.
#[derive(Debug)]
struct Record {
    path: PathBuf,
    bad: Option<BadKind>,
}

fn dmc_config() -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 2000.0,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    }
}

/// Writes record `index` (1e4–1e5 samples of a DMC loop on a plant near its model, with
/// measurement noise and set-point steps).
fn write_record(dir: &Path, index: usize, bad: Option<BadKind>) -> Result<Record> {
    let mut rng = SplitMix(0x50a4_0000 + index as u64);
    let n_samples = 10_000 + rng.below(90_001);
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?.zoh(SAMPLE_TIME)?;
    let gain = 3.04 * (0.8 + 0.45 * rng.uniform());
    let lag = 63.1 * (0.7 + 0.7 * rng.uniform());
    let plant = ContinuousTf::new(vec![gain], vec![lag, 1.0])?.zoh(SAMPLE_TIME)?;
    let dmc = MimoDmc::siso(dmc_config(), &model)?;
    let mut level = 0.0;
    let setpoint: Vec<f64> = (0..n_samples)
        .map(|k| {
            if k >= 20 && k % 200 == 20 {
                level = (rng.uniform() * 4.0 - 2.0).round() / 2.0;
            }
            level
        })
        .collect();
    let noise: Vec<f64> = (0..n_samples).map(|_| 0.02 * rng.normal()).collect();
    let signals = ExternalSignals {
        setpoint: &setpoint,
        output_disturbance: None,
        measurement_noise: Some(&noise),
    };
    let record = simulate_closed_loop(&dmc, &plant, &signals)?;
    let header = if bad == Some(BadKind::MissingColumn) {
        "t,r,u,level"
    } else {
        "t,r,u,y"
    };
    let mut text = String::with_capacity(n_samples * 48);
    text.push_str(header);
    text.push('\n');
    for k in 0..n_samples {
        let y = record.output[k];
        let _ = match bad {
            Some(BadKind::TextCell) if k == n_samples / 2 => {
                writeln!(
                    text,
                    "{},{},{},n/a",
                    k as f64 * SAMPLE_TIME,
                    setpoint[k],
                    record.input[k]
                )
            }
            Some(BadKind::NanCells) if (n_samples / 2..n_samples / 2 + 3).contains(&k) => {
                writeln!(
                    text,
                    "{},{},{},NaN",
                    k as f64 * SAMPLE_TIME,
                    setpoint[k],
                    record.input[k]
                )
            }
            _ => writeln!(
                text,
                "{},{},{},{}",
                k as f64 * SAMPLE_TIME,
                setpoint[k],
                record.input[k],
                y
            ),
        };
    }
    let path = dir.join(format!("record-{index:03}.csv"));
    fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(Record { path, bad })
}

/// Config variant `variant` of `record`.
fn config_text(record: &Record, variant: usize) -> String {
    let (acf_lags, thresholds, gain) = match variant {
        0 => (30, "", 3.04),
        1 => (40, "ivar_lower = 0.9\nivar_upper = 1.1\n", 3.04),
        2 => (20, "", 3.3),
        _ => (60, "", 2.8),
    };
    let bad_values = if record.bad == Some(BadKind::NanCells) {
        "bad_values = \"drop_segment\"\n"
    } else {
        ""
    };
    let c = dmc_config();
    format!(
        "sample_time = {SAMPLE_TIME:?}\n\
         [data]\npath = {path:?}\n{bad_values}\
         [model]\nnum = [{gain:?}]\nden = [63.1, 1.0]\n\
         [nominal]\nsource = \"dmc\"\n\
         [nominal.dmc]\nprediction_horizon = {}\ncontrol_horizon = {}\ncv_weight = {:?}\n\
         move_suppression = {:?}\nweight_convention = \"linear\"\n\
         [assess]\nacf_lags = {acf_lags}\n{thresholds}",
        c.prediction_horizon,
        c.control_horizon,
        c.cv_weight,
        c.move_suppression,
        path = record.path.display().to_string(),
    )
}

/// One loop of the manifest.
#[derive(Debug)]
struct Loop {
    name: String,
    config: PathBuf,
    fails: bool,
}

/// A summary.csv row: loop, status, n_samples, ivar, effect, error.
type Row = Vec<String>;

/// The fields of one CSV line (quotes as the `csv` crate writes them).
fn csv_fields(line: &str) -> Row {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut in_quotes = false;
    let mut chars = line.chars().peekable();
    while let Some(ch) = chars.next() {
        match (ch, in_quotes) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            ('"', _) => in_quotes = !in_quotes,
            (',', false) => fields.push(std::mem::take(&mut field)),
            _ => field.push(ch),
        }
    }
    fields.push(field);
    fields
}

/// The largest RSS among the samples of tenth `tenth` (the deciles the report compares).
fn decile_peak(samples: &[u64], tenth: usize) -> u64 {
    let n = samples.len();
    samples[tenth * n / 10..(tenth + 1) * n / 10]
        .iter()
        .copied()
        .max()
        .unwrap_or(0)
}

/// VmRSS of process `pid`, in kB.
fn rss_kb(pid: u32) -> Option<u64> {
    let status = fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Deletes the output directories of finished loops under `out`.
fn delete_finished(out: &Path) {
    let Ok(entries) = fs::read_dir(out) else {
        return;
    };
    for entry in entries.flatten() {
        let dir = entry.path();
        if dir.is_dir() && OUTPUT_FILES.iter().all(|name| dir.join(name).is_file()) {
            let _ = fs::remove_dir_all(&dir);
        }
    }
}

#[allow(clippy::print_stdout)]
pub(crate) fn run(root: &Path, options: &Options) -> Result<()> {
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    let target = if target.is_absolute() {
        target
    } else {
        root.join(target)
    };
    run_checked(
        Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
            .args([
                "build",
                "--release",
                "-p",
                "nomsens-cli",
                "--bin",
                "nomsens",
            ])
            .current_dir(root),
    )?;
    let nomsens = target.join("release").join("nomsens");
    let soak = target.join("soak");
    let _ = fs::remove_dir_all(&soak);
    let (data, configs, out, single) = (
        soak.join("data"),
        soak.join("configs"),
        soak.join("out"),
        soak.join("single"),
    );
    for dir in [&data, &configs, &single] {
        fs::create_dir_all(dir)?;
    }

    let started = Instant::now();
    let mut records = Vec::with_capacity(options.files);
    for index in 0..options.files {
        let bad = (index + BAD_KINDS.len())
            .checked_sub(options.files)
            .map(|k| BAD_KINDS[k]);
        records.push(write_record(&data, index, bad)?);
    }
    let mut config_paths = Vec::new();
    for (index, record) in records.iter().enumerate() {
        for variant in 0..VARIANTS {
            let path = configs.join(format!("record-{index:03}-v{variant}.toml"));
            fs::write(&path, config_text(record, variant))?;
            config_paths.push((path, record.bad.is_some_and(BadKind::fails)));
        }
    }
    let mut rng = SplitMix(0x50a4_1000);
    let loops: Vec<Loop> = (0..options.loops)
        .map(|index| {
            let (config, fails) = &config_paths[rng.below(config_paths.len())];
            Loop {
                name: format!("loop-{index:05}"),
                config: config.clone(),
                fails: *fails,
            }
        })
        .collect();
    let mut manifest = String::new();
    for entry in &loops {
        let _ = writeln!(
            manifest,
            "[[loop]]\nname = \"{}\"\nconfig = {:?}",
            entry.name,
            entry.config.display().to_string()
        );
    }
    let manifest_path = soak.join("manifest.toml");
    fs::write(&manifest_path, manifest)?;
    let data_bytes: u64 = records
        .iter()
        .map(|r| fs::metadata(&r.path).map_or(0, |m| m.len()))
        .sum();
    println!(
        "soak: {} loops over {} records ({:.0} MB) and {} configs, generated in {:.1} s",
        loops.len(),
        records.len(),
        data_bytes as f64 / 1e6,
        config_paths.len(),
        started.elapsed().as_secs_f64()
    );

    // The batch, in one process, its RSS sampled and its finished outputs deleted.
    let batch_started = Instant::now();
    let mut child = Command::new(&nomsens)
        .arg("assess-batch")
        .arg(&manifest_path)
        .arg("--out")
        .arg(&out)
        .stdout(fs::File::create(soak.join("batch.stdout"))?)
        .stderr(fs::File::create(soak.join("batch.stderr"))?)
        .stdin(Stdio::null())
        .spawn()
        .with_context(|| format!("cannot run {}", nomsens.display()))?;
    let mut rss = Vec::new();
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if let Some(kb) = rss_kb(child.id()) {
            rss.push(kb);
        }
        delete_finished(&out);
        std::thread::sleep(SAMPLE_PERIOD);
    };
    let batch_seconds = batch_started.elapsed().as_secs_f64();
    delete_finished(&out);
    let expected_code = if loops.iter().any(|l| l.fails) { 1 } else { 0 };
    ensure!(
        status.code() == Some(expected_code),
        "assess-batch exited with {status} (expected code {expected_code}); see {}",
        soak.join("batch.stderr").display()
    );

    let mut problems = Vec::new();
    let summary = fs::read_to_string(out.join("summary.csv"))?;
    let rows: Vec<Row> = summary.lines().skip(1).map(csv_fields).collect();
    if let Some(row) = rows.iter().find(|row| row.len() != 6) {
        bail!("summary.csv has a row of {} fields: {row:?}", row.len());
    }
    if rows.len() != loops.len() {
        problems.push(format!(
            "summary.csv has {} rows for {} loops",
            rows.len(),
            loops.len()
        ));
    }
    let mut by_config: BTreeMap<&Path, &Row> = BTreeMap::new();
    for (entry, row) in loops.iter().zip(&rows) {
        let status = row.get(1).map_or("", String::as_str);
        if row.first() != Some(&entry.name) {
            problems.push(format!(
                "summary row {row:?} where {} was expected",
                entry.name
            ));
        } else if entry.fails != (status == "failed") || (entry.fails && row[5].is_empty()) {
            problems.push(format!(
                "{}: {row:?} (expected to fail: {})",
                entry.name, entry.fails
            ));
        }
        match by_config.get(entry.config.as_path()) {
            Some(first) if first[1..] != row[1..] => problems.push(format!(
                "{} disagrees with an earlier loop of {}: {row:?} vs {first:?}",
                entry.name,
                entry.config.display()
            )),
            Some(_) => {}
            None => {
                by_config.insert(&entry.config, row);
            }
        }
    }
    let n_failed = rows
        .iter()
        .filter(|r| r.get(1).is_some_and(|s| s == "failed"))
        .count();

    // A sample of loops on their own: the first failing loop, then evenly spread ones.
    let mut sample: Vec<usize> = loops.iter().position(|l| l.fails).into_iter().collect();
    let step = (loops.len() / options.singles.max(1)).max(1);
    sample.extend(
        (0..loops.len())
            .step_by(step)
            .take(options.singles.saturating_sub(1)),
    );
    for &index in &sample {
        let (entry, Some(row)) = (&loops[index], rows.get(index)) else {
            continue;
        };
        let dir = single.join(&entry.name);
        let output = Command::new(&nomsens)
            .arg("assess")
            .arg(&entry.config)
            .arg("--out")
            .arg(&dir)
            .output()?;
        let stderr = String::from_utf8_lossy(&output.stderr);
        if entry.fails {
            if output.status.code() != Some(2) || !stderr.contains(row[5].as_str()) {
                problems.push(format!(
                    "{} alone: {} {stderr:?}, in the batch: {:?}",
                    entry.name, output.status, row[5]
                ));
            }
        } else {
            let report: serde_json::Value =
                serde_json::from_str(&fs::read_to_string(dir.join("report.json"))?)?;
            let ivar = report["ivar"].as_f64();
            let batch_ivar = row[3].parse::<f64>().ok();
            let same = report["n_samples"].as_u64().map(|n| n.to_string()).as_ref() == row.get(2)
                && ivar.map(f64::to_bits) == batch_ivar.map(f64::to_bits)
                && report["diagnosis"]["effect"].as_str() == row.get(4).map(String::as_str);
            if !same {
                problems.push(format!(
                    "{} alone: n_samples {}, ivar {:?}, effect {}; in the batch: {row:?}",
                    entry.name, report["n_samples"], ivar, report["diagnosis"]["effect"]
                ));
            }
        }
        let _ = fs::remove_dir_all(&dir);
    }

    let mb = |kb: u64| kb as f64 / 1024.0;
    let (first, middle, last) = (
        decile_peak(&rss, 0),
        decile_peak(&rss, 5),
        decile_peak(&rss, 9),
    );
    println!(
        "batch: {} loops ({} failed, as planned: {}) in {:.1} s ({:.2} loops/s); {} agreed with `nomsens assess` alone",
        loops.len(),
        n_failed,
        loops.iter().filter(|l| l.fails).count(),
        batch_seconds,
        loops.len() as f64 / batch_seconds,
        sample.len()
    );
    println!(
        "RSS peak of each tenth of the run ({} samples every {} ms), MB: first {:.1}, middle {:.1}, last {:.1}; overall peak {:.1}",
        rss.len(),
        SAMPLE_PERIOD.as_millis(),
        mb(first),
        mb(middle),
        mb(last),
        mb(rss.iter().copied().max().unwrap_or(0))
    );
    if rss.len() < MIN_RSS_SAMPLES {
        println!(
            "too few RSS samples ({} < {MIN_RSS_SAMPLES}) to judge growth; run more loops",
            rss.len()
        );
    } else {
        for (tenth, peak) in [("middle", middle), ("last", last)] {
            if peak as f64 > (1.0 + MAX_RSS_GROWTH) * first as f64 {
                problems.push(format!(
                    "RSS grew from {:.1} MB (first tenth) to {:.1} MB ({tenth} tenth), more than {:.0} %",
                    mb(first),
                    mb(peak),
                    100.0 * MAX_RSS_GROWTH
                ));
            }
        }
    }
    println!("total time {:.1} s", started.elapsed().as_secs_f64());
    if !problems.is_empty() {
        bail!("soak failed:\n  {}", problems.join("\n  "));
    }
    let _ = fs::remove_dir_all(&soak);
    Ok(())
}
