//! Target `assess_mimo`: a multivariable config built structurally from the bytes, and a
//! record that fits it, assessed end to end.
//!
//! The bytes choose the loop's shape (1–3 CVs, 1–3 MVs); the `[data]` lists (in any order
//! of the file's columns, spelled as scalars or lists, and now and then empty, with a
//! duplicate, an overlap between lists, a column the file lacks, one entry too many, or a
//! header that needs quoting); the file's header (a column missing or twice); the offsets
//! (one number or one per channel, any value TOML can write: nan, ±inf, 1e308, or a list
//! of the wrong length); the model (a continuous or discrete transfer matrix of nice or
//! fuzzed elements and dead times, or a discrete state space a, b, c with `d` absent, zero,
//! nonzero or misshapen; now and then a shape that does not fit the lists); the controller
//! (a DMC with fuzzed horizons, weights as scalars or lists, weight convention and
//! estimator; the offset-free LQ on the state space; a given linear controller) or a
//! source that does not fit the loop; the MV limits (one side, both, equal, inverted,
//! infinite, NaN); now and then a zone on the first CV (its set-point left out of the
//! list or not, its limits a column, a constant, NaN or infinite, an MV's column, a
//! column the file lacks, or absent); and the record (a closed loop of the nice static controller around a
//! simple plant at a fuzzed operating point, or fuzzed cells, set-points that never move,
//! odd cells: empty, NaN, ±inf, text, 1e308).
//!
//! Besides the contract of every target, an `Ok` report must name its CVs, set-points
//! and MVs as the config's lists do, in their order, with every signal as long as the
//! time axis; and when every row was assessed, its r, u and y must be the file's columns
//! of those names, value for value: a column read for another channel is a confident
//! wrong answer.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

mod record;

use record::{record, render_csv};

use super::{
    Bytes, assert_bounded, assert_report_finite, nomsens_assess_min_replicates, toml_float,
    write_scratch,
};

/// A TOML basic string.
fn toml_string(text: &str) -> String {
    let mut out = String::from("\"");
    for ch in text.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A CSV field, quoted when it needs to be.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `[a, b, …]` of floats.
fn toml_list(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|&v| toml_float(v)).collect();
    format!("[{}]", items.join(", "))
}

/// `[[…], …]`: rows of floats.
fn toml_matrix(rows: &[Vec<f64>]) -> String {
    let items: Vec<String> = rows.iter().map(|row| toml_list(row)).collect();
    format!("[{}]", items.join(", "))
}

/// A column list, or one name when `scalar` and the list has one.
fn toml_names(names: &[String], scalar: bool) -> String {
    match names {
        [one] if scalar => toml_string(one),
        _ => {
            let items: Vec<String> = names.iter().map(|n| toml_string(n)).collect();
            format!("[{}]", items.join(", "))
        }
    }
}

/// One number for every channel, or a list (one per channel, or with a length that is off).
fn toml_values(bytes: &mut Bytes<'_>, count: usize, nice: Option<f64>) -> String {
    if let Some(value) = nice {
        return toml_float(value);
    }
    match bytes.byte() % 8 {
        0..=2 => toml_float(bytes.float()),
        3..=6 => toml_list(&(0..count).map(|_| bytes.float()).collect::<Vec<_>>()),
        _ => {
            let count = if bytes.byte() % 2 == 0 {
                count + 1
            } else {
                count.saturating_sub(1)
            };
            toml_list(&(0..count).map(|_| bytes.float()).collect::<Vec<_>>())
        }
    }
}

/// `nice`, or when `fuzzed` now and then a number from the bytes.
fn entry(bytes: &mut Bytes<'_>, fuzzed: bool, nice: f64) -> f64 {
    if fuzzed && bytes.byte() >= 192 {
        bytes.float()
    } else {
        nice
    }
}

/// A matrix `rows × cols` of values from `entry`.
fn matrix(rows: usize, cols: usize, mut entry: impl FnMut(usize, usize) -> f64) -> Vec<Vec<f64>> {
    (0..rows)
        .map(|i| (0..cols).map(|j| entry(i, j)).collect())
        .collect()
}

/// The model's kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ModelKind {
    Continuous,
    DiscreteTf,
    StateSpace,
}

/// The file's columns: their headers and values, and whether a cell was made odd.
struct Table {
    headers: Vec<String>,
    values: Vec<Vec<f64>>,
    odd: Vec<bool>,
}

/// The config's column lists.
struct Lists {
    r: Vec<String>,
    u: Vec<String>,
    y: Vec<String>,
}

/// Target `assess_mimo` (see the module's documentation).
pub fn check_assess_mimo(scratch: &Path, data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let shape = bytes.byte();
    let (p, m) = (1 + usize::from(shape % 3), 1 + usize::from(shape / 3 % 3));
    let kind = match shape / 9 % 3 {
        0 => ModelKind::Continuous,
        1 => ModelKind::DiscreteTf,
        _ => ModelKind::StateSpace,
    };
    let flags = bytes.byte();
    let fuzzed_model = flags & 1 != 0;
    let fuzzed_tuning = flags & 2 != 0;
    let fuzzed_record = flags & 4 != 0;
    let with_time = flags & 8 != 0;
    let with_mode = flags & 0x10 != 0;
    let drop_segment = flags & 0x20 != 0;
    let scalars = flags & 0x40 != 0;
    let linear_controller = flags & 0x80 != 0;
    let n_samples = usize::from(bytes.byte()) + usize::from(bytes.byte() & 0x90);
    let acf_lags = [1, 2, 5, 10][usize::from(bytes.byte() % 4)];

    // The file's columns in the standard order; the config lists them in another.
    let std_r: Vec<String> = (1..=p).map(|i| format!("r{i}")).collect();
    let std_u: Vec<String> = (1..=m).map(|j| format!("u{j}")).collect();
    let std_y: Vec<String> = (1..=p).map(|i| format!("y{i}")).collect();
    let rot_y = usize::from(bytes.byte()) % p;
    let rot_u = usize::from(bytes.byte()) % m;
    // sigma_y[a]: the standard CV of the config's CV a; likewise sigma_u.
    let sigma_y: Vec<usize> = (0..p).map(|a| (a + rot_y) % p).collect();
    let sigma_u: Vec<usize> = (0..m).map(|a| (a + rot_u) % m).collect();
    let mut lists = Lists {
        r: sigma_y.iter().map(|&i| std_r[i].clone()).collect(),
        u: sigma_u.iter().map(|&j| std_u[j].clone()).collect(),
        y: sigma_y.iter().map(|&i| std_y[i].clone()).collect(),
    };
    let weird = "y \"1\", é";
    let list_change = bytes.byte();
    if list_change >= 160 {
        match (list_change - 160) % 12 {
            0 => lists.r.clear(),
            1 => lists.u.clear(),
            2 => lists.y.clear(),
            3 => lists.u.push(lists.u[0].clone()),
            4 => lists.y.push(lists.y[0].clone()),
            5 => lists.u[0] = lists.y[0].clone(),
            6 => lists.r[0] = lists.u[0].clone(),
            7 => *lists.y.last_mut().expect("p ≥ 1") = "nope".to_string(),
            8 => lists.u[0] = lists.u[0].to_uppercase(),
            9 => lists.r.push("r9".to_string()),
            10 => lists.y[0] = weird.to_string(),
            _ => {
                lists.u.push("u9".to_string());
            }
        }
    }
    let (pc, mc) = (lists.y.len().max(1), lists.u.len().max(1));

    // The model, in the config's channel order.
    let model_change = bytes.byte();
    let (rows, cols) = match model_change {
        0..=239 => (pc, mc),
        240..=247 => (pc + 1, mc),
        _ => (pc, mc + 1),
    };
    let mut config = String::from("sample_time = 1.0\n[data]\npath = \"data.csv\"\n");
    let _ = writeln!(
        config,
        "r = {}\nu = {}\ny = {}",
        toml_names(&lists.r, scalars),
        toml_names(&lists.u, scalars),
        toml_names(&lists.y, scalars)
    );
    if with_time {
        config.push_str("time = \"t\"\n");
    }
    if with_mode {
        config.push_str("mode = \"mode\"\nauto = [\"AUTO\", \"CAS\"]\n");
    }
    if drop_segment {
        config.push_str("bad_values = \"drop_segment\"\n");
    }
    config.push_str("[model]\n");
    // The standard plant's gains, in the config's order: what the nice models are near.
    let gain = |a: usize, b: usize| {
        let (i, j) = (sigma_y[a % p], sigma_u[b % m]);
        if j % p == i { 1.0 } else { 0.2 }
    };
    let n_states = 1 + usize::from(bytes.byte() % 4);
    match kind {
        ModelKind::Continuous | ModelKind::DiscreteTf => {
            let continuous = kind == ModelKind::Continuous;
            let mut num = Vec::new();
            let mut den = Vec::new();
            let mut dead = Vec::new();
            for a in 0..rows {
                let (mut num_row, mut den_row, mut dead_row) = (Vec::new(), Vec::new(), Vec::new());
                for b in 0..cols {
                    let e = bytes.byte();
                    let (n, d, t) = if fuzzed_model && e >= 160 {
                        let n_num = 1 + usize::from(e % 3);
                        let n_den = 1 + usize::from(e / 3 % 3);
                        let n: Vec<f64> = (0..n_num).map(|_| bytes.float()).collect();
                        let d: Vec<f64> = (0..n_den).map(|_| bytes.float()).collect();
                        let t = if e >= 224 {
                            bytes.float()
                        } else {
                            f64::from(e / 9 % 4)
                        };
                        (n, d, t)
                    } else {
                        let k = gain(a, b) * [1.0, -0.5, 2.0, 0.8][usize::from(e % 4)];
                        let t = f64::from(e / 16 % 4);
                        if continuous {
                            let tau = [1.0, 3.0, 8.0, 20.0][usize::from(e / 4 % 4)];
                            (vec![k], vec![tau, 1.0], t)
                        } else {
                            let pole = [0.5, 0.8, 0.9, 0.95][usize::from(e / 4 % 4)];
                            (vec![0.0, k * (1.0 - pole)], vec![1.0, -pole], t)
                        }
                    };
                    num_row.push(n);
                    den_row.push(d);
                    dead_row.push(t);
                }
                if model_change == 255 && a == 0 {
                    // A ragged row.
                    num_row.pop();
                    dead_row.pop();
                }
                num.push(num_row);
                den.push(den_row);
                dead.push(dead_row);
            }
            let polynomials = |matrix: &[Vec<Vec<f64>>]| -> String {
                if scalars && matrix.len() == 1 && matrix[0].len() == 1 {
                    return toml_list(&matrix[0][0]);
                }
                let rows: Vec<String> = matrix
                    .iter()
                    .map(|row| {
                        let items: Vec<String> = row.iter().map(|c| toml_list(c)).collect();
                        format!("[{}]", items.join(", "))
                    })
                    .collect();
                format!("[{}]", rows.join(", "))
            };
            let dead_time = if scalars && dead.len() == 1 && dead[0].len() == 1 {
                toml_float(dead[0][0])
            } else {
                toml_matrix(&dead)
            };
            let _ = writeln!(
                config,
                "num = {}\nden = {}\ndead_time = {dead_time}",
                polynomials(&num),
                polynomials(&den)
            );
            if !continuous {
                config.push_str("domain = \"discrete\"\n");
            }
        }
        ModelKind::StateSpace => {
            let n = n_states;
            let mut entry = |nice: f64| entry(&mut bytes, fuzzed_model, nice);
            let a = matrix(n, n, |i, j| {
                entry(match j.cmp(&i) {
                    std::cmp::Ordering::Equal => [0.5, 0.7, 0.8, 0.9][i % 4],
                    std::cmp::Ordering::Greater if j == i + 1 => 0.1,
                    _ => 0.0,
                })
            });
            let b = matrix(n, cols, |i, j| {
                entry(if (i + j) % 2 == 0 { 0.5 } else { 0.2 })
            });
            let c = matrix(rows, n, |i, k| entry(if k % rows == i { 1.0 } else { 0.1 }));
            let _ = writeln!(
                config,
                "domain = \"discrete\"\na = {}\nb = {}\nc = {}",
                toml_matrix(&a),
                toml_matrix(&b),
                toml_matrix(&c)
            );
        }
    }
    // `d`: absent, zero, nonzero or misshapen (and refused beside a transfer matrix).
    let d_choice = bytes.byte();
    let d_choice = if kind == ModelKind::StateSpace || d_choice == 255 {
        d_choice % 8
    } else {
        0
    };
    match d_choice {
        4 => {
            let _ = writeln!(
                config,
                "d = {}",
                toml_matrix(&matrix(rows, cols, |_, _| 0.0))
            );
        }
        5 => {
            let value = bytes.float();
            let d = matrix(
                rows,
                cols,
                |i, j| if (i, j) == (0, 0) { value } else { 0.0 },
            );
            let _ = writeln!(config, "d = {}", toml_matrix(&d));
        }
        6 => {
            let _ = writeln!(
                config,
                "d = {}",
                toml_matrix(&matrix(rows, cols + 1, |_, _| 0.0))
            );
        }
        _ => {}
    }

    // The operating point of the record, and the offsets the config gives.
    let u_op: Vec<f64> = (0..m)
        .map(|_| [0.0, 50.0, -3.5, 1e6][usize::from(bytes.byte() % 4)])
        .collect();
    let y_op: Vec<f64> = (0..p)
        .map(|_| [0.0, 20.0, -7.25, 1e6][usize::from(bytes.byte() % 4)])
        .collect();
    for (key, count, op, sigma) in [
        ("u_offset", mc, &u_op, &sigma_u),
        ("y_offset", pc, &y_op, &sigma_y),
    ] {
        match bytes.byte() % 16 {
            0..=7 => {}
            8..=12 => {
                // The true operating point, in the config's order.
                let values: Vec<f64> = (0..count).map(|a| op[sigma[a % sigma.len()]]).collect();
                if scalars && values.len() == 1 {
                    let _ = writeln!(config, "{key} = {}", toml_float(values[0]));
                } else {
                    let _ = writeln!(config, "{key} = {}", toml_list(&values));
                }
            }
            _ => {
                let _ = writeln!(config, "{key} = {}", toml_values(&mut bytes, count, None));
            }
        }
    }

    // The controller. The nice static law u = u_op + K·(r − y), K[a][b] = 0.05 where the
    // config's MV a acts on its CV b, is the one the nice record was made with.
    let k_nice = matrix(mc, pc, |a, b| {
        if sigma_u[a % m] % p == sigma_y[b % p] {
            0.05
        } else {
            0.0
        }
    });
    let source_change = bytes.byte();
    let source = match (kind, source_change) {
        (_, 250) => "given",
        (_, 251) => "identify",
        (ModelKind::StateSpace, 252) => "dmc",
        (ModelKind::Continuous | ModelKind::DiscreteTf, 252) => "offset_free_lq",
        _ if linear_controller => "controller",
        (ModelKind::StateSpace, _) => "offset_free_lq",
        _ => "dmc",
    };
    let _ = writeln!(config, "[nominal]\nsource = \"{source}\"");
    match source {
        "dmc" => {
            let prediction = if fuzzed_tuning {
                1 + usize::from(bytes.byte() % 40)
            } else {
                20
            };
            let control = if fuzzed_tuning {
                usize::from(bytes.byte()) % (prediction + 1)
            } else {
                3
            };
            let _ = writeln!(
                config,
                "[nominal.dmc]\nprediction_horizon = {prediction}\ncontrol_horizon = {control}"
            );
            let tuning = bytes.byte();
            if tuning >= 224 {
                let _ = writeln!(config, "model_horizon = {}", (tuning - 224) * 2);
            }
            // The default settling tolerance (1e-6) unless the tuning is fuzzed.
            if fuzzed_tuning && tuning % 8 == 0 {
                let tolerance = [1e-3, 1e-2, 0.5][usize::from(bytes.byte() % 4).min(2)];
                let tolerance = if bytes.byte() >= 224 {
                    bytes.float()
                } else {
                    tolerance
                };
                let _ = writeln!(config, "settling_tolerance = {}", toml_float(tolerance));
            }
            let (cv, mv) = if fuzzed_tuning {
                (None, None)
            } else {
                (Some(1.0), Some(0.5))
            };
            let _ = writeln!(
                config,
                "cv_weight = {}\nmove_suppression = {}",
                toml_values(&mut bytes, pc, cv),
                toml_values(&mut bytes, mc, mv)
            );
            match tuning % 16 {
                15 => {}
                1..=4 => config.push_str("weight_convention = \"squared\"\n"),
                _ => config.push_str("weight_convention = \"linear\"\n"),
            }
            match tuning / 16 % 8 {
                6 => {
                    let _ = writeln!(
                        config,
                        "estimator = \"filtered_bias\"\nbias_gain = {}",
                        toml_values(&mut bytes, pc, None)
                    );
                }
                7 => {
                    let _ = writeln!(
                        config,
                        "estimator = \"filtered_bias\"\ndisturbance_to_noise_ratio = {}",
                        toml_float(bytes.float())
                    );
                }
                5 if (pc, mc) == (1, 1) => config.push_str("preview = true\n"),
                _ => {}
            }
        }
        "offset_free_lq" => {
            let n = n_states;
            let nd = pc;
            let mut entry = |nice: f64| entry(&mut bytes, fuzzed_tuning, nice);
            let bd = matrix(n, nd, |_, _| entry(0.0));
            let cd = matrix(pc, nd, |i, j| entry(if i == j { 1.0 } else { 0.0 }));
            let kalman = matrix(n + nd, pc, |i, j| entry(if i == n + j { 0.5 } else { 0.0 }));
            let qs = matrix(pc, pc, |i, j| entry(if i == j { 1.0 } else { 0.0 }));
            let rs = matrix(mc, mc, |i, j| entry(if i == j { 0.1 } else { 0.0 }));
            let _ = writeln!(
                config,
                "[nominal.offset_free_lq]\nbd = {}\ncd = {}\nkalman_gain = {}\noutput_weight = {}\ninput_weight = {}",
                toml_matrix(&bd),
                toml_matrix(&cd),
                toml_matrix(&kalman),
                toml_matrix(&qs),
                toml_matrix(&rs)
            );
        }
        "controller" => {
            let nc = if fuzzed_tuning {
                usize::from(bytes.byte() % 4)
            } else {
                0
            };
            let mut entry = |nice: f64| entry(&mut bytes, fuzzed_tuning, nice);
            let a = matrix(nc, nc, |i, j| entry(if i == j { 0.5 } else { 0.0 }));
            let b_r = matrix(nc, pc, |_, _| entry(0.0));
            let b_y = matrix(nc, pc, |_, _| entry(0.0));
            let c = matrix(mc, nc, |_, _| entry(0.0));
            let d_r = matrix(mc, pc, |a, b| entry(k_nice[a][b]));
            let d_y = matrix(mc, pc, |a, b| entry(-k_nice[a][b]));
            let _ = writeln!(
                config,
                "[nominal.controller]\na = {}\nb_r = {}\nb_y = {}\nc = {}\nd_r = {}\nd_y = {}",
                toml_matrix(&a),
                toml_matrix(&b_r),
                toml_matrix(&b_y),
                toml_matrix(&c),
                toml_matrix(&d_r),
                toml_matrix(&d_y)
            );
        }
        "given" => {
            config.push_str("[nominal.given]\nkind = \"s0\"\nnum = [1.0, -0.5]\nden = [1.0]\n");
        }
        _ => {
            config.push_str("[nominal.identify]\npath = \"data.csv\"\nr = \"r1\"\ny = \"y1\"\n");
        }
    }
    // MV limits: one side, both (equal, inverted, infinite, NaN), one for all or one per MV.
    let limit_choice = bytes.byte();
    let sides: &[&str] = match limit_choice % 8 {
        0..=3 => &[],
        4 => &["u_min"],
        5 => &["u_max"],
        _ => &["u_min", "u_max"],
    };
    let mut lower = Vec::new();
    for side in sides {
        let values: Vec<f64> = (0..mc)
            .map(|a| {
                let op = u_op[sigma_u[a % m]];
                let choice = bytes.byte() % 8;
                match (choice, *side) {
                    (0, "u_min") => op - 1e3,
                    (0, _) => op + 1e3,
                    (1, "u_min") => op - 0.01,
                    (1, _) => op + 0.01,
                    (2, _) => bytes.float(),
                    (3, _) => f64::NEG_INFINITY,
                    (4, _) => f64::INFINITY,
                    (5, _) => f64::NAN,
                    (6, _) => lower.get(a).copied().unwrap_or(op),
                    _ => op,
                }
            })
            .collect();
        if scalars || limit_choice >= 248 {
            let _ = writeln!(config, "{side} = {}", toml_float(values[0]));
        } else {
            let _ = writeln!(config, "{side} = {}", toml_list(&values));
        }
        lower = values;
    }
    let _ = writeln!(
        config,
        "[assess]\nacf_lags = {acf_lags}\nbootstrap_replicates = {}",
        nomsens_assess_min_replicates()
    );
    let length = bytes.byte();
    if length >= 232 {
        let value = [0, 1, 10, 60, 61, 5000, 3, 20][usize::from(length % 8)];
        let _ = writeln!(config, "model_error_length = {value}");
    }

    let table = record(
        &mut bytes,
        (p, m),
        n_samples,
        fuzzed_record,
        (&u_op, &y_op),
        (with_time, with_mode),
    );
    // Now and then the first CV of data.y in zone control (its bytes read after the
    // record's, so that the committed seeds keep their records): its set-point left out of
    // data.r (or not), its limits the set-point's column, constants (NaN, ±inf, inverted
    // now and then), an MV's column, a column the file lacks, or absent.
    let zone_choice = bytes.byte();
    let zoned = zone_choice >= 208 && !lists.y.is_empty() && !lists.r.is_empty();
    if zoned {
        let cv = lists.y[0].clone();
        let r_line = format!("r = {}", toml_names(&lists.r, scalars));
        if zone_choice % 4 != 3 {
            let others: Vec<String> = lists.r[1..].to_vec();
            config = config.replacen(&r_line, &format!("r = {}", toml_names(&others, false)), 1);
        }
        let _ = writeln!(config, "[zones.{}]", toml_string(&cv));
        let level = y_op.first().copied().unwrap_or(0.0);
        for (end, shift) in [("low", -0.5), ("high", 0.5)] {
            let value = match bytes.byte() % 8 {
                0 | 1 => Some(toml_string(&lists.r[0])),
                2 | 3 => Some(toml_float(level + shift)),
                4 => Some(toml_float(bytes.float())),
                5 => Some(toml_string(lists.u.first().map_or("u1", String::as_str))),
                6 => Some(toml_string("lo9")),
                _ => None,
            };
            if let Some(value) = value {
                let _ = writeln!(config, "{end} = {value}");
            }
        }
    }
    write_scratch(
        scratch,
        "data.csv",
        render_csv(&table, n_samples).as_bytes(),
    );
    let config_path = write_scratch(scratch, "config.toml", config.as_bytes());
    match nomsens_files::assess::assess_config(&config_path) {
        Ok(report) => {
            assert_report_finite(&report);
            assert_channels_kept(&report, &lists, &table, (n_samples, zoned));
        }
        Err(error) => assert_bounded(&error),
    }
}

/// An `Ok` report's channels are the config's, in order, and (when every row was
/// assessed) carry the file's columns of those names.
#[track_caller]
fn assert_channels_kept(
    report: &nomsens_pipeline::Report,
    lists: &Lists,
    table: &Table,
    (n, zoned): (usize, bool),
) {
    let cvs: Vec<&str> = report.cvs.iter().map(|c| c.name.as_str()).collect();
    let set_points: Vec<&str> = report.cvs.iter().map(|c| c.set_point.as_str()).collect();
    let mvs: Vec<&str> = report.mvs.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(cvs, lists.y, "the report's CVs are data.y");
    // A zoned first CV's set-point is its zone, its signal the zone's centre.
    let first = usize::from(zoned);
    if zoned {
        assert!(set_points[0].starts_with("zone ["), "{}", set_points[0]);
        assert!(
            report.cvs[0].zone.is_some(),
            "the zoned CV reports its zone"
        );
    }
    assert_eq!(
        set_points[first..],
        lists.r[first..],
        "the report's set-points are data.r"
    );
    assert_eq!(mvs, lists.u, "the report's MVs are data.u");
    let signals = &report.signals;
    let n_kept = signals.time.len();
    assert_eq!(
        signals.segment_lengths.iter().sum::<usize>(),
        n_kept,
        "segment lengths"
    );
    for (what, channels, count) in [
        ("set_points", &signals.set_points, lists.r.len()),
        ("inputs", &signals.inputs, lists.u.len()),
        ("outputs", &signals.outputs, lists.y.len()),
        ("model_outputs", &signals.model_outputs, lists.y.len()),
        ("nominal_outputs", &signals.nominal_outputs, lists.y.len()),
    ] {
        assert_eq!(channels.len(), count, "{what}: one per channel");
        for values in channels {
            assert_eq!(values.len(), n_kept, "{what}: as long as the time axis");
        }
    }
    assert!(n_kept <= n, "{n_kept} samples assessed of {n} rows");
    if n_kept != n {
        return;
    }
    let columns: HashMap<&str, (&Vec<f64>, bool)> = table
        .headers
        .iter()
        .zip(table.values.iter().zip(&table.odd))
        .map(|(h, (v, &odd))| (h.as_str(), (v, odd)))
        .collect();
    for (what, names, channels, skip) in [
        ("r", &lists.r, &signals.set_points, first),
        ("u", &lists.u, &signals.inputs, 0),
        ("y", &lists.y, &signals.outputs, 0),
    ] {
        for (name, assessed) in names.iter().zip(channels).skip(skip) {
            let Some(&(values, odd)) = columns.get(name.as_str()) else {
                panic!("{what} column {name:?} is not in the file, yet the report has it");
            };
            if odd {
                continue;
            }
            let same = values
                .iter()
                .zip(assessed)
                .all(|(a, b)| a == b || (a.is_nan() && b.is_nan()));
            assert!(
                same,
                "{what} channel {name:?} is not the file's column {name:?}"
            );
        }
    }
}
