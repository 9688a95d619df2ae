//! No run destroys data: an output path that is an input is refused before anything is
//! written, reports are replaced all or nothing, and a failed batch loop leaves no stale
//! report that looks current.

mod common;

use common::*;

/// The M2F example with its data file renamed to `data_name`, the config pointing at it.
fn renamed_data(name: &str, data_name: &str) -> std::path::PathBuf {
    let directory = m2f_copy(name);
    std::fs::rename(directory.join("data.csv"), directory.join(data_name)).unwrap();
    edit(
        &directory.join("m2f.toml"),
        "path = \"data.csv\"",
        &format!("path = \"{data_name}\""),
    );
    directory
}

#[test]
fn out_at_the_data_folder_never_overwrites_the_data() {
    for data_name in ["y0.csv", "report.json", "report.md", "report.html"] {
        let directory = renamed_data(&format!("overwrite_{data_name}"), data_name);
        let before = checksums(&directory);
        let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "."]);
        assert_user_error(&run, &["refusing to write", data_name, "--out"]);
        assert_eq!(before, checksums(&directory), "{data_name}: inputs changed");
    }
}

#[test]
fn a_base_case_named_like_a_report_is_not_overwritten() {
    let directory = m2f_copy("base_named_report");
    std::fs::rename(directory.join("nominal.csv"), directory.join("report.md")).unwrap();
    edit(
        &directory.join("m2f.toml"),
        "base = \"nominal.csv\"",
        "base = \"report.md\"",
    );
    let before = checksums(&directory);
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "./sub/.."]);
    assert_user_error(&run, &["refusing to write", "report.md"]);
    assert_eq!(before, checksums(&directory));
}

#[test]
fn a_rerun_on_its_own_output_is_refused() {
    let directory = m2f_copy("rerun_on_output");
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    // Assess the written y0.csv (it has every input column) into the same folder.
    let config = std::fs::read_to_string(directory.join("m2f.toml"))
        .unwrap()
        .replace("path = \"data.csv\"", "path = \"y0.csv\"")
        .replace("base = \"nominal.csv\"", "base = \"../nominal.csv\"");
    std::fs::write(directory.join("out/again.toml"), config).unwrap();
    let before = checksums(&directory.join("out"));
    let run = nomsens_in(
        &directory.join("out"),
        &["assess", "again.toml", "--out", "."],
    );
    assert_user_error(&run, &["refusing to write", "y0.csv"]);
    assert_eq!(before, checksums(&directory.join("out")));
}

#[test]
fn a_linked_input_is_recognised() {
    let directory = m2f_copy("linked_input");
    std::fs::create_dir(directory.join("out")).unwrap();
    std::fs::hard_link(directory.join("data.csv"), directory.join("out/y0.csv")).unwrap();
    let before = checksums(&directory);
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(&run, &["refusing to write", "y0.csv"]);
    assert_eq!(before, checksums(&directory));
}

/// What a user may have put in the output folder under an output's name.
fn put(out: &std::path::Path, name: &str, kind: &str) {
    let path = out.join(name);
    match kind {
        "directory" => {
            std::fs::create_dir_all(&path).unwrap();
            std::fs::write(path.join("keep.txt"), "the user's").unwrap();
        }
        "file" => std::fs::write(&path, "the user's own file\n").unwrap(),
        "link" => {
            std::fs::write(out.join("elsewhere.txt"), "the user's").unwrap();
            #[cfg(unix)]
            std::os::unix::fs::symlink(out.join("elsewhere.txt"), &path).unwrap();
        }
        _ => unreachable!(),
    }
}

/// Every listing of a folder and its sub-folders with their contents, to compare.
fn tree(directory: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![directory.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let meta = std::fs::symlink_metadata(&path).unwrap();
            let name = path.strip_prefix(directory).unwrap().display().to_string();
            if meta.is_dir() {
                stack.push(path);
                out.push((name, Vec::new()));
            } else if meta.file_type().is_symlink() {
                out.push((
                    name,
                    std::fs::read_link(&path)
                        .unwrap()
                        .display()
                        .to_string()
                        .into_bytes(),
                ));
            } else {
                out.push((name, std::fs::read(&path).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn an_output_name_taken_by_the_user_is_never_replaced() {
    for name in ["report.json", "y0.csv", "report.md", "report.html"] {
        for kind in ["directory", "file", "link"] {
            let directory = m2f_copy(&format!("taken_{name}_{kind}"));
            let out = directory.join("out");
            std::fs::create_dir(&out).unwrap();
            put(&out, name, kind);
            let before = tree(&out);
            let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
            let what = if kind == "file" { "a file" } else { kind };
            assert_user_error(
                &run,
                &["refusing to write", name, what, "nomsens did not write"],
            );
            assert_eq!(before, tree(&out), "{name} as a {kind}: the folder changed");
        }
    }
}

#[test]
fn files_named_like_the_staging_files_are_left_alone() {
    let directory = m2f_copy("staging_names");
    let out = directory.join("out");
    std::fs::create_dir(&out).unwrap();
    let mine = [
        ".y0.csv.partial",
        ".report.json.previous",
        ".report.md.partial",
        ".nomsens-files.partial",
    ];
    for name in mine {
        std::fs::write(out.join(name), "the user's").unwrap();
    }
    for _ in 0..2 {
        // Twice: the second run replaces the first's reports, which it wrote.
        let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
        assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
        for name in mine {
            assert_eq!(
                std::fs::read_to_string(out.join(name)).unwrap(),
                "the user's",
                "{name}"
            );
        }
    }
    // Nothing staged is left behind.
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".nomsens-") && n != ".nomsens-files" && !mine.contains(&n.as_str()))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// A file at the manifest's name that is only nearly nomsens' (the header without its line
/// feed, or ended by CR LF) is the user's: the run leaves it as it was (fuzz
/// `output_folder`: the header alone was taken for an empty manifest and rewritten).
#[test]
fn a_file_nearly_like_the_manifest_is_left_alone() {
    let header = nomsens_files::write::MANIFEST_HEADER;
    for (name, content) in [
        ("bare", header.to_string()),
        ("crlf", format!("{header}\r\nreport.json\t1\t1\r\n")),
    ] {
        let directory = m2f_copy(&format!("near_manifest_{name}"));
        let out = directory.join("out");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join(".nomsens-files"), &content).unwrap();
        let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
        assert_eq!(run.status.code(), Some(0), "{name}: {}", stderr(&run));
        assert_eq!(
            std::fs::read_to_string(out.join(".nomsens-files")).unwrap(),
            content,
            "{name}"
        );
    }
}

#[test]
fn a_report_edited_by_the_user_is_not_replaced() {
    let directory = m2f_copy("edited_report");
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    // The user keeps notes in the Markdown report: it is theirs now.
    let md = directory.join("out/report.md");
    let mut text = std::fs::read_to_string(&md).unwrap();
    text.push_str("\nMy notes on this loop.\n");
    std::fs::write(&md, &text).unwrap();
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert_user_error(
        &run,
        &["refusing to write", "report.md", "nomsens did not write"],
    );
    assert_eq!(std::fs::read_to_string(&md).unwrap(), text);
}

#[test]
fn batch_refuses_a_loop_named_like_its_summary() {
    let directory = m2f_copy("batch_summary_name");
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"summary.csv\"\nconfig = \"m2f.toml\"\n",
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_user_error(&run, &["summary.csv", "summary file"]);
    assert_no_output(&directory.join("out"));
}

#[test]
fn a_failed_batch_loop_loses_its_stale_report() {
    let directory = m2f_copy("batch_stale");
    std::fs::write(
        directory.join("batch.toml"),
        "[[loop]]\nname = \"m2f\"\nconfig = \"m2f.toml\"\n",
    )
    .unwrap();
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    assert!(directory.join("out/m2f/report.json").exists());
    edit(
        &directory.join("m2f.toml"),
        "cv_weight = 550.0",
        "cv_weight = -1.0",
    );
    let run = nomsens_in(&directory, &["assess-batch", "batch.toml", "--out", "out"]);
    assert_eq!(run.status.code(), Some(1), "{}", stderr(&run));
    assert!(!directory.join("out/m2f/report.json").exists());
    assert!(!directory.join("out/m2f/report.html").exists());
    let error = std::fs::read_to_string(directory.join("out/m2f/error.txt")).unwrap();
    assert!(error.contains("cv_weight"), "{error}");
}
