//! Minimal realisation of a discrete state-space system: what does not reach the
//! input–output behaviour is removed, and the order never increases.
//!
//! Two stages. First a staircase reduction, for any system, stable or not: an orthonormal
//! basis of the controllable subspace (block Krylov, B, AB, A²B, …, each new direction
//! orthogonalised twice against those found) projects out the uncontrollable part, and
//! the same on (Aᵀ, Cᵀ) the unobservable part. Then, for a stable system, a balanced
//! truncation: the Gramians' Cholesky-like factors by the square-root Smith (doubling)
//! iteration, P = Z_c Z_cᵀ with Z_(k+1) = [Z_k, A^(2^k) Z_k] compressed by QR, so the
//! Hankel singular values come from the SVD of Z_oᵀ Z_c to about machine precision of
//! σ_max (a Gramian formed and then square-rooted would give only its square root); the
//! states of the smallest σ are cut, which removes modes that nearly cancel. The
//! projection is balancing-free (Varga): orthonormal bases of the kept spans instead of
//! the Σ^(−1/2) scaling, which would lose digits when σ spans many decades. On a stable
//! system the staircase's result is kept only when it passes the impulse check below (a
//! Krylov direction can be short and still matter when it is strongly observable).
//!
//! # Systems that are not stable
//! A system whose Gramian series diverge (a pole on or outside the unit circle), or
//! converge too slowly to be useful (not within 2³² terms: a pole within about 10⁻⁸ of
//! the unit circle), is reduced through its image on a larger circle: with ρ the power of two in
//! [2r, 4r) for the spectral radius r ≥ 1, the scaled system (A/ρ, B/ρ, C, D) has the
//! transfer function H(ρz) and Markov parameters ρ^(−k)·h_k, and its poles lie within
//! radius 1/2. It is reduced as a stable system, and the result scaled back (ρÂ, ρB̂, Ĉ,
//! D); the scaling by a power of two is exact. The tolerance then holds for the response
//! on the circle |z| = ρ, that is for the impulse response weighted by ρ^(−k): a near
//! pole–zero cancellation on the unit circle, whose residue would otherwise be judged only
//! by the direction of its Krylov vector (every non-zero direction is new, however small
//! its contribution), is removed once its residue is within the tolerance. A reduction
//! whose spectral radius exceeds the original's (a kept pole moved outwards, which would
//! eventually dominate the response however small its residue) is refused, so such a
//! system may keep more states than the weighted bound alone would allow. An exactly
//! uncontrollable or unobservable mode goes as before, by the staircase.
//!
//! # Tolerance
//! One relative `tol` (default [`MINREAL_TOLERANCE`] = 1e-10) serves both stages: in the
//! staircase a Krylov direction is new when its part orthogonal to those found exceeds tol
//! times its length; in the balanced truncation the cut proposed is the longest tail of
//! Hankel singular values with 2·Σ_tail σ ≤ tol·max(σ_max, ‖D‖) (the truncation's H∞ error is at
//! most 2·Σ of the cut σ, and σ_max is below the system's H∞ norm), and it is accepted
//! only when the impulse responses (all p·m channels, Markov parameters run until both
//! have decayed) differ by at most tol in ℓ1, relative: Σ|h − ĥ| ≤ tol·Σ|h|; otherwise
//! more states are kept (bisection on the number of states). When the decay would take
//! more than 2·10⁸ multiply-adds the Hankel bound alone decides.

use nalgebra::DMatrix;

use crate::bounds::{MAX_DENSE_ORDER, check_order};
use crate::ss::{Discrete, DiscreteSs, StateSpace};
use crate::tf::DiscreteTf;
use crate::{Error, Result};

/// The default relative tolerance of [`StateSpace::minreal`]: Krylov directions shorter
/// than 1e-10 of their length are cut, and balanced states while the impulse response
/// stays within 1e-10 (ℓ1, relative) of the original's.
pub const MINREAL_TOLERANCE: f64 = 1e-10;

/// Doublings of the Smith iteration: 2⁶⁰ terms of the Gramian series.
const MAX_DOUBLINGS: usize = 60;

/// How far inside the unit circle [`StateSpace::minreal`] needs the spectral radius to
/// reduce a system as a stable one: below 1 − 10⁻⁸. Closer poles (whose Gramians would be
/// conditioned beyond 10⁸ and take up to 60 dense doublings each) are reduced through the
/// scaled image, as a system that is not stable.
const STABLE_MARGIN: f64 = 1e-8;

/// Doublings within which the controllability Gramian's series must converge for a
/// system to count as stable when its eigenvalues cannot be computed: 2³² terms, as
/// [`STABLE_MARGIN`].
const STABLE_DOUBLINGS: usize = 32;

/// An orthonormal basis (n × r) of the span of B, AB, A²B, …, a direction kept when its
/// part orthogonal to the basis exceeds `tol` of its length. Each candidate is
/// orthogonalised twice against the whole basis at once (classical Gram–Schmidt twice,
/// as accurate as the modified form), with faer's sequential matrix–vector products on a
/// basis stored contiguously: the hundreds of states of a DMC's truncated loop made the
/// vector-by-vector form memory-bound.
fn krylov_basis(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> DMatrix<f64> {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Par};
    let n = a.nrows();
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let mut basis = faer::Mat::<f64>::zeros(n, n);
    let mut found = 0;
    let mut v = faer::Mat::<f64>::zeros(n, 1);
    let mut projection = faer::Mat::<f64>::zeros(n, 1);
    // Orthogonalises `v` against the basis and appends it when enough of it is new.
    let add = |basis: &mut faer::Mat<f64>,
               found: &mut usize,
               v: &mut faer::Mat<f64>,
               projection: &mut faer::Mat<f64>| {
        let length = v.norm_l2();
        if length == 0.0 || *found == n {
            return;
        }
        if *found > 0 {
            for _ in 0..2 {
                let q = basis.subcols(0, *found);
                let mut h = projection.subrows_mut(0, *found);
                matmul(
                    h.as_mut(),
                    Accum::Replace,
                    q.transpose(),
                    v.as_ref(),
                    1.0,
                    Par::Seq,
                );
                matmul(v.as_mut(), Accum::Add, q, h.as_ref(), -1.0, Par::Seq);
            }
        }
        let rest = v.norm_l2();
        if rest > tol * length {
            let column = *found;
            for i in 0..n {
                basis[(i, column)] = v[(i, 0)] / rest;
            }
            *found += 1;
        }
    };
    for j in 0..b.ncols() {
        for i in 0..n {
            v[(i, 0)] = b[(i, j)];
        }
        add(&mut basis, &mut found, &mut v, &mut projection);
    }
    let mut next = 0;
    while next < found && found < n {
        matmul(
            v.as_mut(),
            Accum::Replace,
            a.as_ref(),
            basis.subcols(next, 1),
            1.0,
            Par::Seq,
        );
        add(&mut basis, &mut found, &mut v, &mut projection);
        next += 1;
    }
    DMatrix::from_fn(n, found, |i, j| basis[(i, j)])
}

/// The projection (QᵀAQ, QᵀB, CQ, D) onto the orthonormal columns of Q.
fn project(sys: &DiscreteSs, q: &DMatrix<f64>) -> Result<DiscreteSs> {
    let qt = q.transpose();
    StateSpace::new(
        &qt * sys.a() * q,
        &qt * sys.b(),
        sys.c() * q,
        sys.d().clone(),
        sys.domain(),
    )
}

/// A factor Z with Σ_k A^k B Bᵀ (Aᵀ)^k = Z Zᵀ (square-root Smith iteration); `None`
/// when the series has not converged after `doublings` doublings.
fn gramian_factor(a: &DMatrix<f64>, b: &DMatrix<f64>, doublings: usize) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let mut z = b.clone();
    let mut power = a.clone();
    for _ in 0..doublings {
        let next = &power * &z;
        let (size, size_next) = (z.norm(), next.norm());
        if !size_next.is_finite() {
            return None;
        }
        if size_next <= 1e-3 * f64::EPSILON * size {
            return Some(z);
        }
        let mut stacked = DMatrix::zeros(n, z.ncols() + next.ncols());
        stacked.view_mut((0, 0), (n, z.ncols())).copy_from(&z);
        stacked
            .view_mut((0, z.ncols()), (n, next.ncols()))
            .copy_from(&next);
        // Z Zᵀ = Rᵀ R for the QR factorisation Zᵀ = Q R: keep the n × min(2q, n) factor Rᵀ.
        z = r_factor_transposed(&stacked);
        power = &power * &power;
    }
    None
}

/// Rᵀ for the QR factorisation Mᵀ = Q·R of an n × q matrix M: n × min(n, q), with
/// M·Mᵀ = Rᵀ·R. faer's blocked Householder QR (nalgebra's is unblocked, several times
/// slower on the hundreds of states of a DMC's truncated loop).
fn r_factor_transposed(m: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, q) = m.shape();
    let transposed = faer::Mat::<f64>::from_fn(q, n, |i, j| m[(j, i)]);
    let qr = transposed.qr();
    let r = qr.thin_R();
    DMatrix::from_fn(n, r.nrows(), |i, j| r[(j, i)])
}

/// The first min(n, q) columns of Q in M = Q·R (n × q), by faer's QR: an orthonormal
/// basis of M's columns when M has full column rank.
fn orthonormal_columns(m: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, q) = m.shape();
    let qr = faer::Mat::<f64>::from_fn(n, q, |i, j| m[(i, j)]).qr();
    let basis = qr.compute_thin_Q();
    DMatrix::from_fn(n, basis.ncols(), |i, j| basis[(i, j)])
}

/// Hankel singular values (descending) with the SVD factors of Z_oᵀ Z_c, from the
/// Gramian factors; `NotStable` when the series diverge.
struct Balancing {
    sigma: Vec<f64>,
    /// Z_c·V, n × r columns in the order of `sigma`.
    right: DMatrix<f64>,
    /// Z_o·U, n × r columns in the order of `sigma`.
    left: DMatrix<f64>,
}

fn balancing(sys: &DiscreteSs) -> Result<Balancing> {
    let not_stable = || Error::NotStable {
        operation: "balanced truncation (Gramians)",
        spectral_radius: sys.spectral_radius().unwrap_or(f64::NAN),
    };
    let zc = gramian_factor(sys.a(), sys.b(), MAX_DOUBLINGS).ok_or_else(not_stable)?;
    let zo = gramian_factor(&sys.a().transpose(), &sys.c().transpose(), MAX_DOUBLINGS)
        .ok_or_else(not_stable)?;
    let product = zo.transpose() * &zc;
    let failed = || Error::EigenFailed {
        field: "Gramian product (SVD)",
    };
    // Sorted descending by `crate::svd`.
    let svd = crate::svd(&product, true, true).ok_or_else(failed)?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(failed());
    };
    let sigma: Vec<f64> = svd.singular_values.iter().copied().collect();
    let right = &zc * v_t.transpose();
    let left = &zo * u;
    Ok(Balancing { sigma, right, left })
}

/// The number of leading Hankel singular values to keep: the shortest head whose tail
/// satisfies 2·Σ_tail σ ≤ tol·size (the H∞ bound of the truncation error), with size
/// = max(σ_max, ‖D‖), zeros always cut.
fn kept_states(sigma: &[f64], tol: f64, size: f64) -> usize {
    let mut keep = usable_states(sigma);
    let mut tail = 0.0;
    while keep > 0 && 2.0 * (tail + sigma[keep - 1]) <= tol * size {
        tail += sigma[keep - 1];
        keep -= 1;
    }
    keep
}

/// The number of Hankel singular values above 1e-150·σ_max; the others are zero to
/// working precision and always cut.
fn usable_states(sigma: &[f64]) -> usize {
    let sigma_max = sigma.first().copied().unwrap_or(0.0);
    sigma
        .iter()
        .take_while(|&&s| s > 1e-150 * sigma_max)
        .count()
}

/// The truncation to the first `keep` balanced states, the static gain D for none (`None`
/// when the projection is singular or the result not finite), balancing-free (Varga's square-root
/// variant): X and Y are orthonormal bases of the spans of Z_c V_r and Z_o U_r, and
/// (A, B, C) ↦ ((YᵀX)⁻¹YᵀAX, (YᵀX)⁻¹YᵀB, CX). The same input–output map as the
/// balanced realisation, without the Σ^(−1/2) scaling whose conditioning (√(σ₁/σ_r))
/// would cost digits.
fn truncate(sys: &DiscreteSs, balanced: &Balancing, keep: usize) -> Option<DiscreteSs> {
    // No state kept: the static gain D (a QR of an n × 0 basis has no factors).
    if keep == 0 {
        return StateSpace::gain(sys.d().clone(), sys.domain()).ok();
    }
    // Beyond the Gramian factors' rank there are no balanced directions to keep.
    if keep > balanced.right.ncols().min(balanced.left.ncols()) {
        return None;
    }
    let x = orthonormal_columns(&balanced.right.columns(0, keep).into_owned());
    let y = orthonormal_columns(&balanced.left.columns(0, keep).into_owned());
    let yt = y.transpose();
    let lu = (&yt * &x).lu();
    let a = lu.solve(&(&yt * sys.a() * &x))?;
    let b = lu.solve(&(&yt * sys.b()))?;
    StateSpace::new(a, b, sys.c() * &x, sys.d().clone(), sys.domain()).ok()
}

/// The multiply-adds spent on one comparison of impulse responses.
const IMPULSE_WORK_BUDGET: usize = 200_000_000;

/// The Markov parameters h_k = C A^(k−1) B (h_0 = D) of a stable system, run until they
/// have decayed (32 samples in a row whose remaining ‖C‖·‖A^k B‖ is below 1e-17 of the ℓ1
/// norm so far), kept to compare reductions against: the full system is run once however
/// many candidates a bisection tries.
struct MarkovReference {
    d: DMatrix<f64>,
    /// h_1, h_2, … (p·m each, column-major).
    values: Vec<f64>,
    /// Σ_k Σ_ij |h_k|.
    scale: f64,
}

/// The samples of a decay that count as "decayed": this many in a row below 1e-17.
const QUIET_SAMPLES: usize = 32;

impl MarkovReference {
    /// `None` when the decay takes more than [`IMPULSE_WORK_BUDGET`] multiply-adds.
    fn new(full: &DiscreteSs) -> Option<Self> {
        let (p, m, n) = (full.n_outputs(), full.n_inputs(), full.n_states());
        let max_samples = IMPULSE_WORK_BUDGET / ((n * n + p * n) * m + 1);
        let mut scale: f64 = full.d().iter().map(|v| v.abs()).sum();
        let c_norm = full.c().norm();
        let mut x = full.b().clone();
        let mut x_next = x.clone();
        let mut h = DMatrix::zeros(p, m);
        let mut values = Vec::new();
        let mut quiet = 0;
        for _ in 0..max_samples {
            h.gemm(1.0, full.c(), &x, 0.0);
            values.extend_from_slice(h.as_slice());
            scale += h.iter().map(|v| v.abs()).sum::<f64>();
            if c_norm * x.norm() <= 1e-17 * scale {
                quiet += 1;
                if quiet >= QUIET_SAMPLES {
                    return Some(Self {
                        d: full.d().clone(),
                        values,
                        scale,
                    });
                }
            } else {
                quiet = 0;
            }
            x_next.gemm(1.0, full.a(), &x, 0.0);
            std::mem::swap(&mut x, &mut x_next);
        }
        None
    }

    /// Σ_k Σ_ij |h_k − ĥ_k| / Σ_k Σ_ij |h_k| for a system with the same inputs and
    /// outputs, run until it has decayed too; `None` when that takes more than
    /// [`IMPULSE_WORK_BUDGET`]. Buffers are allocated once.
    fn distance(&self, reduced: &DiscreteSs) -> Option<f64> {
        let (p, m, r) = (reduced.n_outputs(), reduced.n_inputs(), reduced.n_states());
        let max_samples = IMPULSE_WORK_BUDGET / ((r * r + p * r) * m + 1);
        let mut diff: f64 = (&self.d - reduced.d()).iter().map(|v| v.abs()).sum();
        let cr_norm = reduced.c().norm();
        let mut xr = reduced.b().clone();
        let mut xr_next = xr.clone();
        let mut hr = DMatrix::zeros(p, m);
        let mut reference = self.values.chunks_exact(p * m);
        let mut quiet = 0;
        for _ in 0..max_samples {
            hr.gemm(1.0, reduced.c(), &xr, 0.0);
            match reference.next() {
                Some(h) => {
                    diff += h
                        .iter()
                        .zip(hr.iter())
                        .map(|(a, b)| (a - b).abs())
                        .sum::<f64>()
                }
                None => diff += hr.iter().map(|v| v.abs()).sum::<f64>(),
            }
            if cr_norm * xr.norm() <= 1e-17 * self.scale {
                quiet += 1;
                if quiet >= QUIET_SAMPLES && reference.len() == 0 {
                    return Some(if self.scale == 0.0 {
                        diff
                    } else {
                        diff / self.scale
                    });
                }
            } else {
                quiet = 0;
            }
            xr_next.gemm(1.0, reduced.a(), &xr, 0.0);
            std::mem::swap(&mut xr, &mut xr_next);
        }
        None
    }
}

impl StateSpace<Discrete> {
    /// The Hankel singular values of a stable system, descending, n of them (zeros for
    /// the states beyond the Gramian factors' rank).
    ///
    /// Fails with [`Error::NotStable`] when the Gramian series do not converge (spectral
    /// radius at or above 1) and [`Error::OrderTooHigh`] above [`MAX_DENSE_ORDER`] states.
    pub fn hankel_singular_values(&self) -> Result<Vec<f64>> {
        check_order("Hankel singular values", self.n_states(), MAX_DENSE_ORDER)?;
        let mut sigma = balancing(self)?.sigma;
        sigma.resize(self.n_states(), 0.0);
        Ok(sigma)
    }

    /// A minimal realisation (MATLAB's `minreal`, `balred` for the stable case): the
    /// uncontrollable and unobservable parts removed by the staircase, then, when the
    /// system is stable, the states of the smallest Hankel singular values removed by
    /// balanced truncation while the impulse response stays within `tol` (ℓ1, relative)
    /// of this system's (module documentation: the tolerance semantics).
    ///
    /// D is kept; the order never increases, and it is unchanged (same coordinates, same
    /// matrices) when nothing can be removed. A system that is not stable is reduced
    /// through its image on the circle |z| = ρ (module documentation), so that `tol`
    /// bounds its impulse response weighted by ρ^(−k). `tol` must be finite in [0, 1) (else [`Error::InvalidTolerance`]);
    /// fails with [`Error::OrderTooHigh`] above [`MAX_DENSE_ORDER`] states.
    pub fn minreal(&self, tol: f64) -> Result<DiscreteSs> {
        if !(tol.is_finite() && (0.0..1.0).contains(&tol)) {
            return Err(Error::InvalidTolerance {
                field: "tol",
                value: tol,
            });
        }
        check_order("a minimal realisation", self.n_states(), MAX_DENSE_ORDER)?;
        let radius = self.spectral_radius().ok().filter(|r| r.is_finite());
        self.minreal_given_radius(tol, radius)
    }

    /// [`StateSpace::minreal`] for a caller that already has the spectral radius of A (a
    /// loop whose S0 and T_r share it): the same reduction without computing A's
    /// eigenvalues again, O(n³) saved. `spectral_radius` must be A's (NaN or infinite:
    /// not known, as when the eigenvalues fail); the result is then exactly
    /// [`StateSpace::minreal`]'s.
    ///
    /// # Errors
    /// As [`StateSpace::minreal`].
    pub fn minreal_with_spectral_radius(
        &self,
        tol: f64,
        spectral_radius: f64,
    ) -> Result<DiscreteSs> {
        if !(tol.is_finite() && (0.0..1.0).contains(&tol)) {
            return Err(Error::InvalidTolerance {
                field: "tol",
                value: tol,
            });
        }
        check_order("a minimal realisation", self.n_states(), MAX_DENSE_ORDER)?;
        self.minreal_given_radius(tol, Some(spectral_radius).filter(|r| r.is_finite()))
    }

    /// The body of [`StateSpace::minreal`], with A's spectral radius when it is known.
    fn minreal_given_radius(&self, tol: f64, radius: Option<f64>) -> Result<DiscreteSs> {
        // Stable when the spectral radius is below 1 − 10⁻⁸ (without eigenvalues: when the
        // Gramian series converge within 2³² terms); otherwise the image on |z| = ρ.
        let stable = match radius {
            Some(r) => r < 1.0 - STABLE_MARGIN,
            None => gramian_factor(self.a(), self.b(), STABLE_DOUBLINGS).is_some(),
        };
        if stable {
            return self.minreal_stable(tol, &|_| true);
        }
        match radius {
            Some(r) => self.minreal_scaled(tol, r),
            None => self.staircase(tol),
        }
    }

    /// [`StateSpace::minreal`] of a system that is not stable: the stable reduction of
    /// (A/ρ, B/ρ, C, D), scaled back (module documentation); `self` itself when no state
    /// can go.
    fn minreal_scaled(&self, tol: f64, radius: f64) -> Result<DiscreteSs> {
        // The power of two in [2r, 4r), r ≥ 1: the scaled poles within 1/2, exactly.
        let rho = 2f64.powi(radius.max(1.0).log2().ceil() as i32 + 1);
        if !rho.is_finite() {
            // A spectral radius beyond 2^1022 has no power of two to scale by: the
            // staircase alone, which needs none.
            return self.staircase(tol);
        }
        let scaled = StateSpace::new(
            self.a() / rho,
            self.b() / rho,
            self.c().clone(),
            self.d().clone(),
            self.domain(),
        )?;
        // A balanced truncation may move the poles it keeps. Within the unit circle that
        // is what it is for; here a kept pole moved beyond the spectral radius would grow
        // faster than anything in the original response, and a tiny residue times a
        // faster growth is eventually not tiny: such a reduction is refused. The margin
        // covers the rounding of a pole kept exactly.
        let scaled_radius = radius / rho * (1.0 + tol.max(64.0 * f64::EPSILON));
        let keeps_growth = |candidate: &DiscreteSs| {
            candidate
                .spectral_radius()
                .is_ok_and(|r| r <= scaled_radius)
        };
        let reduced = scaled.minreal_stable(tol, &keeps_growth)?;
        if reduced.n_states() == self.n_states() {
            return Ok(self.clone());
        }
        StateSpace::new(
            reduced.a() * rho,
            reduced.b() * rho,
            reduced.c().clone(),
            reduced.d().clone(),
            self.domain(),
        )
    }

    /// [`StateSpace::minreal`] of a stable system: the staircase, checked on the impulse
    /// response, then the balanced truncation; a reduction is accepted only when it is
    /// also `admissible`.
    fn minreal_stable(
        &self,
        tol: f64,
        admissible: &dyn Fn(&DiscreteSs) -> bool,
    ) -> Result<DiscreteSs> {
        let staircase = self.staircase(tol)?;
        // The full system's Markov parameters, taken once for every candidate.
        let reference = std::cell::OnceCell::new();
        let impulse_error = |candidate: &DiscreteSs| {
            reference
                .get_or_init(|| MarkovReference::new(self))
                .as_ref()?
                .distance(candidate)
        };
        // The staircase's cut is checked like the truncation's: a Krylov direction can be
        // short and still matter when it is strongly observable.
        let sys = if staircase.n_states() < self.n_states()
            && !(impulse_error(&staircase).is_some_and(|err| err <= tol) && admissible(&staircase))
        {
            self.clone()
        } else {
            staircase
        };
        if sys.n_states() == 0 {
            return Ok(sys);
        }
        let Ok(balanced) = balancing(&sys) else {
            return Ok(sys);
        };
        let n = sys.n_states();
        // The Hankel tail's bound proposes a cut; the impulse responses decide it, keeping
        // more states (bisection) until the response is within tol, when that is decidable.
        let size = balanced
            .sigma
            .first()
            .copied()
            .unwrap_or(0.0)
            .max(sys.d().norm());
        let mut keep = kept_states(&balanced.sigma, tol, size);
        if keep >= n {
            return Ok(sys);
        }
        // A truncation is accepted when it is within tol; one that cannot be checked (the
        // decay is beyond the work budget) on the Hankel bound alone.
        let accept = |candidate: &DiscreteSs| {
            impulse_error(candidate).is_none_or(|err| err <= tol) && admissible(candidate)
        };
        if let Some(candidate) = truncate(&sys, &balanced, keep)
            && accept(&candidate)
        {
            return Ok(candidate);
        }
        // The bisection's top: the truncation whose Hankel bound is at rounding (2·Σ of
        // the cut σ within ε of the size), not the full order. The states beyond it are
        // directions of rounding (a Krylov direction of an unobservable mode at 1, which
        // the powers of A do not damp, adds a state but no Hankel singular value): kept,
        // the result is the staircase's, with that mode in it.
        let top = kept_states(&balanced.sigma, f64::EPSILON, size);
        let (mut best, mut hi) = (sys.clone(), n);
        if keep < top && top < n {
            match truncate(&sys, &balanced, top).filter(&accept) {
                Some(candidate) => {
                    best = candidate;
                    hi = top;
                }
                None => return Ok(sys),
            }
        }
        while hi - keep > 1 {
            let mid = keep + (hi - keep) / 2;
            match truncate(&sys, &balanced, mid).filter(&accept) {
                Some(candidate) => {
                    hi = mid;
                    best = candidate;
                }
                None => keep = mid,
            }
        }
        Ok(best)
    }

    /// The staircase stage: projections onto the controllable, then the observable
    /// subspace (Krylov directions kept above `tol` of their length).
    fn staircase(&self, tol: f64) -> Result<DiscreteSs> {
        let n = self.n_states();
        let controllable = krylov_basis(self.a(), self.b(), tol);
        let mut sys = if controllable.ncols() < n {
            project(self, &controllable)?
        } else {
            self.clone()
        };
        let observable = krylov_basis(&sys.a().transpose(), &sys.c().transpose(), tol);
        if observable.ncols() < sys.n_states() {
            sys = project(&sys, &observable)?;
        }
        Ok(sys)
    }
}

impl DiscreteTf {
    /// The transfer function with its near pole–zero cancellations removed (MATLAB's and
    /// python-control's `minreal` on a transfer function), in two steps:
    /// - **Roots.** A zero and a pole closer than √tol·max(1, |p|) cancel (√tol = 1e-5 at
    ///   the default tolerance; python-control uses 1000·√ε ≈ 1.5e-5, MATLAB √ε). The
    ///   square root is the accuracy of a multiple root: coefficients known to a relative
    ///   δ place a double root only to √δ, so a pair that close cannot be told from an exact
    ///   cancellation. A complex pair cancels with its conjugate; a zero pairs with the
    ///   nearest pole not yet taken. (z − 1.00000000001)(z + 1.0000000001)/(z² − 1) is 1.
    /// - **Residues.** What is left is realised, reduced by [`StateSpace::minreal`] with the
    ///   same `tol` (a cancellation judged by its share of the response), and read back.
    ///
    /// `tol = 0` cancels only coincident roots in the first step.
    ///
    /// The delay stays a delay: only as many of its samples are realised as the numerator
    /// is shorter than the denominator (they add no state, and a zero of the numerator at
    /// z = 0 can cancel them), and the rest is put back after the reduction. Those first
    /// samples of the impulse response, zero in the original, are set to exactly zero in
    /// the reduced one, where the reduction leaves them within `tol`. Unchanged when no
    /// state can go.
    ///
    /// # Errors
    /// As [`StateSpace::minreal`]: [`Error::InvalidTolerance`], [`Error::OrderTooHigh`].
    pub fn minreal(&self, tol: f64) -> Result<DiscreteTf> {
        if !(tol.is_finite() && (0.0..1.0).contains(&tol)) {
            return Err(Error::InvalidTolerance {
                field: "tol",
                value: tol,
            });
        }
        match self.cancel_close_roots(tol.sqrt())? {
            Some(cancelled) => cancelled.minreal_residues(tol),
            None => self.minreal_residues(tol),
        }
    }

    /// The first step of [`DiscreteTf::minreal`]: zeros and poles within `distance`·max(1, |p|)
    /// of each other removed, the gain (the numerator's leading coefficient) and the delay
    /// kept; None when none cancel, or when the roots cannot be had (degree above
    /// [`crate::MAX_ROOT_ORDER`], or an eigenvalue failure) — the second step still runs.
    fn cancel_close_roots(&self, distance: f64) -> Result<Option<DiscreteTf>> {
        use crate::poly;
        use nalgebra::Complex;
        // Both padded to one length L with trailing zeros (powers of z⁻¹), then read as
        // descending powers of z: H = N(z)/D(z) with D of degree L − 1 (den[0] = 1), and
        // the leading zeros of num lower N's degree (zeros at infinity: delay).
        let len = self.num().len().max(self.den().len());
        let mut num = self.num().to_vec();
        let mut den = self.den().to_vec();
        num.resize(len, 0.0);
        den.resize(len, 0.0);
        let lead = num.iter().take_while(|&&c| c == 0.0).count();
        if lead + 1 >= len || len - 1 > crate::MAX_ROOT_ORDER {
            return Ok(None);
        }
        let (Ok(zeros), Ok(poles)) = (poly::roots(&num, "num"), poly::roots(&den, "den")) else {
            return Ok(None);
        };
        // Roots within the distance of the real axis count as real; of a complex pair the
        // one above the axis is matched and its conjugate goes with it.
        let near =
            |z: Complex<f64>, p: Complex<f64>| (z - p).norm() <= distance * p.norm().max(1.0);
        let real = |r: &Complex<f64>| r.im.abs() <= distance * r.norm().max(1.0);
        let mut pole_taken = vec![false; poles.len()];
        let mut zero_taken = vec![false; zeros.len()];
        for (i, &z) in zeros.iter().enumerate() {
            if !real(&z) && z.im < 0.0 {
                continue;
            }
            let best = poles
                .iter()
                .enumerate()
                .filter(|&(j, p)| !pole_taken[j] && real(p) == real(&z) && (real(p) || p.im > 0.0))
                .filter(|&(_, &p)| near(z, p))
                .min_by(|a, b| (z - a.1).norm().total_cmp(&(z - b.1).norm()));
            let Some((j, _)) = best else { continue };
            pole_taken[j] = true;
            zero_taken[i] = true;
            if !real(&z) {
                // The conjugates, nearest to the conjugate of each.
                let conj = |roots: &[Complex<f64>], taken: &[bool], of: Complex<f64>| {
                    roots
                        .iter()
                        .enumerate()
                        .filter(|&(k, r)| !taken[k] && r.im < 0.0 && !real(r))
                        .min_by(|a, b| {
                            (a.1 - of.conj())
                                .norm()
                                .total_cmp(&(b.1 - of.conj()).norm())
                        })
                        .map(|(k, _)| k)
                };
                match (
                    conj(&zeros, &zero_taken, z),
                    conj(&poles, &pole_taken, poles[j]),
                ) {
                    (Some(zk), Some(pk)) => {
                        zero_taken[zk] = true;
                        pole_taken[pk] = true;
                    }
                    // Roots not in conjugate pairs: leave the cancellation to the second step.
                    _ => return Ok(None),
                }
            }
        }
        if !pole_taken.contains(&true) {
            return Ok(None);
        }
        let kept = |roots: &[Complex<f64>], taken: &[bool]| -> Vec<Complex<f64>> {
            roots
                .iter()
                .zip(taken)
                .filter(|(_, t)| !**t)
                .map(|(r, _)| if real(r) { Complex::new(r.re, 0.0) } else { *r })
                .collect()
        };
        let mut new_num = vec![0.0; lead];
        new_num.extend(
            poly::from_roots(&kept(&zeros, &zero_taken))
                .into_iter()
                .map(|c| c * num[lead]),
        );
        // Trailing zeros of the numerator (powers of z⁻¹ with nothing in them) add no state.
        new_num.truncate(poly::trim_trailing_zeros(&new_num).len());
        let new_den = poly::from_roots(&kept(&poles, &pole_taken));
        if new_num.iter().chain(&new_den).any(|c| !c.is_finite()) {
            return Ok(None);
        }
        Ok(Some(DiscreteTf::from_parts(
            new_num,
            new_den,
            self.delay(),
            self.domain(),
        )))
    }

    /// The second step of [`DiscreteTf::minreal`]: the state-space reduction.
    fn minreal_residues(&self, tol: f64) -> Result<DiscreteTf> {
        let inner = self
            .delay()
            .min(self.den().len().saturating_sub(self.num().len()));
        let mut num = vec![0.0; inner];
        num.extend_from_slice(self.num());
        let rational = DiscreteTf::from_parts(num, self.den().to_vec(), 0, self.domain());
        let reduced = rational.to_ss()?.minreal(tol)?;
        if reduced.n_states() == rational.order() {
            return Ok(self.clone());
        }
        let tf = reduced.to_tf()?;
        let mut num = tf.num().to_vec();
        let zeroed = inner.min(num.len());
        num[..zeroed].fill(0.0);
        // `normalized` moves the numerator's leading zeros into the delay.
        Ok(
            DiscreteTf::from_parts(num, tf.den().to_vec(), 0, self.domain())
                .normalized()
                .with_delay(self.delay() - inner),
        )
    }
}
