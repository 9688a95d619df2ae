//! `cargo xtask calibrate [--quick] [--class NAME] [--loop NAME] [--check] [--out DIR]`: the
//! calibration study of the verdict (`nomsens_scenarios::calibration_study`), written as
//! `calibration.json` (one object per class and loop), `calibration.md` (the tables) and
//! `cases.csv` (every CV of every case); `--check` fails when a class misses a target.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use nomsens_scenarios::calibration_study::{
    CalibrationRow, CalibrationSettings, CaseOutcome, DisturbanceClass, StudyLoop,
    calibration_rows, class_rows, run_calibration,
};

/// What the command was asked for.
pub struct Options {
    out: PathBuf,
    quick: bool,
    check: bool,
    classes: Vec<DisturbanceClass>,
    loops: Vec<StudyLoop>,
    runs: Option<(usize, usize)>,
}

impl Options {
    /// Parses the command's arguments (`--class` and `--loop` may repeat).
    pub fn parse(root: &Path, args: &[String]) -> Result<Self> {
        let mut options = Self {
            out: root.join("target").join("calibration"),
            quick: false,
            check: false,
            classes: Vec::new(),
            loops: Vec::new(),
            runs: None,
        };
        let mut args = args.iter();
        while let Some(arg) = args.next() {
            match arg.as_str() {
                "--quick" => options.quick = true,
                "--check" => options.check = true,
                "--class" => {
                    let name = args.next().context("--class needs a name")?;
                    let class = DisturbanceClass::from_name(name).with_context(|| {
                        let names: Vec<String> =
                            DisturbanceClass::ALL.iter().map(|c| c.name()).collect();
                        format!("unknown class {name:?}: one of {}", names.join(", "))
                    })?;
                    options.classes.push(class);
                }
                "--loop" => {
                    let name = args.next().context("--loop needs a name")?;
                    let study_loop = StudyLoop::from_name(name).with_context(|| {
                        let names: Vec<&str> = StudyLoop::ALL.iter().map(|l| l.name()).collect();
                        format!("unknown loop {name:?}: one of {}", names.join(", "))
                    })?;
                    options.loops.push(study_loop);
                }
                "--runs" => {
                    let spec = args.next().context("--runs needs PERFECT,MISMATCH")?;
                    let (a, b) = spec
                        .split_once(',')
                        .context("--runs needs PERFECT,MISMATCH")?;
                    options.runs = Some((a.parse()?, b.parse()?));
                }
                "--out" => {
                    options.out = PathBuf::from(args.next().context("--out needs a directory")?)
                }
                other => bail!("unknown calibrate option {other:?}"),
            }
        }
        Ok(options)
    }

    fn settings(&self) -> CalibrationSettings {
        let mut settings = if self.quick {
            CalibrationSettings::quick()
        } else {
            CalibrationSettings::full()
        };
        if !self.classes.is_empty() {
            settings.classes = self.classes.clone();
        }
        if !self.loops.is_empty() {
            settings.loops = self.loops.clone();
        }
        if let Some((perfect, mismatch)) = self.runs {
            settings.perfect_runs = perfect;
            settings.mismatch_runs = mismatch;
        }
        settings
    }
}

/// The targets of the study, as (name, bound, is a lower bound).
pub const TARGETS: [(&str, f64, bool); 4] = [
    ("coverage", 0.93, true),
    ("false_verdict_rate", 0.05, false),
    ("power", 0.80, true),
    ("localisation", 0.90, true),
];

fn value(row: &CalibrationRow, name: &str) -> Option<f64> {
    match name {
        "coverage" => row.coverage,
        "false_verdict_rate" => row.false_verdict_rate,
        "power" => row.power,
        "localisation" => row.localisation,
        _ => None,
    }
}

/// The targets a row misses, as sentences.
pub fn misses(row: &CalibrationRow) -> Vec<String> {
    TARGETS
        .iter()
        .filter_map(|&(name, bound, lower)| {
            let v = value(row, name)?;
            let missed = if lower { v < bound } else { v > bound };
            missed.then(|| {
                format!(
                    "{} on {}: {name} {v:.3} (target {bound})",
                    row.class, row.loop_name
                )
            })
        })
        .collect()
}

fn percent(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |v| format!("{:.1}", 100.0 * v))
}

/// The markdown table of `rows`.
pub fn table(rows: &[CalibrationRow]) -> String {
    let mut out = String::from(
        "| class | loop | CVs | coverage % | false verdicts % | power % | wrong direction % | localisation % | inconclusive % | recovered % | false proposals % | other channels proposed % |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for row in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            row.class,
            row.loop_name,
            row.cvs,
            percent(row.coverage),
            percent(row.false_verdict_rate),
            percent(row.power),
            percent(row.wrong_direction_rate),
            percent(row.localisation),
            percent(row.inconclusive_rate),
            percent(row.repair_recovery),
            percent(row.false_proposal_rate),
            percent(row.other_proposal_rate)
        );
    }
    out
}

fn cases_csv(outcomes: &[CaseOutcome]) -> String {
    let mut out = String::from(
        "class,loop,mismatch,channel,seed,unstable,cv,truth,index,lower,upper,raw,block,effect,first_channel,failure,proposed,gain_ratio,dead_time,time_constant_ratio\n",
    );
    for o in outcomes {
        let channel = format!("y{}<-u{}", o.case.channel.0 + 1, o.case.channel.1 + 1);
        let first = o
            .first_channel
            .map_or(String::new(), |(i, j)| format!("y{}<-u{}", i + 1, j + 1));
        let failure = o.failure.as_deref().unwrap_or("").replace([',', '\n'], ";");
        // The channels proposed for change, and the case channel's proposed terms.
        let (proposed, terms) = o
            .repair
            .as_ref()
            .map_or((String::new(), ",,".to_string()), |r| {
                let proposed: Vec<String> = r
                    .proposed
                    .iter()
                    .map(|(i, j)| format!("y{}<-u{}", i + 1, j + 1))
                    .collect();
                let terms = r.channel.map_or(",,".to_string(), |t| {
                    format!("{},{},{}", t.gain_ratio, t.dead_time, t.time_constant_ratio)
                });
                (proposed.join(";"), terms)
            });
        // A case whose real loop is unstable is not assessed: one row without a CV.
        if let Some(radius) = o.unstable {
            let _ = writeln!(
                out,
                "{},{},{},{channel},{},{radius},,,,,,,,,,,,,,",
                o.case.class.name(),
                o.case.study_loop.name(),
                o.case.mismatch.name(),
                o.case.seed,
            );
        }
        for (i, cv) in o.cvs.iter().enumerate() {
            let (index, lower, upper) = cv.estimate.map_or(
                (String::new(), String::new(), String::new()),
                |(x, l, u)| (format!("{x}"), format!("{l}"), format!("{u}")),
            );
            let _ = writeln!(
                out,
                "{},{},{},{channel},{},{},{},{},{index},{lower},{upper},{},{},{:?},{first},{failure},{proposed},{terms}",
                o.case.class.name(),
                o.case.study_loop.name(),
                o.case.mismatch.name(),
                o.case.seed,
                o.unstable.map_or(String::new(), |r| r.to_string()),
                i + 1,
                cv.truth,
                cv.raw.map_or(String::new(), |r| r.to_string()),
                cv.block.map_or(String::new(), |b| b.to_string()),
                cv.effect
            );
        }
    }
    out
}

/// Runs the study and writes its files.
#[allow(clippy::print_stdout)]
pub fn run(options: &Options) -> Result<()> {
    let settings = options.settings();
    let started = std::time::Instant::now();
    let outcomes = run_calibration(&settings)?;
    let rows = calibration_rows(&settings, &outcomes);
    let classes = class_rows(&settings, &outcomes);
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("creating {}", options.out.display()))?;
    let json = serde_json::to_string_pretty(&rows)?;
    std::fs::write(options.out.join("calibration.json"), json + "\n")?;
    let report = format!(
        "# Calibration of the verdict\n\n{} cases in {:.0} s.\n\n## Per class\n\n{}\n## Per class and loop\n\n{}",
        outcomes.len(),
        started.elapsed().as_secs_f64(),
        table(&classes),
        table(&rows)
    );
    std::fs::write(options.out.join("calibration.md"), &report)?;
    std::fs::write(options.out.join("cases.csv"), cases_csv(&outcomes))?;
    println!("{report}");
    println!("written to {}", options.out.display());
    if options.check {
        let missed: Vec<String> = classes.iter().flat_map(misses).collect();
        if !missed.is_empty() {
            bail!("the study misses its targets:\n{}", missed.join("\n"));
        }
    }
    Ok(())
}
