//! Every input the fuzzers (`fuzz/`, docs/fuzzing.md) found to break the input contract,
//! kept under `fuzz/regressions/<target>/` and checked by the fuzzers' own harness: an
//! `Err` with one bounded line, or an `Ok` with finite numbers, never a panic.

use std::path::{Path, PathBuf};

#[allow(dead_code)]
#[path = "../../../fuzz/src/lib.rs"]
mod harness;

/// The committed inputs of one fuzz target, sorted.
fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target);
    let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("a directory entry").path())
        .collect();
    found.sort();
    assert!(!found.is_empty(), "no inputs in {}", dir.display());
    found
}

/// Runs `check` on every committed input of `target`, naming the input that fails.
fn check(target: &str, check: impl Fn(&Path, &[u8])) {
    let scratch = std::env::temp_dir().join(format!(
        "nomsens-fuzz-regressions-{target}-{}",
        std::process::id()
    ));
    for input in inputs(target) {
        let data = std::fs::read(&input).expect("read a regression input");
        let outcome =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&scratch, &data)));
        let _ = std::fs::remove_dir_all(&scratch);
        if let Err(panic) = outcome {
            let message = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("a panic");
            panic!(
                "regression input {} breaks the contract: {message}",
                input.display()
            );
        }
    }
}

#[test]
fn discretize() {
    check("discretize", |_, data| harness::check_discretize(data));
}

#[test]
fn assess() {
    check("assess", harness::check_assess);
}
