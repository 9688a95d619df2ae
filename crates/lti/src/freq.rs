//! MIMO analysis of state-space systems: DC gain matrix, its invertibility, frequency
//! response and singular values over frequency.
//!
//! The frequency response G(x) = C (xI − A)⁻¹ B + D, at x = e^(jωT) in discrete and x = jω in
//! continuous time, is evaluated on the Hessenberg form of A: A = Q H Qᵀ once (O(n³)), then
//! G(x) = (CQ)(xI − H)⁻¹(QᵀB) + D, where xI − H is upper Hessenberg and is solved by
//! Gaussian elimination with adjacent-row pivoting in O(n²) per right-hand side. A list of
//! f frequencies costs O(n³ + f·(n²·m + p·n·m)) instead of O(f·n³).

use nalgebra::{Complex, DMatrix};

use crate::ss::{Continuous, Discrete, StateSpace, TimeDomain};
use crate::{Error, Result};

type C64 = Complex<f64>;

/// The conditioning of a DC gain matrix: whether it can be inverted (no transmission zero
/// at the DC point), from its singular values.
#[derive(Debug, Clone, PartialEq)]
pub struct DcGainConditioning {
    /// The singular values, largest first (min(p, m) of them).
    pub singular_values: Vec<f64>,
    /// The smallest singular value σ_min (0 for an empty or non-square gain's missing rank).
    pub min_singular_value: f64,
    /// σ_max / σ_min (infinite when σ_min is 0).
    pub condition_number: f64,
    /// True when the gain is square and σ_min > max(p, m)·ε·σ_max: numerically invertible.
    pub invertible: bool,
}

/// The largest and smallest singular values of G at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularValueRange {
    /// The frequency in rad per time unit.
    pub frequency: f64,
    /// σ_max(G), the largest gain over input directions.
    pub max: f64,
    /// σ_min(G) over the min(p, m) singular values, the smallest gain.
    pub min: f64,
}

/// A pole closer than this, relative to max(1, ‖A‖_F), to the DC point counts as an
/// integrator: eigenvalues of a defective pole at 1 (a double integrator) are computed to
/// about √ε, so a tighter bound would miss them.
const INTEGRATOR_TOLERANCE: f64 = 1e-7;

/// The Hessenberg form of a realisation, prepared for evaluations at many points.
struct HessenbergForm {
    h: DMatrix<f64>,
    qt_b: DMatrix<f64>,
    c_q: DMatrix<f64>,
    d: DMatrix<f64>,
    /// Workspace: xI − H, eliminated in place.
    work: DMatrix<C64>,
    /// Workspace: the right-hand sides QᵀB, overwritten by the solution.
    rhs: DMatrix<C64>,
}

impl HessenbergForm {
    fn new<T: TimeDomain>(sys: &StateSpace<T>) -> Result<Self> {
        let n = sys.n_states();
        crate::bounds::check_order("frequency response", n, crate::MAX_DENSE_ORDER)?;
        let (q, h) = if n == 0 {
            (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0))
        } else {
            sys.a().clone().hessenberg().unpack()
        };
        Ok(Self {
            qt_b: q.transpose() * sys.b(),
            c_q: sys.c() * &q,
            h,
            d: sys.d().clone(),
            work: DMatrix::zeros(n, n),
            rhs: DMatrix::zeros(n, sys.n_inputs()),
        })
    }

    /// G(x) = (CQ)(xI − H)⁻¹(QᵀB) + D, or `None` when xI − H is singular (x is a pole).
    fn eval(&mut self, x: C64) -> Option<DMatrix<C64>> {
        let n = self.h.nrows();
        let m = self.qt_b.ncols();
        let zero = C64::new(0.0, 0.0);
        // xI − H and the right-hand sides, complex.
        for j in 0..n {
            for i in 0..n {
                let diag = if i == j { x } else { zero };
                self.work[(i, j)] = diag - C64::new(self.h[(i, j)], 0.0);
            }
        }
        for j in 0..m {
            for i in 0..n {
                self.rhs[(i, j)] = C64::new(self.qt_b[(i, j)], 0.0);
            }
        }
        // Elimination: only row i + 1 has an entry below the diagonal of column i.
        for i in 0..n.saturating_sub(1) {
            if self.work[(i + 1, i)].norm() > self.work[(i, i)].norm() {
                for j in i..n {
                    self.work.swap((i, j), (i + 1, j));
                }
                for j in 0..m {
                    self.rhs.swap((i, j), (i + 1, j));
                }
            }
            let pivot = self.work[(i, i)];
            let below = self.work[(i + 1, i)];
            if below == zero {
                continue;
            }
            if pivot == zero {
                return None;
            }
            let l = below / pivot;
            self.work[(i + 1, i)] = zero;
            for j in i + 1..n {
                let v = self.work[(i, j)];
                self.work[(i + 1, j)] -= l * v;
            }
            for j in 0..m {
                let v = self.rhs[(i, j)];
                self.rhs[(i + 1, j)] -= l * v;
            }
        }
        // Back substitution on the upper-triangular factor.
        for i in (0..n).rev() {
            let pivot = self.work[(i, i)];
            if pivot == zero || !pivot.re.is_finite() || !pivot.im.is_finite() {
                return None;
            }
            for j in 0..m {
                let mut acc = self.rhs[(i, j)];
                for k in i + 1..n {
                    acc -= self.work[(i, k)] * self.rhs[(k, j)];
                }
                self.rhs[(i, j)] = acc / pivot;
            }
        }
        let p = self.c_q.nrows();
        let mut g = DMatrix::from_fn(p, m, |i, j| C64::new(self.d[(i, j)], 0.0));
        for j in 0..m {
            for k in 0..n {
                let v = self.rhs[(k, j)];
                for i in 0..p {
                    g[(i, j)] += self.c_q[(i, k)] * v;
                }
            }
        }
        Some(g)
    }
}

fn check_frequencies(frequencies: &[f64]) -> Result<()> {
    crate::error::check_finite("frequencies", frequencies)
}

fn responses<T: TimeDomain>(
    sys: &StateSpace<T>,
    frequencies: &[f64],
    point: impl Fn(f64) -> C64,
) -> Result<Vec<DMatrix<C64>>> {
    check_frequencies(frequencies)?;
    let mut form = HessenbergForm::new(sys)?;
    frequencies
        .iter()
        .map(|&w| {
            form.eval(point(w))
                .ok_or(Error::PoleAtFrequency { frequency: w })
        })
        .collect()
}

fn singular_value_ranges(
    frequencies: &[f64],
    responses: Vec<DMatrix<C64>>,
) -> Vec<SingularValueRange> {
    frequencies
        .iter()
        .zip(responses)
        .map(|(&frequency, g)| {
            let (max, min) = if g.is_empty() {
                (0.0, 0.0)
            } else {
                // NaN for a response that is not finite.
                crate::singular_value_extremes(&g)
            };
            SingularValueRange {
                frequency,
                max,
                min,
            }
        })
        .collect()
}

/// C (xI − A)⁻¹ B + D at the real DC point x, refusing a pole there.
fn dc_gain_at<T: TimeDomain>(sys: &StateSpace<T>, point: f64) -> Result<DMatrix<f64>> {
    const OPERATION: &str = "dc_gain_matrix";
    let n = sys.n_states();
    if n == 0 {
        return Ok(sys.d().clone());
    }
    let scale = sys.a().norm().max(1.0);
    let nearest = sys
        .poles()?
        .into_iter()
        .min_by(|a, b| {
            (a - point)
                .norm()
                .partial_cmp(&(b - point).norm())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .expect("n > 0 states have n poles");
    let integrator = Error::IntegratingSystem {
        operation: OPERATION,
        pole: nearest,
        point,
    };
    if (nearest - point).norm() <= INTEGRATOR_TOLERANCE * scale {
        return Err(integrator);
    }
    let m = DMatrix::identity(n, n) * point - sys.a();
    let x = m.lu().solve(sys.b()).ok_or(integrator)?;
    Ok(sys.c() * x + sys.d())
}

fn conditioning(gain: &DMatrix<f64>) -> DcGainConditioning {
    let (p, m) = gain.shape();
    let singular_values: Vec<f64> = if gain.is_empty() {
        Vec::new()
    } else {
        // NaN for a gain that is not finite: neither invertible nor conditioned.
        crate::singular_values(gain).unwrap_or_else(|| vec![f64::NAN; p.min(m)])
    };
    let max = singular_values.first().copied().unwrap_or(0.0);
    let min = singular_values.last().copied().unwrap_or(0.0);
    let condition_number = if min > 0.0 { max / min } else { f64::INFINITY };
    let invertible = p == m && p > 0 && min > (p.max(m) as f64) * f64::EPSILON * max;
    DcGainConditioning {
        singular_values,
        min_singular_value: min,
        condition_number,
        invertible,
    }
}

impl StateSpace<Discrete> {
    /// The DC gain matrix C (I − A)⁻¹ B + D (p × m), the steady state of a constant input.
    ///
    /// # Errors
    /// [`Error::IntegratingSystem`] naming the pole when one lies within 1e-7·max(1, ‖A‖_F)
    /// of z = 1 (an integrator, infinite gain); the pole computation's errors (above
    /// [`crate::MAX_ROOT_ORDER`] states).
    pub fn dc_gain_matrix(&self) -> Result<DMatrix<f64>> {
        dc_gain_at(self, 1.0)
    }

    /// Whether the DC gain can be inverted: its singular values, smallest singular value
    /// and condition number. A square gain that is singular means a transmission zero at
    /// z = 1: some output direction cannot be held at a steady set-point.
    ///
    /// # Errors
    /// As [`StateSpace::dc_gain_matrix`].
    pub fn dc_gain_conditioning(&self) -> Result<DcGainConditioning> {
        Ok(conditioning(&self.dc_gain_matrix()?))
    }

    /// The frequency response G(e^(jωT)) = C (e^(jωT) I − A)⁻¹ B + D, one p × m matrix per
    /// frequency ω in rad per time unit (T the sample time); ω = 0 is the DC gain.
    ///
    /// One Hessenberg reduction of A, then O(n²·m + p·n·m) per frequency.
    ///
    /// # Errors
    /// [`Error::NonFinite`] (field `"frequencies"`) for a non-finite frequency;
    /// [`Error::PoleAtFrequency`] when e^(jωT) is a pole; [`Error::OrderTooHigh`] above
    /// [`crate::MAX_DENSE_ORDER`] states.
    pub fn frequency_response(&self, frequencies: &[f64]) -> Result<Vec<DMatrix<C64>>> {
        let ts = self.sample_time();
        responses(self, frequencies, |w| C64::from_polar(1.0, w * ts))
    }

    /// σ_max and σ_min of G(e^(jωT)) at each frequency (rad per time unit).
    ///
    /// # Errors
    /// As [`StateSpace::frequency_response`].
    pub fn singular_values_over_frequency(
        &self,
        frequencies: &[f64],
    ) -> Result<Vec<SingularValueRange>> {
        Ok(singular_value_ranges(
            frequencies,
            self.frequency_response(frequencies)?,
        ))
    }
}

impl StateSpace<Continuous> {
    /// The DC gain matrix −C A⁻¹ B + D (p × m).
    ///
    /// # Errors
    /// [`Error::IntegratingSystem`] naming the pole when one lies within 1e-7·max(1, ‖A‖_F)
    /// of s = 0; the pole computation's errors.
    pub fn dc_gain_matrix(&self) -> Result<DMatrix<f64>> {
        dc_gain_at(self, 0.0)
    }

    /// Whether the DC gain can be inverted (see the discrete
    /// [`StateSpace::dc_gain_conditioning`]).
    ///
    /// # Errors
    /// As [`StateSpace::dc_gain_matrix`].
    pub fn dc_gain_conditioning(&self) -> Result<DcGainConditioning> {
        Ok(conditioning(&self.dc_gain_matrix()?))
    }

    /// The frequency response G(jω) = C (jωI − A)⁻¹ B + D at each ω in rad per time unit.
    ///
    /// # Errors
    /// As the discrete [`StateSpace::frequency_response`].
    pub fn frequency_response(&self, frequencies: &[f64]) -> Result<Vec<DMatrix<C64>>> {
        responses(self, frequencies, |w| C64::new(0.0, w))
    }

    /// σ_max and σ_min of G(jω) at each frequency (rad per time unit).
    ///
    /// # Errors
    /// As [`StateSpace::frequency_response`].
    pub fn singular_values_over_frequency(
        &self,
        frequencies: &[f64],
    ) -> Result<Vec<SingularValueRange>> {
        Ok(singular_value_ranges(
            frequencies,
            self.frequency_response(frequencies)?,
        ))
    }
}
