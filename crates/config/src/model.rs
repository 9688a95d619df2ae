//! The `[model]` table: G0 as a transfer matrix (continuous or discrete; one polynomial
//! each for a 1 × 1 loop) or a discrete state space, and the operating point.

use nalgebra::DMatrix;
use nomsens_lti::MAX_DELAY_SAMPLES;
use nomsens_pipeline::{Domain, ModelSpec, TimeUnit, TransferElement};

use crate::check::{Checker, bounded_states, matrix, per_channel, rows_of};
use crate::error::{Result, listed};
use crate::raw::{DeadTimes, DomainName, Polynomials, RawModel};
use crate::spec::{ModelSource, StepResponseFile};

/// The `[model]` table checked: G0 and the operating point, when given.
pub(crate) struct ModelTable {
    pub(crate) spec: ModelSource,
    pub(crate) u_offset: Option<Vec<f64>>,
    pub(crate) y_offset: Option<Vec<f64>>,
    pub(crate) d_offset: Option<Vec<f64>>,
}

/// G0 and its operating point (u_offset, y_offset, d_offset), checked against the loop's
/// shape (p CVs, m MVs, q DVs): G0 is p × (m + q), the MVs' columns first.
pub(crate) fn check_model(
    c: &Checker<'_>,
    mut model: RawModel,
    (cvs, n_mvs, q): (&[String], usize, usize),
    sample_time: f64,
    unit: TimeUnit,
) -> Result<ModelTable> {
    let p = cvs.len();
    let m = n_mvs + q;
    // What G0's columns are, for the messages.
    let (columns, column_sources) = if q == 0 {
        ("MVs", "MVs from data.u".to_string())
    } else {
        (
            "MVs then DVs",
            format!("{n_mvs} MVs from data.u, then {q} DVs from data.d"),
        )
    };
    let d_offset = model
        .d_offset
        .map(|v| {
            per_channel(
                c,
                "model.d_offset",
                v,
                q,
                "one per DV, in the order of data.d",
            )
        })
        .transpose()?;
    if q == 0 && d_offset.is_some() {
        return Err(c.invalid(
            "model.d_offset",
            "is given, but data.d names no measured disturbance; list the DV columns in data.d or leave d_offset out",
        ));
    }
    let u_offset = model
        .u_offset
        .map(|v| {
            per_channel(
                c,
                "model.u_offset",
                v,
                n_mvs,
                "one per MV, in the order of data.u",
            )
        })
        .transpose()?;
    let y_offset = model
        .y_offset
        .map(|v| {
            per_channel(
                c,
                "model.y_offset",
                v,
                p,
                "one per CV, in the order of data.y",
            )
        })
        .transpose()?;
    let domain = match model.domain.unwrap_or_default() {
        DomainName::Continuous => Domain::Continuous,
        DomainName::Discrete => Domain::Discrete,
    };
    let state_space = model.a.is_some() || model.b.is_some() || model.c.is_some();
    let transfer = model.num.is_some() || model.den.is_some() || model.dead_time.is_some();
    let integrating = integrating_cvs(c, model.integrating.take(), cvs)?;
    if integrating.is_some() && model.step_response.is_none() {
        return Err(c.invalid(
            "model.integrating",
            "marks the CVs of a step-response table that integrate; a transfer function's integrators are found from its poles (den ending in 0: 1/(s·(τ s + 1))), so leave integrating out",
        ));
    }
    if let Some(file) = &model.step_response {
        if state_space || transfer || model.d.is_some() {
            return Err(c.invalid(
                "model",
                "has both a step-response table (step_response) and a transfer matrix or state space (num, den, dead_time, a, b, c, d); give one",
            ));
        }
        if model.domain == Some(DomainName::Continuous) {
            return Err(c.invalid(
                "model.domain",
                "is \"continuous\", but a step-response table holds the response at the sample time; leave domain out",
            ));
        }
        return Ok(ModelTable {
            spec: ModelSource::StepResponse(StepResponseFile {
                path: c.resolve(file),
                integrating: integrating.unwrap_or_else(|| vec![false; p]),
            }),
            u_offset,
            y_offset,
            d_offset,
        });
    }
    let spec = if state_space {
        if model.num.is_some() || model.den.is_some() || model.dead_time.is_some() {
            return Err(c.invalid(
                "model",
                "has both a state space (a, b, c) and a transfer matrix (num, den, dead_time); give one",
            ));
        }
        if domain != Domain::Discrete {
            return Err(c.invalid(
                "model.domain",
                "must be \"discrete\" for a state-space model (a, b, c at the sample time)",
            ));
        }
        let n = rows_of(c, "model", "a", &model.a, "the n × n state matrix, as rows")?;
        let n = bounded_states(c, "model.a", n)?;
        let what = format!("n × m: n = {n} states from model.a, m = {m}: {column_sources}");
        let a = matrix(
            c,
            "model.a",
            model.a.unwrap_or_default(),
            (n, n),
            "n × n, square",
        )?;
        let b = matrix(
            c,
            "model.b",
            c.required(model.b, "model", "b", "the n × m input matrix")?,
            (n, m),
            &what,
        )?;
        let cc = matrix(
            c,
            "model.c",
            c.required(model.c, "model", "c", "the p × n output matrix")?,
            (p, n),
            &format!("p × n: p = {p} CVs from data.y, n = {n} states"),
        )?;
        let d = match model.d {
            None => DMatrix::zeros(p, m),
            Some(rows) => matrix(
                c,
                "model.d",
                rows,
                (p, m),
                &format!("p × m: CVs × {columns}"),
            )?,
        };
        ModelSource::Given(ModelSpec::StateSpace { a, b, c: cc, d })
    } else {
        if model.d.is_some() {
            return Err(c.invalid(
                "model.d",
                "is for a state-space model, which needs a, b and c too",
            ));
        }
        let matrix_of = |value: Option<Polynomials>,
                         key: &str,
                         hint: &str|
         -> Result<Vec<Vec<Vec<f64>>>> {
            match c.required(value, "model", key, hint)? {
                Polynomials::Matrix(rows) => Ok(rows),
                Polynomials::One(coefficients) if (p, m) == (1, 1) => Ok(vec![vec![coefficients]]),
                Polynomials::One(_) => Err(c.invalid(
                    &format!("model.{key}"),
                    format!("is one polynomial, but the loop is {p} × {m}; give a matrix [[[…], …], …], rows CVs, columns {columns}"),
                )),
            }
        };
        let num = matrix_of(model.num, "num", "the numerator coefficients")?;
        let den = matrix_of(model.den, "den", "the denominator coefficients")?;
        for (key, rows) in [("model.num", &num), ("model.den", &den)] {
            if !(rows.len() == p && rows.iter().all(|row| row.len() == m)) {
                return Err(c.invalid(
                    key,
                    format!(
                        "must be {p} × {m} (rows: CVs from data.y, columns: {column_sources}), got {} rows of [{}] entries",
                        rows.len(),
                        listed(rows.iter().map(|row| row.len().to_string()))
                    ),
                ));
            }
        }
        let dead_time = match model.dead_time {
            None => vec![vec![0.0; m]; p],
            Some(DeadTimes::Scalar(v)) if (p, m) == (1, 1) => vec![vec![v]],
            Some(DeadTimes::Scalar(_)) => {
                return Err(c.invalid(
                    "model.dead_time",
                    format!("is one number, but num is {p} × {m}; give a {p} × {m} matrix (rows CVs, columns {columns})"),
                ));
            }
            Some(DeadTimes::Matrix(rows)) => {
                if !(rows.len() == p && rows.iter().all(|row| row.len() == m)) {
                    return Err(c.invalid(
                        "model.dead_time",
                        format!(
                            "must be {p} × {m} like model.num, got {} rows of [{}] entries",
                            rows.len(),
                            listed(rows.iter().map(|row| row.len().to_string()))
                        ),
                    ));
                }
                rows
            }
        };
        for (i, row) in dead_time.iter().enumerate() {
            for (j, &value) in row.iter().enumerate() {
                let key = if (p, m) == (1, 1) {
                    "model.dead_time".to_string()
                } else {
                    format!("model.dead_time[{}][{}]", i + 1, j + 1)
                };
                check_dead_time(c, &key, value, domain, sample_time, unit)?;
            }
        }
        let elements = num
            .into_iter()
            .zip(den)
            .zip(dead_time)
            .map(|((num_row, den_row), dead_row)| {
                num_row
                    .into_iter()
                    .zip(den_row)
                    .zip(dead_row)
                    .map(|((num, den), dead_time)| TransferElement {
                        num,
                        den,
                        dead_time,
                    })
                    .collect()
            })
            .collect();
        ModelSource::Given(ModelSpec::Transfer { elements, domain })
    };
    Ok(ModelTable {
        spec,
        u_offset,
        y_offset,
        d_offset,
    })
}

/// A dead time: finite, non-negative, within the delay limit, and for a discrete model a
/// whole number of samples (refused with the nearest whole numbers).
fn check_dead_time(
    c: &Checker<'_>,
    key: &str,
    dead_time: f64,
    domain: Domain,
    sample_time: f64,
    unit: TimeUnit,
) -> Result<()> {
    let unit = unit.symbol();
    if !(dead_time.is_finite() && dead_time >= 0.0) {
        return Err(c.invalid(
            key,
            format!(
                "must be a non-negative time in time_unit ({unit}), got {}",
                crate::number(dead_time)
            ),
        ));
    }
    let samples = dead_time / sample_time;
    // Checked here, before anything is sized by it: the delay becomes a shift register.
    if samples > MAX_DELAY_SAMPLES as f64 {
        return Err(c.invalid(
            key,
            format!(
                "= {dead_time} {unit} is {samples:.3e} samples of {sample_time} {unit}; at most {MAX_DELAY_SAMPLES} samples are supported"
            ),
        ));
    }
    if domain == Domain::Discrete && (samples - samples.round()).abs() > 1e-9 * samples.max(1.0) {
        let (below, above) = (samples.floor(), samples.ceil());
        return Err(c.invalid(
            key,
            format!(
                "= {dead_time} {unit} is {samples:.4} samples of {sample_time} {unit}, but a discrete model's dead time is a whole number of samples, given in {unit}: write dead_time = {} ({below} samples) or {} ({above} samples)",
                below * sample_time,
                above * sample_time
            ),
        ));
    }
    Ok(())
}

/// `[model] integrating`: CV headers of data.y (one or a list), each once; per CV whether
/// it is listed.
fn integrating_cvs(
    c: &Checker<'_>,
    names: Option<crate::raw::Names>,
    cvs: &[String],
) -> Result<Option<Vec<bool>>> {
    let Some(names) = names else {
        return Ok(None);
    };
    let mut out = vec![false; cvs.len()];
    for name in names.into_vec() {
        let Some(index) = cvs.iter().position(|cv| *cv == name) else {
            let hint = crate::suggest::closest(&name, cvs.iter().map(String::as_str))
                .map_or_else(String::new, |n| {
                    format!(" (did you mean \"{}\"?)", crate::error::quoted(n))
                });
            return Err(c.invalid(
                "model.integrating",
                format!(
                    "lists \"{}\", which is not a CV: it takes headers of data.y{hint}",
                    crate::error::quoted(&name)
                ),
            ));
        };
        if out[index] {
            return Err(c.invalid(
                "model.integrating",
                format!("lists \"{}\" twice", crate::error::quoted(&name)),
            ));
        }
        out[index] = true;
    }
    Ok(Some(out))
}
