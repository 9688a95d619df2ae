//! The Riccati solver on scipy's own test cases and on DAREX examples
//! (`data/gen_dare_scipy_cases.py` → `data/dare_scipy_cases.json`): the real cases of
//! scipy/linalg/tests/test_solvers.py `TestSolveDiscreteAre::test_solve_discrete_are`
//! (cases 3–18; 0–2 are complex, which nomsens's real solver does not take), checked with
//! scipy's measure (the largest entry of the residual A'XA − X + Q − (A'XB + S)(R +
//! B'XB)⁻¹(B'XA + S')) against scipy's tolerance for the case, and SLICOT BB02AD examples
//! with a cross term or an ill-conditioned R. Where an exact (or 60-digit) solution exists,
//! nomsens's relative error (Frobenius) must be within ten times scipy's, or 1e-13. Every
//! case is held to these bounds, the badly scaled pencils of cases 15–17 (entries 1e6
//! apart, or B = 1e-8) too: the Newton steps on the residual that follow the pencil
//! recover the digits its QZ loses there.

use nalgebra::DMatrix;
use nomsens_mpc::solve_discrete_are_with_cross_term;
use serde::Deserialize;

#[derive(Deserialize)]
struct Case {
    name: String,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    s: Vec<Vec<f64>>,
    atol: f64,
    scipy_residual: f64,
    exact: Option<Vec<Vec<f64>>>,
    scipy_error: Option<f64>,
}

#[derive(Deserialize)]
struct Cases {
    cases: Vec<Case>,
}

fn mat(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let (n, m) = (rows.len(), rows.first().map_or(0, Vec::len));
    DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

/// scipy's measure of a solution: the largest entry of the residual.
fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> f64 {
    let gain = (r + b.transpose() * x * b)
        .lu()
        .solve(&(b.transpose() * x * a + s.transpose()))
        .unwrap();
    let res = a.transpose() * x * a - x + q - (a.transpose() * x * b + s) * gain;
    res.amax()
}

/// The residual may reach this many ε of the equation's largest terms.
const ROUNDING_FACTOR: f64 = 8.0;

/// A relative error within ten times scipy's, or this, passes.
const ERROR_FLOOR: f64 = 1e-13;

#[test]
fn scipy_and_darex_cases_are_solved_to_scipy_accuracy() {
    let data: Cases = serde_json::from_str(include_str!("data/dare_scipy_cases.json")).unwrap();
    assert_eq!(data.cases.len(), 19);
    let mut failures = Vec::new();
    for case in &data.cases {
        let (a, b, q, r, s) = (
            mat(&case.a),
            mat(&case.b),
            mat(&case.q),
            mat(&case.r),
            mat(&case.s),
        );
        let x = match solve_discrete_are_with_cross_term(&a, &b, &q, &r, &s) {
            Ok(x) => x,
            Err(e) => {
                failures.push(format!("{}: {e}", case.name));
                continue;
            }
        };
        let res = residual(&a, &b, &q, &r, &s, &x);
        // scipy's tolerance, but never below rounding of the equation's terms: scipy's
        // own X is exact in case 6 (X = I) and its tolerance 1.5e-18 is below ε·‖X‖.
        let terms = (a.transpose() * &x * &a).amax() + q.amax() + x.amax();
        let tolerance = case.atol.max(ROUNDING_FACTOR * f64::EPSILON * terms);
        let mut line = format!(
            "{}: residual {res:.1e} (scipy {:.1e}, tolerance {tolerance:.1e})",
            case.name, case.scipy_residual
        );
        if res > tolerance {
            failures.push(line.clone());
        }
        if let (Some(exact), Some(scipy_error)) = (&case.exact, case.scipy_error) {
            let exact = mat(exact);
            let err = (&x - &exact).norm() / exact.norm();
            line += &format!(", error {err:.1e} (scipy {scipy_error:.1e})");
            let bound = (10.0 * scipy_error).max(ERROR_FLOOR);
            if err > bound {
                failures.push(line.clone());
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
