//! `assess-batch`: one loop's bad data fails that loop, not the batch.

mod common;

use common::*;

/// A scratch copy of the M2F example with a second config, `bad.toml`, whose data
/// (`bad.csv`) has a non-numeric cell on line 20.
fn with_bad_loop(name: &str) -> std::path::PathBuf {
    let directory = m2f_copy(name);
    std::fs::copy(directory.join("data.csv"), directory.join("bad.csv")).unwrap();
    replace_line(&directory.join("bad.csv"), 20, "270,0,oops,0");
    let bad_config = std::fs::read_to_string(directory.join("m2f.toml"))
        .unwrap()
        .replace("path = \"data.csv\"", "path = \"bad.csv\"");
    std::fs::write(directory.join("bad.toml"), bad_config).unwrap();
    directory
}

#[test]
fn one_bad_loop_fails_alone() {
    let directory = with_bad_loop("batch-one-bad");
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"good\"\nconfig = \"m2f.toml\"\n\n\
         [[loop]]\nname = \"bad\"\nconfig = \"bad.toml\"\n\n\
         [[loop]]\nname = \"absent\"\nconfig = \"absent.toml\"\n",
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    // Exit code 1: the batch ran, some loops failed.
    assert_eq!(run.status.code(), Some(1), "stderr: {}", stderr(&run));
    let summary = std::fs::read_to_string(directory.join("out/summary.csv")).unwrap();
    let lines: Vec<&str> = summary.lines().collect();
    assert_eq!(lines.len(), 4, "{summary}");
    assert!(lines[1].starts_with("good,ok,1220,"), "{}", lines[1]);
    assert!(
        lines[2].starts_with("bad,failed,,,,")
            && lines[2].contains("bad.csv line 20, column \"\"u\"\": \"\"oops\"\" is not a number"),
        "{}",
        lines[2]
    );
    assert!(lines[3].starts_with("absent,failed,,,,") && lines[3].contains("cannot read"));
    assert!(directory.join("out/good/report.html").is_file());
    let mut left: Vec<String> = std::fs::read_dir(directory.join("out/bad"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        [".nomsens-files", "error.txt"],
        "no report for the failed loop, only its error, listed as nomsens' own"
    );
    let table = stdout(&run);
    assert!(table.contains("FAILED"), "{table}");
    assert!(table.contains("1 of 3 loops assessed"), "{table}");
}

#[test]
fn duplicate_loop_names_fail_the_batch() {
    let directory = scratch("batch-duplicate");
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"a\"\nconfig = \"a.toml\"\n[[loop]]\nname = \"a\"\nconfig = \"b.toml\"\n",
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_user_error(&run, &["\"a\" is used twice"]);
    assert_no_output(&directory.join("out"));
}

/// A loop that failed and then succeeds loses the `error.txt` its failure left; an
/// `error.txt` of the user's in another loop's folder stays as it was.
#[test]
fn a_loop_that_succeeds_again_loses_its_error() {
    let directory = with_bad_loop("batch-recovers");
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"recovers\"\nconfig = \"bad.toml\"\n\n\
         [[loop]]\nname = \"good\"\nconfig = \"m2f.toml\"\n",
    )
    .unwrap();
    let user_error = "this loop failed on the last run: my own notes\n";
    std::fs::create_dir_all(directory.join("out/good")).unwrap();
    std::fs::write(directory.join("out/good/error.txt"), user_error).unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(1), "stderr: {}", stderr(&run));
    assert!(directory.join("out/recovers/error.txt").is_file());
    std::fs::copy(directory.join("data.csv"), directory.join("bad.csv")).unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "stderr: {}", stderr(&run));
    assert!(directory.join("out/recovers/report.json").is_file());
    assert!(!directory.join("out/recovers/error.txt").exists());
    let manifest = std::fs::read_to_string(directory.join("out/recovers/.nomsens-files")).unwrap();
    assert!(!manifest.contains("error.txt"), "{manifest}");
    assert_eq!(
        std::fs::read_to_string(directory.join("out/good/error.txt")).unwrap(),
        user_error
    );
}
