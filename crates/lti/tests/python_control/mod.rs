//! Readers shared by the python-control ports: the cases written by
//! `data/gen_python_control_cases.py`, in python-control's conventions (matrices as rows,
//! polynomials in descending powers of s or z, complex numbers as [re, im]).
#![allow(dead_code)]

use nomsens_lti::{Complex, ContinuousSs, DMatrix, Discrete, DiscreteSs, DiscreteTf, StateSpace};
use serde_json::Value;

/// One file's cases, after checking that the generator and its versions are named.
pub fn cases(text: &str) -> Vec<Value> {
    let file: Value = serde_json::from_str(text).expect("the case file parses");
    assert_eq!(file["python_control"], "0.10.2", "python-control's version");
    file["cases"].as_array().expect("cases").clone()
}

/// "name (source)", for failure messages.
pub fn what(case: &Value) -> String {
    format!(
        "{} ({})",
        case["name"].as_str().expect("name"),
        case["source"].as_str().expect("source")
    )
}

pub fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array of numbers")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// A matrix from rows, `rows × cols` when the list is empty.
pub fn matrix(v: &Value, rows: usize, cols: usize) -> DMatrix<f64> {
    let list = v.as_array().expect("rows");
    if list.is_empty() {
        return DMatrix::zeros(rows, cols);
    }
    let data: Vec<Vec<f64>> = list.iter().map(f64s).collect();
    DMatrix::from_fn(data.len(), data[0].len(), |i, j| data[i][j])
}

pub fn complex(v: &Value) -> Complex<f64> {
    let pair = f64s(v);
    Complex::new(pair[0], pair[1])
}

pub fn complexes(v: &Value) -> Vec<Complex<f64>> {
    v.as_array()
        .expect("complex list")
        .iter()
        .map(complex)
        .collect()
}

/// A complex matrix from rows of [re, im].
pub fn complex_matrix(v: &Value) -> DMatrix<Complex<f64>> {
    let rows: Vec<Vec<Complex<f64>>> = v.as_array().expect("rows").iter().map(complexes).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn parts(v: &Value) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (m, p) = (
        v["n_inputs"].as_u64().expect("n_inputs") as usize,
        v["n_outputs"].as_u64().expect("n_outputs") as usize,
    );
    let n = v["a"].as_array().expect("a").len();
    (
        matrix(&v["a"], n, n),
        matrix(&v["b"], n, m),
        matrix(&v["c"], p, n),
        matrix(&v["d"], p, m),
    )
}

pub fn continuous_ss(v: &Value) -> ContinuousSs {
    let (a, b, c, d) = parts(v);
    StateSpace::new(a, b, c, d, nomsens_lti::Continuous).expect("a valid system")
}

pub fn discrete_ss(v: &Value, ts: f64) -> DiscreteSs {
    let (a, b, c, d) = parts(v);
    StateSpace::new(a, b, c, d, Discrete::new(ts).unwrap()).expect("a valid system")
}

/// python-control's num(z)/den(z), descending powers of z, as nomsens' ascending powers of
/// z⁻¹: both divided by z^deg(den), so the numerator gains deg(den) − deg(num) leading
/// zeros (a proper transfer function).
pub fn z_to_ascending(num: &[f64], den: &[f64]) -> (Vec<f64>, Vec<f64>) {
    assert!(
        num.len() <= den.len(),
        "a proper discrete transfer function"
    );
    let mut ascending = vec![0.0; den.len() - num.len()];
    ascending.extend_from_slice(num);
    (ascending, den.to_vec())
}

pub fn discrete_tf(tf: &Value, ts: f64) -> DiscreteTf {
    let (num, den) = z_to_ascending(&f64s(&tf["num"]), &f64s(&tf["den"]));
    DiscreteTf::new(num, den, ts).expect("a valid transfer function")
}

/// nomsens' numerator (delay folded in) and denominator, normalised to den[0] = 1 and
/// padded with zeros to `len`.
pub fn ascending_coefficients(g: &DiscreteTf, len: usize) -> (Vec<f64>, Vec<f64>) {
    let mut num = g.delayed_num().expect("a bounded delay");
    let mut den = g.den().to_vec();
    let lead = den[0];
    num.iter_mut().for_each(|c| *c /= lead);
    den.iter_mut().for_each(|c| *c /= lead);
    let len = len.max(num.len()).max(den.len());
    num.resize(len, 0.0);
    den.resize(len, 0.0);
    (num, den)
}

/// max |a − b| over max |b| (the absolute error when b is zero).
pub fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "lengths");
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    if scale == 0.0 { err } else { err / scale }
}

/// max |a − b| over max |b| for complex matrices.
pub fn relative_complex_error(a: &DMatrix<Complex<f64>>, b: &DMatrix<Complex<f64>>) -> f64 {
    assert_eq!(a.shape(), b.shape(), "shapes");
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.norm()));
    let err = a
        .iter()
        .zip(b.iter())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).norm()));
    if scale == 0.0 { err } else { err / scale }
}

/// Sorted by real part, then imaginary part, for comparing root sets.
pub fn sorted(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
    v.sort_by(|a, b| {
        (a.re, a.im)
            .partial_cmp(&(b.re, b.im))
            .expect("finite roots")
    });
    v
}

/// The SISO subsystem from input `j` to output `i`.
pub fn siso<T: nomsens_lti::TimeDomain>(sys: &StateSpace<T>, i: usize, j: usize) -> StateSpace<T> {
    StateSpace::new(
        sys.a().clone(),
        sys.b().columns(j, 1).into_owned(),
        sys.c().rows(i, 1).into_owned(),
        sys.d().view((i, j), (1, 1)).into_owned(),
        sys.domain(),
    )
    .expect("a subsystem of a valid system")
}
