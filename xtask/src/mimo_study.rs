//! `cargo xtask mimo-study [--quick] [--plant wood-berry|shell] [--controller dmc|lq] [--out DIR]`: the
//! multivariable case study of `nomsens_scenarios::mimo_study` (single-channel mismatches
//! of Wood–Berry and the Shell 3 × 3 under the MIMO DMC and the offset-free LQ MPC, two
//! tunings; `--plant` keeps one plant's cases), written as a table in `report.md` and a
//! figure, `localisation.svg`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use nomsens_scenarios::mimo_study::{
    CaseResult, StudyController, StudyPlant, StudySettings, run_study,
};

use crate::figures::{Legend, PALETTE, Panel, Series, render};

/// What the command was asked for.
pub struct Options {
    out: PathBuf,
    quick: bool,
    plant: Option<StudyPlant>,
    controller: Option<StudyController>,
}

impl Options {
    /// `--quick`, `--plant wood-berry|shell` (only that plant's cases), `--controller
    /// dmc|lq` (only that controller's) and `--out DIR` (default `target/mimo-study`).
    pub fn parse(root: &Path, args: &[String]) -> Result<Self> {
        let mut options = Self {
            out: root.join("target").join("mimo-study"),
            quick: false,
            plant: None,
            controller: None,
        };
        let mut args = args.iter();
        while let Some(arg) = args.next() {
            match arg.as_str() {
                "--quick" => options.quick = true,
                "--plant" => {
                    options.plant = Some(match args.next().map(String::as_str) {
                        Some("wood-berry") => StudyPlant::WoodBerry,
                        Some("shell") => StudyPlant::Shell,
                        other => bail!("--plant needs wood-berry or shell, not {other:?}"),
                    })
                }
                "--controller" => {
                    options.controller = Some(match args.next().map(String::as_str) {
                        Some("dmc") => StudyController::Dmc,
                        Some("lq") => StudyController::OffsetFreeLq,
                        other => bail!("--controller needs dmc or lq, not {other:?}"),
                    })
                }
                "--out" => {
                    options.out = PathBuf::from(args.next().context("--out needs a directory")?)
                }
                other => bail!("unknown mimo-study option {other:?}"),
            }
        }
        Ok(options)
    }
}

fn channel_name((i, j): (usize, usize)) -> String {
    format!("y{} ← u{}", i + 1, j + 1)
}

fn list(values: &[f64]) -> String {
    let shown: Vec<String> = values.iter().map(|v| format!("{v:.3}")).collect();
    shown.join(", ")
}

/// The score of the mismatched channel over the largest other score: above one when the
/// mismatched channel is ranked first.
fn margin(result: &CaseResult) -> Option<f64> {
    let a = result.assessed.as_ref()?;
    let channels = a.localisation.channels();
    let own = channels
        .iter()
        .find(|c| (c.output, c.input) == result.case.channel)?
        .score;
    let other = channels
        .iter()
        .filter(|c| (c.output, c.input) != result.case.channel)
        .fold(0.0f64, |m, c| m.max(c.score));
    Some(own / other.max(f64::MIN_POSITIVE))
}

/// Runs the study and writes its report and figure.
#[allow(clippy::print_stdout)]
pub fn run(options: &Options) -> Result<()> {
    let settings = StudySettings {
        plant: options.plant,
        controller: options.controller,
        ..if options.quick {
            StudySettings::quick()
        } else {
            StudySettings::full()
        }
    };
    let started = std::time::Instant::now();
    let results = run_study(&settings).context("the multivariable study")?;
    let elapsed = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&options.out)?;

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Multivariable study: per-CV Ivar and localisation of single-channel mismatches\n\n\
         {} form{}, {} samples per case, seed {}; set-points step independently on every CV, white \
         measurement noise σ = 0.01. `first` is the channel localisation ranks first; the case is \
         a success when it is the mismatched one. Unstable real loops are reported, not assessed.\n",
        if options.quick { "Quick" } else { "Full" },
        match (options.plant, options.controller) {
            (None, None) => String::new(),
            (plant, controller) => format!(
                " ({} only)",
                plant
                    .map(|p| p.name().to_string())
                    .into_iter()
                    .chain(controller.map(|c| c.name().to_string()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        },
        settings.n_samples,
        settings.seed
    );
    let _ = writeln!(
        md,
        "| plant | controller | tuning | mismatched channel | mismatch | set-points moving | real loop ρ | Ivar per CV | matched Ivar per CV | first | named first | separable (inflation) |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let (mut assessed, mut named, mut unstable, mut refused_ok, mut refused_cases) =
        (0, 0, 0, 0, 0);
    let mut not_estimable = 0;
    for result in &results {
        let c = &result.case;
        let tuning = if c.tuning == 0 { "fast" } else { "slow" };
        let moving = if c.all_set_points {
            "all"
        } else {
            "first only"
        };
        match &result.assessed {
            None if result.failure.is_some() => {
                not_estimable += 1;
                let _ = writeln!(
                    md,
                    "| {} | {} | {tuning} | {} | {} | {moving} | {:.4} | not estimable: {} | — | — | **no** | — |",
                    c.plant.name(),
                    c.controller.name(),
                    channel_name(c.channel),
                    c.mismatch.name(),
                    result.spectral_radius,
                    result.failure.as_deref().unwrap_or("")
                );
            }
            None => {
                unstable += 1;
                let _ = writeln!(
                    md,
                    "| {} | {} | {tuning} | {} | {} | {moving} | {:.4} (unstable) | — | — | — | — | — |",
                    c.plant.name(),
                    c.controller.name(),
                    channel_name(c.channel),
                    c.mismatch.name(),
                    result.spectral_radius
                );
            }
            Some(a) => {
                let matched: Vec<f64> = a
                    .matched_ivar
                    .iter()
                    .map(|v| v.unwrap_or(f64::NAN))
                    .collect();
                let first = a.first();
                let ok = first == c.channel;
                if c.all_set_points {
                    assessed += 1;
                    named += usize::from(ok);
                } else {
                    refused_cases += 1;
                    refused_ok += usize::from(!a.localisation.separable());
                }
                let _ = writeln!(
                    md,
                    "| {} | {} | {tuning} | {} | {} | {moving} | {:.4} | {} | {} | {} | {} | {} ({:.1e}) |",
                    c.plant.name(),
                    c.controller.name(),
                    channel_name(c.channel),
                    c.mismatch.name(),
                    result.spectral_radius,
                    list(&a.ivar),
                    list(&matched),
                    channel_name(first),
                    if ok { "yes" } else { "**no**" },
                    if a.localisation.separable() {
                        "yes"
                    } else {
                        "no"
                    },
                    a.localisation.input_condition()
                );
            }
        }
    }
    let _ = writeln!(
        md,
        "\n**Summary.** With every set-point moving, the mismatched channel is named first in {named} of {assessed} assessed cases; {unstable} cases have an unstable real loop; in {not_estimable} the model error could not be estimated. With only the first set-point moving, the data are reported as unable to separate the channels in {refused_ok} of {refused_cases} cases. Run time {elapsed:.1} s.\n"
    );

    // The figure: per plant and controller, the margin of every assessed case.
    let mut panels = Vec::new();
    let mut groups: Vec<(String, Vec<&CaseResult>)> = Vec::new();
    for result in results.iter().filter(|r| r.case.all_set_points) {
        let name = format!(
            "{}, {}",
            result.case.plant.name(),
            result.case.controller.name()
        );
        match groups.iter_mut().find(|(n, _)| *n == name) {
            Some((_, members)) => members.push(result),
            None => groups.push((name, vec![result])),
        }
    }
    for (name, members) in &groups {
        let mut series = Vec::new();
        for (tuning, label) in [(0, "fast tuning"), (1, "slow tuning")] {
            let points: Vec<(f64, f64)> = members
                .iter()
                .filter(|r| r.case.tuning == tuning)
                .enumerate()
                .filter_map(|(index, r)| margin(r).map(|m| (index as f64, m.log10())))
                .collect();
            if !points.is_empty() {
                series.push(Series::solid(label, points, PALETTE[tuning]));
            }
        }
        let n_cases = members.iter().filter(|r| r.case.tuning == 0).count().max(1) as f64;
        series.push(Series::dashed(
            "named first above this line",
            vec![(0.0, 0.0), (n_cases - 1.0, 0.0)],
            PALETTE[6],
        ));
        panels.push(Panel {
            title: format!("{name}: log10(score of the mismatched channel / largest other)"),
            x_label: "case (channel-major; gain ×0.5, gain ×1.6, τ ×2, dead time +2 min)".into(),
            y_label: "log10 margin [-]".into(),
            series,
            log_x: false,
            legend: Legend::UpperRight,
        });
    }
    let svg = render(&panels, 1, (1000, 380))?;
    std::fs::write(options.out.join("localisation.svg"), svg)?;
    let _ = writeln!(md, "![localisation margins](localisation.svg)");
    std::fs::write(options.out.join("report.md"), &md)?;
    println!(
        "mimo-study: named first in {named} of {assessed} cases ({unstable} unstable); one set-point: not separable in {refused_ok} of {refused_cases}; wrote {}",
        options.out.join("report.md").display()
    );
    if named < assessed || refused_ok < refused_cases || not_estimable > 0 {
        bail!("localisation missed the mismatched channel in a case (see the report)");
    }
    Ok(())
}
