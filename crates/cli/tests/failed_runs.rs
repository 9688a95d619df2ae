//! A run that fails leaves the disk as it found it: the output directories it created
//! are removed again (only while empty), a directory that was there before stays.

mod common;

use common::*;

#[test]
fn a_failed_run_removes_the_directories_it_made() {
    let directory = m2f_copy("failed-run-directories");
    std::fs::remove_file(directory.join("data.csv")).unwrap();
    let run = nomsens_in(
        &directory,
        &["assess", "m2f.toml", "--out", "new/deeper/out"],
    );
    assert_user_error(&run, &["data.csv"]);
    assert!(!directory.join("new").exists(), "the run left new/");
    // A directory the user made stays, empty as it was.
    std::fs::create_dir(directory.join("mine")).unwrap();
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "mine/out"]);
    assert_user_error(&run, &["data.csv"]);
    assert!(directory.join("mine").is_dir());
    assert!(!directory.join("mine/out").exists());
    std::fs::create_dir(directory.join("kept")).unwrap();
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "kept"]);
    assert_user_error(&run, &["data.csv"]);
    assert!(directory.join("kept").is_dir());
}
