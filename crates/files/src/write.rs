//! Writing an assessment's files: everything staged under temporary names and renamed
//! into place only when every output succeeded, so that a failure never leaves a partial
//! report that looks complete next to older complete files; no output may be an input.
//!
//! Nothing nomsens did not write is ever replaced, moved or deleted: an output's name may
//! hold only a file nomsens wrote there (listed with its size and time in the directory's
//! [`MANIFEST`], or, for the reports of a run before the manifest, recognised by their
//! content); a directory, a link or a user's file of that name stops the run before
//! anything is written. Temporary and set-aside files get names no file has, created
//! exclusively.

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::data::RawRecords;
use crate::error::{Error, Result};

/// What to write into one file.
#[derive(Debug, Clone, Copy)]
pub enum Contents<'a> {
    /// These bytes.
    Bytes(&'a [u8]),
    /// A CSV of the input's records (when kept) followed by these named columns, all
    /// `n_rows` long (see [`write_table`]).
    Table {
        /// The input's records, repeated verbatim.
        raw: Option<&'a RawRecords>,
        /// The columns written after them.
        columns: &'a [(&'a str, &'a [f64])],
        /// The number of rows.
        n_rows: usize,
    },
}

/// A file written under a temporary name, waiting to be renamed into place.
#[derive(Debug)]
pub struct Staged {
    temporary: PathBuf,
    target: PathBuf,
}

/// The file in an output directory that lists the files nomsens wrote there, one per line
/// as `name<TAB>bytes<TAB>modified (ns since 1970)`, after [`MANIFEST_HEADER`].
pub const MANIFEST: &str = ".nomsens-files";

/// The first line of a [`MANIFEST`].
pub const MANIFEST_HEADER: &str =
    "# files nomsens wrote in this directory (name, bytes, modified ns); it replaces only these";

/// A file's size and modification time, as the manifest records them.
fn stamp(metadata: &std::fs::Metadata) -> Option<(u64, u128)> {
    let modified = metadata
        .modified()
        .ok()?
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?;
    Some((metadata.len(), modified.as_nanos()))
}

/// The most bytes a [`MANIFEST`] may have: it lists the few files of one directory.
const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// What a directory holds under the manifest's name.
enum Manifest {
    /// Nothing: no nomsens run since manifests were kept wrote there.
    Absent,
    /// nomsens' manifest (a regular file, not a link, of at most [`MAX_MANIFEST_BYTES`],
    /// starting with [`MANIFEST_HEADER`] and a line feed): its entries, name, bytes and
    /// modification time.
    Ours(Vec<(String, u64, u128)>),
    /// Anything else (a directory, a link, a FIFO, a device, another file): never
    /// followed, trusted or replaced.
    Foreign,
}

/// The first `limit` bytes of `path` when it is a regular file itself (not a link, a
/// directory or a FIFO, whose opening would wait for a writer); `None` otherwise.
fn regular_head(path: &Path, limit: u64) -> Option<Vec<u8>> {
    if !std::fs::symlink_metadata(path).ok()?.is_file() {
        return None;
    }
    let file = std::fs::File::open(path).ok()?;
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut std::io::Read::take(file, limit), &mut bytes).ok()?;
    Some(bytes)
}

/// The manifest of `directory`, judged without following a link or reading past
/// [`MAX_MANIFEST_BYTES`].
fn manifest(directory: &Path) -> Manifest {
    let path = directory.join(MANIFEST);
    match std::fs::symlink_metadata(&path) {
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Manifest::Absent,
        Ok(metadata) if metadata.is_file() && metadata.len() <= MAX_MANIFEST_BYTES => {}
        _ => return Manifest::Foreign,
    }
    let Some(text) =
        regular_head(&path, MAX_MANIFEST_BYTES).and_then(|b| String::from_utf8(b).ok())
    else {
        return Manifest::Foreign;
    };
    // nomsens writes the header and a line feed: the header alone, or ended by CR LF, is
    // someone else's file.
    let Some(entries) = text
        .strip_prefix(MANIFEST_HEADER)
        .and_then(|rest| rest.strip_prefix('\n'))
    else {
        return Manifest::Foreign;
    };
    Manifest::Ours(
        entries
            .lines()
            .filter_map(|line| {
                let mut fields = line.split('\t');
                let name = fields.next()?.to_string();
                let bytes = fields.next()?.parse().ok()?;
                let modified = fields.next()?.parse().ok()?;
                Some((name, bytes, modified))
            })
            .collect(),
    )
}

/// Records `placed` (names in `directory`, just written) in the manifest, with the other
/// entries whose files are still as nomsens left them. Best effort: a manifest that is not
/// nomsens' is left alone, and a later run then refuses to replace these files.
fn record_written(directory: &Path, placed: &[&str]) {
    let previous = match manifest(directory) {
        Manifest::Foreign => return,
        Manifest::Absent => Vec::new(),
        Manifest::Ours(entries) => entries,
    };
    let mut text = format!("{MANIFEST_HEADER}\n");
    let current = |name: &str| {
        std::fs::symlink_metadata(directory.join(name))
            .ok()
            .filter(std::fs::Metadata::is_file)
            .and_then(|m| stamp(&m))
    };
    for (name, bytes, modified) in previous {
        if !placed.contains(&name.as_str()) && current(&name) == Some((bytes, modified)) {
            text.push_str(&format!("{name}\t{bytes}\t{modified}\n"));
        }
    }
    for name in placed {
        if let Some((bytes, modified)) = current(name) {
            text.push_str(&format!("{name}\t{bytes}\t{modified}\n"));
        }
    }
    let _ = replace_with(directory, MANIFEST, text.as_bytes());
}

/// Writes `contents` to a new file beside `directory/name` and renames it over `name`, so
/// that whatever was there (and any other link to its data) is replaced, never written
/// into. Best effort: the new file is removed when anything fails.
fn replace_with(directory: &Path, name: &str, contents: &[u8]) -> std::io::Result<()> {
    let (temporary, mut file) = create_unique(directory, name, "partial")?;
    let written = file
        .write_all(contents)
        .and_then(|()| file.flush())
        .and_then(|()| {
            drop(file);
            std::fs::rename(&temporary, directory.join(name))
        });
    if written.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    written
}

/// True when `directory/name` is a regular file that nomsens wrote: listed in the
/// manifest as it is now, or, in a directory without a manifest (a run of an earlier
/// version), a report recognised by its content
/// (`report.json`, `report.md`, `report.html`, a batch's `summary.csv`, a failed loop's
/// `error.txt`, and `y0.csv` beside such a `report.json`). Nothing under the manifest's name but nomsens' own
/// manifest is read as one, and no link is followed.
pub fn written_by_nomsens(directory: &Path, name: &str) -> bool {
    let path = directory.join(name);
    let Ok(metadata) = std::fs::symlink_metadata(&path) else {
        return false;
    };
    if !metadata.is_file() {
        return false;
    }
    // A directory with nomsens' manifest is judged by it alone: a report the user has
    // edited since is theirs. Anything else under the manifest's name vouches for nothing.
    match manifest(directory) {
        Manifest::Ours(entries) => {
            return stamp(&metadata).is_some_and(|now| {
                entries
                    .iter()
                    .any(|(n, bytes, modified)| n == name && (*bytes, *modified) == now)
            });
        }
        Manifest::Foreign => return false,
        Manifest::Absent => {}
    }
    let head = |name: &str| {
        regular_head(&directory.join(name), 4096)
            .map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
    };
    let report_json = || head("report.json").is_some_and(|h| h.contains("\"nomsens_version\""));
    match name {
        "report.json" => report_json(),
        "report.md" | "report.html" => head(name).is_some_and(|h| h.contains("nomsens")),
        "summary.csv" => {
            head(name).is_some_and(|h| h.starts_with("loop,status,n_samples,ivar,effect,error"))
        }
        "error.txt" => regular_head(&path, FAILED_PREFIX.len() as u64)
            .is_some_and(|head| head == FAILED_PREFIX.as_bytes()),
        "y0.csv" => {
            report_json()
                && head(name).is_some_and(|h| {
                    h.lines()
                        .next()
                        .is_some_and(|l| l.split([',', ';', '\t']).any(|c| c.starts_with("y0")))
                })
        }
        _ => false,
    }
}

/// Refuses to write `names` into `directory` when one of them is taken by anything
/// nomsens did not write there ([`written_by_nomsens`]): a directory, a link, a special
/// file or a user's file.
pub fn refuse_replacing_foreign(directory: &Path, names: &[&str]) -> Result<()> {
    for name in names {
        let path = directory.join(name);
        let Ok(metadata) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        let kind = metadata.file_type();
        let what = if kind.is_dir() {
            "a directory"
        } else if kind.is_symlink() {
            "a link"
        } else if !kind.is_file() {
            "a special file"
        } else if written_by_nomsens(directory, name) {
            continue;
        } else {
            "a file"
        };
        return Err(Error::NotOurs { path, what });
    }
    Ok(())
}

/// A new file beside `directory/name` whose name no file has (`.NAME.nomsens-PID-K.SUFFIX`),
/// created exclusively.
fn create_unique(
    directory: &Path,
    name: &str,
    suffix: &str,
) -> std::io::Result<(PathBuf, std::fs::File)> {
    let pid = std::process::id();
    let mut k = 0u32;
    loop {
        let path = directory.join(format!(".{name}.nomsens-{pid}-{k}.{suffix}"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(file) => return Ok((path, file)),
            Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists && k < 1000 => {
                k += 1;
            }
            Err(error) => return Err(error),
        }
    }
}

/// A name beside `directory/name` that nothing has (`.NAME.nomsens-PID-K.previous`).
fn unused_name(directory: &Path, name: &str) -> PathBuf {
    let pid = std::process::id();
    (0u32..)
        .map(|k| directory.join(format!(".{name}.nomsens-{pid}-{k}.previous")))
        .find(|path| std::fs::symlink_metadata(path).is_err())
        .expect("some name is unused")
}

/// Writes `contents` to a temporary file beside `directory/name` (the directory must exist).
pub fn stage(directory: &Path, name: &str, contents: Contents<'_>) -> Result<Staged> {
    let target = directory.join(name);
    let (temporary, file) =
        create_unique(directory, name, "partial").map_err(|source| Error::Write {
            path: target.clone(),
            source,
        })?;
    let write = |file: std::fs::File| -> std::io::Result<()> {
        let mut file = std::io::BufWriter::with_capacity(1 << 20, file);
        match contents {
            Contents::Bytes(bytes) => file.write_all(bytes)?,
            Contents::Table {
                raw,
                columns,
                n_rows,
            } => write_table(&mut file, raw, columns, n_rows)?,
        }
        file.flush()
    };
    let result = write(file);
    match result {
        Ok(()) => Ok(Staged { temporary, target }),
        Err(source) => {
            // Removal is best effort: the write error is the one worth reporting.
            let _ = std::fs::remove_file(&temporary);
            Err(Error::Write {
                path: temporary,
                source,
            })
        }
    }
}

/// Removes staged files (best effort: used on the way out of an error).
pub fn discard(staged: &[Staged]) {
    for file in staged {
        let _ = std::fs::remove_file(&file.temporary);
    }
}

/// Renames every staged file into place, all or nothing.
///
/// Nothing is renamed when a target is taken by anything nomsens did not write
/// ([`refuse_replacing_foreign`]). Files being replaced are first moved aside (to a name
/// nothing has); only when every new file is in place are they removed. If a rename fails,
/// the new files already in place are removed again and the previous ones restored, so
/// the directory holds either the old report or the new one, never a mix. The files
/// placed are recorded in the directory's [`MANIFEST`].
pub fn commit(staged: Vec<Staged>) -> Result<Vec<PathBuf>> {
    let parts = |file: &Staged| {
        let directory = file.target.parent().unwrap_or(Path::new(".")).to_path_buf();
        let name = file
            .target
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        (directory, name)
    };
    for file in &staged {
        let (directory, name) = parts(file);
        if let Err(error) = refuse_replacing_foreign(&directory, &[name.as_str()]) {
            discard(&staged);
            return Err(error);
        }
    }
    let mut moved: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut placed: Vec<&Path> = Vec::new();
    let mut failure = None;
    for file in &staged {
        if std::fs::symlink_metadata(&file.target).is_ok() {
            let (directory, name) = parts(file);
            let previous = unused_name(&directory, &name);
            if let Err(source) = std::fs::rename(&file.target, &previous) {
                failure = Some((file.target.clone(), source));
                break;
            }
            moved.push((previous, file.target.clone()));
        }
        if let Err(source) = std::fs::rename(&file.temporary, &file.target) {
            failure = Some((file.target.clone(), source));
            break;
        }
        placed.push(&file.target);
    }
    if let Some((path, source)) = failure {
        // Roll back (best effort: the first error is the one worth reporting).
        for target in placed {
            let _ = std::fs::remove_file(target);
        }
        for (previous, target) in &moved {
            let _ = std::fs::rename(previous, target);
        }
        discard(&staged);
        return Err(Error::Write { path, source });
    }
    for (previous, _) in &moved {
        let _ = std::fs::remove_file(previous);
    }
    let mut by_directory: Vec<(PathBuf, Vec<String>)> = Vec::new();
    for file in &staged {
        let (directory, name) = parts(file);
        match by_directory.iter_mut().find(|(d, _)| *d == directory) {
            Some((_, names)) => names.push(name),
            None => by_directory.push((directory, vec![name])),
        }
    }
    for (directory, names) in &by_directory {
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        record_written(directory, &names);
    }
    Ok(staged.into_iter().map(|file| file.target).collect())
}

/// The directories a path's creation would make: `path` and its ancestors that do not
/// exist yet, the deepest first, so that a failed run can remove what it made.
pub(crate) struct NewDirectories(Vec<PathBuf>);

impl NewDirectories {
    /// The directories of `path` that do not exist now.
    pub(crate) fn of(path: &Path) -> Self {
        Self(
            path.ancestors()
                .take_while(|p| !p.as_os_str().is_empty() && !p.exists())
                .map(Path::to_path_buf)
                .collect(),
        )
    }

    /// Removes each of them that is an empty directory now, the deepest first; one that
    /// holds anything (or is not there) is left, and so are its ancestors.
    pub(crate) fn remove_if_empty(&self) {
        for directory in &self.0 {
            if std::fs::remove_dir(directory).is_err() {
                break;
            }
        }
    }
}

/// The files an assessment writes into its output directory.
pub const OUTPUT_FILES: [&str; 4] = ["y0.csv", "report.md", "report.html", "report.json"];

/// Refuses to write `names` into `directory` when one of them is (by canonical path, or
/// as the same file through a link) one of `inputs`: a report must never overwrite the
/// data, the config or a base case it was made from.
///
/// The directory is created first, so that `..` and links in its path resolve.
pub fn refuse_overwriting_inputs(directory: &Path, names: &[&str], inputs: &[&Path]) -> Result<()> {
    std::fs::create_dir_all(directory).map_err(|source| Error::Write {
        path: directory.to_path_buf(),
        source,
    })?;
    let inputs: Vec<(PathBuf, std::fs::Metadata)> = inputs
        .iter()
        .filter_map(|input| Some((input.canonicalize().ok()?, std::fs::metadata(input).ok()?)))
        .collect();
    for name in names {
        let target = directory.join(name);
        let Ok(canonical) = target.canonicalize() else {
            continue; // It does not exist, so it is no input.
        };
        let metadata = std::fs::metadata(&target).ok();
        for (input, input_metadata) in &inputs {
            if canonical == *input
                || metadata
                    .as_ref()
                    .is_some_and(|m| same_file(m, input_metadata))
            {
                return Err(Error::OutputIsInput {
                    output: target,
                    input: input.clone(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    false
}

/// After a loop failed, removes the report it wrote on an earlier run, so that nothing in
/// `directory` looks like a current result, and leaves `error.txt` with the reason.
///
/// Only files that nomsens wrote are removed or replaced ([`written_by_nomsens`]), since the
/// same names could be a user's input files; `y0.csv` is left, since without
/// `report.json` nothing presents it as a result.
pub fn mark_failed(directory: &Path, message: &str) {
    // Decided before any is removed: y0.csv is recognised beside report.json.
    let ours: Vec<&str> = ["report.md", "report.html", "report.json"]
        .into_iter()
        .filter(|name| written_by_nomsens(directory, name))
        .collect();
    for name in &ours {
        let _ = std::fs::remove_file(directory.join(name));
    }
    let error = directory.join("error.txt");
    let free = match std::fs::symlink_metadata(&error) {
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
        Ok(_) => written_by_nomsens(directory, "error.txt"),
    };
    if directory.is_dir()
        && free
        && replace_with(
            directory,
            "error.txt",
            format!("{FAILED_PREFIX} {message}\n").as_bytes(),
        )
        .is_ok()
    {
        record_written(directory, &["error.txt"]);
    }
}

/// After a loop succeeded, removes the `error.txt` an earlier failed run left, so that
/// nothing in `directory` says the loop failed beside its current report. Only an
/// `error.txt` the directory's manifest lists as nomsens left it is removed.
pub fn clear_failed(directory: &Path) {
    if matches!(manifest(directory), Manifest::Ours(_))
        && written_by_nomsens(directory, "error.txt")
        && std::fs::remove_file(directory.join("error.txt")).is_ok()
    {
        record_written(directory, &[]);
    }
}

/// How `error.txt` starts, which is how a later run knows it may replace it.
const FAILED_PREFIX: &str = "this loop failed on the last run:";

/// Writes each file under a temporary name, then renames them all into place; on any
/// failure the temporary files are removed and nothing is renamed.
pub fn write_files(directory: &Path, files: &[(&str, Contents<'_>)]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(directory).map_err(|source| Error::Write {
        path: directory.to_path_buf(),
        source,
    })?;
    write_files_after(directory, Vec::with_capacity(files.len()), files)
}

/// [`write_files`] into an existing `directory`, after the files already `staged` there
/// (renamed into place with them, or discarded with them on failure).
pub fn write_files_after(
    directory: &Path,
    mut staged: Vec<Staged>,
    files: &[(&str, Contents<'_>)],
) -> Result<Vec<PathBuf>> {
    for (name, contents) in files {
        match stage(directory, name, *contents) {
            Ok(file) => staged.push(file),
            Err(error) => {
                discard(&staged);
                return Err(error);
            }
        }
    }
    commit(staged)
}

/// Rows per piece of `y0.csv`; pieces are rendered in parallel, a batch at a time.
const CSV_ROWS_PER_PIECE: usize = 1 << 15;
/// Pieces per batch: enough to keep every core busy, few enough that the reused buffers
/// stay small (a few tens of megabytes) whatever the record length.
const CSV_PIECES_PER_BATCH: usize = 8;

/// Renders batches of rows into pieces in parallel while the batch before is written.
struct Renderer<'a> {
    columns: &'a [(&'a str, &'a [f64])],
    delimiter: u8,
    decimal_comma: bool,
    /// The pieces rendered and not yet written, and how many of them are in use.
    current: (Vec<Vec<u8>>, usize),
    /// The buffers the next batch is rendered into.
    next: Vec<Vec<u8>>,
}

impl Renderer<'_> {
    /// Renders the rows from `first` on (`raw`'s records before them when given, else
    /// `count` rows) while writing the batch rendered before.
    fn push(
        &mut self,
        writer: &mut (impl Write + Send),
        first: usize,
        raw: Option<&[&[u8]]>,
        count: usize,
    ) -> std::io::Result<()> {
        let n_pieces = count.div_ceil(CSV_ROWS_PER_PIECE);
        if self.next.len() < n_pieces {
            // 25 bytes holds the longest shortest-form f64 plus its separator; raw rows
            // are appended to the same buffers, which grow once to fit.
            let capacity = CSV_ROWS_PER_PIECE * self.columns.len() * 25;
            self.next
                .resize_with(n_pieces, || Vec::with_capacity(capacity));
        }
        let (columns, delimiter, decimal_comma) =
            (self.columns, self.delimiter, self.decimal_comma);
        let (buffers, in_use) = &self.current;
        let (written, ()) = rayon::join(
            || -> std::io::Result<()> {
                for out in &buffers[..*in_use] {
                    writer.write_all(out)?;
                }
                Ok(())
            },
            || {
                self.next[..n_pieces]
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(piece, out)| {
                        let rows = piece * CSV_ROWS_PER_PIECE
                            ..((piece + 1) * CSV_ROWS_PER_PIECE).min(count);
                        out.clear();
                        let mut buffer = zmij::Buffer::new();
                        for row in rows {
                            if let Some(raw) = raw {
                                out.extend_from_slice(raw[row]);
                                out.push(delimiter);
                            }
                            for (index, (_, values)) in columns.iter().enumerate() {
                                if index > 0 {
                                    out.push(delimiter);
                                }
                                let text = buffer.format(values[first + row]).as_bytes();
                                if decimal_comma {
                                    out.extend(
                                        text.iter().map(|&b| if b == b'.' { b',' } else { b }),
                                    );
                                } else {
                                    out.extend_from_slice(text);
                                }
                            }
                            out.push(b'\n');
                        }
                    });
            },
        );
        written?;
        std::mem::swap(&mut self.current.0, &mut self.next);
        self.current.1 = n_pieces;
        Ok(())
    }

    /// Writes the last batch rendered.
    fn finish(mut self, writer: &mut impl Write) -> std::io::Result<()> {
        let (buffers, in_use) = &mut self.current;
        for out in &buffers[..*in_use] {
            writer.write_all(out)?;
        }
        *in_use = 0;
        Ok(())
    }
}

/// Writes a CSV: each of `raw`'s records (when given) verbatim, followed by `columns`,
/// every row rendered in the shortest form that reads back to the same f64, in the
/// input's dialect. Rows are rendered in parallel into reused buffers, a batch at a time,
/// and written in order while the next batch is rendered.
///
/// # Errors
/// Writing fails, or the records of a streamed input cannot be read again (or changed).
pub fn write_table(
    writer: &mut (impl Write + Send),
    raw: Option<&RawRecords>,
    columns: &[(&str, &[f64])],
    n_rows: usize,
) -> std::io::Result<()> {
    // Appended columns follow the input's dialect, so that a `;` file with decimal
    // commas stays one.
    let (delimiter, decimal_comma) = raw.map_or((b',', false), |raw| {
        let dialect = raw.dialect();
        (dialect.delimiter, dialect.decimal == b',')
    });
    let header: Vec<String> = columns.iter().map(|(name, _)| csv_field(name)).collect();
    if let Some(raw) = raw {
        assert_eq!(
            raw.n_rows(),
            n_rows,
            "raw records and signals must be equally long"
        );
        writer.write_all(raw.header())?;
        writer.write_all(&[delimiter])?;
    }
    writer.write_all(
        header
            .join(char::from(delimiter).to_string().as_str())
            .as_bytes(),
    )?;
    writer.write_all(b"\n")?;
    let mut renderer = Renderer {
        columns,
        delimiter,
        decimal_comma,
        current: (Vec::new(), 0),
        next: Vec::new(),
    };
    let batch = CSV_ROWS_PER_PIECE * CSV_PIECES_PER_BATCH;
    match raw {
        Some(raw) => {
            let mut first = 0;
            raw.for_each_batch(batch, |rows| {
                if first + rows.len() > n_rows {
                    return Err(std::io::Error::other(
                        "the input has more records than the signals have samples",
                    ));
                }
                renderer.push(writer, first, Some(rows), rows.len())?;
                first += rows.len();
                Ok(())
            })?;
            if first != n_rows {
                return Err(std::io::Error::other(
                    "the input has fewer records than the signals have samples",
                ));
            }
        }
        None => {
            for first in (0..n_rows).step_by(batch) {
                renderer.push(writer, first, None, batch.min(n_rows - first))?;
            }
        }
    }
    renderer.finish(writer)
}

/// A header quoted when it needs to be.
fn csv_field(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}
