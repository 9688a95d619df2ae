//! The parallel parse of a CSV's body: the body split at line ends into chunks, each
//! parsed straight into the columns allocated once for the whole file, the first bad cell
//! in file order the one reported, and the time steps checked across chunk boundaries.

use std::ops::Range;
use std::path::Path;

use super::{
    BadValues, ColumnKind, ColumnRequest, Dialect, TIME_STEP_RELATIVE_TOLERANCE, TimeCheck,
    looks_like_decimal_comma, trim_line_end,
};
use crate::error::{Error, Result};

/// The number of line ends in `bytes`.
pub(super) fn count_lines(bytes: &[u8]) -> u64 {
    memchr::memchr_iter(b'\n', bytes).count() as u64
}

/// Splits `body` into ranges of about `target` bytes, each ending just after a line end
/// (the last one at the end of the body).
pub(super) fn split_at_line_ends(body: &[u8], target: usize) -> Vec<Range<usize>> {
    let mut chunks = Vec::with_capacity(body.len() / target + 1);
    let mut start = 0;
    while start < body.len() {
        let tentative = (start + target).min(body.len());
        let end = match body[tentative..].iter().position(|&b| b == b'\n') {
            Some(offset) => tentative + offset + 1,
            None => body.len(),
        };
        chunks.push(start..end);
        start = end;
    }
    chunks
}

/// What every chunk's parser needs to know.
pub(super) struct ChunkContext<'a> {
    pub(super) path: &'a Path,
    pub(super) headers: &'a [String],
    pub(super) requests: &'a [ColumnRequest],
    pub(super) wanted: &'a [Vec<usize>],
    pub(super) time_check: Option<TimeCheck>,
    pub(super) quoted: bool,
    pub(super) dialect: Dialect,
    pub(super) bad_values: BadValues,
    /// The line of the first record, where a units row would be.
    pub(super) first_data_line: u64,
}

/// Where one chunk's parser writes: one slice per request (empty for absent columns),
/// and the records' byte offsets (empty unless the raw text is kept), each long enough
/// for every line of the chunk.
pub(super) struct ChunkTarget<'a> {
    pub(super) values: Vec<&'a mut [f64]>,
    pub(super) row_starts: &'a mut [usize],
}

/// What parsing one chunk found: its number of records, and its first and last time
/// stamps so that the step across the chunk boundary can be checked.
pub(super) struct Chunk {
    pub(super) n_rows: usize,
    pub(super) first_time: Option<(u64, f64)>,
    pub(super) last_time: Option<f64>,
    /// Whether a time cell was an ISO date-time, and whether one carried a zone.
    pub(super) iso: bool,
    pub(super) zoned: bool,
}

impl ChunkContext<'_> {
    /// Checks one time step; `iso` is `Some(zoned)` when the stamps were date-times, for
    /// the message.
    pub(super) fn check_step(
        &self,
        check: TimeCheck,
        line: u64,
        previous: f64,
        time: f64,
        iso: Option<bool>,
    ) -> Result<()> {
        let step = time - previous;
        let tolerance = TIME_STEP_RELATIVE_TOLERANCE * check.sample_time;
        if (step - check.sample_time).abs() > tolerance {
            let unit_seconds = match self.requests[check.column].kind {
                ColumnKind::Time { unit_seconds } => unit_seconds,
                _ => 1.0,
            };
            let text = |value: f64| match iso {
                Some(zoned) => nomsens_config::time::format_iso(value * unit_seconds, zoned),
                None => value.to_string(),
            };
            return Err(Error::NonUniformTime {
                path: self.path.to_path_buf(),
                line,
                column: self.requests[check.column].header.clone(),
                previous: text(previous),
                current: text(time),
                step,
                sample_time: check.sample_time,
                unit: check.unit.to_string(),
            });
        }
        Ok(())
    }

    /// The error for a bad cell.
    fn cell_error(&self, problem: CellProblem, line: u64, position: usize, cell: &[u8]) -> Error {
        let path = self.path.to_path_buf();
        let column = self.headers[position].clone();
        let text = String::from_utf8_lossy(cell).into_owned();
        match problem {
            CellProblem::NotANumber => Error::NonNumeric {
                path,
                line,
                column,
                hint: if line == self.first_data_line && cell.iter().any(u8::is_ascii_alphabetic) {
                    "; if this row under the header holds units or descriptions, set [data] skip_rows = 1".to_string()
                } else if self.dialect.decimal == b'.' && looks_like_decimal_comma(cell) {
                    "; the file seems to use decimal commas: set [data] decimal = \",\" (and delimiter)".to_string()
                } else if self.dialect.decimal == b',' && cell.contains(&b'.') {
                    "; with decimal = \",\" a '.' is not a decimal sign".to_string()
                } else {
                    String::new()
                },
                value: text,
            },
            CellProblem::BadTime(reason) => Error::BadTime {
                path,
                line,
                column,
                value: text,
                reason,
                hint: if line == self.first_data_line {
                    "; if this row under the header holds units or descriptions, set [data] skip_rows = 1".to_string()
                } else {
                    String::new()
                },
            },
            CellProblem::Empty => Error::MissingValue {
                path,
                line,
                column,
                what: if line == self.first_data_line {
                    "empty cell (if this row under the header holds units or descriptions, set [data] skip_rows = 1)".to_string()
                } else {
                    "empty cell".to_string()
                },
            },
            CellProblem::NotFinite => Error::MissingValue {
                path,
                line,
                column,
                what: format!("\"{}\" is not finite", nomsens_config::quoted(&text)),
            },
        }
    }

    /// Stores one record's fields (already split) as row `state.n_rows` of `target`.
    fn store<'f>(
        &self,
        fields: impl Iterator<Item = &'f [u8]>,
        line: u64,
        state: &mut Chunk,
        target: &mut ChunkTarget<'_>,
    ) -> Result<usize> {
        let mut n_fields = 0;
        for (position, field) in fields.enumerate() {
            n_fields = position + 1;
            if let Some(requests) = self.wanted.get(position) {
                self.store_field(requests, field, position, line, state, target)?;
            }
        }
        Ok(n_fields)
    }

    /// Stores one record written on the line `content` (no quotes) as row `state.n_rows`
    /// of `target`, as [`ChunkContext::store`] of its fields split at the delimiter
    /// would: a cell that plainly holds a number (one the fast parser reads whole, finite,
    /// with nothing but blanks around it) is read in place, any other by
    /// [`ChunkContext::store_field`], which gives the same value and every error.
    fn store_line(
        &self,
        content: &[u8],
        line: u64,
        state: &mut Chunk,
        target: &mut ChunkTarget<'_>,
    ) -> Result<usize> {
        let delimiter = self.dialect.delimiter;
        let mut position = 0;
        let mut start = 0;
        loop {
            let requests = self.wanted.get(position).map_or(&[][..], Vec::as_slice);
            let plain = if self.dialect.decimal == b'.'
                && !requests.is_empty()
                && requests
                    .iter()
                    .all(|&r| !matches!(self.requests[r].kind, ColumnKind::Flag { .. }))
            {
                plain_number(content, start, delimiter)
            } else {
                None
            };
            let end = match plain {
                Some((value, end)) => {
                    for &request in requests {
                        target.values[request][state.n_rows] = value;
                    }
                    end
                }
                None => {
                    let end = memchr::memchr(delimiter, &content[start..])
                        .map_or(content.len(), |offset| start + offset);
                    let field = &content[start..end];
                    self.store_field(requests, field, position, line, state, target)?;
                    end
                }
            };
            position += 1;
            if end >= content.len() {
                return Ok(position);
            }
            start = end + 1;
        }
    }

    /// Stores the cell `field` at `position` for each of `requests` (none: nothing).
    fn store_field(
        &self,
        requests: &[usize],
        field: &[u8],
        position: usize,
        line: u64,
        state: &mut Chunk,
        target: &mut ChunkTarget<'_>,
    ) -> Result<()> {
        for &request in requests {
            let cell = field.trim_ascii();
            let value = match &self.requests[request].kind {
                ColumnKind::Number => match parse_cell(cell, self.dialect.decimal) {
                    Ok(value) => value,
                    Err(_) if self.bad_values == BadValues::DropSegment => f64::NAN,
                    Err(problem) => {
                        return Err(self.cell_error(problem, line, position, cell));
                    }
                },
                ColumnKind::Time { unit_seconds } => {
                    match parse_time(cell, self.dialect.decimal, *unit_seconds) {
                        Ok((value, zone)) => {
                            if let Some(zoned) = zone {
                                state.iso = true;
                                state.zoned |= zoned;
                            }
                            value
                        }
                        Err(problem) => {
                            return Err(self.cell_error(problem, line, position, cell));
                        }
                    }
                }
                ColumnKind::Flag { accepted } => {
                    let text = cell
                        .strip_prefix(b"\"")
                        .and_then(|c| c.strip_suffix(b"\""))
                        .unwrap_or(cell)
                        .trim_ascii();
                    let automatic = accepted
                        .iter()
                        .any(|a| a.trim().as_bytes().eq_ignore_ascii_case(text));
                    f64::from(u8::from(automatic))
                }
            };
            target.values[request][state.n_rows] = value;
        }
        Ok(())
    }

    /// Parses one chunk, whose first byte is at `offset` in the file and on line
    /// `first_line`, into `target`.
    pub(super) fn parse(
        &self,
        chunk: &[u8],
        offset: usize,
        first_line: u64,
        target: &mut ChunkTarget<'_>,
    ) -> Result<Chunk> {
        let mut state = Chunk {
            n_rows: 0,
            first_time: None,
            last_time: None,
            iso: false,
            zoned: false,
        };
        if self.quoted {
            // A record ends at a line feed only, as on the route without quotes and in the
            // line count the columns are sized by: a lone CR inside a line (the csv crate
            // ends records at one by default) stays in its cell, and a CR before the line
            // feed is trimmed with the cell's blanks.
            let mut reader = csv::ReaderBuilder::new()
                .has_headers(false)
                .delimiter(self.dialect.delimiter)
                .terminator(csv::Terminator::Any(b'\n'))
                .flexible(true)
                .from_reader(chunk);
            let mut record = csv::ByteRecord::new();
            loop {
                let more = reader
                    .read_byte_record(&mut record)
                    .map_err(|error| Error::Csv {
                        path: self.path.to_path_buf(),
                        message: error.to_string(),
                    })?;
                if !more {
                    break;
                }
                // A line holding only its CR (a blank line of a CR LF file) is no record, as
                // on the route without quotes.
                if record.len() == 1 && record[0].iter().all(|&b| b == b'\r') {
                    continue;
                }
                let position = record
                    .position()
                    .cloned()
                    .unwrap_or_else(csv::Position::new);
                let line = first_line + position.line().max(1) - 1;
                let n_fields = self.store(record.iter(), line, &mut state, target)?;
                let start = offset + usize::try_from(position.byte()).unwrap_or(0);
                self.finish_record(&mut state, target, line, start, n_fields)?;
            }
        } else {
            let mut start = 0usize;
            let mut line = first_line;
            while start < chunk.len() {
                let end = memchr::memchr(b'\n', &chunk[start..]).map_or(chunk.len(), |p| start + p);
                let content = trim_line_end(&chunk[start..end]);
                // Empty lines are no records, as for the csv crate.
                if !content.is_empty() {
                    let n_fields = self.store_line(content, line, &mut state, target)?;
                    self.finish_record(&mut state, target, line, offset + start, n_fields)?;
                }
                start = end + 1;
                line += 1;
            }
        }
        Ok(state)
    }

    /// Checks a stored record's field count and time step, records where it starts
    /// (`start`, in the file) and counts it.
    fn finish_record(
        &self,
        state: &mut Chunk,
        target: &mut ChunkTarget<'_>,
        line: u64,
        start: usize,
        n_fields: usize,
    ) -> Result<()> {
        if n_fields != self.headers.len() {
            return Err(Error::RaggedRow {
                path: self.path.to_path_buf(),
                line,
                expected: self.headers.len() as u64,
                found: n_fields as u64,
            });
        }
        if !target.row_starts.is_empty() {
            target.row_starts[state.n_rows] = start;
        }
        if let Some(check) = self.time_check {
            let time = target.values[check.column][state.n_rows];
            match state.last_time {
                Some(previous) => {
                    let format = state.iso.then_some(state.zoned);
                    self.check_step(check, line, previous, time, format)?;
                }
                None => state.first_time = Some((line, time)),
            }
            state.last_time = Some(time);
        }
        state.n_rows += 1;
        Ok(())
    }
}

pub(super) enum CellProblem {
    Empty,
    NotANumber,
    NotFinite,
    /// A time cell that looks like a date-time but is not a valid one, and why.
    BadTime(String),
}

/// The number the cell starting at byte `start` of `line` plainly holds, and where the
/// cell ends (at the delimiter or the line's end): a number the fast parser reads whole,
/// finite, with nothing but blanks around it; `None` for anything else (left to
/// [`parse_cell`], which reads every such cell to the same value).
fn plain_number(line: &[u8], start: usize, delimiter: u8) -> Option<(f64, usize)> {
    let blank = |b: u8| b.is_ascii_whitespace() && b != delimiter;
    let mut begin = start;
    while begin < line.len() && blank(line[begin]) {
        begin += 1;
    }
    let (value, used) = fast_float2::parse_partial::<f64, _>(&line[begin..]).ok()?;
    let mut end = begin + used;
    while end < line.len() && blank(line[end]) {
        end += 1;
    }
    (value.is_finite() && (end == line.len() || line[end] == delimiter)).then_some((value, end))
}

/// The longest number cell read with a decimal comma (longer ones are not numbers).
pub(super) const MAX_NUMBER_BYTES: usize = 64;

pub(super) fn parse_cell(cell: &[u8], decimal: u8) -> Result<f64, CellProblem> {
    if cell.is_empty() {
        return Err(CellProblem::Empty);
    }
    let mut buffer = [0u8; MAX_NUMBER_BYTES];
    let cell = if decimal == b',' {
        // A '.' is then a thousands separator or a mistake, never a decimal sign.
        if cell.len() > MAX_NUMBER_BYTES || cell.contains(&b'.') {
            return Err(CellProblem::NotANumber);
        }
        for (slot, &byte) in buffer.iter_mut().zip(cell) {
            *slot = if byte == b',' { b'.' } else { byte };
        }
        &buffer[..cell.len()]
    } else {
        cell
    };
    let value = std::str::from_utf8(cell)
        .ok()
        .and_then(|text| text.parse::<f64>().ok())
        .ok_or(CellProblem::NotANumber)?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CellProblem::NotFinite)
    }
}

/// A time cell: a number, or an ISO 8601 date-time as seconds since 1970 divided by
/// `unit_seconds`, with `Some(zoned)` for a date-time.
pub(super) fn parse_time(
    cell: &[u8],
    decimal: u8,
    unit_seconds: f64,
) -> Result<(f64, Option<bool>), CellProblem> {
    match parse_cell(cell, decimal) {
        Ok(value) => Ok((value, None)),
        Err(CellProblem::NotANumber) => {
            let text = std::str::from_utf8(cell).map_err(|_| CellProblem::NotANumber)?;
            let text = text.trim_matches('"');
            match nomsens_config::time::parse_iso(text) {
                Ok(date_time) => Ok((date_time.seconds / unit_seconds, Some(date_time.zoned))),
                Err(reason) if nomsens_config::time::looks_like_date(text) => {
                    Err(CellProblem::BadTime(reason))
                }
                Err(_) => Err(CellProblem::BadTime(
                    "neither a number nor an ISO 8601 date-time".to_string(),
                )),
            }
        }
        Err(problem) => Err(problem),
    }
}
