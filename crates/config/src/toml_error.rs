//! TOML text into the raw schema, and its syntax and serde errors as messages a person can
//! act on: the line, the table and the closest valid name.

use std::path::Path;

use crate::error::{Error, Result, bounded, quoted};
use crate::suggest::closest;

/// `[table]`, or "the top level".
pub(crate) fn table_name(table: &str) -> String {
    if table.is_empty() {
        "the top level".to_string()
    } else {
        format!("[{table}]")
    }
}

/// Parses the TOML `text` of the file `path` (named in messages) into `T`.
pub(super) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|error| toml_error(path, text, &error))
}

/// A TOML or serde error as a message a person can act on.
///
/// Serde names an unknown key or value together with every valid one (`unknown field
/// `pth`, expected one of `path`, `r`, …`), so the struct and enum definitions of `raw` are
/// the only list of names; this picks the closest for a "did you mean".
fn toml_error(path: &Path, text: &str, error: &toml::de::Error) -> Error {
    let start = error.span().map(|span| span.start.min(text.len()));
    let line = start.map(|offset| text[..offset].matches('\n').count() + 1);
    let message = error.message();
    if let Some((key, expected)) = unknown_name(message, "unknown field `") {
        return Error::UnknownKey {
            path: path.to_path_buf(),
            line,
            table: table_name(&start.map_or_else(String::new, |offset| table_at(text, offset))),
            key: quoted(&key),
            suggestion: closest(&key, expected.iter().map(String::as_str)).map(str::to_string),
        };
    }
    if let Some((value, expected)) = unknown_name(message, "unknown variant `") {
        let suggestion = closest(&value, expected.iter().map(String::as_str))
            .map(|name| format!(" (did you mean \"{name}\"?)"))
            .unwrap_or_default();
        let listed: Vec<String> = expected
            .iter()
            .map(|name| format!("\"{}\"", name.escape_default()))
            .collect();
        return Error::ConfigSyntax {
            path: path.to_path_buf(),
            line,
            message: format!(
                "{}is \"{}\"{suggestion}; it must be one of {}",
                start.map_or_else(String::new, |offset| key_at(text, offset)),
                quoted(&value),
                listed.join(", ")
            ),
        };
    }
    // A value of the wrong shape for a key that takes one of several (`Values`, `Names`, …):
    // say what it takes rather than the serde type's name.
    if let Some(name) = message
        .split("did not match any variant of untagged enum ")
        .nth(1)
        .map(str::trim)
    {
        let takes = match name {
            "Values" => "a number or a list of numbers",
            "Names" => "a column header (a string) or a list of them",
            "Polynomials" => "a polynomial (a list of numbers) or a matrix of them",
            "DeadTimes" => "a number or a matrix of numbers",
            _ => "a value of another shape",
        };
        return Error::ConfigSyntax {
            path: path.to_path_buf(),
            line,
            message: format!(
                "{}must be {takes}",
                start.map_or_else(String::new, |offset| key_at(text, offset))
            ),
        };
    }
    Error::ConfigSyntax {
        path: path.to_path_buf(),
        line,
        message: bounded(
            &message.split_whitespace().collect::<Vec<_>>().join(" "),
            200,
        ),
    }
}

/// From serde's "unknown field `x`, expected one of `a`, `b`" (or "expected `a` or `b`"),
/// the name `x` and the valid names. The name is the user's text and may itself hold
/// backticks (or "`, expected "), the valid names never do: the name ends at the last
/// "`, expected ".
fn unknown_name(message: &str, prefix: &str) -> Option<(String, Vec<String>)> {
    let rest = &message[message.find(prefix)? + prefix.len()..];
    let (name, rest) = match rest.rfind("`, expected ") {
        Some(end) => (&rest[..end], &rest[end + 1..]),
        None => rest.rsplit_once('`')?,
    };
    let expected = rest
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    Some((name.to_string(), expected))
}

/// The dotted name of the table that holds byte `offset`: the last `[header]` before it
/// (`[[loop]]` gives `loop`), or the top level.
fn table_at(text: &str, offset: usize) -> String {
    text[..offset]
        .lines()
        .rev()
        .map(str::trim)
        .find(|line| line.starts_with('['))
        .map(|line| {
            let line = line.split('#').next().unwrap_or(line).trim();
            line.trim_matches(['[', ']', ' ']).to_string()
        })
        .unwrap_or_default()
}

/// "`table.key` " for the assignment on the line holding byte `offset`, or nothing.
fn key_at(text: &str, offset: usize) -> String {
    let line_start = text[..offset].rfind('\n').map_or(0, |index| index + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let table = table_at(text, line_start);
    match line.split_once('=') {
        Some((key, _)) if !key.trim().is_empty() => {
            let key = key.trim();
            let dotted = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            format!("`{}` ", quoted(&dotted))
        }
        _ => String::new(),
    }
}
