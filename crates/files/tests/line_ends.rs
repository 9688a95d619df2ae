//! Where a record ends: at a line feed only, with quotes in the file or without, so that
//! a lone CR inside a line (mixed line ends, a stray byte) stays in its cell on both
//! routes, CR LF line ends read as LF, and a blank CR LF line is no record. A file with quotes and more lone CRs than line
//! feeds once overran the columns, sized by the line feeds (fuzz `csv_columns`).

use std::path::PathBuf;

use nomsens_files::data::{ColumnRequest, CsvOptions, read_columns_with};

fn write(name: &str, text: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nomsens-line-ends-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn requests() -> Vec<ColumnRequest> {
    vec![
        ColumnRequest::required("r", "the set-point r", "[data] r"),
        ColumnRequest::required("u", "the controller output u", "[data] u"),
        ColumnRequest::required("y", "the measured output y", "[data] y"),
    ]
}

/// The columns read, or the error's text with the file name cut off.
fn read(name: &str, text: &[u8]) -> Result<Vec<Vec<f64>>, String> {
    let path = write(name, text);
    read_columns_with(&path, &requests(), None, false, &CsvOptions::default())
        .map(|c| c.columns.into_iter().map(|c| c.unwrap().1).collect())
        .map_err(|e| e.to_string().replace(&path.display().to_string(), "FILE"))
}

#[test]
fn quoted_and_plain_files_end_records_at_the_same_place() {
    let cases: [(&str, &[u8]); 5] = [
        ("crlf", b"r,u,y\r\n1,2,3\r\n4,5,6\r\n"),
        ("crlf-blank-line", b"r,u,y\r\n1,2,3\r\n\r\n4,5,6\r\n"),
        ("lone-cr-in-a-cell", b"r,u,y\n1,2,3\r4\n5,6,7\n"),
        ("lone-crs-more-than-lines", b"r,u,y\n1,2,3\r\r\r\r\r\n"),
        ("lone-cr-between-cells", b"r,u,y\n1,2\r,3\n"),
    ];
    for (name, plain) in cases {
        // The same file with its set-point cells quoted (the csv crate's route).
        let text = String::from_utf8(plain.to_vec()).unwrap();
        let mut quoted = String::new();
        for (i, line) in text.split('\n').enumerate() {
            if i > 0 {
                quoted.push('\n');
            }
            match line.split_once(',') {
                Some((first, rest)) if i > 0 => quoted.push_str(&format!("\"{first}\",{rest}")),
                _ => quoted.push_str(line),
            }
        }
        let a = read(&format!("{name}-plain.csv"), plain);
        let b = read(&format!("{name}-quoted.csv"), quoted.as_bytes());
        assert_eq!(a, b, "{name}");
    }
    assert_eq!(
        read("crlf-values.csv", b"r,u,y\r\n1,2,3\r\n4,5,6\r\n"),
        Ok(vec![vec![1.0, 4.0], vec![2.0, 5.0], vec![3.0, 6.0]])
    );
    // The stray CRs are blanks at the end of the cell: one record.
    assert_eq!(
        read("crs-values.csv", b"r,u,y\n\"1\",2,3\r\r\r\r\r\n"),
        Ok(vec![vec![1.0], vec![2.0], vec![3.0]])
    );
}
