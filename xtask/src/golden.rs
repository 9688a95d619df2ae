//! `cargo xtask golden [--check]`: the reference vectors and the scripts that write them.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::run_checked;

/// Every `crates/*/tests/data/gen_*.py`, sorted.
fn generators(root: &Path) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    for krate in fs::read_dir(root.join("crates"))? {
        let data = krate?.path().join("tests").join("data");
        let Ok(entries) = fs::read_dir(&data) else {
            continue;
        };
        for entry in entries {
            let path = entry?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if name.starts_with("gen_") && name.ends_with(".py") {
                found.push(path);
            }
        }
    }
    found.sort();
    Ok(found)
}

#[allow(clippy::print_stdout)]
pub(crate) fn run(root: &Path, check: bool) -> Result<()> {
    let scripts = generators(root)?;
    if scripts.is_empty() {
        bail!("no generator scripts found under crates/*/tests/data");
    }
    let mut drift = Vec::new();
    for script in &scripts {
        let folder = script.parent().context("script has a folder")?;
        if !check {
            println!("running {}", script.display());
            run_checked(Command::new("python3").arg(script).current_dir(folder))?;
            continue;
        }
        // Run in a scratch copy so that the committed files are untouched.
        let scratch = std::env::temp_dir().join(format!("nomsens-golden-{}", std::process::id()));
        let _ = fs::remove_dir_all(&scratch);
        fs::create_dir_all(&scratch)?;
        for entry in fs::read_dir(folder)? {
            let path = entry?.path();
            if path.is_file() {
                fs::copy(&path, scratch.join(path.file_name().context("file name")?))?;
            }
        }
        run_checked(Command::new("python3").arg(script).current_dir(&scratch))?;
        for entry in fs::read_dir(&scratch)? {
            let fresh = entry?.path();
            let committed = folder.join(fresh.file_name().context("file name")?);
            if fs::read(&fresh)? != fs::read(&committed).unwrap_or_default() {
                drift.push(committed.display().to_string());
            }
        }
        let _ = fs::remove_dir_all(&scratch);
        println!("checked {}", script.display());
    }
    if !drift.is_empty() {
        bail!(
            "reference vectors differ from what their scripts write: {}",
            drift.join(", ")
        );
    }
    Ok(())
}
