//! The files of a nomsens assessment: the one crate besides the front ends that touches
//! the file system. It reads a config ([`load::read_config`]), the historian CSV a loop's
//! record comes from ([`data`]: named columns, every cell checked with its line and
//! column, the dialect detected, ISO 8601 time stamps; [`select`]: the rows in the window
//! and in automatic mode, as segments), the nominal simulation and the base case; runs
//! `nomsens-pipeline` on them ([`assess`]); and writes the reports ([`write`](mod@write): staged
//! under temporary names and renamed into place all or nothing, never over an input).
//! [`batch`] runs many loops in parallel, [`init`] guesses a template config from a CSV.
//!
//! # Example
//! ```
//! let dir = std::env::temp_dir().join(format!("nomsens-files-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let csv = dir.join("loop.csv");
//! std::fs::write(&csv, "t;FIC.SP;FIC.OP;FIC.PV\n0;1,5;2;1,25\n1;1,5;2;1,5\n").unwrap();
//! // The dialect (semicolons, decimal commas) is detected; the columns are named.
//! let guess = nomsens_files::init::guess(&csv, "loop.csv")?;
//! assert_eq!((guess.delimiter, guess.decimal), (b';', b','));
//! assert_eq!(guess.set_points, ["FIC.SP"]);
//! assert!(guess.template().contains("r = \"FIC.SP\""));
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), nomsens_files::Error>(())
//! ```
#![deny(missing_docs)]
// Errors carry the file, place and candidates a message needs; one is built per run at
// most, never on a hot path, so their size does not matter.
#![allow(clippy::result_large_err)]

pub mod assess;
pub mod batch;
pub mod data;
mod error;
pub mod init;
pub mod load;
pub mod select;
pub mod steps;
pub mod write;

pub use error::{Error, Result, bounded, quoted};
