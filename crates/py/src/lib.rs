//! The Python bindings of nomsens: the native module `nomsens._nomsens`, which the pure
//! Python package `nomsens` (`crates/py/python/nomsens`) wraps.
//!
//! The library crates know nothing of Python; this crate converts at the boundary and
//! nothing more, so a Python result is the Rust result:
//! - [`systems`]: the controller's model G0 ([`systems::DiscreteModel`], from
//!   `nomsens_pipeline::discretize`, the code of `nomsens discretize`), state-space
//!   systems and S0 ([`systems::Sensitivity`], a `nomsens_pipeline::Nominal`: S0 with the
//!   controller it comes from).
//! - [`controllers`]: the DMC (1 × 1 and multivariable), the offset-free LQ MPC and the
//!   general linear controller, each built through `nomsens_pipeline::Controller`, with
//!   its nominal loop (S0, T_r, spectral radius).
//! - [`assessment`]: the nominal output through `nomsens_assess::NominalOutputFilter`, the
//!   assessment of arrays through `nomsens_pipeline::assess` (a SISO loop as the 1 × 1
//!   case), and [`assessment::assess_config`], which runs a config through
//!   `nomsens-files`, the code of `nomsens assess`.
//! - [`multivariable`]: the same for p × m loops (2-D signals, one row per channel).
//!
//! Signals come in as read-only numpy views (`PyReadonlyArray1<f64>`, no copy; the Python
//! layer converts other dtypes, non-contiguous arrays and pandas columns first) and the
//! GIL is released while the numerics run. Errors become Python exceptions carrying the
//! message the CLI prints after `nomsens: error: `: `ValueError` for bad input, `OSError`
//! for files that cannot be read or written.
//!
//! The crate is built by maturin (`crates/py/pyproject.toml`) as one abi3 wheel and tested
//! from Python (`crates/py/tests`); it has no Rust tests of its own.
#![deny(missing_docs)]
// Errors of `nomsens-files` carry the file, place and candidates a message needs; one is
// built per call at most.
#![allow(clippy::result_large_err)]

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

pub mod assessment;
pub mod controllers;
pub mod multivariable;
pub mod systems;

/// A library error as the Python exception with the CLI's message: one line, as
/// `nomsens assess` prints it.
pub(crate) fn value_error(error: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(one_line(&error))
}

/// A file error as a Python exception: `OSError` when a file cannot be read or written,
/// `ValueError` for everything the input got wrong.
pub(crate) fn files_error(error: nomsens_files::Error) -> PyErr {
    match error {
        nomsens_files::Error::Read { .. } | nomsens_files::Error::Write { .. } => {
            PyOSError::new_err(one_line(&error))
        }
        other => PyValueError::new_err(one_line(&other)),
    }
}

/// The message on one line, as `nomsens`'s `main` prints it.
fn one_line(error: &impl std::fmt::Display) -> String {
    error.to_string().replace(['\n', '\r'], " ")
}

/// The native module.
#[pymodule]
fn _nomsens(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(systems::discretize, m)?)?;
    m.add_function(wrap_pyfunction!(systems::discretize_matrix, m)?)?;
    m.add_class::<systems::DiscreteModel>()?;
    m.add_class::<systems::DiscreteModelMatrix>()?;
    m.add_class::<systems::StateSpace>()?;
    m.add_class::<systems::Sensitivity>()?;
    m.add_class::<controllers::Dmc>()?;
    m.add_class::<controllers::MultivariableDmc>()?;
    m.add_class::<controllers::OffsetFreeLq>()?;
    m.add_class::<controllers::LinearController>()?;
    m.add_class::<controllers::NominalLoop>()?;
    m.add_function(wrap_pyfunction!(assessment::nominal_output, m)?)?;
    m.add_function(wrap_pyfunction!(
        assessment::nominal_output_with_model_output,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(assessment::assess, m)?)?;
    m.add_function(wrap_pyfunction!(multivariable::nominal_output_channels, m)?)?;
    m.add_function(wrap_pyfunction!(
        multivariable::nominal_output_channels_with_model_output,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(multivariable::assess_channels, m)?)?;
    m.add_function(wrap_pyfunction!(assessment::assess_config, m)?)?;
    m.add_function(wrap_pyfunction!(assessment::read_manifest, m)?)?;
    m.add_class::<assessment::Assessment>()?;
    m.add_class::<assessment::MultivariableAssessment>()?;
    Ok(())
}
