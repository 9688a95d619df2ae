//! Interconnection: series, parallel, negative feedback, I − T.
//!
//! The transfer-function forms (SISO) multiply polynomials and cancel nothing (as MATLAB's
//! `series`/`feedback` on `tf` objects); the state-space forms (MIMO, discrete and
//! continuous, SISO being the 1 × 1 case of the same code) stack states and keep every
//! mode, which is the better route for high orders.
//!
//! Shapes are written (outputs, inputs). Conventions, with G = `self`:
//! - `g.series(&h)` is H·G (G first): needs H's inputs = G's outputs; states [x_G; x_H].
//! - `g.parallel(&h)` is G + H: needs equal shapes; states [x_G; x_H].
//! - `g.feedback(&k)` is negative feedback (I + G·K)⁻¹·G, K in the return path from G's
//!   outputs to its inputs (K is m × p for a p × m G): u_G = r − K·y, y = G·u_G. The
//!   algebraic loop must be well posed: I + D_G·D_K invertible.
//! - `t.one_minus()` is I − T for a square T.

use nalgebra::DMatrix;

use crate::bounds::check_delay_samples;
use crate::poly;
use crate::ss::{Continuous, Discrete, StateSpace, TimeDomain};
use crate::tf::DiscreteTf;
use crate::{Error, Result};

fn same_sample_time(left: f64, right: f64) -> Result<()> {
    // Sample times that agree to rounding are the same clock.
    if (left - right).abs() <= 1e-12 * left.abs().max(right.abs()) {
        Ok(())
    } else {
        Err(Error::SampleTimeMismatch { left, right })
    }
}

impl DiscreteTf {
    /// The series connection `other · self` (self first); for SISO the order does not matter.
    pub fn series(&self, other: &DiscreteTf) -> Result<DiscreteTf> {
        same_sample_time(self.sample_time(), other.sample_time())?;
        let delay = self.delay().saturating_add(other.delay());
        check_delay_samples(delay)?;
        Ok(DiscreteTf::from_parts(
            poly::mul(self.num(), other.num()),
            poly::mul(self.den(), other.den()),
            delay,
            self.domain(),
        ))
    }

    /// The parallel connection `self + other`.
    pub fn parallel(&self, other: &DiscreteTf) -> Result<DiscreteTf> {
        same_sample_time(self.sample_time(), other.sample_time())?;
        let common = self.delay().min(other.delay());
        // The difference of the delays becomes numerator coefficients.
        check_delay_samples(self.delay().max(other.delay()) - common)?;
        let left =
            poly::shift_ascending(&poly::mul(self.num(), other.den()), self.delay() - common);
        let right =
            poly::shift_ascending(&poly::mul(other.num(), self.den()), other.delay() - common);
        Ok(DiscreteTf::from_parts(
            poly::add_ascending(&left, &right),
            poly::mul(self.den(), other.den()),
            common,
            self.domain(),
        ))
    }

    /// Negative feedback `self / (1 + self · other)`, `other` in the return path.
    ///
    /// Fails with [`Error::IllPosedFeedback`] when the algebraic loop has gain −1.
    pub fn feedback(&self, other: &DiscreteTf) -> Result<DiscreteTf> {
        same_sample_time(self.sample_time(), other.sample_time())?;
        // The loop's delay becomes denominator coefficients.
        let loop_delay = self.delay().saturating_add(other.delay());
        check_delay_samples(loop_delay)?;
        let loop_num = poly::shift_ascending(&poly::mul(self.num(), other.num()), loop_delay);
        let den = poly::add_ascending(&poly::mul(self.den(), other.den()), &loop_num);
        if den[0] == 0.0 {
            return Err(Error::IllPosedFeedback);
        }
        Ok(DiscreteTf::from_parts(
            poly::mul(self.num(), other.den()),
            den,
            self.delay(),
            self.domain(),
        ))
    }

    /// The complement `1 − self`: the sensitivity S = 1 − T of a complementary sensitivity T.
    ///
    /// The delay becomes numerator coefficients, so it fails above
    /// [`crate::MAX_DELAY_SAMPLES`].
    pub fn one_minus(&self) -> Result<DiscreteTf> {
        let num = poly::add_ascending(
            self.den(),
            &self.delayed_num()?.iter().map(|c| -c).collect::<Vec<_>>(),
        );
        Ok(DiscreteTf::from_parts(
            num,
            self.den().to_vec(),
            0,
            self.domain(),
        ))
    }
}

fn block_diag(a1: &DMatrix<f64>, a2: &DMatrix<f64>) -> DMatrix<f64> {
    let (n1, n2) = (a1.nrows(), a2.nrows());
    let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
    a.view_mut((0, 0), (n1, n1)).copy_from(a1);
    a.view_mut((n1, n1), (n2, n2)).copy_from(a2);
    a
}

fn stack_rows(top: &DMatrix<f64>, bottom: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(top.nrows() + bottom.nrows(), top.ncols());
    m.view_mut((0, 0), top.shape()).copy_from(top);
    m.view_mut((top.nrows(), 0), bottom.shape())
        .copy_from(bottom);
    m
}

fn stack_cols(left: &DMatrix<f64>, right: &DMatrix<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(left.nrows(), left.ncols() + right.ncols());
    m.view_mut((0, 0), left.shape()).copy_from(left);
    m.view_mut((0, left.ncols()), right.shape())
        .copy_from(right);
    m
}

fn shape<T: TimeDomain>(sys: &StateSpace<T>) -> (usize, usize) {
    (sys.n_outputs(), sys.n_inputs())
}

/// H·G (G first), states [x_G; x_H]; shapes checked.
fn series_parts<T: TimeDomain>(g: &StateSpace<T>, h: &StateSpace<T>) -> Result<StateSpace<T>> {
    if h.n_inputs() != g.n_outputs() {
        return Err(Error::IncompatibleShapes {
            operation: "series",
            left: shape(g),
            right: shape(h),
            requirement: "the second system's inputs must equal the first's outputs",
        });
    }
    let mut a = block_diag(g.a(), h.a());
    let ng = g.n_states();
    a.view_mut((ng, 0), (h.n_states(), ng))
        .copy_from(&(h.b() * g.c()));
    let b = stack_rows(g.b(), &(h.b() * g.d()));
    let c = stack_cols(&(h.d() * g.c()), h.c());
    let d = h.d() * g.d();
    StateSpace::new(a, b, c, d, g.domain())
}

/// G + H, states [x_G; x_H]; shapes checked.
fn parallel_parts<T: TimeDomain>(g: &StateSpace<T>, h: &StateSpace<T>) -> Result<StateSpace<T>> {
    if shape(g) != shape(h) {
        return Err(Error::IncompatibleShapes {
            operation: "parallel",
            left: shape(g),
            right: shape(h),
            requirement: "both systems must have the same inputs and outputs",
        });
    }
    let a = block_diag(g.a(), h.a());
    let b = stack_rows(g.b(), h.b());
    let c = stack_cols(g.c(), h.c());
    let d = g.d() + h.d();
    StateSpace::new(a, b, c, d, g.domain())
}

/// (I + G·K)⁻¹·G, states [x_G; x_K]; shapes and well-posedness checked.
fn feedback_parts<T: TimeDomain>(g: &StateSpace<T>, k: &StateSpace<T>) -> Result<StateSpace<T>> {
    if k.n_inputs() != g.n_outputs() || k.n_outputs() != g.n_inputs() {
        return Err(Error::IncompatibleShapes {
            operation: "feedback",
            left: shape(g),
            right: shape(k),
            requirement: "the return path must map the system's outputs to its inputs (m × p for a p × m system)",
        });
    }
    let p = g.n_outputs();
    let (dg, dk) = (g.d(), k.d());
    // y = Cg xg + Dg (r − Ck xk − Dk y), so (I + Dg Dk) y = Cg xg − Dg Ck xk + Dg r.
    let loop_matrix = DMatrix::<f64>::identity(p, p) + dg * dk;
    if p > 0 {
        // Not finite (D·D overflowed): as ill-posed, since no loop gain can be formed.
        let (max, min) = crate::singular_value_extremes(&loop_matrix);
        let well_posed = min > (p as f64) * f64::EPSILON * max.max(1.0);
        if !well_posed {
            return Err(Error::IllPosedFeedback);
        }
    }
    let lu = loop_matrix.lu();
    let solve = |rhs: DMatrix<f64>| lu.solve(&rhs).ok_or(Error::IllPosedFeedback);
    let cy = solve(stack_cols(g.c(), &(-(dg * k.c()))))?;
    let dy = solve(dg.clone())?;
    let (ng, nk) = (g.n_states(), k.n_states());
    // u_G = r − Ck xk − Dk y.
    let mut ce = -(dk * &cy);
    ce.view_mut((0, ng), (k.n_outputs(), nk))
        .add_assign_from(&(-k.c()));
    let de = DMatrix::<f64>::identity(g.n_inputs(), g.n_inputs()) - dk * &dy;
    // xg⁺ = Ag xg + Bg u_G; xk⁺ = Ak xk + Bk y.
    let mut a = block_diag(g.a(), k.a());
    a.view_mut((0, 0), (ng, ng + nk))
        .add_assign_from(&(g.b() * &ce));
    a.view_mut((ng, 0), (nk, ng + nk))
        .add_assign_from(&(k.b() * &cy));
    let b = stack_rows(&(g.b() * de), &(k.b() * &dy));
    StateSpace::new(a, b, cy, dy, g.domain())
}

/// I − T for a square T.
fn one_minus_parts<T: TimeDomain>(t: &StateSpace<T>) -> Result<StateSpace<T>> {
    if t.n_inputs() != t.n_outputs() {
        return Err(Error::IncompatibleShapes {
            operation: "one_minus",
            left: shape(t),
            right: shape(t),
            requirement: "I − T needs a square system",
        });
    }
    let p = t.n_outputs();
    StateSpace::new(
        t.a().clone(),
        t.b().clone(),
        -t.c(),
        DMatrix::identity(p, p) - t.d(),
        t.domain(),
    )
}

macro_rules! interconnections {
    ($domain:ty, $check:expr) => {
        impl StateSpace<$domain> {
            /// The series connection `other · self` (self first): states [x_self; x_other].
            ///
            /// # Errors
            /// [`Error::IncompatibleShapes`] when `other`'s inputs are not `self`'s
            /// outputs; [`Error::SampleTimeMismatch`] in discrete time when the sample
            /// times differ.
            pub fn series(&self, other: &Self) -> Result<Self> {
                $check(self, other)?;
                series_parts(self, other)
            }

            /// The parallel connection `self + other`: states [x_self; x_other].
            ///
            /// # Errors
            /// [`Error::IncompatibleShapes`] when the shapes differ;
            /// [`Error::SampleTimeMismatch`] in discrete time when the sample times differ.
            pub fn parallel(&self, other: &Self) -> Result<Self> {
                $check(self, other)?;
                parallel_parts(self, other)
            }

            /// Negative feedback (I + self · other)⁻¹ · self, `other` in the return path
            /// (from `self`'s outputs to its inputs): states [x_self; x_other].
            ///
            /// # Errors
            /// [`Error::IncompatibleShapes`] when `other` is not m × p for a p × m `self`;
            /// [`Error::IllPosedFeedback`] when I + D_self·D_other is singular (smallest
            /// singular value at most p·ε·max(1, largest));
            /// [`Error::SampleTimeMismatch`] in discrete time when the sample times differ.
            pub fn feedback(&self, other: &Self) -> Result<Self> {
                $check(self, other)?;
                feedback_parts(self, other)
            }

            /// The complement I − self: the sensitivity S = I − T of a complementary
            /// sensitivity T.
            ///
            /// # Errors
            /// [`Error::IncompatibleShapes`] when `self` is not square.
            pub fn one_minus(&self) -> Result<Self> {
                one_minus_parts(self)
            }
        }
    };
}

interconnections!(
    Discrete,
    |g: &StateSpace<Discrete>, h: &StateSpace<Discrete>| {
        same_sample_time(g.sample_time(), h.sample_time())
    }
);
interconnections!(Continuous, |_: &StateSpace<Continuous>,
                               _: &StateSpace<Continuous>|
 -> Result<()> { Ok(()) });

trait AddAssignFrom {
    fn add_assign_from(&mut self, other: &DMatrix<f64>);
}

impl AddAssignFrom for nalgebra::DMatrixViewMut<'_, f64> {
    fn add_assign_from(&mut self, other: &DMatrix<f64>) {
        for j in 0..self.ncols() {
            for i in 0..self.nrows() {
                self[(i, j)] += other[(i, j)];
            }
        }
    }
}
