//! The crate's one error type: every message names the config file, the place in it and
//! what to do.

use std::path::{Path, PathBuf};

/// What can be wrong with a config or a batch manifest.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The TOML is malformed or a value has the wrong type.
    #[error("{}: {message}", at_line(path, *line))]
    ConfigSyntax {
        /// The configuration file.
        path: PathBuf,
        /// The 1-based line, when known.
        line: Option<usize>,
        /// The parser's explanation, on one line.
        message: String,
    },
    /// A key that nomsens does not know, usually a typo.
    #[error(
        "{}: unknown key `{key}` in {table}{}",
        at_line(path, *line),
        crate::suggest::did_you_mean(suggestion.as_deref())
    )]
    UnknownKey {
        /// The configuration file.
        path: PathBuf,
        /// The 1-based line, when found.
        line: Option<usize>,
        /// The table, for example `[data]`.
        table: String,
        /// The key as written.
        key: String,
        /// The closest valid key, when one is close.
        suggestion: Option<String>,
    },
    /// A required key is absent.
    #[error("{}: missing key `{key}` in {table}{hint}", path.display())]
    MissingKey {
        /// The configuration file.
        path: PathBuf,
        /// The table, for example `[nominal.dmc]`.
        table: String,
        /// The key.
        key: String,
        /// A hint on what to put there, starting with "; " (or empty).
        hint: String,
    },
    /// A value is present but not acceptable.
    #[error("{}: `{field}` {requirement}", path.display())]
    InvalidSetting {
        /// The configuration file.
        path: PathBuf,
        /// The key, dotted (`nominal.dmc.control_horizon`).
        field: String,
        /// What is wrong and what is accepted.
        requirement: String,
    },
}

/// At most this many characters of user content are quoted in a message.
const MAX_QUOTED: usize = 40;

/// `text` as it may be quoted in a one-line message: control characters as spaces, and
/// cut to 40 characters (with the full length) when longer, so that a 100 MB cell or line
/// never comes back in an error.
pub fn quoted(text: &str) -> String {
    bounded(text, MAX_QUOTED)
}

/// `text` with control characters as spaces, cut to `max` characters (with the full
/// length) when longer.
pub fn bounded(text: &str, max: usize) -> String {
    let length = text.chars().count();
    let clean = |c: char| if c.is_control() { ' ' } else { c };
    if length <= max {
        text.chars().map(clean).collect()
    } else {
        let head: String = text.chars().take(max).map(clean).collect();
        format!("{head}… ({length} characters)")
    }
}

/// The most characters of a list that a message quotes ([`listed`]).
pub const MAX_LISTED: usize = 200;

/// `items` joined by ", " for a one-line message: as many as fit in [`MAX_LISTED`]
/// characters (the first always), then how many more there are (" and 9997 more"), so that
/// a list taken from the input (headers, row lengths, column numbers, mode values) never
/// makes a message grow with it. The items themselves should be bounded ([`quoted`]).
pub fn listed<I>(items: I) -> String
where
    I: IntoIterator<Item = String>,
{
    let mut out = String::new();
    let (mut used, mut more) = (0, 0usize);
    for item in items {
        let chars = item.chars().count() + 2;
        if more > 0 || (!out.is_empty() && used + chars > MAX_LISTED) {
            more += 1;
            continue;
        }
        if !out.is_empty() {
            out.push_str(", ");
        }
        out.push_str(&item);
        used += chars;
    }
    if more > 0 {
        out.push_str(&format!(" and {more} more"));
    }
    out
}

/// `path line N` when the line is known, else `path`.
fn at_line(path: &Path, line: Option<usize>) -> String {
    match line {
        Some(line) => format!("{} line {line}", path.display()),
        None => path.display().to_string(),
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
