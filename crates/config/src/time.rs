//! Time stamps as historians write them: ISO 8601 date-times, parsed to seconds since
//! 1970-01-01T00:00:00 (UTC when a zone is given, the clock's own reading when not), and
//! written back for reports.
//!
//! A small hand parser rather than a date-time crate: nomsens needs one thing, a time
//! stamp as a number of seconds so that steps can be checked against the sample time and
//! windows compared, for one family of formats (`YYYY-MM-DD` then `T` or a space, then
//! `hh:mm[:ss[.fff]]`, then nothing, `Z` or `±hh[:mm]`). Civil-date arithmetic for the
//! proleptic Gregorian calendar is a dozen lines (Howard Hinnant's `days_from_civil`),
//! cheaper than a dependency's compile time; no time-zone database is needed because a
//! zone is always an explicit offset. Leap seconds are not represented (as in Unix time).
//!
//! Stamps without a zone are read as they are, as if UTC: local clock times that cross a
//! daylight-saving change then step by an hour, which the sample-time check refuses with
//! the line; export in UTC or with offsets (`+01:00`) to assess across such a change.

/// A parsed ISO 8601 date-time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DateTime {
    /// Seconds since 1970-01-01T00:00:00 (UTC when `zoned`).
    pub seconds: f64,
    /// Whether the text carried a zone (`Z` or an offset).
    pub zoned: bool,
}

/// Parses `text` as an ISO 8601 date-time, or says what is wrong with it.
pub fn parse_iso(text: &str) -> Result<DateTime, String> {
    let bytes = text.trim().as_bytes();
    let mut cursor = Cursor { bytes, at: 0 };
    let year = cursor.digits(4, "a four-digit year")? as i64;
    cursor.expect(b'-', "'-' after the year")?;
    let month = cursor.digits(2, "a two-digit month")?;
    cursor.expect(b'-', "'-' after the month")?;
    let day = cursor.digits(2, "a two-digit day")?;
    if !(1..=12).contains(&month) {
        return Err(format!("month {month} is not 1 to 12"));
    }
    let days_in_month = match month {
        2 if year % 4 == 0 && (year % 100 != 0 || year % 400 == 0) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    };
    if !(1..=days_in_month).contains(&day) {
        return Err(format!("day {day} is not in month {month} of {year}"));
    }
    match cursor.next() {
        Some(b'T' | b't' | b' ') => {}
        Some(_) => return Err("expected 'T' or a space between date and time".to_string()),
        None => return Err("a date without a time of day".to_string()),
    }
    let hour = cursor.digits(2, "a two-digit hour")?;
    cursor.expect(b':', "':' after the hour")?;
    let minute = cursor.digits(2, "two-digit minutes")?;
    let mut second = 0.0;
    if cursor.peek() == Some(b':') {
        cursor.at += 1;
        second = f64::from(cursor.digits(2, "two-digit seconds")?);
        if matches!(cursor.peek(), Some(b'.' | b',')) {
            cursor.at += 1;
            let start = cursor.at;
            while cursor.peek().is_some_and(|b| b.is_ascii_digit()) {
                cursor.at += 1;
            }
            if cursor.at == start {
                return Err("no digits after the decimal sign of the seconds".to_string());
            }
            // Digits past the ninth (below a nanosecond) are ignored.
            let digits = &bytes[start..cursor.at.min(start + 9)];
            let fraction = digits
                .iter()
                .fold(0u64, |value, d| value * 10 + u64::from(d - b'0'));
            second += fraction as f64 / 10f64.powi(digits.len() as i32);
        }
    }
    if hour > 23 || minute > 59 || second >= 60.0 {
        return Err(format!(
            "{hour:02}:{minute:02}:{second:02} is not a time of day"
        ));
    }
    let (offset, zoned) = match cursor.next() {
        None => (0, false),
        Some(b'Z' | b'z') => (0, true),
        Some(sign @ (b'+' | b'-')) => {
            let hours = cursor.digits(2, "a two-digit zone offset")?;
            if cursor.peek() == Some(b':') {
                cursor.at += 1;
            }
            let minutes = if cursor.peek().is_some() {
                cursor.digits(2, "two-digit zone offset minutes")?
            } else {
                0
            };
            if hours > 23 || minutes > 59 {
                return Err(format!(
                    "zone offset {hours:02}:{minutes:02} is out of range"
                ));
            }
            let offset = i64::from(hours * 3600 + minutes * 60);
            (if sign == b'+' { offset } else { -offset }, true)
        }
        Some(_) => {
            return Err("unexpected text after the time of day".to_string());
        }
    };
    if cursor.peek().is_some() {
        return Err("unexpected text after the zone".to_string());
    }
    let days = days_from_civil(year, month, day);
    let whole = days * 86_400 + i64::from(hour * 3600 + minute * 60) - offset;
    Ok(DateTime {
        seconds: whole as f64 + second,
        zoned,
    })
}

/// `seconds` since 1970-01-01T00:00:00 as ISO 8601 text, to the millisecond when not
/// whole, with `Z` when `zoned` (the time is then UTC).
pub fn format_iso(seconds: f64, zoned: bool) -> String {
    let rounded = (seconds * 1000.0).round() / 1000.0;
    let whole = rounded.floor();
    let millis = ((rounded - whole) * 1000.0).round() as i64;
    let whole = whole as i64;
    let (days, in_day) = (whole.div_euclid(86_400), whole.rem_euclid(86_400));
    let (year, month, day) = civil_from_days(days);
    let mut text = format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}",
        in_day / 3600,
        in_day % 3600 / 60,
        in_day % 60
    );
    if millis != 0 {
        text.push_str(&format!(".{millis:03}"));
    }
    if zoned {
        text.push('Z');
    }
    text
}

/// Whether `text` looks like a date-time at all (starts like `YYYY-MM-DD`), so that a
/// message can say which format was attempted.
pub fn looks_like_date(text: &str) -> bool {
    let bytes = text.trim().as_bytes();
    bytes.len() >= 10
        && bytes[..4].iter().all(u8::is_ascii_digit)
        && bytes[4] == b'-'
        && bytes[7] == b'-'
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.at).copied()
    }

    fn next(&mut self) -> Option<u8> {
        let byte = self.peek();
        self.at += usize::from(byte.is_some());
        byte
    }

    fn digits(&mut self, count: usize, what: &str) -> Result<u32, String> {
        let end = self.at + count;
        match self.bytes.get(self.at..end) {
            Some(digits) if digits.iter().all(u8::is_ascii_digit) => {
                self.at = end;
                Ok(digits
                    .iter()
                    .fold(0, |value, d| value * 10 + u32::from(d - b'0')))
            }
            _ => Err(format!("expected {what}")),
        }
    }

    fn expect(&mut self, byte: u8, what: &str) -> Result<(), String> {
        if self.next() == Some(byte) {
            Ok(())
        } else {
            Err(format!("expected {what}"))
        }
    }
}

/// Days since 1970-01-01 of a proleptic Gregorian date (Hinnant's algorithm).
fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let year = if month <= 2 { year - 1 } else { year };
    let era = year.div_euclid(400);
    let year_of_era = year - era * 400;
    let month = i64::from(month);
    let day_of_year =
        (153 * (if month > 2 { month - 3 } else { month + 9 }) + 2) / 5 + i64::from(day) - 1;
    let day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
    era * 146_097 + day_of_era - 719_468
}

/// The date of a number of days since 1970-01-01 (Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z - era * 146_097;
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let mp = (5 * day_of_year + 2) / 153;
    let day = (day_of_year - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forms_agree() {
        let base = parse_iso("2026-11-01T00:00:00").unwrap().seconds;
        assert_eq!(base, 1_793_491_200.0);
        for (text, offset, zoned) in [
            ("2026-11-01 00:00:00", 0.0, false),
            ("2026-11-01T00:00", 0.0, false),
            ("2026-11-01T00:00:01.5", 1.5, false),
            ("2026-11-01T00:00:00Z", 0.0, true),
            ("2026-11-01T01:00:00+01:00", 0.0, true),
            ("2026-10-31T23:00:00-0100", 0.0, true),
        ] {
            let parsed = parse_iso(text).unwrap();
            assert_eq!(parsed.seconds, base + offset, "{text}");
            assert_eq!(parsed.zoned, zoned, "{text}");
        }
        assert_eq!(format_iso(base, true), "2026-11-01T00:00:00Z");
        assert_eq!(format_iso(base + 2.25, false), "2026-11-01T00:00:02.250");
        assert_eq!(format_iso(951_782_400.0, false), "2000-02-29T00:00:00");
    }

    #[test]
    fn bad_text_is_explained() {
        for text in [
            "2026-13-01T00:00:00",
            "2026-02-29T00:00:00",
            "2026-11-01",
            "2026-11-01T25:00:00",
            "2026-11-01T00:00:00 CET",
            "yesterday",
        ] {
            assert!(parse_iso(text).is_err(), "{text}");
        }
    }
}
