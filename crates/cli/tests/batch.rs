//! `assess-batch`: one loop's bad data fails that loop, not the batch.

mod common;

use common::*;

#[test]
fn one_bad_loop_fails_alone() {
    let directory = m2f_copy("batch-one-bad");
    // A second config whose data has a non-numeric cell.
    std::fs::copy(directory.join("data.csv"), directory.join("bad.csv")).unwrap();
    replace_line(&directory.join("bad.csv"), 20, "270,0,oops,0");
    let bad_config = std::fs::read_to_string(directory.join("m2f.toml"))
        .unwrap()
        .replace("path = \"data.csv\"", "path = \"bad.csv\"");
    std::fs::write(directory.join("bad.toml"), bad_config).unwrap();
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
