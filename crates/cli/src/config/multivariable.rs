//! The multivariable forms of a config: lists of columns, a transfer matrix or a state
//! space model, and the MIMO DMC, offset-free LQ and general linear controller tables.
//! A 1 × 1 loop written in these forms is assessed by the same multivariable path.

use nalgebra::DMatrix;
use nomsens_lti::MAX_DELAY_SAMPLES;
use nomsens_mpc::{
    MAX_MIMO_CHANNELS, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
};
use serde::Deserialize;

use super::check::Checker;
use super::raw::{EstimatorName, Names, RawData, RawDmc, RawModel, RawNominal, Source};
use super::spec::{ColumnNames, Domain, SystemSpec};
use crate::error::Result;
use crate::time::TimeUnit;

/// `num` or `den`: one polynomial (SISO), or a p × m matrix of them.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum Polynomials {
    Siso(Vec<f64>),
    Mimo(Vec<Vec<Vec<f64>>>),
}

/// `dead_time`: one time (SISO), or a p × m matrix.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum DeadTimes {
    Scalar(f64),
    Matrix(Vec<Vec<f64>>),
}

/// A number (SISO), or a list of them (one per CV or MV).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum Values {
    Scalar(f64),
    List(Vec<f64>),
}

/// `[nominal.offset_free_lq]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOffsetFreeLq {
    bd: Option<Vec<Vec<f64>>>,
    cd: Option<Vec<Vec<f64>>>,
    kalman_gain: Option<Vec<Vec<f64>>>,
    output_weight: Option<Vec<Vec<f64>>>,
    input_weight: Option<Vec<Vec<f64>>>,
    u_min: Option<Vec<f64>>,
    u_max: Option<Vec<f64>>,
}

/// `[nominal.controller]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawController {
    a: Option<Vec<Vec<f64>>>,
    b_r: Option<Vec<Vec<f64>>>,
    b_y: Option<Vec<Vec<f64>>>,
    c: Option<Vec<Vec<f64>>>,
    d_r: Option<Vec<Vec<f64>>>,
    d_y: Option<Vec<Vec<f64>>>,
    u_min: Option<Vec<f64>>,
    u_max: Option<Vec<f64>>,
}

/// The controller's model G0 of a multivariable loop, in deviation variables.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoModelSpec {
    /// The system.
    pub system: MimoSystem,
    /// The MVs' operating points (m), subtracted from u (zero when not given).
    pub u_offset: Vec<f64>,
    /// The CVs' operating points (p), subtracted from y and r (zero when not given).
    pub y_offset: Vec<f64>,
}

/// The form of a multivariable model.
#[derive(Debug, Clone, PartialEq)]
pub enum MimoSystem {
    /// Discrete state space x(k+1) = a x + b u, y = c x + d u (d zero when not given).
    StateSpace {
        /// n × n.
        a: DMatrix<f64>,
        /// n × m.
        b: DMatrix<f64>,
        /// p × n.
        c: DMatrix<f64>,
        /// p × m.
        d: DMatrix<f64>,
    },
    /// A p × m transfer matrix: element (i, j) from MV j to CV i.
    Transfer {
        /// Numerators, rows CVs, columns MVs.
        num: Vec<Vec<Vec<f64>>>,
        /// Denominators, the same shape.
        den: Vec<Vec<Vec<f64>>>,
        /// Dead times in the time unit (a whole number of samples for a discrete model).
        dead_time: Vec<Vec<f64>>,
        /// The variable the coefficients are in.
        domain: Domain,
    },
}

/// `[nominal.offset_free_lq]`: the offset-free LQ MPC of `nomsens-mpc` (its model is
/// `[model]`'s state space).
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetFreeLqSpec {
    /// Bd (n × nd).
    pub bd: DMatrix<f64>,
    /// Cd (p × nd).
    pub cd: DMatrix<f64>,
    /// The predictor-form Kalman gain ((n + nd) × p).
    pub kalman_gain: DMatrix<f64>,
    /// Qs (p × p).
    pub output_weight: DMatrix<f64>,
    /// Rs (m × m).
    pub input_weight: DMatrix<f64>,
    /// Lower MV limits in absolute units (−∞ for none).
    pub u_min: Vec<f64>,
    /// Upper MV limits in absolute units (+∞ for none).
    pub u_max: Vec<f64>,
}

/// `[nominal.controller]`: xc(k+1) = a xc + b_r r + b_y y, u(k) = c xc + d_r r + d_y y,
/// in deviation variables (the model's offsets).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpec {
    /// nc × nc.
    pub a: DMatrix<f64>,
    /// nc × p.
    pub b_r: DMatrix<f64>,
    /// nc × p.
    pub b_y: DMatrix<f64>,
    /// m × nc.
    pub c: DMatrix<f64>,
    /// m × p.
    pub d_r: DMatrix<f64>,
    /// m × p.
    pub d_y: DMatrix<f64>,
}

/// The controller of a multivariable loop, and the MV limits for the saturation check.
#[derive(Debug, Clone, PartialEq)]
pub enum MimoNominalSpec {
    /// The offset-free LQ MPC (its limits clip u).
    OffsetFreeLq(OffsetFreeLqSpec),
    /// A given linear controller.
    Controller {
        /// The realisation.
        controller: ControllerSpec,
        /// The MV limits (absolute units), when given.
        limits: Option<(Vec<f64>, Vec<f64>)>,
    },
    /// The unconstrained MIMO DMC.
    Dmc {
        /// The tuning.
        config: MimoDmcConfig,
        /// The MV limits (absolute units), when given.
        limits: Option<(Vec<f64>, Vec<f64>)>,
    },
}

impl MimoNominalSpec {
    /// The MV limits (lower, upper), when known.
    pub fn limits(&self) -> Option<(&[f64], &[f64])> {
        match self {
            Self::OffsetFreeLq(lq) => Some((&lq.u_min, &lq.u_max)),
            Self::Controller { limits, .. } | Self::Dmc { limits, .. } => limits
                .as_ref()
                .map(|(lo, hi)| (lo.as_slice(), hi.as_slice())),
        }
    }

    /// The source's name as the config spells it.
    pub fn source(&self) -> &'static str {
        match self {
            Self::OffsetFreeLq(_) => "offset_free_lq",
            Self::Controller { .. } => "controller",
            Self::Dmc { .. } => "dmc",
        }
    }
}

/// Whether a config uses the multivariable forms anywhere.
pub(super) fn is_multivariable(data: &RawData, model: &RawModel, nominal: &RawNominal) -> bool {
    data.r.is_list()
        || data.u.is_list()
        || data.y.is_list()
        || model.a.is_some()
        || model.b.is_some()
        || model.c.is_some()
        || matches!(model.num, Some(Polynomials::Mimo(_)))
        || matches!(model.den, Some(Polynomials::Mimo(_)))
        || matches!(model.dead_time, Some(DeadTimes::Matrix(_)))
        || matches!(
            nominal.source,
            Some(Source::OffsetFreeLq | Source::Controller)
        )
}

/// The SISO forms have no state space: a, b, c or d there is a mistake to name.
pub(super) fn refuse_state_space_keys(c: &Checker<'_>, model: &RawModel) -> Result<()> {
    if model.d.is_some() {
        return Err(c.invalid(
            "model.d",
            "is for a state-space model, which needs a, b and c too",
        ));
    }
    Ok(())
}

/// The column lists: non-empty, as many set-points as outputs.
pub(super) fn check_names(c: &Checker<'_>, r: &Names, u: &Names, y: &Names) -> Result<()> {
    let count = |names: &Names| match names {
        Names::One(_) => 1,
        Names::Many(list) => list.len(),
    };
    for (key, names) in [("data.r", r), ("data.u", u), ("data.y", y)] {
        if count(names) == 0 {
            return Err(c.invalid(
                key,
                "is an empty list; name one column per CV (r, y) or MV (u)",
            ));
        }
        if count(names) > MAX_MIMO_CHANNELS {
            return Err(c.invalid(
                key,
                format!(
                    "lists {} columns; at most {MAX_MIMO_CHANNELS} CVs and {MAX_MIMO_CHANNELS} MVs are supported",
                    count(names)
                ),
            ));
        }
    }
    if count(r) != count(y) {
        return Err(c.invalid(
            "data.r",
            format!(
                "lists {} set-point columns but data.y lists {} outputs; give one set-point per CV, in the order of data.y",
                count(r),
                count(y)
            ),
        ));
    }
    Ok(())
}

/// The most states a model, a disturbance model or a controller may have: their nominal
/// loop is reduced by dense algebra (`minreal`), O(n³).
const MAX_STATES: usize = nomsens_lti::MAX_DENSE_ORDER;

/// Refuses a dimension above [`MAX_STATES`] before anything is sized by it.
fn bounded_states(c: &Checker<'_>, key: &str, n: usize) -> Result<usize> {
    if n > MAX_STATES {
        return Err(c.invalid(
            key,
            format!("has {n} rows (states); at most {MAX_STATES} are supported"),
        ));
    }
    Ok(n)
}

/// A matrix written as rows, checked to be `expected` (rows, columns) and finite;
/// `meaning` explains the expected shape ("n × m: n states from model.a, m MVs").
fn matrix(
    c: &Checker<'_>,
    key: &str,
    rows: Vec<Vec<f64>>,
    expected: (usize, usize),
    meaning: &str,
) -> Result<DMatrix<f64>> {
    if let Some(first) = rows.first() {
        if let Some((index, row)) = rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != first.len())
        {
            return Err(c.invalid(
                key,
                format!(
                    "has ragged rows: row {} has {} entries, row 1 has {}; every row of a matrix must be equally long",
                    index + 1,
                    row.len(),
                    first.len()
                ),
            ));
        }
    }
    let found = (rows.len(), rows.first().map_or(expected.1, Vec::len));
    // An empty list is a matrix with no rows: any column count fits it.
    let found = if rows.is_empty() {
        (0, expected.1)
    } else {
        found
    };
    if found != expected {
        return Err(c.invalid(
            key,
            format!(
                "must be {} × {} ({meaning}), got {} × {}",
                expected.0, expected.1, found.0, found.1
            ),
        ));
    }
    if let Some((i, j)) = rows
        .iter()
        .enumerate()
        .find_map(|(i, r)| r.iter().position(|v| !v.is_finite()).map(|j| (i, j)))
    {
        return Err(c.invalid(
            key,
            format!("has a non-finite entry at row {}, column {}", i + 1, j + 1),
        ));
    }
    Ok(DMatrix::from_fn(expected.0, expected.1, |i, j| rows[i][j]))
}

/// The number of rows of a required matrix (its first dimension), or an error.
fn rows_of(
    c: &Checker<'_>,
    table: &str,
    key: &str,
    value: &Option<Vec<Vec<f64>>>,
    hint: &str,
) -> Result<usize> {
    match value {
        Some(rows) => Ok(rows.len()),
        None => Err(c.required::<()>(None, table, key, hint).unwrap_err()),
    }
}

/// A vector of `expected` finite values (or ±∞ where `infinite_ok`).
fn vector(
    c: &Checker<'_>,
    key: &str,
    values: Vec<f64>,
    expected: usize,
    meaning: &str,
    infinite_ok: bool,
) -> Result<Vec<f64>> {
    if values.len() != expected {
        return Err(c.invalid(
            key,
            format!(
                "must list {expected} values ({meaning}), got {}",
                values.len()
            ),
        ));
    }
    if let Some(index) = values
        .iter()
        .position(|v| v.is_nan() || (!infinite_ok && v.is_infinite()))
    {
        return Err(c.invalid(
            key,
            format!("has a non-finite value at position {}", index + 1),
        ));
    }
    Ok(values)
}

/// A per-channel list, or one number for every channel.
fn per_channel(
    c: &Checker<'_>,
    key: &str,
    value: Values,
    expected: usize,
    meaning: &str,
) -> Result<Vec<f64>> {
    match value {
        Values::Scalar(v) => Ok(vec![v; expected]),
        Values::List(list) => vector(c, key, list, expected, meaning, false),
    }
}

/// MV limits: both or neither, m each, u_min ≤ u_max.
fn limits(
    c: &Checker<'_>,
    table: &str,
    u_min: Option<Vec<f64>>,
    u_max: Option<Vec<f64>>,
    m: usize,
) -> Result<Option<(Vec<f64>, Vec<f64>)>> {
    let (lo, hi) = match (u_min, u_max) {
        (None, None) => return Ok(None),
        (Some(lo), None) => (lo, vec![f64::INFINITY; m]),
        (None, Some(hi)) => (vec![f64::NEG_INFINITY; m], hi),
        (Some(lo), Some(hi)) => (lo, hi),
    };
    let lo = vector(c, &format!("{table}.u_min"), lo, m, "one per MV", true)?;
    let hi = vector(c, &format!("{table}.u_max"), hi, m, "one per MV", true)?;
    if let Some(j) = (0..m).find(|&j| lo[j] > hi[j]) {
        return Err(c.invalid(
            &format!("{table}.u_min"),
            format!(
                "is above u_max for MV {} ({} > {}); each lower limit must be at most its upper limit",
                j + 1,
                lo[j],
                hi[j]
            ),
        ));
    }
    Ok(Some((lo, hi)))
}

/// Checks the multivariable model and nominal tables against the column lists.
pub(super) fn check(
    c: &Checker<'_>,
    columns: &ColumnNames,
    model: RawModel,
    nominal: RawNominal,
    sample_time: f64,
    unit: TimeUnit,
) -> Result<SystemSpec> {
    let (p, m) = (columns.outputs.len(), columns.inputs.len());
    let model_spec = check_model(c, model, (p, m), sample_time, unit)?;
    let hint = "\"offset_free_lq\", \"controller\" or \"dmc\"";
    let nominal_spec = match c.required(nominal.source, "nominal", "source", hint)? {
        Source::OffsetFreeLq => {
            let lq = c.required(
                nominal.offset_free_lq,
                "nominal",
                "offset_free_lq",
                "a [nominal.offset_free_lq] table",
            )?;
            MimoNominalSpec::OffsetFreeLq(check_lq(c, lq, &model_spec, (p, m))?)
        }
        Source::Controller => {
            let raw = c.required(
                nominal.controller,
                "nominal",
                "controller",
                "a [nominal.controller] table",
            )?;
            check_controller(c, raw, (p, m))?
        }
        Source::Dmc => {
            let raw = c.required(nominal.dmc, "nominal", "dmc", "a [nominal.dmc] table")?;
            if !matches!(model_spec.system, MimoSystem::Transfer { .. }) {
                return Err(c.invalid(
                    "nominal.source",
                    "= \"dmc\" needs the model as a transfer matrix (num, den, dead_time): DMC's step-response model comes from it",
                ));
            }
            check_dmc(c, raw, (p, m))?
        }
        Source::Identify | Source::Given => {
            return Err(c.invalid(
                "nominal.source",
                "= \"identify\" and \"given\" take one r, u and y column (a SISO loop); for a multivariable loop use \"offset_free_lq\", \"controller\" or \"dmc\"",
            ));
        }
    };
    Ok(SystemSpec::Multivariable {
        model: Box::new(model_spec),
        nominal: Box::new(nominal_spec),
    })
}

fn check_model(
    c: &Checker<'_>,
    model: RawModel,
    (p, m): (usize, usize),
    sample_time: f64,
    unit: TimeUnit,
) -> Result<MimoModelSpec> {
    let offsets = |value: Option<Values>, key: &str, count: usize, meaning: &str| match value {
        None => Ok(vec![0.0; count]),
        Some(value) => per_channel(c, key, value, count, meaning),
    };
    let u_offset = offsets(
        model.u_offset,
        "model.u_offset",
        m,
        "one per MV, in the order of data.u",
    )?;
    let y_offset = offsets(
        model.y_offset,
        "model.y_offset",
        p,
        "one per CV, in the order of data.y",
    )?;
    let state_space = model.a.is_some() || model.b.is_some() || model.c.is_some();
    let system = if state_space {
        if model.num.is_some() || model.den.is_some() {
            return Err(c.invalid(
                "model",
                "has both a state space (a, b, c) and a transfer matrix (num, den); give one",
            ));
        }
        if model.domain != Domain::Discrete {
            return Err(c.invalid(
                "model.domain",
                "must be \"discrete\" for a state-space model (a, b, c at the sample time)",
            ));
        }
        let n = rows_of(c, "model", "a", &model.a, "the n × n state matrix, as rows")?;
        let n = bounded_states(c, "model.a", n)?;
        let what = format!("n × m: n = {n} states from model.a, m = {m} MVs from data.u");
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
            Some(rows) => matrix(c, "model.d", rows, (p, m), "p × m: CVs × MVs")?,
        };
        MimoSystem::StateSpace { a, b, c: cc, d }
    } else {
        let matrix_of = |value: Option<Polynomials>, key: &str| -> Result<Vec<Vec<Vec<f64>>>> {
            match c.required(value, "model", key, "a p × m matrix of polynomials")? {
                Polynomials::Mimo(rows) => Ok(rows),
                Polynomials::Siso(coefficients) if p == 1 && m == 1 => {
                    Ok(vec![vec![coefficients]])
                }
                Polynomials::Siso(_) => Err(c.invalid(
                    &format!("model.{key}"),
                    format!("is one polynomial, but the loop is {p} × {m}; give a matrix [[[…], …], …], rows CVs, columns MVs"),
                )),
            }
        };
        let num = matrix_of(model.num, "num")?;
        let den = matrix_of(model.den, "den")?;
        for (key, rows) in [("model.num", &num), ("model.den", &den)] {
            let shape_ok = rows.len() == p && rows.iter().all(|row| row.len() == m);
            if !shape_ok {
                let found: Vec<String> = rows.iter().map(|row| row.len().to_string()).collect();
                return Err(c.invalid(
                    key,
                    format!(
                        "must be {p} × {m} (rows: CVs from data.y, columns: MVs from data.u), got {} rows of [{}] entries",
                        rows.len(),
                        found.join(", ")
                    ),
                ));
            }
        }
        let dead_time = match model.dead_time {
            None => vec![vec![0.0; m]; p],
            Some(DeadTimes::Scalar(v)) if p == 1 && m == 1 => vec![vec![v]],
            Some(DeadTimes::Scalar(_)) => {
                return Err(c.invalid(
                    "model.dead_time",
                    format!("is one number, but num is {p} × {m}; give a {p} × {m} matrix (rows CVs, columns MVs)"),
                ));
            }
            Some(DeadTimes::Matrix(rows)) => {
                let shape_ok = rows.len() == p && rows.iter().all(|row| row.len() == m);
                if !shape_ok {
                    let found: Vec<String> = rows.iter().map(|row| row.len().to_string()).collect();
                    return Err(c.invalid(
                        "model.dead_time",
                        format!(
                            "must be {p} × {m} like model.num, got {} rows of [{}] entries",
                            rows.len(),
                            found.join(", ")
                        ),
                    ));
                }
                rows
            }
        };
        let symbol = unit.symbol();
        for (i, row) in dead_time.iter().enumerate() {
            for (j, &value) in row.iter().enumerate() {
                let key = format!("model.dead_time[{}][{}]", i + 1, j + 1);
                if !(value.is_finite() && value >= 0.0) {
                    return Err(c.invalid(
                        &key,
                        format!("must be a non-negative time in time_unit ({symbol}), got {value}"),
                    ));
                }
                let samples = value / sample_time;
                if samples > MAX_DELAY_SAMPLES as f64 {
                    return Err(c.invalid(&key, format!("= {value} {symbol} is {samples:.3e} samples; at most {MAX_DELAY_SAMPLES} are supported")));
                }
                if model.domain == Domain::Discrete
                    && (samples - samples.round()).abs() > 1e-9 * samples.max(1.0)
                {
                    return Err(c.invalid(&key, format!("= {value} {symbol} is {samples:.4} samples, but a discrete model's dead time is a whole number of samples")));
                }
            }
        }
        MimoSystem::Transfer {
            num,
            den,
            dead_time,
            domain: model.domain,
        }
    };
    Ok(MimoModelSpec {
        system,
        u_offset,
        y_offset,
    })
}

fn check_lq(
    c: &Checker<'_>,
    lq: RawOffsetFreeLq,
    model: &MimoModelSpec,
    (p, m): (usize, usize),
) -> Result<OffsetFreeLqSpec> {
    const T: &str = "nominal.offset_free_lq";
    let MimoSystem::StateSpace { a, .. } = &model.system else {
        return Err(c.invalid(
            "nominal.source",
            "= \"offset_free_lq\" needs the model in state space (model.a, b, c, domain = \"discrete\")",
        ));
    };
    let n = a.nrows();
    let bd_rows = c.required(lq.bd, T, "bd", "the n × nd disturbance input matrix")?;
    let nd = bd_rows.first().map_or(0, Vec::len);
    let nd = bounded_states(c, "nominal.offset_free_lq.bd", nd)?;
    let bd = matrix(
        c,
        "nominal.offset_free_lq.bd",
        bd_rows,
        (n, nd),
        &format!("n × nd: n = {n} states, nd disturbances"),
    )?;
    let cd = matrix(
        c,
        "nominal.offset_free_lq.cd",
        c.required(lq.cd, T, "cd", "the p × nd disturbance output matrix")?,
        (p, nd),
        &format!("p × nd: p = {p} CVs, nd = {nd} disturbances from bd"),
    )?;
    let kalman_gain = matrix(
        c,
        "nominal.offset_free_lq.kalman_gain",
        c.required(
            lq.kalman_gain,
            T,
            "kalman_gain",
            "the (n + nd) × p predictor-form Kalman gain",
        )?,
        (n + nd, p),
        &format!("(n + nd) × p: {n} + {nd} augmented states, p = {p} CVs"),
    )?;
    let output_weight = matrix(
        c,
        "nominal.offset_free_lq.output_weight",
        c.required(lq.output_weight, T, "output_weight", "Qs, p × p")?,
        (p, p),
        "p × p: CVs",
    )?;
    let input_weight = matrix(
        c,
        "nominal.offset_free_lq.input_weight",
        c.required(lq.input_weight, T, "input_weight", "Rs, m × m")?,
        (m, m),
        "m × m: MVs",
    )?;
    let (u_min, u_max) = limits(c, T, lq.u_min, lq.u_max, m)?
        .unwrap_or((vec![f64::NEG_INFINITY; m], vec![f64::INFINITY; m]));
    Ok(OffsetFreeLqSpec {
        bd,
        cd,
        kalman_gain,
        output_weight,
        input_weight,
        u_min,
        u_max,
    })
}

fn check_controller(
    c: &Checker<'_>,
    raw: RawController,
    (p, m): (usize, usize),
) -> Result<MimoNominalSpec> {
    const T: &str = "nominal.controller";
    let nc = rows_of(
        c,
        T,
        "a",
        &raw.a,
        "the controller's nc × nc state matrix ([] for none)",
    )?;
    let nc = bounded_states(c, "nominal.controller.a", nc)?;
    let key = |k: &str| format!("{T}.{k}");
    let states = format!("nc = {nc} controller states from a");
    let a = matrix(
        c,
        &key("a"),
        raw.a.unwrap_or_default(),
        (nc, nc),
        "nc × nc, square",
    )?;
    let b_r = matrix(
        c,
        &key("b_r"),
        c.required(raw.b_r, T, "b_r", "nc × p")?,
        (nc, p),
        &format!("nc × p: {states}, p = {p} set-points"),
    )?;
    let b_y = matrix(
        c,
        &key("b_y"),
        c.required(raw.b_y, T, "b_y", "nc × p")?,
        (nc, p),
        &format!("nc × p: {states}, p = {p} CVs"),
    )?;
    let cc = matrix(
        c,
        &key("c"),
        c.required(raw.c, T, "c", "m × nc")?,
        (m, nc),
        &format!("m × nc: m = {m} MVs, {states}"),
    )?;
    let d_r = matrix(
        c,
        &key("d_r"),
        c.required(raw.d_r, T, "d_r", "m × p")?,
        (m, p),
        &format!("m × p: m = {m} MVs, p = {p} set-points"),
    )?;
    let d_y = matrix(
        c,
        &key("d_y"),
        c.required(raw.d_y, T, "d_y", "m × p")?,
        (m, p),
        &format!("m × p: m = {m} MVs, p = {p} CVs"),
    )?;
    Ok(MimoNominalSpec::Controller {
        controller: ControllerSpec {
            a,
            b_r,
            b_y,
            c: cc,
            d_r,
            d_y,
        },
        limits: limits(c, T, raw.u_min, raw.u_max, m)?,
    })
}

fn check_dmc(c: &Checker<'_>, dmc: RawDmc, (p, m): (usize, usize)) -> Result<MimoNominalSpec> {
    const T: &str = "nominal.dmc";
    if dmc.preview {
        return Err(c.invalid(
            "nominal.dmc.preview",
            "is for a SISO DMC; the multivariable DMC holds the set-points over the horizon",
        ));
    }
    let estimator = match dmc.estimator {
        EstimatorName::Bias => MimoEstimator::Bias,
        EstimatorName::FilteredBias => {
            let gain = super::check_nominal::filtered_bias_gain(
                c,
                &dmc,
                "= \"filtered_bias\" needs exactly one of bias_gain (L in (0, 1], every CV) or disturbance_to_noise_ratio",
            )?;
            MimoEstimator::FilteredBias {
                gains: vec![gain; p],
            }
        }
    };
    let prediction_horizon = c.required(dmc.prediction_horizon, T, "prediction_horizon", "P")?;
    let control_horizon = c.required(dmc.control_horizon, T, "control_horizon", "M")?;
    let weight_convention: WeightConvention = c.required(
        dmc.weight_convention,
        T,
        "weight_convention",
        "\"linear\" (textbook DMC) or \"squared\" (MATLAB MPC Toolbox), which read the same weights differently",
    )?;
    let cv_weights = per_channel(
        c,
        "nominal.dmc.cv_weight",
        c.required(dmc.cv_weight, T, "cv_weight", "one weight per CV")?,
        p,
        "one per CV, in the order of data.y",
    )?;
    let move_suppressions = per_channel(
        c,
        "nominal.dmc.move_suppression",
        c.required(dmc.move_suppression, T, "move_suppression", "one λ per MV")?,
        m,
        "one per MV, in the order of data.u",
    )?;
    Ok(MimoNominalSpec::Dmc {
        config: MimoDmcConfig {
            prediction_horizon,
            control_horizon,
            model_horizon: dmc
                .model_horizon
                .map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
            settling_tolerance: c
                .positive(dmc.settling_tolerance, "nominal.dmc.settling_tolerance")?,
            cv_weights,
            move_suppressions,
            weight_convention,
            estimator,
            preview: false,
            constraints: None,
        },
        limits: limits(c, T, dmc.u_min, dmc.u_max, m)?,
    })
}
