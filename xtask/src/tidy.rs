//! `cargo xtask tidy`: what ARCHITECTURE.md says about the workspace, checked. `cargo test`
//! runs it (the test at the bottom), so the map cannot drift from the territory:
//!
//! - the crate graph: every `nomsens-*` dependency of every crate (its `[dependencies]`,
//!   not its dev-dependencies) is an edge of the graph ARCHITECTURE.md draws in its
//!   `crates` block, and every edge drawn is a dependency;
//! - no file system or terminal in the library crates: no `std::fs`, `File::`, `print!`
//!   or `eprint!` (and their `ln` forms) outside comments in their `src/`; only
//!   `nomsens-files` and the front ends (the binary, the Python module, the fuzz harness,
//!   xtask) touch them;
//! - no file of logic (a `src/` file) over [`MAX_LINES`] lines, but for the named
//!   exceptions, each held to the length it has;
//! - no measured figures in doc comments (timings, throughputs, reports of a
//!   measurement): they go to commit messages and the README's performance section;
//! - every example config (`examples/**/*.toml`) parses: a loop's config through
//!   `nomsens-config`, a batch manifest as one;
//! - no nalgebra SVD in the library crates but through lti's `singular_values` and `svd`
//!   (nalgebra's sorts with a panic on NaN): no `.svd(` or `.singular_values()` outside
//!   comments in their `src/` but in `crates/lti/src/singular.rs` and the files that call
//!   faer's SVD (which returns a `Result`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// The longest a file of logic may be.
pub const MAX_LINES: usize = 800;

/// Files of logic allowed above [`MAX_LINES`] until they are split, each at most the
/// length it had when it was listed (so none grows).
const LONG_FILES: [(&str, usize); 2] = [
    ("crates/lti/src/sim.rs", 1105),
    ("xtask/src/reproduce.rs", 809),
];

/// Doc comments allowed to carry a measured figure until they are rewritten.
const FIGURES_ALLOWED: [&str; 1] = ["crates/assess/src/evidence.rs"];

/// The files of library crates that may call an SVD themselves: lti's wrapper, and faer's
/// SVD (a `Result`, no panic) in ident.
const SVD_ALLOWED: [&str; 3] = [
    "crates/lti/src/singular.rs",
    "crates/ident/src/lstsq.rs",
    "crates/ident/src/structured.rs",
];

/// The crates that may touch the file system and the terminal.
const FRONT_ENDS: [&str; 5] = ["files", "cli", "py", "fuzz", "xtask"];

/// Runs every check, returning every problem found.
pub fn check(root: &Path) -> Result<Vec<String>> {
    let mut problems = Vec::new();
    problems.extend(crate_graph(root)?);
    for (name, src) in crate_sources(root)? {
        for file in rust_files(&src)? {
            let relative = file
                .strip_prefix(root)
                .unwrap_or(&file)
                .display()
                .to_string();
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {relative}"))?;
            if !FRONT_ENDS.contains(&name.as_str()) {
                problems.extend(io_uses(&relative, &text));
                if !SVD_ALLOWED.contains(&relative.as_str()) {
                    problems.extend(svd_uses(&relative, &text));
                }
            }
            problems.extend(length(&relative, &text));
            if !FIGURES_ALLOWED.contains(&relative.as_str()) {
                problems.extend(figures(&relative, &text));
            }
        }
    }
    problems.extend(example_configs(root)?);
    Ok(problems)
}

/// `cargo xtask tidy`: fails listing every problem.
pub fn run(root: &Path) -> Result<()> {
    let problems = check(root)?;
    if problems.is_empty() {
        return Ok(());
    }
    bail!(
        "tidy found {} problem(s):\n{}",
        problems.len(),
        problems.join("\n")
    )
}

/// Each crate's short name and its `src/`: `crates/<name>`, `fuzz` and `xtask`.
fn crate_sources(root: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut crates = Vec::new();
    for entry in std::fs::read_dir(root.join("crates")).context("cannot list crates/")? {
        let path = entry?.path();
        if path.join("Cargo.toml").is_file() {
            let name = path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            crates.push((name, path.join("src")));
        }
    }
    crates.push(("fuzz".to_string(), root.join("fuzz/src")));
    crates.push(("xtask".to_string(), root.join("xtask/src")));
    crates.sort();
    Ok(crates)
}

/// Every `.rs` file below `dir`, sorted.
fn rust_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(dir) = pending.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries {
            let path = entry?.path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files)
}

/// The `crates` block of ARCHITECTURE.md: `name: dependency dependency …` per line.
fn drawn_graph(root: &Path) -> Result<BTreeMap<String, BTreeSet<String>>> {
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md"))
        .context("cannot read ARCHITECTURE.md")?;
    let Some(start) = text.find("```crates\n") else {
        bail!("ARCHITECTURE.md has no ```crates block drawing the crate graph");
    };
    let block = &text[start + "```crates\n".len()..];
    let block = &block[..block.find("```").unwrap_or(block.len())];
    let mut graph = BTreeMap::new();
    for line in block.lines().filter(|l| !l.trim().is_empty()) {
        let (name, deps) = line.split_once(':').with_context(|| {
            format!("ARCHITECTURE.md's crate graph: {line:?} is not `name: dependencies`")
        })?;
        graph.insert(
            name.trim().to_string(),
            deps.split_whitespace().map(str::to_string).collect(),
        );
    }
    Ok(graph)
}

/// The `nomsens-*` crates of a manifest's `[dependencies]`, by short name.
fn dependencies(manifest: &Path) -> Result<BTreeSet<String>> {
    let text = std::fs::read_to_string(manifest)
        .with_context(|| format!("cannot read {}", manifest.display()))?;
    let value: toml::Table =
        toml::from_str(&text).with_context(|| format!("{} is not TOML", manifest.display()))?;
    Ok(value
        .get("dependencies")
        .and_then(toml::Value::as_table)
        .map(|deps| {
            deps.keys()
                .filter_map(|k| k.strip_prefix("nomsens-"))
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default())
}

/// The crate graph's problems: each difference between the drawn and the real edges.
fn crate_graph(root: &Path) -> Result<Vec<String>> {
    let drawn = drawn_graph(root)?;
    let mut problems = Vec::new();
    let mut names = Vec::new();
    for (name, src) in crate_sources(root)? {
        let manifest = src.parent().unwrap_or(root).join("Cargo.toml");
        let real = dependencies(&manifest)?;
        names.push(name.clone());
        let Some(edges) = drawn.get(&name) else {
            problems.push(format!(
                "ARCHITECTURE.md's crate graph does not draw the crate {name}"
            ));
            continue;
        };
        for missing in real.difference(edges) {
            problems.push(format!(
                "{name} depends on {missing}, which ARCHITECTURE.md's crate graph does not draw"
            ));
        }
        for extra in edges.difference(&real) {
            problems.push(format!(
                "ARCHITECTURE.md's crate graph draws {name} → {extra}, which is no dependency"
            ));
        }
    }
    for name in drawn.keys().filter(|n| !names.contains(n)) {
        problems.push(format!(
            "ARCHITECTURE.md's crate graph draws {name}, which is no crate"
        ));
    }
    Ok(problems)
}

/// The code of a line: what precedes a `//` comment (a line of a doc comment has none).
fn code(line: &str) -> &str {
    line.find("//").map_or(line, |i| &line[..i])
}

/// File-system and terminal uses in a library crate's file.
fn io_uses(file: &str, text: &str) -> Vec<String> {
    const FORBIDDEN: [&str; 7] = [
        "std::fs",
        "fs::",
        "File::",
        "println!",
        "eprintln!",
        "print!(",
        "eprint!(",
    ];
    forbidden_uses(
        file,
        text,
        &FORBIDDEN,
        "in a library crate (only nomsens-files and the front ends touch files and the terminal)",
    )
}

/// nalgebra SVD calls in a library crate's file (lti's `singular_values` and `svd` instead).
fn svd_uses(file: &str, text: &str) -> Vec<String> {
    const FORBIDDEN: [&str; 2] = [".svd(", ".singular_values()"];
    forbidden_uses(
        file,
        text,
        &FORBIDDEN,
        "(nalgebra's SVD panics on NaN; use nomsens_lti::singular_values or svd)",
    )
}

/// One problem per line of `text` whose code (comments cut) holds one of `forbidden`.
fn forbidden_uses(file: &str, text: &str, forbidden: &[&str], why: &str) -> Vec<String> {
    text.lines()
        .enumerate()
        .filter_map(|(i, line)| {
            let code = code(line);
            forbidden
                .iter()
                .find(|f| code.contains(*f))
                .map(|f| format!("{file}:{}: `{f}` {why}", i + 1))
        })
        .collect()
}

/// A file of logic over [`MAX_LINES`] (or over its listed length).
fn length(file: &str, text: &str) -> Option<String> {
    let n = text.lines().count();
    let limit = LONG_FILES
        .iter()
        .find(|(name, _)| *name == file)
        .map_or(MAX_LINES, |&(_, ceiling)| ceiling);
    (n > limit).then(|| format!("{file}: {n} lines, above {limit}; split it by what its parts do"))
}

/// Measured figures in doc comments.
fn figures(file: &str, text: &str) -> Vec<String> {
    let units = ["s", "ms", "µs", "ns"];
    let mut found = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if !(trimmed.starts_with("///") || trimmed.starts_with("//!")) {
            continue;
        }
        let lower = trimmed.to_lowercase();
        let phrase = [
            "measured on",
            "measured in one run",
            "was measured",
            "samples/s",
            "samples per second",
            "× faster",
            "times faster",
        ]
        .iter()
        .find(|p| lower.contains(*p) && !lower.contains("was measured and"));
        // "takes about 2 s", "took 0.8 ms", "spends 8 s": a timing.
        let words: Vec<&str> = lower.split_whitespace().collect();
        let timing = words.windows(4).any(|w| {
            matches!(w[0], "takes" | "took" | "spends" | "spent")
                && [(w[1], w[2]), (w[2], w[3])].iter().any(|(number, unit)| {
                    number.parse::<f64>().is_ok()
                        && units.contains(&unit.trim_end_matches([',', '.', ';', ')']))
                })
        });
        if phrase.is_some() || timing {
            found.push(format!(
                "{file}:{}: a measured figure in a doc comment; say what the thing is and its contract, and put the figure in the commit message or the README's performance section",
                i + 1
            ));
        }
    }
    found
}

/// Every example config parses.
fn example_configs(root: &Path) -> Result<Vec<String>> {
    let mut problems = Vec::new();
    let mut pending = vec![root.join("examples")];
    let mut configs = Vec::new();
    while let Some(dir) = pending.pop() {
        for entry in
            std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))?
        {
            let path = entry?.path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "toml") {
                configs.push(path);
            }
        }
    }
    configs.sort();
    if configs.is_empty() {
        problems.push("examples/ holds no config".to_string());
    }
    for path in configs {
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let relative = path
            .strip_prefix(root)
            .unwrap_or(&path)
            .display()
            .to_string();
        let outcome = if text.contains("[[loop]]") {
            nomsens_config::parse_manifest(&text, &path).map(|_| ())
        } else {
            nomsens_config::Config::from_toml(&text, &path).map(|_| ())
        };
        if let Err(error) = outcome {
            problems.push(format!("{relative} does not parse: {error}"));
        }
    }
    Ok(problems)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The workspace keeps what ARCHITECTURE.md says.
    #[test]
    fn tidy() {
        let root = crate::workspace_root().unwrap();
        let problems = check(&root).unwrap();
        assert!(
            problems.is_empty(),
            "cargo xtask tidy:\n{}",
            problems.join("\n")
        );
    }

    /// The checks find what they look for (each on a made-up file).
    #[test]
    fn the_checks_find_their_problems() {
        assert_eq!(
            io_uses(
                "a.rs",
                "let t = std::fs::read(p);\n// std::fs in a comment\n"
            )
            .len(),
            1
        );
        assert_eq!(io_uses("a.rs", "    println!(\"x\");").len(), 1);
        assert!(io_uses("a.rs", "/// reads no `std::fs`").is_empty());
        assert_eq!(svd_uses("a.rs", "let sv = m.singular_values();").len(), 1);
        assert_eq!(
            svd_uses("a.rs", "let f = m.clone().svd(true, true);").len(),
            1
        );
        assert!(svd_uses("a.rs", "let sv = nomsens_lti::singular_values(&m);").is_empty());
        let long = "x\n".repeat(MAX_LINES + 1);
        assert!(length("a.rs", &long).is_some());
        assert!(length("a.rs", &"x\n".repeat(MAX_LINES)).is_none());
        assert_eq!(
            figures("a.rs", "/// The filter takes about 2 s at 500 states.").len(),
            1
        );
        assert_eq!(
            figures("a.rs", "//! Measured on the study: 177 of 178.").len(),
            1
        );
        assert_eq!(figures("a.rs", "/// At 2.1 M samples/s.").len(), 1);
        assert!(figures("a.rs", "/// y(k) was measured and held; 3.04/(63.1 s + 1).").is_empty());
        assert!(figures("a.rs", "let takes = 2; // takes 2 s").is_empty());
    }
}
