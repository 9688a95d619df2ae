//! The discrete algebraic Riccati equation by the extended symplectic pencil.
//!
//! X = Aᵀ·X·A − (Aᵀ·X·B + S)·(R + Bᵀ·X·B)⁻¹·(Bᵀ·X·A + Sᵀ) + Q, the stabilising solution
//! (A − B·K stable for K = (R + Bᵀ·X·B)⁻¹·(Bᵀ·X·A + Sᵀ)), the equation of scipy's
//! `solve_discrete_are(a, b, q, r, s=s)` and of MATLAB's `dare`. The method is theirs in
//! principle (Arnold and Laub 1984; Van Dooren 1981): the (2n + m)-square pencil
//!
//! ```text
//!     [ A   0   B ]       [ I   0   0 ]
//! H = [ −Q  I  −S ],  J = [ 0   Aᵀ  0 ]
//!     [ Sᵀ  0   R ]       [ 0  −Bᵀ  0 ]
//! ```
//!
//! is scaled by the symplectic balancing diag(D, D⁻¹, ·) (Benner's: the balancing of
//! |H| + |J| fitted to that structure in powers of two), compressed to 2n × 2n by the
//! orthogonal complement of its last m columns (so R need not be invertible), and reduced
//! to the ordered generalised Schur form with the n eigenvalues inside the unit circle
//! first (faer's QZ, ordered in [`crate::qz`]). The first n right Schur vectors [U₁; U₂]
//! span the stable deflating subspace and X = U₂·U₁⁻¹. Nothing is inverted but U₁, so
//! an ill-conditioned or singular R and an indefinite Q cost no accuracy of their own.
//! Up to three Newton steps on the equation's residual follow (Hewer's iteration in defect
//! form, each a Stein equation solved by doubling), each kept only when it shrinks the
//! residual: scipy stops at the subspace, whose digits a badly scaled pencil loses.
//!
//! When the pencil's solution fails its checks and R is positive definite, the structured
//! doubling algorithm ([`crate::dare_doubling`]) is tried before giving up. The result is
//! always checked: n eigenvalues inside the unit circle, U₁ invertible
//! (reciprocal condition above ε), U₁ᴴ·U₂ Hermitian (scipy's test of eigenvalues too close
//! to the unit circle), X finite, the residual of the equation small relative to its
//! terms, and A − B·K stable; anything else is [`Error::NoStabilisingSolution`].

use faer::c64;
use nalgebra::DMatrix;

use crate::checks::check_matrix;
use crate::dare_doubling::symmetrise;
use crate::{Error, Result};

/// The relative residual above which a solution is refused (Frobenius norm of the
/// residual over ‖AᵀXA‖ + ‖Q‖ + ‖X‖ + ‖S‖).
const RESIDUAL_LIMIT: f64 = 1e-8;

/// The stabilising solution X of the discrete algebraic Riccati equation without a cross
/// term (S = 0), the same equation as scipy's `solve_discrete_are(a, b, q, r)`: A (n × n),
/// B (n × m), Q (n × n) and R (m × m), both symmetric (module documentation).
///
/// # Errors
/// As [`solve_discrete_are_with_cross_term`].
pub fn solve_discrete_are(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let s = DMatrix::zeros(a.nrows(), b.ncols());
    solve_discrete_are_with_cross_term(a, b, q, r, &s)
}

/// The stabilising solution X of the discrete algebraic Riccati equation with the cross
/// term S (n × m) of the cost Σ xᵀQx + 2xᵀSu + uᵀRu (module documentation), scipy's
/// `solve_discrete_are(a, b, q, r, s=s)`. Q and R must be symmetric but need not be
/// definite: R may be singular and Q indefinite, as long as the stabilising solution
/// exists (the pencil has no eigenvalue on the unit circle and R + Bᵀ·X·B is invertible).
///
/// # Errors
/// [`Error::ShapeMismatch`], [`Error::NonFiniteEntry`], [`Error::NotSymmetric`] naming
/// `"q"` or `"r"`, and [`Error::NoStabilisingSolution`] with the reason.
pub fn solve_discrete_are_with_cross_term(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    check_matrix("a", a, (n, n))?;
    let m = b.ncols();
    check_matrix("b", b, (n, m))?;
    check_matrix("q", q, (n, n))?;
    check_matrix("r", r, (m, m))?;
    check_matrix("s", s, (n, m))?;
    check_symmetric("q", q)?;
    check_symmetric("r", r)?;
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let equation = Equation { a, b, q, r, s };
    let pencil = equation
        .pencil_solution()
        .map(|x| equation.refined(x))
        .and_then(|x| equation.check_solution(&x).map(|()| x));
    match pencil {
        Ok(x) => Ok(x),
        // The doubling needs R positive definite and no eigenvalues: it takes over where
        // the pencil's eigenvalues are too inaccurate (long Jordan blocks at 0 and ∞).
        Err(error) => match crate::dare_doubling::doubling(a, b, q, r, s) {
            Some(x) if equation.check_solution(&x).is_ok() => Ok(x),
            _ => Err(error),
        },
    }
}

/// The data of one Riccati equation (module documentation), checked in shape, finiteness
/// and symmetry.
#[derive(Clone, Copy)]
struct Equation<'a> {
    a: &'a DMatrix<f64>,
    b: &'a DMatrix<f64>,
    q: &'a DMatrix<f64>,
    r: &'a DMatrix<f64>,
    s: &'a DMatrix<f64>,
}

impl Equation<'_> {
    /// X from the stable deflating subspace of the balanced, compressed pencil, unchecked
    /// but for the subspace's own tests.
    fn pencil_solution(&self) -> Result<DMatrix<f64>> {
        let (n, m) = self.b.shape();
        let (mut h, mut j) = self.extended_pencil();
        let scale = symplectic_balancing(&h, &j, n);
        for row in 0..h.nrows() {
            for col in 0..h.ncols() {
                let factor = scale[row] / scale[col];
                h[(row, col)] *= factor;
                j[(row, col)] *= factor;
            }
        }
        // Rows orthogonal to H's last m columns remove u: a 2n × 2n pencil in (x, λ).
        let compress = orthogonal_complement(&h.columns(2 * n, m).into_owned());
        let h2 = &compress * h.columns(0, 2 * n);
        let j2 = &compress * j.columns(0, 2 * n);
        // The pencil's eigenvalues come in pairs (λ, 1/λ̄): the stable subspace is that of the
        // n smallest. Classifying each against the unit circle instead would misplace the
        // eigenvalues of a long Jordan block at 0 or ∞ (a nilpotent A), which rounding
        // spreads over a circle of radius ε^(1/n) around them; a mode on the unit circle
        // shows in the n-th and (n+1)-th moduli, and in the checks of the solution.
        let (z, moduli) = crate::qz::ordered_right_schur_vectors(&h2, &j2, n)
            .ok_or_else(|| no_solution("the extended pencil is not finite"))?;
        if !(moduli[n - 1] < 1.0 && moduli[n] > 1.0) && (moduli[n] - moduli[n - 1]) <= 1e-8 {
            return Err(no_solution(&format!(
                "the symplectic pencil has eigenvalues on the unit circle (moduli {:e} and \
                 {:e}): a mode on it is not stabilisable or not detectable through q",
                moduli[n - 1],
                moduli[n]
            )));
        }
        let u1 = z.view((0, 0), (n, n)).into_owned();
        let u2 = z.view((n, 0), (n, n)).into_owned();
        let x = solution_from_subspace(&u1, &u2)?;
        // Undo the balancing: X = D·X̃·D for the scaling D of the state block.
        let mut x = DMatrix::from_fn(n, n, |i, k| x[(i, k)] * scale[i] * scale[k]);
        symmetrise(&mut x);
        Ok(x)
    }

    /// Newton steps (Hewer's, in defect form) on the Riccati residual: with K = K(X) and
    /// A_K = A − B·K, the residual is A_Kᵀ·X·A_K − X + Q_K, so X + Δ for the solution Δ of the
    /// Stein equation A_Kᵀ·Δ·A_K − Δ + residual(X) = 0 is one Newton step. The pencil's X is
    /// already within rounding of the subspace it came from, but a badly scaled pencil (entries
    /// 1e6 apart, a B of 1e-8) loses digits there that the equation itself does not: the steps
    /// recover them. A step is kept only while it shrinks the residual (at most
    /// [`MAX_NEWTON_STEPS`]); nothing is kept when A_K is not stable or a step is not finite.
    fn refined(&self, mut x: DMatrix<f64>) -> DMatrix<f64> {
        let Equation { a, b, r, s, .. } = *self;
        let Some(mut residual) = self.riccati_residual(&x) else {
            return x;
        };
        for _ in 0..MAX_NEWTON_STEPS {
            let Ok(k) = gain_with_cross_term(a, b, r, s, &x) else {
                break;
            };
            let closed = a - b * &k;
            let Some(delta) = stein_solution(&closed, &residual.0) else {
                break;
            };
            let mut next = &x + delta;
            symmetrise(&mut next);
            match self.riccati_residual(&next) {
                Some(next_residual) if next_residual.1 < residual.1 => {
                    x = next;
                    residual = next_residual;
                }
                _ => break,
            }
        }
        x
    }

    /// The residual AᵀXA − X + Q − (AᵀXB + S)·K(X), symmetrised, with its Frobenius norm;
    /// `None` when R + BᵀXB is singular or the residual not finite.
    fn riccati_residual(&self, x: &DMatrix<f64>) -> Option<(DMatrix<f64>, f64)> {
        let Equation { a, b, q, r, s } = *self;
        let k = gain_with_cross_term(a, b, r, s, x).ok()?;
        let mut residual = a.transpose() * x * a - x + q - (a.transpose() * x * b + s) * k;
        symmetrise(&mut residual);
        let norm = residual.norm();
        norm.is_finite().then_some((residual, norm))
    }

    /// The pencil (H, J) of the module documentation, (2n + m) square.
    fn extended_pencil(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let Equation { a, b, q, r, s } = *self;
        let (n, m) = b.shape();
        let size = 2 * n + m;
        let mut h = DMatrix::zeros(size, size);
        h.view_mut((0, 0), (n, n)).copy_from(a);
        h.view_mut((0, 2 * n), (n, m)).copy_from(b);
        h.view_mut((n, 0), (n, n)).copy_from(&(-q));
        h.view_mut((n, n), (n, n)).fill_with_identity();
        h.view_mut((n, 2 * n), (n, m)).copy_from(&(-s));
        h.view_mut((2 * n, 0), (m, n)).copy_from(&s.transpose());
        h.view_mut((2 * n, 2 * n), (m, m)).copy_from(r);
        let mut j = DMatrix::zeros(size, size);
        j.view_mut((0, 0), (n, n)).fill_with_identity();
        j.view_mut((n, n), (n, n)).copy_from(&a.transpose());
        j.view_mut((2 * n, n), (m, n)).copy_from(&(-b.transpose()));
        (h, j)
    }

    fn check_solution(&self, x: &DMatrix<f64>) -> Result<()> {
        let Equation { a, b, q, r, s } = *self;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(no_solution("the solution is not finite"));
        }
        let k = gain_with_cross_term(a, b, r, s, x)?;
        let at_x_a = a.transpose() * x * a;
        let cross = a.transpose() * x * b + s;
        let residual = &at_x_a - &cross * &k + q - x;
        let scale = at_x_a.norm() + q.norm() + x.norm() + s.norm();
        if residual.norm() > RESIDUAL_LIMIT * scale.max(f64::MIN_POSITIVE) {
            return Err(no_solution(&format!(
                "the Riccati residual is {:e} relative",
                residual.norm() / scale
            )));
        }
        let closed = a - b * &k;
        let rho = closed
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        if rho.is_nan() || rho >= 1.0 {
            return Err(no_solution(&format!(
                "the solution found leaves A − B·K with spectral radius {}",
                nomsens_lti::radius_text(rho)
            )));
        }
        Ok(())
    }
}

/// At most this many Newton steps refine the pencil's solution.
const MAX_NEWTON_STEPS: usize = 3;

/// Δ = Σ_k (Aᵀ)^k·W·A^k, the solution of AᵀΔA − Δ + W = 0 for a stable A, by the Smith
/// doubling (Δ ← Δ + MᵀΔM, M ← M², from Δ = W, M = A); `None` when the series has not
/// converged to rounding after 64 doublings (A not stable) or is not finite.
fn stein_solution(a: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut delta = w.clone();
    let mut power = a.clone();
    for _ in 0..64 {
        let term = power.transpose() * &delta * &power;
        let (size, size_term) = (delta.norm(), term.norm());
        if !size_term.is_finite() {
            return None;
        }
        delta += term;
        if size_term <= f64::EPSILON * size {
            return Some(delta);
        }
        power = &power * &power;
    }
    None
}

/// Scaling factors d (powers of two) for D·(H, J)·D⁻¹: the balancing of |H| + |J|
/// (diagonal removed, 2-norms of rows against columns, Parlett and Reinsch) fitted to the
/// symplectic structure diag(D₁, D₁⁻¹, D₃), D₁ the geometric mean of the first block's
/// factor and the inverse of the second's, rounded to a power of two.
fn symplectic_balancing(h: &DMatrix<f64>, j: &DMatrix<f64>, n: usize) -> Vec<f64> {
    let size = h.nrows();
    let mut mag = h.abs() + j.abs();
    mag.fill_diagonal(0.0);
    // log₂ of T for the balanced T⁻¹·M·T.
    let mut log_t = vec![0i32; size];
    for _sweep in 0..100 {
        let mut changed = false;
        for i in 0..size {
            let col = mag.column(i).norm();
            let row = mag.row(i).norm();
            if col == 0.0 || row == 0.0 || !(col.is_finite() && row.is_finite()) {
                continue;
            }
            // The power of two f bringing col·f and row/f closest.
            let f_log = ((row / col).log2() / 2.0).round() as i32;
            let f = 2f64.powi(f_log);
            if f_log != 0 && (col * f + row / f) < 0.95 * (col + row) {
                mag.column_mut(i).scale_mut(f);
                mag.row_mut(i).scale_mut(1.0 / f);
                log_t[i] += f_log;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    // D = T⁻¹ fitted to diag(D₁, D₁⁻¹): log D₁ = (log t₂ − log t₁)/2, rounded.
    let mut scale = vec![1.0; size];
    for i in 0..n {
        let s = ((log_t[n + i] - log_t[i]) as f64 / 2.0).round() as i32;
        scale[i] = 2f64.powi(s);
        scale[n + i] = 2f64.powi(-s);
    }
    for i in 2 * n..size {
        scale[i] = 2f64.powi(-log_t[i]);
    }
    scale
}

/// The (rows − cols) × rows matrix whose rows are an orthonormal basis of the orthogonal
/// complement of the columns of `block` (rows × cols): the last rows of Qᵀ for the
/// full QR factorisation block = Q·R.
fn orthogonal_complement(block: &DMatrix<f64>) -> DMatrix<f64> {
    let (rows, cols) = block.shape();
    let faer_block = faer::Mat::<f64>::from_fn(rows, cols, |i, k| block[(i, k)]);
    let q = faer_block.qr().compute_Q();
    DMatrix::from_fn(rows - cols, rows, |i, k| q[(k, cols + i)])
}

/// X = U₂·U₁⁻¹ (real part) after the checks of U₁'s condition and of U₁ᴴ·U₂'s symmetry.
fn solution_from_subspace(u1: &DMatrix<c64>, u2: &DMatrix<c64>) -> Result<DMatrix<f64>> {
    let n = u1.nrows();
    let (max, min) = nomsens_lti::singular_value_extremes(u1);
    if min.is_nan() || min <= f64::EPSILON * max {
        return Err(no_solution(&format!(
            "the stable subspace's U₁ is singular to working precision (reciprocal \
             condition {:e}): no finite solution",
            min / max
        )));
    }
    let product = u1.adjoint() * u2;
    let asymmetry = (&product - product.adjoint()).norm();
    if asymmetry > (0.1 * product.norm()).max(1000.0 * f64::EPSILON) {
        return Err(no_solution(
            "the symplectic pencil has eigenvalues too close to the unit circle",
        ));
    }
    // Xᵀ = U₁⁻ᵀ·U₂ᵀ.
    let xt = u1
        .transpose()
        .lu()
        .solve(&u2.transpose())
        .ok_or_else(|| no_solution("the stable subspace's U₁ is singular"))?;
    Ok(DMatrix::from_fn(n, n, |i, k| xt[(k, i)].re))
}

/// The gain K = (R + Bᵀ·X·B)⁻¹·(Bᵀ·X·A + Sᵀ); `NoStabilisingSolution` when R + Bᵀ·X·B
/// is singular.
fn gain_with_cross_term(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let bt_x = b.transpose() * x;
    let mut denominator = r + &bt_x * b;
    symmetrise(&mut denominator);
    denominator
        .lu()
        .solve(&(bt_x * a + s.transpose()))
        .filter(|k| k.iter().all(|v| v.is_finite()))
        .ok_or_else(|| no_solution("R + BᵀXB is singular"))
}

/// The infinite-horizon LQR gain K = (R + Bᵀ·X·B)⁻¹·Bᵀ·X·A, u = −K·x, from the
/// stabilising solution of [`solve_discrete_are`].
///
/// # Errors
/// As [`solve_discrete_are`].
pub fn lqr_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let x = solve_discrete_are(a, b, q, r)?;
    gain_with_cross_term(a, b, r, &DMatrix::zeros(b.nrows(), b.ncols()), &x)
}

/// The predictor-form Kalman gain L of x̂(k+1) = A·x̂(k) + B·u(k) + L·(y(k) − C·x̂(k)) for
/// process noise covariance `process` (n × n) and measurement noise covariance
/// `measurement` (p × p), both symmetric: L = A·P·Cᵀ·(C·P·Cᵀ + Rv)⁻¹ with P the
/// stabilising solution of the dual equation, `solve_discrete_are(Aᵀ, Cᵀ, Qw, Rv)`.
///
/// # Errors
/// As [`solve_discrete_are`] on the dual data (field names `"a"`, `"b"` for Aᵀ and Cᵀ,
/// `"q"`, `"r"` for the covariances).
pub fn kalman_predictor_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    process: &DMatrix<f64>,
    measurement: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let p = solve_discrete_are(&a.transpose(), &c.transpose(), process, measurement)?;
    // L = A·P·Cᵀ·(C·P·Cᵀ + Rv)⁻¹ is the transpose of the dual LQR gain.
    let zero = DMatrix::zeros(c.ncols(), c.nrows());
    Ok(gain_with_cross_term(&a.transpose(), &c.transpose(), measurement, &zero, &p)?.transpose())
}

fn no_solution(reason: &str) -> Error {
    Error::NoStabilisingSolution {
        reason: reason.to_string(),
    }
}

/// Symmetric to 1e-12 relative to the largest entry.
fn check_symmetric(field: &'static str, m: &DMatrix<f64>) -> Result<()> {
    let asymmetry = (m - m.transpose()).amax();
    if asymmetry > 1e-12 * m.amax() {
        return Err(Error::NotSymmetric { field, asymmetry });
    }
    Ok(())
}

/// Checks that a weight matrix is symmetric (to 1e-12 relative) and positive definite
/// (`definite`) or semidefinite (its smallest eigenvalue not below −1e-12 of its largest).
pub(crate) fn check_symmetric_psd(
    field: &'static str,
    m: &DMatrix<f64>,
    definite: bool,
) -> Result<()> {
    let requirement = if definite { "definite" } else { "semidefinite" };
    let scale = m.amax();
    let asymmetry = (m - m.transpose()).amax();
    if asymmetry > 1e-12 * scale {
        return Err(Error::NotPositiveDefinite {
            field,
            requirement,
            reason: format!("it is not symmetric (largest |m − mᵀ| entry {asymmetry:e})"),
        });
    }
    if m.nrows() == 0 {
        return Ok(());
    }
    let mut sym = m.clone();
    symmetrise(&mut sym);
    if let Some(index) = sym.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFiniteEntry {
            field,
            row: index % sym.nrows(),
            col: index / sym.nrows(),
            value: sym[index],
        });
    }
    let eig = sym.symmetric_eigenvalues();
    let min = eig.min();
    let bad = if definite {
        min.is_nan() || min <= 0.0 || nalgebra::Cholesky::new(sym).is_none()
    } else {
        min < -1e-12 * scale
    };
    if bad {
        return Err(Error::NotPositiveDefinite {
            field,
            requirement,
            reason: format!("its smallest eigenvalue is {min:e}"),
        });
    }
    Ok(())
}
