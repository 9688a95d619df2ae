//! The batch manifest: `[[loop]]` tables naming each loop and its config.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::check::Checker;
use crate::error::{Result, quoted};
use crate::toml_error::parse_toml;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    #[serde(rename = "loop", default)]
    loops: Vec<RawLoopEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLoopEntry {
    name: Option<String>,
    config: Option<String>,
}

/// One loop of a batch manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopEntry {
    /// The loop's name: its row in the summary and its output sub-directory.
    pub name: String,
    /// Its assessment config, resolved against the manifest's directory.
    pub config: PathBuf,
}

/// Names a loop cannot have: the batch's own output files.
pub const RESERVED_LOOP_NAMES: &[&str] = &["summary.csv"];

/// Parses a batch manifest, the TOML `text` of the file `path`: `[[loop]]` tables with
/// `name` and `config` (resolved against the manifest's directory).
///
/// The manifest itself must be valid (every loop named, names unique and usable as
/// directory names, none of them the batch's own output files); the loops' configs are
/// only read when each loop runs, so one bad config fails its loop, not the batch.
pub fn parse_manifest(text: &str, path: &Path) -> Result<Vec<LoopEntry>> {
    let raw: RawManifest = parse_toml(text, path)?;
    let checker = Checker::new(path);
    if raw.loops.is_empty() {
        return Err(checker.invalid(
            "loop",
            "is empty: add [[loop]] tables with name = \"…\" and config = \"….toml\"",
        ));
    }
    let mut entries = Vec::with_capacity(raw.loops.len());
    for (index, entry) in raw.loops.into_iter().enumerate() {
        let table = format!("loop #{}", index + 1);
        let name = checker.required(entry.name, &table, "name", "the loop's name")?;
        let config = checker.required(entry.config, &table, "config", "its config file")?;
        let usable = !name.is_empty()
            && name.len() <= 200
            && name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
            && name != "."
            && name != "..";
        if !usable {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{}\" must be 1 to 200 letters, digits, '-', '_' or '.', since it names the loop's output directory", quoted(&name)),
            ));
        }
        if RESERVED_LOOP_NAMES
            .iter()
            .any(|reserved| reserved.eq_ignore_ascii_case(&name))
        {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{name}\" is the name of the batch's summary file; choose another"),
            ));
        }
        if entries.iter().any(|e: &LoopEntry| e.name == name) {
            return Err(checker.invalid(
                &format!("{table}.name"),
                format!("\"{name}\" is used twice; loop names must be unique"),
            ));
        }
        entries.push(LoopEntry {
            name,
            config: checker.resolve(&config),
        });
    }
    Ok(entries)
}
