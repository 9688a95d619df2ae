//! `nomsens init DATA.csv`: a commented template config guessed from a CSV's header and
//! first rows.
//!
//! What can be read off the file is filled in: the r, u, y, time and mode columns (by the
//! words of their tags, such as `.SP`, `.OP`, `.PV`: every column of a role, so that an
//! export of a multivariable loop gives lists, each CV's set-point the one of its own
//! tag), the delimiter and decimal sign, a units row under the header, the sample time
//! (the median step of the time column) and the mode values. What cannot, the
//! controller's model and tuning, is left as commented placeholders (in the shapes the
//! loop needs) that the config check names until they are filled.

use std::io::Read;
use std::path::Path;

use crate::data::{CsvOptions, DELIMITERS, detect_dialect};
use crate::error::{Error, Result, quoted};

/// Bytes of the file read to guess from: a header and some thousands of rows.
const HEAD_BYTES: u64 = 1 << 20;

/// Rows used to guess the sample time and the mode values.
const GUESS_ROWS: usize = 2000;

/// Leading rows under the header that may be skipped as units or descriptions.
const MAX_SKIPPED_ROWS: usize = 3;

/// What `init` guessed about a file, rendered by [`InitGuess::template`].
#[derive(Debug, Clone, PartialEq)]
pub struct InitGuess {
    /// The data file as the config should name it.
    pub data_path: String,
    /// The field delimiter.
    pub delimiter: u8,
    /// The decimal sign.
    pub decimal: u8,
    /// Rows under the header that are not numbers (a units row).
    pub skip_rows: usize,
    /// The set-point columns, one per CV in the order of `outputs` (empty when none is
    /// found).
    pub set_points: Vec<String>,
    /// The controller output (MV) columns.
    pub inputs: Vec<String>,
    /// The measured output (CV) columns.
    pub outputs: Vec<String>,
    /// The time column.
    pub time: Option<String>,
    /// The mode column.
    pub mode: Option<String>,
    /// The distinct values of the mode column in the rows read.
    pub mode_values: Vec<String>,
    /// The median step of the time column, and whether it is in seconds of date-times.
    pub sample_time: Option<(f64, bool)>,
    /// The first time stamp as written.
    pub first_time: Option<String>,
    /// Every header, for the comment that lists them.
    pub headers: Vec<String>,
}

/// Guesses a config for the CSV at `path`, naming it `data_path` in the config.
pub fn guess(path: &Path, data_path: &str) -> Result<InitGuess> {
    let mut head = Vec::new();
    std::fs::File::open(path)
        .and_then(|file| file.take(HEAD_BYTES).read_to_end(&mut head))
        .map_err(|source| Error::Read {
            path: path.to_path_buf(),
            source,
        })?;
    let text =
        String::from_utf8_lossy(head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&head)).into_owned();
    if text.trim().is_empty() {
        return Err(Error::EmptyFile {
            path: path.to_path_buf(),
        });
    }
    // The delimiter from the header; the decimal sign once a units row is skipped.
    let delimiter = detect_dialect(text.as_bytes(), &CsvOptions::default()).delimiter;
    let mut reader = crate::data::csv_reader(text.as_bytes(), delimiter);
    let headers = crate::data::header_row(&mut reader, path)?;
    let mut rows: Vec<Vec<String>> = Vec::new();
    for record in reader.records().take(GUESS_ROWS + MAX_SKIPPED_ROWS) {
        // The last record of the head may be cut in the middle; it is not needed.
        let Ok(record) = record else { break };
        rows.push(record.iter().map(str::to_string).collect());
    }
    let numeric = |cell: &str| {
        let cell = cell.trim();
        !cell.is_empty()
            && (cell.parse::<f64>().is_ok() || cell.replace(',', ".").parse::<f64>().is_ok())
    };
    let skip_rows = rows
        .iter()
        .take(MAX_SKIPPED_ROWS)
        .take_while(|row| !row.iter().any(|cell| numeric(cell)))
        .count();
    let decimal = detect_dialect(
        text.as_bytes(),
        &CsvOptions {
            delimiter: Some(delimiter),
            skip_rows,
            ..CsvOptions::default()
        },
    )
    .decimal;
    let rows = &rows[skip_rows.min(rows.len())..];

    let mut taken: Vec<usize> = Vec::new();
    let mut pick = |matches: &dyn Fn(&str) -> bool| {
        let index = (0..headers.len())
            .find(|&i| !taken.contains(&i) && matches(&headers[i].to_ascii_uppercase()))?;
        taken.push(index);
        Some(index)
    };
    let ends = |name: &str, suffixes: &[&str]| suffixes.iter().any(|s| name.ends_with(s));
    let time = pick(&|h| {
        matches!(
            h,
            "T" | "TIME" | "TIMESTAMP" | "DATE" | "DATETIME" | "DATE TIME"
        ) || ends(h, &["TIME", "TIMESTAMP", "DATE"])
    });
    let mode = pick(&|h| ends(h, &["MODE"]));
    // Roles by the words of a tag, so that an attribute suffix (DeltaV's `.CV`, `.VALUE`)
    // or spelled-out names ("Setpoint", "Process Value") do not hide them; a column with a
    // set-point or output word is never taken as the measured output.
    let has = |h: &str, words: &[&str]| tag_words(h).iter().any(|w| words.contains(&w.as_str()));
    let set_point_words = ["SP", "SETPOINT", "SPT", "SETP"];
    let input_words = ["OP", "MV", "OUT", "OUTPUT"];
    let is_set_point = |h: &str| {
        h == "R"
            || has(h, &set_point_words)
            || tag_words(h)
                .windows(2)
                .any(|w| w[0] == "SET" && w[1] == "POINT")
    };
    let is_input = |h: &str| h == "U" || has(h, &input_words);
    let is_output = |h: &str| {
        let words = tag_words(h);
        h == "Y"
            || (!is_set_point(h)
                && !is_input(h)
                && (has(h, &["PV", "MEAS", "MEASUREMENT"])
                    || words
                        .windows(2)
                        .any(|w| w[0] == "PROCESS" && w[1] == "VALUE")
                    || words.last().is_some_and(|w| w == "CV")))
    };
    let mut every = |matches: &dyn Fn(&str) -> bool| {
        let mut found = Vec::new();
        while let Some(index) = pick(matches) {
            found.push(index);
        }
        found
    };
    let set_point_columns = every(&|h| is_set_point(h));
    let inputs = every(&|h| !is_set_point(h) && is_input(h));
    let outputs = every(&is_output);
    // Each CV's set-point is the one of its own tag (the tag's words less the role's),
    // else the next one left, in file order.
    let role_words = [
        "SP",
        "SETPOINT",
        "SPT",
        "SETP",
        "SET",
        "POINT",
        "PV",
        "MEAS",
        "MEASUREMENT",
        "PROCESS",
        "VALUE",
        "CV",
    ];
    let base = |index: usize| -> Vec<String> {
        tag_words(&headers[index])
            .into_iter()
            .filter(|w| !role_words.contains(&w.as_str()))
            .collect()
    };
    let mut unassigned = set_point_columns.clone();
    let mut set_points = Vec::new();
    for &output in &outputs {
        let own = unassigned.iter().position(|&sp| base(sp) == base(output));
        match own.or((!unassigned.is_empty()).then_some(0)) {
            Some(position) => set_points.push(unassigned.remove(position)),
            None => break,
        }
    }

    let column = |index: usize| rows.iter().filter_map(move |row| row.get(index));
    let (sample_time, first_time) = match time {
        Some(index) => {
            let mut stamps: Vec<(f64, bool)> = Vec::new();
            for cell in column(index) {
                let number = cell
                    .parse::<f64>()
                    .ok()
                    .or_else(|| (decimal == b',').then(|| cell.replace(',', ".").parse().ok())?);
                match number {
                    Some(value) => stamps.push((value, false)),
                    None => match nomsens_config::time::parse_iso(cell) {
                        Ok(date_time) => stamps.push((date_time.seconds, true)),
                        Err(_) => break,
                    },
                }
            }
            let mut steps: Vec<f64> = stamps.windows(2).map(|w| w[1].0 - w[0].0).collect();
            steps.retain(|step| step.is_finite() && *step > 0.0);
            steps.sort_by(f64::total_cmp);
            let median = steps.get(steps.len() / 2).copied();
            let iso = stamps.first().is_some_and(|(_, iso)| *iso);
            (median.map(|m| (m, iso)), column(index).next().cloned())
        }
        None => (None, None),
    };
    let mut mode_values: Vec<String> = Vec::new();
    if let Some(index) = mode {
        for cell in column(index) {
            if !cell.is_empty() && !mode_values.contains(cell) && mode_values.len() < 20 {
                mode_values.push(cell.clone());
            }
        }
    }
    let name = |index: Option<usize>| index.map(|i| headers[i].clone());
    let names = |indices: &[usize]| indices.iter().map(|&i| headers[i].clone()).collect();
    Ok(InitGuess {
        data_path: data_path.to_string(),
        delimiter,
        decimal,
        skip_rows,
        set_points: names(&set_points),
        inputs: names(&inputs),
        outputs: names(&outputs),
        time: name(time),
        mode: name(mode),
        mode_values,
        sample_time,
        first_time,
        headers,
    })
}

/// `value` as a TOML basic string.
fn toml_string(value: &str) -> String {
    let mut out = String::from("\"");
    for c in value.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A key line with its comment aligned at column 36.
fn line(text: &mut String, assignment: &str, comment: &str) {
    if comment.is_empty() {
        text.push_str(assignment);
    } else {
        text.push_str(&format!("{assignment:<34} # {comment}"));
    }
    text.push('\n');
}

impl InitGuess {
    /// The template config.
    pub fn template(&self) -> String {
        let mut t = String::new();
        t.push_str(
            "# nomsens assessment config, written by `nomsens init` from the header and first rows\n\
             # of the data file. Check every guess, then fill in [model] and [nominal]: nomsens\n\
             # cannot read the controller off the data. Keys are documented in docs/config.md.\n\n",
        );
        match self.sample_time {
            Some((step, true)) => line(
                &mut t,
                &format!("sample_time = {step:?}"),
                "seconds: the median step of the time column",
            ),
            Some((step, false)) => line(
                &mut t,
                &format!("sample_time = {step:?}"),
                "the median step of the time column, in its unit (time_unit)",
            ),
            None => line(
                &mut t,
                "# sample_time = ...",
                "FILL IN (required): no time column found; the sample time in time_unit",
            ),
        }
        line(
            &mut t,
            "# time_unit = \"s\"",
            "\"s\", \"min\" or \"h\": sample_time, a numeric time column, the model's time",
        );
        t.push_str("\n[data]\n");
        line(
            &mut t,
            &format!("path = {}", toml_string(&self.data_path)),
            "",
        );
        let listed: Vec<String> = self.headers.iter().map(|h| quoted(h)).collect();
        t.push_str(&format!("# columns: {}\n", listed.join(", ")));
        let (p, m) = self.shape();
        let role =
            |t: &mut String, key: &str, values: &[String], what: &str, count: usize| match values {
                [] => line(
                    t,
                    &format!("{key} = \"\""),
                    &format!("FILL IN: the header of {what} (not guessed)"),
                ),
                [one] if count == 1 => line(t, &format!("{key} = {}", toml_string(one)), what),
                many => {
                    let listed: Vec<String> = many.iter().map(|h| toml_string(h)).collect();
                    let missing = count.saturating_sub(many.len());
                    let note = if missing > 0 {
                        format!("{what}s; FILL IN {missing} more (not guessed)")
                    } else {
                        format!("{what}s, in order")
                    };
                    line(t, &format!("{key} = [{}]", listed.join(", ")), &note)
                }
            };
        role(&mut t, "r", &self.set_points, "the set-point", p);
        role(&mut t, "u", &self.inputs, "the controller output (MV)", m);
        role(&mut t, "y", &self.outputs, "the measured output (CV)", p);
        line(
            &mut t,
            "# d = []",
            "the measured disturbances (DVs, feedforward), if any: their headers; G0 then has a column per DV after the MVs'",
        );
        match &self.time {
            Some(header) => line(
                &mut t,
                &format!("time = {}", toml_string(header)),
                "numbers in time_unit, or ISO 8601 date-times",
            ),
            None => line(&mut t, "# time = \"t\"", "no time column found"),
        }
        let delimiter_name = DELIMITERS
            .iter()
            .find(|(d, _)| *d == self.delimiter)
            .map_or("comma", |(_, name)| name);
        let delimiter = if self.delimiter == b'\t' {
            "\\t".to_string()
        } else {
            char::from(self.delimiter).to_string()
        };
        line(
            &mut t,
            &format!("delimiter = \"{delimiter}\""),
            &format!("detected: {delimiter_name}"),
        );
        line(
            &mut t,
            &format!("decimal = \"{}\"", char::from(self.decimal)),
            "detected from the first rows",
        );
        if self.skip_rows > 0 {
            line(
                &mut t,
                &format!("skip_rows = {}", self.skip_rows),
                "rows under the header that hold no numbers (units)",
            );
        } else {
            line(
                &mut t,
                "# skip_rows = 1",
                "rows under the header to skip (a units row)",
            );
        }
        match &self.mode {
            Some(header) => {
                line(
                    &mut t,
                    &format!("mode = {}", toml_string(header)),
                    "only samples in automatic are assessed",
                );
                let automatic: Vec<&String> = self
                    .mode_values
                    .iter()
                    .filter(|v| {
                        let v = v.to_ascii_uppercase();
                        v.starts_with("AUT") || v == "CAS" || v == "CASCADE" || v == "ON"
                    })
                    .collect();
                let auto: Vec<String> = if automatic.is_empty() {
                    vec![toml_string("AUTO")]
                } else {
                    automatic.iter().map(|v| toml_string(v)).collect()
                };
                let seen: Vec<String> = self.mode_values.iter().map(|v| quoted(v)).collect();
                line(
                    &mut t,
                    &format!("auto = [{}]", auto.join(", ")),
                    &format!("values seen: {}", seen.join(", ")),
                );
            }
            None => line(
                &mut t,
                "# mode = \"MODE\"",
                "a mode column: keep samples whose value is in auto",
            ),
        }
        line(
            &mut t,
            "# bad_values = \"error\"",
            "or \"drop_segment\": a bad cell ends the segment there",
        );
        match &self.first_time {
            Some(first) => line(
                &mut t,
                &format!(
                    "# start = {}",
                    match first.replace(',', ".").parse::<f64>() {
                        Ok(value) => format!("{value:?}"),
                        Err(_) => toml_string(first),
                    }
                ),
                "first time stamp assessed (here: the file's first)",
            ),
            None => line(&mut t, "# start = 0.0", "first time stamp assessed"),
        }
        line(&mut t, "# end = ...", "last time stamp assessed");
        t.push_str(
            "\n# A CV kept within a zone rather than at a set-point (range control, a DMC's):\n\
             # [zones.\"CV\"]                    # keyed by its header of y; it then has no r column\n\
             # low = \"CV.LO\"                   # a column's header or a number; an end not given is open\n\
             # high = 61.5\n",
        );
        if (p, m) != (1, 1) {
            t.push_str(&multivariable_placeholders(p, m));
            return t;
        }
        t.push_str(
            "\n[model]                            # FILL IN: the controller's model G0\n\
             # num = [3.04]                     # continuous: descending powers of s\n\
             # den = [63.1, 1.0]\n\
             # dead_time = 0.0                  # in time_unit\n\
             # domain = \"discrete\"              # then num/den in z^-1, dead_time still in time_unit, a multiple of sample_time\n\
             # (or a DMC's step-response table: step_response = \"model.csv\", one column headed CV:MV, the y and u headers)\n\
             \n[nominal]                          # FILL IN: where the nominal sensitivity S0 comes from\n\
             # source = \"dmc\"                   # \"dmc\", \"identify\" or \"given\"\n\
             \n# [nominal.dmc]                    # S0 exact from the DMC tuning\n\
             # prediction_horizon = 32\n\
             # control_horizon = 8\n\
             # cv_weight = 1.0\n\
             # move_suppression = 10.0\n\
             # weight_convention = \"linear\"     # \"linear\" (textbook DMC) or \"squared\" (MATLAB)\n\
             \n[assess]\n\
             # acf_lags = 30                    # each segment needs at least 4 x acf_lags samples\n",
        );
        t
    }
}

impl InitGuess {
    /// The loop's shape (CVs, MVs) as guessed: at least 1 × 1.
    pub fn shape(&self) -> (usize, usize) {
        (self.outputs.len().max(1), self.inputs.len().max(1))
    }
}

/// The `[model]`, `[nominal]` and `[assess]` placeholders of a p × m loop.
fn multivariable_placeholders(p: usize, m: usize) -> String {
    let row = |value: &str| format!("[{}]", vec![value; m].join(", "));
    let matrix = |value: &str| format!("[{}]", vec![row(value); p].join(", "));
    let list = |value: &str, count: usize| format!("[{}]", vec![value; count].join(", "));
    format!(
        "\n[model]                            # FILL IN: the controller's model G0, {p} × {m} (rows CVs, columns MVs)\n\
         # num = {}   # continuous: descending powers of s\n\
         # den = {}\n\
         # dead_time = {}                   # in time_unit\n\
         # u_offset = {}                    # the MVs' operating point (else found from a settled start)\n\
         # y_offset = {}                    # the CVs' operating point\n\
         # (or a discrete state space: a, b, c with domain = \"discrete\")\n\
         # (or a DMC's step-response table: step_response = \"model.csv\", one column per CV:MV)\n\
         \n[nominal]                          # FILL IN: the controller that made the data\n\
         # source = \"dmc\"                   # \"dmc\", \"offset_free_lq\" or \"controller\"\n\
         \n# [nominal.dmc]                    # S0 exact from the DMC tuning\n\
         # prediction_horizon = 32\n\
         # control_horizon = 8\n\
         # cv_weight = {}                   # one per CV\n\
         # move_suppression = {}            # one per MV\n\
         # weight_convention = \"linear\"     # \"linear\" (textbook DMC) or \"squared\" (MATLAB)\n\
         # u_min = {}                       # MV limits its QP holds (and du_max, moves per sample): the verdict then uses the replay twin\n\
         # u_max = {}\n\
         \n[assess]\n\
         # acf_lags = 30                    # each segment needs at least 4 x acf_lags samples\n",
        matrix("[1.0]"),
        matrix("[10.0, 1.0]"),
        matrix("0.0"),
        list("0.0", m),
        list("0.0", p),
        list("1.0", p),
        list("10.0", m),
        list("0.0", m),
        list("100.0", m),
    )
}

/// Writes `text` to `path`; refuses to replace an existing file unless `force`.
pub fn write_template(path: &Path, text: &str, force: bool) -> Result<()> {
    use std::io::Write;
    let mut options = std::fs::OpenOptions::new();
    options.write(true);
    if force {
        options.create(true).truncate(true);
    } else {
        options.create_new(true);
    }
    let result = options
        .open(path)
        .and_then(|mut file| file.write_all(text.as_bytes()));
    match result {
        Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => {
            Err(Error::WouldOverwrite {
                path: path.to_path_buf(),
            })
        }
        Err(source) => Err(Error::Write {
            path: path.to_path_buf(),
            source,
        }),
        Ok(()) => Ok(()),
    }
}

/// How a config at `config` should name `data`: relative to the config's directory (so
/// that the two can move together), or the path as given when no relative path exists
/// (another drive) or no config file is named.
pub fn data_path_for(data: &Path, config: Option<&Path>) -> String {
    let Some(config) = config else {
        return data.display().to_string();
    };
    let directory = |p: &Path| {
        p.parent()
            .filter(|parent| !parent.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .canonicalize()
            .ok()
    };
    let (Some(from), Some(to), Some(name)) = (directory(config), directory(data), data.file_name())
    else {
        return data.display().to_string();
    };
    let from: Vec<_> = from.components().collect();
    let to: Vec<_> = to.components().collect();
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return data
            .canonicalize()
            .unwrap_or_else(|_| data.to_path_buf())
            .display()
            .to_string();
    }
    let mut relative = std::path::PathBuf::new();
    for _ in common..from.len() {
        relative.push("..");
    }
    for component in &to[common..] {
        relative.push(component.as_os_str());
    }
    relative.push(name);
    relative.display().to_string()
}

/// The words of a tag name (upper case): the runs of letters and digits, e.g.
/// `LIC_300/SP.CV` → LIC, 300, SP, CV.
fn tag_words(header: &str) -> Vec<String> {
    header
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_ascii_uppercase)
        .collect()
}
