//! The `nomsens` command: assess model–plant mismatch of an MPC loop from the files a plant
//! historian exports, and write a report a control engineer wants to read.
//!
//! The binary (`src/main.rs`) parses the command line with clap, calls this library and
//! maps every error to exit code 2 and one line on stderr. The library does the file
//! work; the numerics are those of `nomsens-lti`, `nomsens-mpc`, `nomsens-ident` and
//! `nomsens-assess`.
//!
//! # How the pieces fit
//! - [`config`]: the TOML config, checked against a schema first (an unknown key is named,
//!   with the closest valid key from [`suggest`]), then into an [`config::AssessConfig`]
//!   whose paths are resolved against the config file's directory.
//! - [`data`]: CSV columns by header, every cell checked (line and column in the message),
//!   an optional time column (numbers or ISO 8601 date-times, see [`time`]) checked for
//!   uniform sampling, parsed in parallel chunks; the delimiter and decimal sign detected
//!   or given, rows under the header skipped.
//! - [`select`]: which rows are assessed (the `start`/`end` window, the mode column, bad
//!   values): each continuous run is a segment, assessed from its own start.
//! - [`init`]: `nomsens init`, a commented template config guessed from a CSV.
//! - [`model`]: the controller's model G0 (ZOH of a continuous model, or discrete).
//! - [`assess`]: [`assess::measure`] (data, G0, S0, ŷ = G0·u, y0 = y − S0·(y − ŷ)) and
//!   [`assess::conclude`] (Ivar, ACFs, SQR, diagnosis); [`assess::assess_and_write`]
//!   writes `y0.csv` as soon as y0 exists, while the controller replay, the matched Ivar
//!   and the indices are computed (each deterministic, so the result does not depend on
//!   the number of cores).
//! - [`replay`]: for `source = "dmc"`, the configured controller replayed on the record
//!   (beside y0) and the fit of its moves to the recorded ones, with a warning below 90 %.
//! - [`report`]: `report.json` and `y0.csv`, staged under temporary names and renamed into
//!   place only when every output succeeded; `report.md` and the self-contained
//!   `report.html` (inline SVG plots from plotters) come from a private `html` module.
//! - [`multivariable`]: a config in the multivariable forms (lists of columns, a transfer
//!   matrix or a discrete state space, `offset_free_lq`, `controller` or `dmc`): y0, Ivar,
//!   matched Ivar and diagnosis per CV, the channels ranked, saturation and innovations
//!   (docs/config.md).
//! - [`batch`]: `assess-batch`, loops in parallel with rayon, one loop's error kept in its
//!   row of the summary.
//! - [`discretize`]: `nomsens discretize`, a model's ZOH discretisation as JSON.
//!
//! # Commands
//! ```text
//! nomsens init DATA.csv [-o CONFIG.toml] [--force] # a template config guessed from the CSV
//! nomsens assess CONFIG.toml [--out DIR]        # default DIR: ./nomsens-report
//! nomsens assess-batch MANIFEST.toml [--out DIR] # default DIR: ./nomsens-batch
//! nomsens discretize --num 3.04 --den 63.1 1 [--dead-time 30] --ts 15
//! ```
//! Exit codes: 0 success; 2 for any error of the input or the command line (one line on
//! stderr: file, place, what to do); `assess-batch` exits with 1 when the batch ran but
//! some loops failed (their errors are in `summary.csv`).
//!
//! # The config
//! ```toml
//! sample_time = 15.0                 # in time_unit
//! # time_unit = "s"                  # "s" (default), "min" or "h": the unit of sample_time, of a numeric
//! #                                  # time column and of a continuous model's time (coefficients, dead_time)
//! [data]
//! path = "data.csv"                  # header row; columns r, u, y by default
//! # r = "SP"  u = "MV"  y = "CV"      # renames
//! # time = "t"                       # a time column "t" is checked when present; a named one must exist;
//! #                                  # numbers in time_unit or ISO 8601 date-times (T or space, fractional
//! #                                  # seconds, Z or ±hh:mm; without a zone read as UTC)
//! # delimiter = ";"                  # ",", ";", "\t" or "|"; detected from the header row when left out
//! # decimal = ","                    # "." or ","; detected from the first rows when left out
//! # skip_rows = 1                    # rows under the header that are not data (a units row)
//! # start = "2026-11-01T06:00:00"    # window: first and last time-column values assessed (inclusive),
//! # end = 36000.0                    # numbers for a numeric column, date-times for an ISO one
//! # mode = "FIC101.MODE"             # keep only samples whose mode cell is one of auto
//! # auto = ["AUTO", "CAS"]           # (default ["AUTO"]; trimmed, case ignored)
//! # bad_values = "error"             # or "drop_segment": a bad r/u/y cell ends the segment there
//! #                                  # (a bad time stamp is always an error)
//! [model]                            # the controller's model G0
//! num = [3.04]                       # continuous: descending powers of s
//! den = [63.1, 1.0]
//! dead_time = 0.0                    # in time_unit
//! # domain = "discrete"              # then num/den are in z^-1 and dead_time a whole number of samples
//! [nominal]
//! source = "dmc"                     # "dmc", "identify" or "given"
//! [nominal.dmc]                      # S0 exact from the controller's linear realisation
//! prediction_horizon = 32
//! control_horizon = 8
//! # model_horizon = 200              # default: until the step response settles (settling_tolerance, 1e-6)
//! cv_weight = 550.0
//! move_suppression = 100.0
//! weight_convention = "linear"       # required: "linear" (textbook DMC) or "squared" (MATLAB)
//! # estimator = "bias"               # or "filtered_bias" with bias_gain = L or disturbance_to_noise_ratio = σ
//! # preview = false
//! # [nominal.identify]               # S0 = 1 − T0, T0 identified from a nominal simulation r → y
//! # path = "nominal.csv"   r = "r"   y = "y"
//! # structure = "arx"                # na, nb, nk (nk defaults to G0's delay); or "fir": length, nk;
//! #                                  # orders omitted: selected by BIC up to max_order (default 6)
//! # [nominal.given]                  # coefficients in z^-1 at sample_time
//! # kind = "t0"                      # or "s0"
//! # num = [...]   den = [...]   delay = 0
//! [assess]
//! acf_lags = 40                      # default 30
//! # base = "base.csv"                # base case for SQR (column base_column, default "y")
//! # ivar_lower = 0.95   ivar_upper = 1.05
//! ```
//! The batch manifest is `[[loop]]` tables with `name` (the loop's output sub-directory)
//! and `config`.
//!
//! # Outputs
//! - `report.json`: `ivar`, `var_control_error`, `var_nominal_control_error` (population
//!   variances), `acf_y`, `acf_y0` (lags 0..=`acf_lags`), `acf_band` (1.96/√n),
//!   `diagnosis` (`effect`, thresholds, oscillation, sentences), `g0` and `s0`
//!   (`num`, `den` in z⁻¹, `delay`, `sample_time`; S0 also `source` and `spectral_radius`),
//!   `n_samples`, `sample_time` and `time_unit` (`"s"`, `"min"`, `"h"`), `time_range`
//!   (`first`, `last`: the first and last time stamps assessed, ISO text when the time
//!   column held date-times, UTC with `Z` when they had a zone; `from_column`),
//!   `data_quality` (`samples_used`, `segments`, `segments_dropped`, `set_point_moves`,
//!   `saturation_fraction`, `starts_at_rest`, `u_offset`, `y_offset`, `operating_point`),
//!   `matched_ivar` (the verdict's index and interval), `controller_replay` (for
//!   `source = "dmc"`: `fit_percent` of the configured controller's replayed moves to the
//!   recorded ones, `samples`, and `reason` when the fit is not defined; null for the other
//!   sources; see [`replay`]), `warnings`, `sqr` (`sum`, `mean`) when a base case is given,
//!   and `notes`.
//!
//! With a window or a mode column, each continuous run of selected rows is a segment; ŷ
//! and y0 are computed per segment from zero state, segments shorter than
//! 4·`acf_lags` (at least `nomsens_assess::MIN_SAMPLES`) are dropped and counted, and the
//! indices pool the segments (`nomsens_assess::diagnose_segmented`: Ivar from population
//! variances over all pooled samples; each ACF with one mean and denominator over the
//! pooled samples, lagged products summed within segments only, band 1.96/√n).
//! - `y0.csv`: the input rows assessed, as written (every column, the user's number
//!   format; no skipped rows), then `yhat` and `y0` (`nomsens_yhat`/`nomsens_y0` if the
//!   input already has those names), in the input's delimiter and decimal sign.
//! - `report.md`, `report.html`: the verdict, the indices, plots of r, y, y0 and of y, ŷ
//!   over time and of both ACFs with their band, the models and the caveats. The page has
//!   no script and fetches nothing.
//!
//! # Checks that are not in CI
//! The end-to-end time on a year of 3-second data (1e7 samples), in release:
//! ```sh
//! cargo build --release -p nomsens-cli --bin nomsens --example m2f_data
//! target/release/examples/m2f_data --samples 10000000 /tmp/nomsens-1e7
//! grep -v '^base' examples/m2f/m2f.toml > /tmp/nomsens-1e7/m2f.toml
//! sync   # let the writeback of earlier runs finish, or it competes with this one
//! /usr/bin/time -v target/release/nomsens assess /tmp/nomsens-1e7/m2f.toml --out /tmp/nomsens-1e7/out
//! ```
//! Measured on this 2-core machine in one run of four rounds, alternating three builds on
//! the same data (517 MB in, 886 MB of `y0.csv` out; the machine otherwise idle, but its
//! times vary by ±30 % from round to round):
//! - before the data-quality checks, the controller replay, the innovations and the
//!   matched Ivar were added: 4.6–6.7 s (1.3 GB peak memory);
//! - with them, y0.csv written after the matched Ivar: 9.7–13.8 s;
//! - now, y0.csv written while the replay, the matched Ivar and the indices run, the
//!   matched Ivar's block scores in parallel: 7.0–11.2 s (1.7 GB peak), 0.66–0.85 of the
//!   previous build's time in each round and 1.4–2.0 times the first's. perf puts the
//!   matched Ivar's first pass (the cross products of its instruments and regressors,
//!   faer's matrix products on 1024-row chunks) at about a tenth of the CPU time, the
//!   replay at about a twentieth.
//!
//! A 2 × 2 loop of the same length (the TCLab controller on a plant with a 20 % stronger
//! input matrix, 947 MB of CSV):
//! ```sh
//! cargo build --release -p nomsens-cli --bin nomsens --example tclab_data
//! target/release/examples/tclab_data --samples 10000000 /tmp/nomsens-tclab-1e7
//! target/release/nomsens assess /tmp/nomsens-tclab-1e7/loop.toml --out /tmp/nomsens-tclab-1e7/out
//! ```
//! Measured in one run of four rounds, each running the build before the matched Ivar
//! filtered its regressors block by block and then this one, SISO and 2 × 2, on the same
//! files (the machine otherwise idle), then four more rounds of this build alone:
//!
//! | build | SISO | 2 × 2 | 2 × 2 / SISO, per round |
//! |---|---|---|---|
//! | before | 6.1–7.2 s, 1.77 GB peak | 15.9–17.4 s, 4.76 GB peak | 2.2–2.8 |
//! | now | 5.9–6.4 s, 1.42 GB peak | 10.2–11.6 s, 3.14 GB peak | 1.6–2.0 (median 1.67) |
//! | now, alone | 6.0–6.4 s | 9.9–10.9 s | 1.63–1.71 |
//!
//! The build before kept S0's channels applied to every regressor signal for the whole
//! record (p²·(m·(1 + K) + 1) records); perf put a quarter of its 2 × 2 time in the
//! kernel zeroing the fresh pages. Now the matched Ivar's filters run once forward, block
//! by block beside the cross products (`nomsens_assess::mismatch_evidence_channels`),
//! `y0.csv` is written while the indices are computed and the CVs' diagnoses run in
//! parallel. Of the 2 × 2 run's 10 s, reading the 947 MB CSV takes 3.3 s (SISO: 1.8 s
//! for 517 MB) and the ACFs at 60 lags of two CVs (SISO: 40 lags, one CV) 1.3 s.
//! The rendering of `report.html` in headless Chromium (Debian package `chromium`):
//! ```sh
//! target/release/nomsens assess examples/m2f/m2f.toml --out /tmp/m2f-report
//! chromium --headless --no-sandbox --disable-gpu --disable-background-networking \
//!   --disable-component-update --disable-sync --no-first-run --user-data-dir="$(mktemp -d)" \
//!   --screenshot=/tmp/m2f-report.png --window-size=1200,2400 file:///tmp/m2f-report/report.html
//! ```
//! then look at `/tmp/m2f-report.png`: the verdict box, the indices table, three plots
//! with axes, legends and the ACF band, the models and the notes.
//!
//! # Example
//! The ZOH model `nomsens discretize` prints, and a suggestion for a misspelled key:
//! ```
//! let model = nomsens_cli::discretize::discretize(&[3.04], &[63.1, 1.0], 0.0, 15.0)?;
//! // 3.04/(63.1 s + 1) at 15 s: 0.6432 z⁻¹/(1 − 0.7884 z⁻¹).
//! assert_eq!(model.tf.delay, 1);
//! assert!((model.tf.den[1] + (-15.0f64 / 63.1).exp()).abs() < 1e-15);
//! assert!(model.stable);
//! let keys = ["path", "r", "u", "y", "time"];
//! assert_eq!(nomsens_cli::suggest::closest("pth", keys), Some("path"));
//! # Ok::<(), nomsens_cli::Error>(())
//! ```
#![deny(missing_docs)]
// Errors carry the file, place and candidates a message needs; one is built per run at
// most, never on a hot path, so their size does not matter.
#![allow(clippy::result_large_err)]

pub mod assess;
pub mod batch;
pub mod config;
pub mod data;
pub mod discretize;
mod error;
mod html;
pub mod init;
pub mod model;
pub mod multivariable;
pub mod replay;
pub mod report;
pub mod select;
pub mod suggest;
pub mod time;

pub use error::{Error, Result};

/// The self-contained `report.html` page of `assessment`, as `nomsens assess` writes it
/// (for callers that compute the assessment themselves, such as the Python bindings).
///
/// # Errors
/// [`Error::Render`] when a plot cannot be drawn.
pub fn render_html(assessment: &report::Assessment) -> Result<String> {
    html::render_html(assessment).map_err(|message| Error::Render { message })
}

/// The report page of a multivariable assessment, as `nomsens assess` writes it.
///
/// # Errors
/// [`Error::Render`] when a plot cannot be drawn.
pub fn render_multivariable_html(assessment: &multivariable::MimoAssessment) -> Result<String> {
    html::render_mimo_html(assessment).map_err(|message| Error::Render { message })
}
