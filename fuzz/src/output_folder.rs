//! Target `output_folder`: what already lies in the output folder before a run, and
//! what the run may do to it.
//!
//! The bytes choose the run (`assess` into a folder, the folder being the inputs' own
//! with the data named like an output, or `assess-batch` with one or two loops, one of
//! which may fail after the output checks), whether an earlier run of the same command
//! left its files there first, and then up to eight changes to the folder and the loops'
//! folders: a user's file (of plain text, a report's look, a manifest's header, raw bytes)
//! under an output's name, a staging name (`.y0.csv.partial`, `.report.json.previous`,
//! `.NAME.nomsens-PID-K.partial` with this process's id) or another name; a directory; a
//! link (to a user's file or directory, dangling, to `/dev/zero`, to a FIFO); a FIFO; a
//! hard link to a user's file; an edit or a new time of a file there; a removal; and the
//! manifest `.nomsens-files` written with entries that are true, lie about sizes or times,
//! or name files that are not there or not files, with junk lines, without its header, or
//! as raw bytes (or any of the other kinds under its name).
//!
//! The run must end in `Ok` or in an `Err` of one bounded line (every loop's error too),
//! and the folders must keep everything nomsens did not write: each file, directory and
//! link that was there before is there after, of the same kind and content, unless it is
//! a regular file that the earlier run wrote or that a true manifest entry lists, and was
//! not touched since (or, in a folder without a manifest, a report recognised by its
//! content, as docs/config.md allows for the reports of earlier versions). Nothing new
//! may be left but the outputs, and no input or file elsewhere may change.

use std::collections::{BTreeMap, HashSet};
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use nomsens_files::write::{MANIFEST, MANIFEST_HEADER, OUTPUT_FILES};

use super::{Bytes, assert_bounded};

/// The good loop's record: set-point steps under a simple loop, 240 samples (enough for every stage, so that the run can succeed).
fn good_csv() -> String {
    let mut csv = String::from("r,u,y\n");
    let (mut u, mut y) = (0.0f64, 0.0f64);
    for k in 0..240 {
        let r = if (k / 40) % 2 == 1 { 1.0 } else { 0.0 };
        u = 0.9 * u + 0.5 * (r - y);
        y = 0.8 * y + 0.2 * u;
        csv.push_str(&format!("{r:?},{u:?},{y:?}\n"));
    }
    csv
}

/// A loop's config: a first-order model under a DMC, 40 bootstrap replicates.
fn config(data: &str) -> String {
    format!(
        "sample_time = 1.0\n[data]\npath = \"{data}\"\n[model]\nnum = [0.0, 0.2]\nden = [1.0, -0.8]\ndomain = \"discrete\"\n[nominal]\nsource = \"dmc\"\n[nominal.dmc]\nprediction_horizon = 10\ncontrol_horizon = 2\ncv_weight = 1.0\nmove_suppression = 0.5\nweight_convention = \"linear\"\n[assess]\nacf_lags = 5\nbootstrap_replicates = {}\n",
        super::nomsens_assess_min_replicates()
    )
}

/// Who may change a path: nomsens (it wrote it, or a true manifest entry lists it) or
/// the user.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Owner {
    Nomsens,
    User,
}

/// One entry of a folder, as compared before and after.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Entry {
    File(Vec<u8>),
    Directory,
    Link(PathBuf),
    Other,
}

/// Every entry under `root` (not following links), by path.
fn snapshot(root: &Path, into: &mut BTreeMap<PathBuf, Entry>) {
    let Ok(metadata) = std::fs::symlink_metadata(root) else {
        return;
    };
    let kind = metadata.file_type();
    let entry = if kind.is_symlink() {
        Entry::Link(std::fs::read_link(root).unwrap_or_default())
    } else if kind.is_dir() {
        Entry::Directory
    } else if kind.is_file() {
        Entry::File(std::fs::read(root).unwrap_or_default())
    } else {
        Entry::Other
    };
    let directory = entry == Entry::Directory;
    into.insert(root.to_path_buf(), entry);
    if directory && let Ok(listing) = std::fs::read_dir(root) {
        for item in listing.flatten() {
            snapshot(&item.path(), into);
        }
    }
}

/// Removes whatever is at `path` (a link itself, not its target).
fn remove(path: &Path) {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => {
            let _ = std::fs::remove_dir_all(path);
        }
        Ok(_) => {
            let _ = std::fs::remove_file(path);
        }
        Err(_) => {}
    }
}

/// A file's size and modification time in ns, as the manifest records them.
fn stamp(path: &Path) -> Option<(u64, u128)> {
    let metadata = std::fs::symlink_metadata(path).ok()?;
    let modified = metadata.modified().ok()?.duration_since(UNIX_EPOCH).ok()?;
    metadata
        .is_file()
        .then_some((metadata.len(), modified.as_nanos()))
}

/// The folder's scratch layout.
struct Layout {
    inputs: PathBuf,
    out: PathBuf,
    elsewhere: PathBuf,
    fifo: Option<PathBuf>,
}

/// A FIFO at `path`, made once per scratch directory (`mkfifo`; `None` where there is no
/// such command).
fn fifo(path: &Path) -> Option<PathBuf> {
    let exists = std::fs::symlink_metadata(path).is_ok();
    let made = exists
        || std::process::Command::new("mkfifo")
            .arg(path)
            .status()
            .is_ok_and(|s| s.success());
    made.then(|| path.to_path_buf())
}

/// The changes to the folders, and who owns each path afterwards.
struct Changes<'a> {
    bytes: Bytes<'a>,
    layout: &'a Layout,
    owners: BTreeMap<PathBuf, Owner>,
    /// User files get times long past, so that no stamp the manifest holds matches them.
    clock: u64,
}

impl Changes<'_> {
    /// A user's time: 2001 plus a few ns per file.
    fn user_time(&mut self) -> SystemTime {
        self.clock += 1;
        UNIX_EPOCH + Duration::from_secs(1_000_000_000) + Duration::from_nanos(self.clock)
    }

    /// A user file's content, from pieces that look like nomsens' files and from raw bytes.
    fn content(&mut self) -> Vec<u8> {
        let pieces: [&[u8]; 10] = [
            b"the user's own file\n",
            b"{\"nomsens_version\": \"0.1.0\"}\n",
            b"# notes on the nomsens run\n",
            b"<html><body>nomsens</body></html>\n",
            b"loop,status,n_samples,ivar,effect,error\n",
            b"t,r,u,y,yhat,y0\n1,2,3,4,5,6\n",
            b"this loop failed on the last run: x\n",
            b"\xef\xbb\xbf\0\xff\r\n",
            MANIFEST_HEADER.as_bytes(),
            b"\n",
        ];
        let n = self.bytes.byte() % 4;
        let mut content = Vec::new();
        for _ in 0..n {
            let choice = usize::from(self.bytes.byte());
            if choice < 200 {
                content.extend_from_slice(pieces[choice % pieces.len()]);
            } else {
                for _ in 0..(choice - 200) % 16 {
                    content.push(self.bytes.byte());
                }
            }
        }
        content
    }

    /// Writes a user file at `path`.
    fn user_file(&mut self, path: &Path, content: &[u8]) {
        remove(path);
        if std::fs::write(path, content).is_ok() {
            let time = self.user_time();
            if let Ok(file) = std::fs::File::options().write(true).open(path) {
                let _ = file.set_modified(time);
            }
        }
        self.owners.insert(path.to_path_buf(), Owner::User);
    }

    /// The manifest of `directory`, written by the user: entries true or not, junk, a
    /// header or none.
    fn manifest(&mut self, directory: &Path) {
        let path = directory.join(MANIFEST);
        let style = self.bytes.byte();
        if style % 8 == 7 {
            let content = self.content();
            return self.user_file(&path, &content);
        }
        let mut text = String::new();
        if style % 8 != 6 {
            text.push_str(MANIFEST_HEADER);
            text.push('\n');
        } else {
            text.push_str("# files nomsens wrote\n");
        }
        let mut names: Vec<String> = std::fs::read_dir(directory)
            .map(|listing| {
                listing
                    .flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names.extend(
            [
                "report.json",
                "y0.csv",
                "../inputs/config.toml",
                "",
                "report.md\tx",
            ]
            .map(String::from),
        );
        let mut listed = Vec::new();
        for name in &names {
            let lie = self.bytes.byte();
            if lie % 4 == 0 {
                continue;
            }
            let file = directory.join(name);
            let (bytes, modified) = stamp(&file).unwrap_or((7, 7));
            let line = match lie / 4 % 8 {
                0 => format!("{name}\t{}\t{modified}\n", bytes + 1),
                1 => format!("{name}\t{bytes}\t{}\n", modified + 1),
                2 => format!("{name}\t{bytes}\n"),
                3 => format!("{name}\t-{bytes}\t{modified}\n"),
                _ => {
                    if stamp(&file).is_some() && !name.contains(['/', '\t']) && !name.is_empty() {
                        listed.push(file.clone());
                    }
                    format!("{name}\t{bytes}\t{modified}\n")
                }
            };
            text.push_str(&line);
        }
        if style & 0x10 != 0 {
            text.push_str("junk\nreport.html\t\t\n\t\t\n");
        }
        self.user_file(&path, text.as_bytes());
        // A manifest in nomsens' format is nomsens' to rewrite; the files its true
        // entries list are nomsens' to replace.
        if text.starts_with(&format!("{MANIFEST_HEADER}\n")) {
            self.owners.insert(path, Owner::Nomsens);
            for file in listed {
                // Listed with the stamp it had then: true only if the user's time was kept.
                self.owners.insert(file, Owner::Nomsens);
            }
        }
    }

    /// One change to `directory`.
    fn change(&mut self, directory: &Path, loops: &[String]) {
        let pid = std::process::id();
        let mut names: Vec<String> = [
            "report.json",
            "report.html",
            "report.md",
            "y0.csv",
            "summary.csv",
            "error.txt",
            MANIFEST,
            ".y0.csv.partial",
            ".report.json.previous",
            "notes.txt",
        ]
        .map(String::from)
        .to_vec();
        for k in 0..2 {
            for (name, suffix) in [
                ("report.json", "partial"),
                ("y0.csv", "partial"),
                ("report.md", "previous"),
                ("report.html", "previous"),
                (MANIFEST, "partial"),
            ] {
                names.push(format!(".{name}.nomsens-{pid}-{k}.{suffix}"));
            }
        }
        names.extend(loops.iter().cloned());
        let name = names[usize::from(self.bytes.byte()) % names.len()].clone();
        let path = directory.join(&name);
        let _ = std::fs::create_dir_all(directory);
        let layout: &Layout = self.layout;
        let elsewhere = &layout.elsewhere;
        let link = |target: &Path| {
            remove(&path);
            #[cfg(unix)]
            let _ = std::os::unix::fs::symlink(target, &path);
        };
        let mut manifest_written = false;
        match self.bytes.byte() % 13 {
            0 | 1 if name == MANIFEST => {
                self.manifest(directory);
                manifest_written = true;
            }
            0..=2 => {
                let content = self.content();
                self.user_file(&path, &content);
            }
            3 => {
                remove(&path);
                let _ = std::fs::create_dir(&path);
                let _ = std::fs::write(path.join("keep.txt"), "the user's");
            }
            4 => link(
                &elsewhere.join(["file.txt", "manifest.txt"][usize::from(self.bytes.byte() % 2)]),
            ),
            5 => link(&elsewhere.join("directory")),
            6 => link(&elsewhere.join("nothing")),
            7 => link(Path::new(
                ["/dev/zero", "/dev/null"][usize::from(self.bytes.byte() % 2)],
            )),
            8 => match &layout.fifo {
                Some(fifo) if self.bytes.byte() % 2 == 0 => link(fifo),
                Some(fifo) => {
                    remove(&path);
                    let _ = std::fs::hard_link(fifo, &path);
                }
                None => {}
            },
            9 => {
                remove(&path);
                let _ = std::fs::hard_link(elsewhere.join("file.txt"), &path);
            }
            10 => remove(&path),
            11 => {
                // The user edits the file (it grows, so its stamp changes).
                let edited = std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file())
                    && std::fs::OpenOptions::new()
                        .append(true)
                        .open(&path)
                        .and_then(|mut f| std::io::Write::write_all(&mut f, b"\nMy notes.\n"))
                        .is_ok();
                if !edited {
                    return;
                }
            }
            _ => {
                // The user touches the file: same bytes, another time.
                let time = self.user_time();
                let touched = std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file())
                    && std::fs::File::options()
                        .write(true)
                        .open(&path)
                        .and_then(|f| f.set_modified(time))
                        .is_ok();
                if !touched {
                    return;
                }
            }
        }
        // Whatever is there now is the user's (a manifest sets its own owners).
        if !manifest_written {
            self.owners.insert(path, Owner::User);
        }
    }
}

/// How the run goes.
#[derive(Debug, Clone, Copy)]
enum Run {
    /// `nomsens assess`: the config, into the folder.
    Assess,
    /// `nomsens assess-batch`: the manifest, into the folder.
    Batch,
}

/// Runs the command once; every error must be one bounded line.
fn run(run: Run, layout: &Layout, out: &Path) {
    match run {
        Run::Assess => {
            match nomsens_files::assess::assess_and_write(&layout.inputs.join("config.toml"), out) {
                Ok(written) => {
                    for file in &written.files {
                        let regular = std::fs::symlink_metadata(file).is_ok_and(|m| m.is_file());
                        assert!(
                            regular,
                            "{} written, but it is no regular file",
                            file.display()
                        );
                    }
                }
                Err(error) => assert_bounded(&error),
            }
        }
        Run::Batch => {
            match nomsens_files::batch::run_batch(&layout.inputs.join("batch.toml"), out, &|_| {}) {
                Ok(outcomes) => {
                    for outcome in &outcomes {
                        if let Err(error) = &outcome.result {
                            assert_bounded(error);
                        }
                    }
                    // As the command does after the loops.
                    let summary = nomsens_files::batch::summary_csv(&outcomes);
                    if let Err(error) = nomsens_files::write::write_files(
                        out,
                        &[(
                            "summary.csv",
                            nomsens_files::write::Contents::Bytes(&summary),
                        )],
                    ) {
                        assert_bounded(&error);
                    }
                }
                Err(error) => assert_bounded(&error),
            }
        }
    }
}

/// Whether `path` is a report of an earlier version that nomsens may recognise by its
/// content: in a folder without a manifest, a report's name and nomsens' marks in its
/// first 4096 bytes (`error.txt`: the line a failed loop leaves).
fn legacy_report(path: &Path) -> bool {
    let Some(directory) = path.parent() else {
        return false;
    };
    if std::fs::symlink_metadata(directory.join(MANIFEST)).is_ok() {
        return false;
    }
    // Looked at before it is opened: opening a FIFO would wait for a writer.
    if !std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
        return false;
    }
    let Ok(file) = std::fs::File::open(path) else {
        return false;
    };
    let mut head = Vec::new();
    let _ = file.take(4096).read_to_end(&mut head);
    let head = String::from_utf8_lossy(&head);
    match path.file_name().and_then(|n| n.to_str()) {
        Some("report.json" | "report.md" | "report.html") => head.contains("nomsens"),
        Some("summary.csv") => head.starts_with("loop,status"),
        Some("y0.csv") => head.contains("y0"),
        Some("error.txt") => head.starts_with("this loop failed on the last run:"),
        _ => false,
    }
}

/// Target `output_folder` (see the module's documentation).
pub fn check_output_folder(scratch: &Path, data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let setup = bytes.byte();
    let run_kind = if setup & 1 == 0 {
        Run::Assess
    } else {
        Run::Batch
    };
    let prior_run = setup & 2 != 0;
    let in_place = setup & 4 != 0 && matches!(run_kind, Run::Assess);
    let data_name = ["data.csv", "y0.csv", "report.json", "error.txt"][usize::from(setup >> 3 & 3)];
    let out_state = setup >> 5;

    std::fs::create_dir_all(scratch).expect("create the scratch directory");
    let layout = Layout {
        inputs: scratch.join("inputs"),
        out: scratch.join("out"),
        elsewhere: scratch.join("elsewhere"),
        fifo: fifo(&scratch.join("fifo")),
    };
    for directory in [&layout.inputs, &layout.out, &layout.elsewhere] {
        remove(directory);
    }
    let out = if in_place {
        layout.inputs.clone()
    } else {
        layout.out.clone()
    };
    std::fs::create_dir_all(&layout.inputs).expect("create the inputs' folder");
    std::fs::create_dir_all(layout.elsewhere.join("directory")).expect("create a folder");
    std::fs::write(layout.elsewhere.join("file.txt"), "the user's, elsewhere\n")
        .expect("write a user file");
    std::fs::write(layout.elsewhere.join("directory/keep.txt"), "the user's\n")
        .expect("write a user file");
    std::fs::write(
        layout.elsewhere.join("manifest.txt"),
        format!("{MANIFEST_HEADER}\n"),
    )
    .expect("write a user file");

    // The inputs: a good loop, a loop that fails after the output checks (too few
    // samples for its acf_lags), and a batch of one or two of them.
    let good = good_csv();
    let short: String = good.lines().take(12).map(|l| format!("{l}\n")).collect();
    std::fs::write(layout.inputs.join(data_name), &good).expect("write the data");
    std::fs::write(layout.inputs.join("short.csv"), &short).expect("write the data");
    std::fs::write(layout.inputs.join("config.toml"), config(data_name)).expect("write the config");
    std::fs::write(layout.inputs.join("failing.toml"), config("short.csv"))
        .expect("write the config");
    let loop_names = ["L1", "L2", "report.json", "y0.csv", "error.txt"];
    let batch = bytes.byte();
    let mut loops: Vec<String> = vec![loop_names[usize::from(batch % 5)].to_string()];
    if batch & 0x20 != 0 {
        let second = loop_names[usize::from(batch / 5 % 5)].to_string();
        if second != loops[0] {
            loops.push(second);
        }
    }
    let mut manifest = String::new();
    for (index, name) in loops.iter().enumerate() {
        let config = if batch >> (6 + index) & 1 == 1 {
            "failing.toml"
        } else {
            "config.toml"
        };
        manifest.push_str(&format!(
            "[[loop]]\nname = \"{name}\"\nconfig = \"{config}\"\n"
        ));
    }
    std::fs::write(layout.inputs.join("batch.toml"), manifest).expect("write the manifest");
    if !matches!(run_kind, Run::Batch) {
        loops.clear();
    }

    let mut changes = Changes {
        bytes,
        layout: &layout,
        owners: BTreeMap::new(),
        clock: 0,
    };
    let mut before = BTreeMap::new();
    snapshot(&layout.inputs, &mut before);
    for path in before.keys() {
        changes.owners.insert(path.clone(), Owner::User);
    }
    if prior_run {
        run(run_kind, &layout, &out);
        let mut after = BTreeMap::new();
        snapshot(&out, &mut after);
        for (path, entry) in after {
            if matches!(entry, Entry::File(_)) && !changes.owners.contains_key(&path) {
                changes.owners.insert(path, Owner::Nomsens);
            }
        }
    }
    match out_state {
        6 => remove(&out),
        7 => {
            let content = changes.content();
            remove(&out);
            changes.user_file(&out, &content);
        }
        _ => {
            let _ = std::fs::create_dir_all(&out);
        }
    }
    let n_changes = changes.bytes.byte() % 9;
    for _ in 0..n_changes {
        let place = usize::from(changes.bytes.byte()) % (loops.len() + 1);
        let directory = match place {
            0 => out.clone(),
            i => out.join(&loops[i - 1]),
        };
        changes.change(&directory, &loops);
    }

    let mut before = BTreeMap::new();
    for root in [&layout.inputs, &layout.out, &layout.elsewhere] {
        snapshot(root, &mut before);
    }
    let mut changeable: HashSet<PathBuf> = changes
        .owners
        .iter()
        .filter(|(_, owner)| **owner == Owner::Nomsens)
        .map(|(path, _)| path.clone())
        .collect();
    // A manifest entry is true only while the file keeps its stamp; the snapshot is
    // what counts.
    changeable.extend(before.keys().filter(|p| legacy_report(p)).cloned());
    // A manifest in nomsens' format is nomsens' own, whoever edited it last.
    let header = format!("{MANIFEST_HEADER}\n");
    changeable.extend(
        before
            .iter()
            .filter(|(path, entry)| {
                path.file_name().is_some_and(|n| n == MANIFEST)
                    && matches!(entry, Entry::File(bytes) if bytes.starts_with(header.as_bytes()))
            })
            .map(|(path, _)| path.clone()),
    );
    run(run_kind, &layout, &out);
    let mut after = BTreeMap::new();
    for root in [&layout.inputs, &layout.out, &layout.elsewhere] {
        snapshot(root, &mut after);
    }

    for (path, entry) in &before {
        if changeable.contains(path) && matches!(entry, Entry::File(_)) {
            continue;
        }
        let now = after.get(path);
        assert!(
            now == Some(entry),
            "{} was {} and is {} after the run, but nomsens did not write it",
            path.display(),
            describe(Some(entry)),
            describe(now)
        );
    }
    let outputs: HashSet<&str> = OUTPUT_FILES
        .iter()
        .copied()
        .chain(["summary.csv", "error.txt", MANIFEST])
        .chain(loops.iter().map(String::as_str))
        .collect();
    for (path, entry) in &after {
        if before.contains_key(path) || path == &out {
            continue;
        }
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        assert!(
            outputs.contains(name),
            "{} ({}) is left after the run",
            path.display(),
            describe(Some(entry))
        );
    }
}

/// An entry as a message names it.
fn describe(entry: Option<&Entry>) -> String {
    match entry {
        None => "gone".to_string(),
        Some(Entry::File(bytes)) => format!(
            "a file of {} bytes ({:?})",
            bytes.len(),
            String::from_utf8_lossy(&bytes[..bytes.len().min(60)])
        ),
        Some(Entry::Directory) => "a directory".to_string(),
        Some(Entry::Link(target)) => format!("a link to {}", target.display()),
        Some(Entry::Other) => "a special file".to_string(),
    }
}
