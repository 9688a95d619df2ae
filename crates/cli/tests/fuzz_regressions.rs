//! Every input the fuzzers (`fuzz/`, docs/fuzzing.md) found to break the input contract,
//! kept under `fuzz/regressions/<target>/` and checked by the fuzzers' own harness: an
//! `Err` with one bounded line, or an `Ok` with finite numbers, never a panic. For the
//! structured targets (`assess_mimo`, `output_folder`) the committed seeds of
//! `fuzz/corpus/<target>/` are checked too.

use std::path::{Path, PathBuf};

#[allow(dead_code)]
#[path = "../../../fuzz/src/lib.rs"]
mod harness;

/// The committed inputs of one fuzz target under `fuzz/<kind>/<target>/` (`regressions`
/// or `corpus`), sorted; none when there is no such directory.
fn committed(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz")
        .join(kind)
        .join(target);
    let Ok(listing) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = listing
        .map(|entry| entry.expect("a directory entry").path())
        .collect();
    found.sort();
    found
}

/// The regression inputs of one fuzz target.
fn inputs(target: &str) -> Vec<PathBuf> {
    let found = committed("regressions", target);
    assert!(!found.is_empty(), "no regression inputs for {target}");
    found
}

/// Runs `check` on every regression input of `target`, naming the input that fails.
fn check(target: &str, check: impl Fn(&Path, &[u8])) {
    check_all(target, inputs(target), check);
}

/// Runs `check` on every regression input of `target` and on its committed seeds
/// (`fuzz/corpus/<target>/`), of which there must be some.
fn check_with_seeds(target: &str, check: impl Fn(&Path, &[u8])) {
    let seeds = committed("corpus", target);
    assert!(!seeds.is_empty(), "no seeds for {target}");
    let mut all = committed("regressions", target);
    all.extend(seeds);
    check_all(target, all, check);
}

/// Runs `check` on each of `inputs`, naming the input that fails.
fn check_all(target: &str, inputs: Vec<PathBuf>, check: impl Fn(&Path, &[u8])) {
    let scratch = std::env::temp_dir().join(format!(
        "nomsens-fuzz-regressions-{target}-{}",
        std::process::id()
    ));
    for input in inputs {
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
fn csv_columns() {
    check("csv_columns", harness::check_csv);
}

#[test]
fn step_table() {
    check_with_seeds("step_table", harness::check_step_table);
}

#[test]
fn config() {
    check("config", harness::check_config);
}

#[test]
fn discretize() {
    check("discretize", |_, data| harness::check_discretize(data));
}

#[test]
fn assess() {
    check("assess", harness::check_assess);
}

#[test]
fn assess_mimo() {
    check_with_seeds("assess_mimo", harness::check_assess_mimo);
}

#[test]
fn output_folder() {
    check_with_seeds("output_folder", harness::check_output_folder);
}

/// The sweep of the fuzzers' scratch directories removes those it marked whose process
/// has ended, and nothing else: not an unmarked one, not a live process's, not another
/// name.
#[test]
fn the_scratch_sweep_removes_only_its_own_ended_directories() {
    let base = std::env::temp_dir().join(format!("nomsens-sweep-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    // No process has an id this large (Linux's pid_max is at most 2^22).
    let ended = u32::MAX;
    let make = |name: String, marked: bool| {
        let dir = base.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("data.csv"), b"t,y\n").unwrap();
        if marked {
            std::fs::write(dir.join(harness::SCRATCH_MARKER), b"").unwrap();
        }
        dir
    };
    let swept = make(format!("nomsens-fuzz-{ended}"), true);
    let unmarked = make(format!("nomsens-fuzz-{}", ended - 1), false);
    let live = make(format!("nomsens-fuzz-{}", std::process::id()), true);
    let other = make(format!("user-{ended}"), true);
    harness::sweep_scratch(&base);
    let on_linux = Path::new("/proc/self").is_dir();
    assert_eq!(
        swept.exists(),
        !on_linux,
        "an ended process's marked directory"
    );
    assert!(
        unmarked.join("data.csv").is_file(),
        "an unmarked directory is kept"
    );
    assert!(
        live.join("data.csv").is_file(),
        "a live process's directory is kept"
    );
    assert!(other.join("data.csv").is_file(), "another name is kept");
    std::fs::remove_dir_all(&base).unwrap();
}
