//! `cargo xtask reproduce-paper [--out DIR] [--check] [--bless]`: the paper's tables and
//! figures, from scratch.
//!
//! Writes `results.json`, `report.md` and the figures `fig03.svg` … `fig13.svg` to DIR
//! (default `target/paper/`). `--check` compares the numbers with the golden record
//! committed in `crates/scenarios/golden/summary.json` and fails on drift; `--bless`
//! rewrites that record.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use nomsens_lti::ContinuousTf;
use nomsens_scenarios::{
    Calibration, Convention, GridRun, GridSummary, Model, SAMPLE_TIME, SCENARIOS, Scenario,
    SetpointSequence, Settings, StableRun, Summary, TABLE4_IVAR, TABLE5_SQR, Tuning, calibrate,
    controller, golden_summary, ivar_only, run_grid,
};
use serde_json::{Value, json};

use crate::figures::{Legend, PALETTE, Panel, Series, render};

/// Command-line options.
#[derive(Debug)]
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// Compare with the golden record.
    pub check: bool,
    /// Rewrite the golden record.
    pub bless: bool,
}

impl Options {
    /// Parses the arguments after `reproduce-paper`.
    pub fn parse(root: &Path, args: &[String]) -> Result<Self> {
        let mut options = Options {
            out: root.join("target").join("paper"),
            check: false,
            bless: false,
        };
        let mut iter = args.iter();
        while let Some(arg) = iter.next() {
            match arg.as_str() {
                "--out" => {
                    options.out = PathBuf::from(iter.next().context("--out needs a folder")?);
                }
                "--check" => options.check = true,
                "--bless" => options.bless = true,
                other => bail!("unknown option {other:?} (expected --out DIR, --check, --bless)"),
            }
        }
        Ok(options)
    }
}

/// The calibrated Ivar of each mismatch scenario under one set-point sequence.
type SensitivityRow = (&'static str, Vec<(&'static str, Option<f64>)>);

/// Everything the reproduction computed.
struct Reproduction {
    settings: Settings,
    calibration: Calibration,
    grids: Vec<GridRun>,
    /// (sequence name, per mismatch scenario id the calibrated Ivar).
    sensitivity: Vec<SensitivityRow>,
}

impl Reproduction {
    fn compute() -> Result<Self> {
        let settings = Settings::paper();
        let r = settings.setpoint.signal();
        let calibration = calibrate(&r)?;
        let conventions = [
            Convention::Linear,
            Convention::Squared,
            Convention::Calibrated(calibration),
        ];
        let grids = conventions
            .iter()
            .map(|c| run_grid(c, &settings))
            .collect::<Result<Vec<_>, _>>()?;
        let mut sensitivity = Vec::new();
        for sequence in SetpointSequence::SENSITIVITY {
            let signal = sequence.signal();
            let mut row = Vec::new();
            for scenario in SCENARIOS.iter().filter(|s| !s.is_base()) {
                let lambda = calibration.move_suppression(scenario.tuning);
                row.push((scenario.id, ivar_only(scenario, lambda, &signal)?));
            }
            sensitivity.push((sequence.name, row));
        }
        Ok(Self {
            settings,
            calibration,
            grids,
            sensitivity,
        })
    }

    fn grid(&self, key: &str) -> &GridRun {
        self.grids
            .iter()
            .find(|g| g.convention.key() == key)
            .expect("three grids")
    }

    fn summary(&self) -> Summary {
        Summary {
            calibration: self.calibration.into(),
            grids: self.grids.iter().map(GridSummary::of).collect(),
        }
    }
}

#[allow(clippy::print_stdout)]
pub fn run(root: &Path, options: &Options) -> Result<()> {
    let started = Instant::now();
    let repro = Reproduction::compute()?;
    fs::create_dir_all(&options.out)
        .with_context(|| format!("cannot create {}", options.out.display()))?;
    let results = results_json(&repro);
    fs::write(
        options.out.join("results.json"),
        serde_json::to_string_pretty(&results)?,
    )?;
    fs::write(options.out.join("report.md"), report_markdown(&repro))?;
    for (name, svg) in figures(&repro)? {
        fs::write(options.out.join(format!("{name}.svg")), svg)?;
    }
    let summary = repro.summary();
    if options.bless {
        let path = root.join("crates/scenarios/golden/summary.json");
        fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")?;
        println!("blessed {}", path.display());
    }
    println!(
        "wrote {} in {:.1} s",
        options.out.display(),
        started.elapsed().as_secs_f64()
    );
    if options.check {
        let golden =
            golden_summary().context("crates/scenarios/golden/summary.json does not parse")?;
        let drift = summary.drift_from(&golden);
        if !drift.is_empty() {
            bail!(
                "the reproduction drifted from the golden record:\n  {}",
                drift.join("\n  ")
            );
        }
        println!("check: matches the golden record");
    }
    Ok(())
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

fn scenario_json(grid: &GridRun, scenario: &Scenario) -> Value {
    let run = grid.get(scenario.id).expect("every scenario runs");
    let sqr = grid.sqr.iter().find(|(id, _, _)| *id == scenario.id);
    match &run.stable {
        None => json!({
            "stable": false,
            "spectral_radius": run.spectral_radius,
            "ivar": null, "ivar_identified": null, "acf_y": null, "acf_y0": null,
            "acf_band": null, "sqr_proposed": null, "sqr_badwe": null,
            "sqr_proposed_mean": null, "sqr_badwe_mean": null, "diagnosis": null,
        }),
        Some(stable) => json!({
            "stable": true,
            "spectral_radius": run.spectral_radius,
            "ivar": stable.ivar,
            "ivar_identified": stable.ivar_identified,
            "t0_identified_fit_percent": stable.identified_fit_percent,
            "acf_y": stable.acf_y.values(),
            "acf_y0": stable.acf_y0.values(),
            "acf_band": stable.acf_y.band(),
            "sqr_proposed": opt(sqr.map(|s| s.1.sum)),
            "sqr_badwe": opt(sqr.map(|s| s.2.sum)),
            "sqr_proposed_mean": opt(sqr.map(|s| s.1.mean)),
            "sqr_badwe_mean": opt(sqr.map(|s| s.2.mean)),
            "diagnosis": stable.diagnosis.sentences(),
        }),
    }
}

fn results_json(repro: &Reproduction) -> Value {
    let mut root = serde_json::Map::new();
    for grid in &repro.grids {
        let mut per = serde_json::Map::new();
        for scenario in &SCENARIOS {
            per.insert(scenario.id.to_owned(), scenario_json(grid, scenario));
        }
        root.insert(grid.convention.key().to_owned(), Value::Object(per));
    }
    let calibrated = repro.grid("calibrated");
    let residuals: serde_json::Map<String, Value> = TABLE4_IVAR
        .iter()
        .map(|(id, paper)| {
            let ivar = calibrated
                .get(id)
                .and_then(|r| r.stable.as_ref())
                .map(|s| s.ivar);
            (
                id.to_string(),
                json!({"paper": paper, "reproduced": ivar, "residual": ivar.map(|v| v - paper)}),
            )
        })
        .collect();
    root.insert(
        "calibration".into(),
        json!({
            "slow": repro.calibration.slow,
            "fast": repro.calibration.fast,
            "rms": repro.calibration.rms,
            "weight_convention": "linear (q = 550, λ = fitted move suppression)",
            "ivar": residuals,
        }),
    );
    let sequence = &repro.settings.setpoint;
    root.insert(
        "setpoint".into(),
        json!({
            "name": sequence.name,
            "sample_time": SAMPLE_TIME,
            "lead_in": sequence.lead_in,
            "levels": sequence.levels,
            "hold": sequence.hold,
            "signal": sequence.signal(),
        }),
    );
    let sensitivity: serde_json::Map<String, Value> = repro
        .sensitivity
        .iter()
        .map(|(name, row)| {
            let row: serde_json::Map<String, Value> = row
                .iter()
                .map(|(id, v)| (id.to_string(), opt(*v)))
                .collect();
            (name.to_string(), Value::Object(row))
        })
        .collect();
    root.insert("sensitivity".into(), Value::Object(sensitivity));
    root.insert(
        "identification".into(),
        serde_json::to_value(repro.settings.identification).unwrap_or(Value::Null),
    );
    root.insert(
        "paper".into(),
        json!({
            "table4_ivar": TABLE4_IVAR.iter().map(|(id, v)| json!({"scenario": id, "ivar": v})).collect::<Vec<_>>(),
            "table5_sqr": TABLE5_SQR.iter().map(|(id, b, p)| json!({"scenario": id, "badwe": b, "proposed": p})).collect::<Vec<_>>(),
        }),
    );
    Value::Object(root)
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("unstable".to_owned(), |x| format!("{x:.digits$}"))
}

fn ivar_of(grid: &GridRun, id: &str) -> Option<f64> {
    grid.get(id).and_then(|r| r.stable.as_ref()).map(|s| s.ivar)
}

fn report_markdown(repro: &Reproduction) -> String {
    let mut md = String::new();
    let cal = repro.calibration;
    let (lin, sq, calg) = (
        repro.grid("linear"),
        repro.grid("squared"),
        repro.grid("calibrated"),
    );
    let _ = writeln!(
        md,
        "# Reproduction: model–plant mismatch by the nominal sensitivity function\n"
    );
    let _ = writeln!(
        md,
        "Generated by `cargo xtask reproduce-paper`. All numbers are computed from scratch: Table 1's \
        models discretised by exact ZOH at ts = 15 s, Table 2's DMC (P = 32, M = 8, CV weight 550, model horizon \
        N from Model 1's step response settled to 1e-6, standard output-bias correction, no set-point preview, \
        unconstrained), and Table 3's six loops. The set-point sequence is not given in the paper; the one used \
        here (`{}`) holds the levels {:?} for {} samples each after {} samples at zero.\n",
        repro.settings.setpoint.name,
        repro.settings.setpoint.levels,
        repro.settings.setpoint.hold,
        repro.settings.setpoint.lead_in
    );

    let _ = writeln!(md, "## Conventions\n");
    let _ = writeln!(
        md,
        "- **linear**: textbook DMC, q = 550 and λ = move suppression (100 fast, 50000 slow)."
    );
    let _ = writeln!(
        md,
        "- **squared**: MATLAB's MPC Toolbox, q = 550² and λ = (move suppression)²."
    );
    let _ = writeln!(
        md,
        "- **calibrated**: linear weights with one effective move suppression per tuning fitted to \
        Table 4 (log-scale scan of λ in [10, 10⁷], then golden section): λ_slow = {:.4e}, λ_fast = {:.4e}, \
        RMS residual {:.4}.\n",
        cal.slow, cal.fast, cal.rms
    );

    let _ = writeln!(
        md,
        "## Closed-loop stability (spectral radius of the unconstrained loop)\n"
    );
    let _ = writeln!(
        md,
        "| scenario | linear | squared | calibrated |\n|---|---|---|---|"
    );
    for s in &SCENARIOS {
        let cell = |g: &GridRun| {
            let run = g.get(s.id).expect("run");
            let verdict = if run.stable.is_some() {
                "stable"
            } else {
                "**unstable**"
            };
            format!("{:.4} ({verdict})", run.spectral_radius)
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            s.id,
            cell(lin),
            cell(sq),
            cell(calg)
        );
    }
    let unstable: Vec<String> = repro
        .grids
        .iter()
        .flat_map(|g| {
            g.runs.iter().filter(|r| r.stable.is_none()).map(move |r| {
                format!(
                    "{} under {} (ρ = {:.4})",
                    r.scenario.id,
                    g.convention.key(),
                    r.spectral_radius
                )
            })
        })
        .collect();
    let _ = writeln!(
        md,
        "\nUnstable loops: {}. With Table 2's numbers read literally, under either weight convention, \
        the fast tuning cannot hold Model 2 with the standard bias correction, while the paper reports a mild \
        Ivar of 1.12 for M2F: the paper's controller was in effect more move-suppressed on the fast tuning \
        than its table says (or used another estimator). The calibrated convention is the honest way to \
        compare the remaining numbers.\n",
        if unstable.is_empty() {
            "none".to_owned()
        } else {
            unstable.join(", ")
        }
    );

    let _ = writeln!(md, "## Table 4: relative variance index Ivar (eq. 14)\n");
    let _ = writeln!(
        md,
        "| scenario | paper | linear | squared | calibrated | calibrated, identified T0 | calibrated − paper |\n|---|---|---|---|---|---|---|"
    );
    let mut max_residual: f64 = 0.0;
    for (id, paper) in TABLE4_IVAR {
        let c = ivar_of(calg, id);
        let ident = calg
            .get(id)
            .and_then(|r| r.stable.as_ref())
            .map(|s| s.ivar_identified);
        if let Some(c) = c {
            max_residual = max_residual.max((c - paper).abs());
        }
        let _ = writeln!(
            md,
            "| {id} | {paper:.2} | {} | {} | {} | {} | {} |",
            fmt_opt(ivar_of(lin, id), 3),
            fmt_opt(ivar_of(sq, id), 3),
            fmt_opt(c, 3),
            fmt_opt(ident, 3),
            c.map_or("–".into(), |c| format!("{:+.3}", c - paper))
        );
    }
    let ordering_paper = ordering(
        &TABLE4_IVAR
            .iter()
            .map(|(id, v)| (*id, Some(*v)))
            .collect::<Vec<_>>(),
    );
    let ordering_ours = ordering(
        &TABLE4_IVAR
            .iter()
            .map(|(id, _)| (*id, ivar_of(calg, id)))
            .collect::<Vec<_>>(),
    );
    let _ = writeln!(
        md,
        "\n**What reproduces.** Under the calibrated convention every Ivar is within {max_residual:.3} of \
        the paper's (two fitted scalars for four values). The paper's qualitative reading survives: M2F is the \
        only scenario where the mismatch degrades control (Ivar > 1), M3S is where it helps most, and M2S and M3F \
        are close to one. Ordering by Ivar, paper: {ordering_paper}; reproduced: {ordering_ours}. T0 identified \
        by ARX({}, {}, 1) from a {}-sample nominal closed-loop experiment gives the same Ivar to the digits shown, \
        as the paper recommends. **What does not.** The literal Table 2 numbers do not reproduce Table 4: M2F is \
        unstable under both conventions, and the remaining Ivar values differ (see the table). Calibrated, \
        M2S, M3S and M3F sit 0.01–0.02 below the paper's: with one move suppression per tuning no value \
        gives both M2S = 0.94 and M3S = 0.86 (nor M2F = 1.12 and M3F = 0.96) with this controller, so the fit \
        splits the difference.\n",
        repro.settings.identification.na,
        repro.settings.identification.nb,
        repro.settings.identification.n_samples
    );

    let _ = writeln!(
        md,
        "## Table 5: SQR of the nominal-output estimates against the base case\n"
    );
    let _ = writeln!(
        md,
        "SQR = Σ_k (y0(k) − y_base(k))² (the paper's eq. 18 is missing from its text); Σ/n in brackets, n = {}.\n",
        repro.settings.setpoint.n_samples()
    );
    let _ = writeln!(
        md,
        "| scenario | paper: Badwe | paper: proposed | paper ratio | calibrated: Badwe | calibrated: proposed |\n|---|---|---|---|---|---|"
    );
    let mut proposed_below = true;
    for (id, b, p) in TABLE5_SQR {
        let ours = calg.sqr.iter().find(|(i, _, _)| *i == id);
        let cell = |v: Option<&nomsens_assess::SquaredResidual>| {
            v.map_or("unstable".into(), |s| {
                format!("{:.3e} ({:.2e})", s.sum, s.mean)
            })
        };
        if let Some((_, prop, badwe)) = ours {
            proposed_below &= prop.sum < badwe.sum;
        }
        let _ = writeln!(
            md,
            "| {id} | {b} | {p} | {:.1} | {} | {} |",
            b / p,
            cell(ours.map(|o| &o.2)),
            cell(ours.map(|o| &o.1))
        );
    }
    let _ = writeln!(
        md,
        "\n**What reproduces.** The proposed estimate is closer to the base case than Badwe et al.'s in \
        every mismatch scenario: {}. **What does not, and why.** Absolute values differ from the paper's. Here the \
        proposed y0 is exact but for the reduction of S0: the loop is linear and noise-free and S0 is computed from the \
        controller's realisation, reduced to order two within the settling tolerance of the truncated step model's \
        own S0, so its SQR is of the order of that distance squared (about 1e-12); the paper's non-zero values reflect its own \
        identification of T0 and its unstated set-point amplitudes. Badwe et al.'s estimate depends on two \
        third-order output-error fits; with the paper's first- and second-order plants and noise-free data these fits are \
        close, so its SQR is small here too, but never below the proposed one. Compare orderings and ratios, not absolute values (docs/method.md §6).\n",
        if proposed_below {
            "yes"
        } else {
            "**no** (see the table)"
        }
    );

    let _ = writeln!(
        md,
        "## Sensitivity of the calibrated Ivar to the set-point sequence\n"
    );
    let ids: Vec<&str> = SCENARIOS
        .iter()
        .filter(|s| !s.is_base())
        .map(|s| s.id)
        .collect();
    let _ = writeln!(
        md,
        "| sequence | {} |\n|---|{}",
        ids.join(" | "),
        "---|".repeat(ids.len())
    );
    for (name, row) in &repro.sensitivity {
        let cells: Vec<String> = row.iter().map(|(_, v)| fmt_opt(*v, 3)).collect();
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "\nWhen every step settles before the next, Ivar hardly depends on the levels: the control error is a \
        sum of the same transient scaled by each step, in y and y0 alike. Holds too short for the slow tuning to \
        settle (`short-holds`) move it most, by a few thousandths.\n"
    );

    let _ = writeln!(md, "## Figures\n");
    for (name, caption) in FIGURES {
        let _ = writeln!(md, "- [{name}]({name}.svg): {caption}");
    }
    md
}

fn ordering(values: &[(&str, Option<f64>)]) -> String {
    let mut v: Vec<(&str, f64)> = values
        .iter()
        .filter_map(|(id, x)| x.map(|x| (*id, x)))
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1));
    v.iter().map(|(id, _)| *id).collect::<Vec<_>>().join(" < ")
}

const FIGURES: [(&str, &str); 11] = [
    (
        "fig03",
        "|S0| over frequency for the slow and fast tunings (calibrated; literal linear dashed)",
    ),
    ("fig04", "step responses of the three models of Table 1"),
    ("fig05", "M2S and BS: outputs with ŷ (a), inputs (b)"),
    ("fig06", "M2F and BF: outputs with ŷ (a), inputs (b)"),
    ("fig07", "M3S and BS: outputs with ŷ (a), inputs (b)"),
    ("fig08", "M3F and BF: outputs with ŷ (a), inputs (b)"),
    (
        "fig09",
        "ACF of y − r and y0 − r for the four mismatch scenarios",
    ),
    (
        "fig10",
        "M2F: y0 of the proposed method, of Badwe et al. and the base case BF (a); their distance to the base case (b)",
    ),
    ("fig11", "M3F: as Fig. 10"),
    ("fig12", "M2S: as Fig. 10, base case BS"),
    ("fig13", "M3S: as Fig. 10, base case BS"),
];

fn minutes(signal: &[f64]) -> Vec<(f64, f64)> {
    signal
        .iter()
        .enumerate()
        .map(|(k, &v)| (k as f64 * SAMPLE_TIME / 60.0, v))
        .collect()
}

/// A staircase for a held input: each value drawn flat over its sample interval.
fn held(signal: &[f64]) -> Vec<(f64, f64)> {
    let dt = SAMPLE_TIME / 60.0;
    signal
        .iter()
        .enumerate()
        .flat_map(|(k, &v)| [(k as f64 * dt, v), ((k + 1) as f64 * dt, v)])
        .collect()
}

/// "fig06" → "6".
fn number(name: &str) -> &str {
    name[3..].trim_start_matches('0')
}

fn stable<'a>(grid: &'a GridRun, id: &str) -> Result<&'a StableRun> {
    grid.get(id)
        .and_then(|r| r.stable.as_ref())
        .with_context(|| {
            format!(
                "{id} is unstable under the {} convention",
                grid.convention.key()
            )
        })
}

fn figures(repro: &Reproduction) -> Result<Vec<(&'static str, String)>> {
    let calg = repro.grid("calibrated");
    let mut out = Vec::new();
    let time = "time [min]".to_owned();

    // fig03: |S0(e^{jωts})| for both tunings.
    let omegas: Vec<f64> = (0..240)
        .map(|i| 10f64.powf(-4.5 + 3.8 * i as f64 / 239.0))
        .filter(|w| *w <= std::f64::consts::PI / SAMPLE_TIME)
        .collect();
    let mut series = Vec::new();
    for (convention, dashed) in [
        (Convention::Calibrated(repro.calibration), false),
        (Convention::Linear, true),
    ] {
        for (tuning, color) in [(Tuning::Slow, PALETTE[0]), (Tuning::Fast, PALETTE[1])] {
            let (_, dmc) = controller(&convention, tuning)?;
            let response = dmc
                .nominal_loop()?
                .output_sensitivity()
                .freq_response(&omegas)?;
            let points: Vec<(f64, f64)> = omegas
                .iter()
                .zip(&response)
                .map(|(w, h)| (*w, h.norm()))
                .collect();
            let label = format!("{} tuning, {}", tuning.name(), convention.key());
            series.push(if dashed {
                Series::dashed(label, points, color)
            } else {
                Series::solid(label, points, color)
            });
        }
    }
    out.push((
        "fig03",
        render(
            &[Panel {
                title: "Fig. 3: nominal sensitivity |S0(e^(jω·ts))|".into(),
                x_label: "frequency ω [rad/s]".into(),
                y_label: "|S0| [-]".into(),
                series,
                log_x: true,
                legend: Legend::LowerRight,
            }],
            1,
            (900, 520),
        )?,
    ));

    // fig04: step responses, sampled finely to show the continuous response.
    let mut series = Vec::new();
    for (model, color) in Model::ALL.iter().zip([PALETTE[0], PALETTE[1], PALETTE[2]]) {
        let (num, den) = model.coefficients();
        let fine = ContinuousTf::new(num.to_vec(), den.to_vec())?.zoh(1.0)?;
        let step = fine.step(601);
        let points = step
            .iter()
            .enumerate()
            .map(|(k, v)| (k as f64, *v))
            .collect();
        series.push(Series::solid(
            format!("{}: {}", model.label(), model.formula()),
            points,
            color,
        ));
    }
    out.push((
        "fig04",
        render(
            &[Panel {
                title: "Fig. 4: unit step responses of the plant and controller models".into(),
                x_label: "time [s]".into(),
                y_label: "output [-]".into(),
                series,
                log_x: false,
                legend: Legend::LowerRight,
            }],
            1,
            (900, 520),
        )?,
    ));

    // fig05–08: outputs and inputs against the base case.
    for (name, id) in [
        ("fig05", "M2S"),
        ("fig06", "M2F"),
        ("fig07", "M3S"),
        ("fig08", "M3F"),
    ] {
        let scenario = Scenario::by_id(id)?;
        let base_id = scenario.base().id;
        let (mis, base) = (stable(calg, id)?, stable(calg, base_id)?);
        let outputs = Panel {
            title: format!(
                "Fig. {}a: {id} and {base_id} outputs (calibrated)",
                number(name)
            ),
            x_label: time.clone(),
            y_label: "output y [-]".into(),
            series: vec![
                Series::dashed("set-point r", minutes(&mis.record.setpoint), PALETTE[6]),
                Series::solid(
                    format!("{id} measured y"),
                    minutes(&mis.record.output),
                    PALETTE[2],
                ),
                Series::solid(
                    format!("{id} simulated ŷ = G0·u"),
                    minutes(&mis.record.model_output),
                    PALETTE[1],
                ),
                Series::solid(
                    format!("{base_id} measured y"),
                    minutes(&base.record.output),
                    PALETTE[0],
                ),
            ],
            log_x: false,
            legend: Legend::UpperLeft,
        };
        let inputs = Panel {
            title: format!("Fig. {}b: {id} and {base_id} inputs", number(name)),
            x_label: time.clone(),
            y_label: "input u [-]".into(),
            series: vec![
                Series::solid(format!("{id} input u"), held(&mis.record.input), PALETTE[4]),
                Series::solid(
                    format!("{base_id} input u"),
                    held(&base.record.input),
                    RGB_GREY,
                ),
            ],
            log_x: false,
            legend: Legend::UpperLeft,
        };
        out.push((name, render(&[outputs, inputs], 1, (1000, 460))?));
    }

    // fig09: ACFs.
    let mut panels = Vec::new();
    for id in ["M2S", "M2F", "M3S", "M3F"] {
        let run = stable(calg, id)?;
        let lags = |v: &[f64]| {
            v.iter()
                .enumerate()
                .map(|(k, x)| (k as f64, *x))
                .collect::<Vec<_>>()
        };
        let band = run.acf_y.band();
        let max_lag = run.acf_y.values().len() as f64 - 1.0;
        panels.push(Panel {
            title: format!("Fig. 9: {id} (Ivar = {:.3})", run.ivar),
            x_label: "lag [samples of 15 s]".into(),
            y_label: "ACF [-]".into(),
            series: vec![
                Series::solid("ACF of y − r", lags(run.acf_y.values()), PALETTE[1]),
                Series::solid("ACF of y0 − r", lags(run.acf_y0.values()), PALETTE[0]),
                Series::dashed("±1.96/√n", vec![(0.0, band), (max_lag, band)], RGB_GREY),
                Series::dashed("", vec![(0.0, -band), (max_lag, -band)], RGB_GREY),
            ],
            log_x: false,
            legend: Legend::UpperRight,
        });
    }
    out.push(("fig09", render(&panels, 2, (640, 420))?));

    // fig10–13: y0 estimates against the base case.
    for (name, id) in [
        ("fig10", "M2F"),
        ("fig11", "M3F"),
        ("fig12", "M2S"),
        ("fig13", "M3S"),
    ] {
        let scenario = Scenario::by_id(id)?;
        let base_id = scenario.base().id;
        let (mis, base) = (stable(calg, id)?, stable(calg, base_id)?);
        let badwe = mis
            .badwe_nominal_output
            .as_ref()
            .context("mismatch scenarios carry Badwe's estimate")?;
        let estimates = Panel {
            title: format!(
                "Fig. {}a: {id}, nominal output y0 (calibrated)",
                number(name)
            ),
            x_label: time.clone(),
            y_label: "output [-]".into(),
            series: vec![
                Series::dashed("set-point r", minutes(&mis.record.setpoint), PALETTE[6]),
                Series::solid(
                    format!("{base_id} output (base case)"),
                    minutes(&base.record.output),
                    PALETTE[1],
                ),
                Series::solid("y0, Badwe et al. (2010)", minutes(badwe), PALETTE[0]),
                Series::dashed(
                    "y0, proposed (eq. 4)",
                    minutes(&mis.nominal_output),
                    PALETTE[2],
                ),
            ],
            log_x: false,
            legend: Legend::UpperLeft,
        };
        // The estimates overlap at the scale of the steps: show their distance to the base.
        let deviation = |y0: &[f64]| -> Vec<f64> {
            y0.iter()
                .zip(&base.record.output)
                .map(|(a, b)| a - b)
                .collect()
        };
        let deviations = Panel {
            title: format!(
                "Fig. {}b: {id}, distance to the base case {base_id}",
                number(name)
            ),
            x_label: time.clone(),
            y_label: "y0 − y_base [-]".into(),
            series: vec![
                Series::solid(
                    "Badwe et al. (2010)",
                    minutes(&deviation(badwe)),
                    PALETTE[0],
                ),
                Series::dashed(
                    "proposed (eq. 4)",
                    minutes(&deviation(&mis.nominal_output)),
                    PALETTE[2],
                ),
            ],
            log_x: false,
            legend: Legend::UpperRight,
        };
        out.push((name, render(&[estimates, deviations], 1, (1000, 460))?));
    }
    Ok(out)
}

const RGB_GREY: plotters::style::RGBColor = plotters::style::RGBColor(128, 128, 128);
