//! The record of target `assess_mimo`: the loop's signals, the file's header and odd
//! cells, and the CSV text.

use super::super::{Bytes, csv_float};
use super::{Table, csv_field};

/// The record: set-point steps, the nice static law around a simple plant at the
/// operating point (or fuzzed cells), the time and mode columns, a few odd cells, and
/// the header's changes.
pub(super) fn record(
    bytes: &mut Bytes<'_>,
    (p, m): (usize, usize),
    n_samples: usize,
    fuzzed: bool,
    (u_op, y_op): (&[f64], &[f64]),
    (with_time, with_mode): (bool, bool),
) -> Table {
    let record_change = bytes.byte();
    // The choices that keep a record assessable are those of byte 0, the byte every
    // read gives once the input has run out.
    let moving = record_change % 8 != 7;
    let amplitude = [1.0, -0.5, 1e-9, 1e9][usize::from(record_change / 8 % 4)];
    let mut r = vec![vec![0.0; n_samples]; p];
    let mut u = vec![vec![0.0; n_samples]; m];
    let mut y = vec![vec![0.0; n_samples]; p];
    let (mut u_dev, mut y_dev) = (vec![0.0; m], vec![0.0; p]);
    for k in 0..n_samples {
        for i in 0..p {
            let period = 40 + 10 * i;
            let step = moving && ((k + 13 * i) / period) % 2 == 1;
            r[i][k] = y_op[i] + if step { amplitude } else { 0.0 };
        }
        for (j, u_j) in u_dev.iter_mut().enumerate() {
            let i = j % p;
            *u_j = 0.05 * ((r[i][k] - y_op[i]) - y_dev[i]);
        }
        for i in 0..p {
            y[i][k] = y_op[i] + y_dev[i];
        }
        for j in 0..m {
            u[j][k] = u_op[j] + u_dev[j];
        }
        for (i, y_i) in y_dev.iter_mut().enumerate() {
            let drive: f64 = (0..m)
                .map(|j| if j % p == i { u_dev[j] } else { 0.2 * u_dev[j] })
                .sum();
            *y_i = 0.8 * *y_i + 0.2 * drive;
        }
        if fuzzed && !bytes.is_empty() {
            for column in r.iter_mut().chain(u.iter_mut()).chain(y.iter_mut()) {
                column[k] = bytes.float();
            }
        }
    }
    let mut headers: Vec<String> = Vec::new();
    let mut values: Vec<Vec<f64>> = Vec::new();
    for (prefix, columns) in [("r", r), ("u", u), ("y", y)] {
        for (index, column) in columns.into_iter().enumerate() {
            headers.push(format!("{prefix}{}", index + 1));
            values.push(column);
        }
    }
    if with_time {
        headers.push("t".to_string());
        values.push((0..n_samples).map(|k| k as f64).collect());
    }
    if with_mode {
        // 1 for AUTO, 0 for MAN, as the mode flag reads them.
        headers.push("mode".to_string());
        values.push(
            (0..n_samples)
                .map(|k| if k % 97 == 96 { 0.0 } else { 1.0 })
                .collect(),
        );
    }
    let n_columns = headers.len();
    let mut odd = vec![false; n_columns];
    match record_change / 32 {
        5 => {
            // A column missing.
            headers.remove(n_columns - 1 - usize::from(with_time) - usize::from(with_mode));
            values.remove(n_columns - 1 - usize::from(with_time) - usize::from(with_mode));
            odd.pop();
        }
        6 => {
            // A column twice.
            headers.push(headers[p].clone());
            values.push(values[p].clone());
            odd.push(false);
            odd[p] = true;
        }
        7 => {
            // A header that needs quoting, as one of the lists may name it.
            headers[p + m] = "y \"1\", é".to_string();
        }
        _ => {}
    }
    // Odd cells: NaN in the values stands for an empty cell, the rest are written as is.
    let n_odd = if record_change % 4 == 1 {
        usize::from(bytes.byte() % 4)
    } else {
        0
    };
    for _ in 0..n_odd {
        let row = usize::from(bytes.byte()) * n_samples / 256;
        let column = usize::from(bytes.byte()) % headers.len();
        let value = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e308,
            -1e308,
            5e-324,
            -0.0,
            f64::MAX,
        ][usize::from(bytes.byte() % 8)];
        if row < n_samples {
            values[column][row] = value;
            odd[column] = true;
        }
    }
    Table {
        headers,
        values,
        odd,
    }
}

/// The CSV text of `table`: NaN cells written empty, mode cells as AUTO or MAN.
pub(super) fn render_csv(table: &Table, n_samples: usize) -> String {
    let header: Vec<String> = table.headers.iter().map(|h| csv_field(h)).collect();
    let mut csv = header.join(",");
    csv.push('\n');
    for k in 0..n_samples {
        for (index, (name, column)) in table.headers.iter().zip(&table.values).enumerate() {
            if index > 0 {
                csv.push(',');
            }
            let value = column[k];
            if name == "mode" {
                csv.push_str(if value == 1.0 { "AUTO" } else { "MAN" });
            } else if !value.is_nan() {
                csv.push_str(&csv_float(value));
            }
        }
        csv.push('\n');
    }
    csv
}
