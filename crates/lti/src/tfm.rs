//! Transfer matrices: p × m elements, each a SISO transfer function with its own dead
//! time, and their compact state-space realisation.
//!
//! The SISO types do the work per element: validation is [`ContinuousTf::new`] and
//! [`DiscreteTf::new`], discretisation is [`ContinuousTf::zoh`], the inverse is
//! [`DiscreteTf::d2c`]. What this module adds is the shape, the error naming the element,
//! and the realisation of the whole matrix as one [`DiscreteSs`].

use nalgebra::DMatrix;

use crate::bounds::{MAX_DELAY_SAMPLES, MAX_DENSE_ORDER, check_order};
use crate::ss::{Discrete, DiscreteSs, StateSpace};
use crate::tf::{ContinuousTf, DiscreteTf};
use crate::{Error, Result};

/// The raw parts of a continuous element: (num, den, dead time), descending powers of s,
/// dead time in seconds.
pub type ContinuousElement = (Vec<f64>, Vec<f64>, f64);

/// The raw parts of a discrete element: (num, den, delay), ascending powers of z⁻¹, delay
/// in samples.
pub type DiscreteElement = (Vec<f64>, Vec<f64>, usize);

/// Wraps an element's error with its position.
fn at(row: usize, column: usize) -> impl Fn(Error) -> Error {
    move |source| Error::InvalidElement {
        row,
        column,
        source: Box::new(source),
    }
}

/// Checks that `rows` is a non-empty rectangle and flattens it row-major.
fn flatten<E>(rows: Vec<Vec<E>>) -> Result<(usize, usize, Vec<E>)> {
    let n_outputs = rows.len();
    let n_inputs = rows.first().map_or(0, Vec::len);
    if n_outputs == 0 || n_inputs == 0 {
        return Err(Error::EmptyTransferMatrix {
            n_outputs,
            n_inputs,
        });
    }
    if let Some((row, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != n_inputs) {
        return Err(Error::RaggedTransferMatrix {
            row,
            expected: n_inputs,
            found: r.len(),
        });
    }
    Ok((n_outputs, n_inputs, rows.into_iter().flatten().collect()))
}

/// Applies `f` to every element of a rectangle of raw parts, naming the element on error.
fn build<R, E>(rows: Vec<Vec<R>>, f: impl Fn(R) -> Result<E>) -> Result<Vec<Vec<E>>> {
    rows.into_iter()
        .enumerate()
        .map(|(i, row)| {
            row.into_iter()
                .enumerate()
                .map(|(j, raw)| f(raw).map_err(at(i, j)))
                .collect()
        })
        .collect()
}

/// The shape and the row-major elements of a transfer matrix, continuous or discrete.
#[derive(Debug, Clone, PartialEq)]
struct Grid<E> {
    n_outputs: usize,
    n_inputs: usize,
    elements: Vec<E>,
}

impl<E> Grid<E> {
    /// Element (i, j); panics out of the shape (an index out of it is a bug).
    #[track_caller]
    fn get(&self, i: usize, j: usize) -> &E {
        assert!(
            i < self.n_outputs && j < self.n_inputs,
            "element ({i}, {j}) of a {} × {} transfer matrix",
            self.n_outputs,
            self.n_inputs
        );
        &self.elements[i * self.n_inputs + j]
    }

    /// Each element through `f`, a failure naming the element's row and column.
    fn try_map<F>(&self, f: impl Fn(&E) -> Result<F>) -> Result<Grid<F>> {
        let elements = self
            .elements
            .iter()
            .enumerate()
            .map(|(index, e)| f(e).map_err(at(index / self.n_inputs, index % self.n_inputs)))
            .collect::<Result<_>>()?;
        Ok(Grid {
            n_outputs: self.n_outputs,
            n_inputs: self.n_inputs,
            elements,
        })
    }

    /// The p × m matrix of `f` applied to each element.
    fn matrix(&self, f: impl Fn(&E) -> f64) -> DMatrix<f64> {
        DMatrix::from_fn(self.n_outputs, self.n_inputs, |i, j| f(self.get(i, j)))
    }
}

/// A continuous transfer matrix G(s): p outputs × m inputs, element (i, j) a proper
/// [`ContinuousTf`] num_ij(s)/den_ij(s)·e^(−θ_ij s) with its own dead time θ_ij in seconds.
///
/// Elements are stored row-major; a SISO [`ContinuousTf`] is the 1 × 1 case
/// (`ContinuousTfm::try_from(g)`).
///
/// # Example
/// The Wood–Berry column (minutes), discretised at 1 min and realised in 14 states:
/// ```
/// use nomsens_lti::ContinuousTfm;
///
/// let g = ContinuousTfm::from_parts(vec![
///     vec![(vec![12.8], vec![16.7, 1.0], 1.0), (vec![-18.9], vec![21.0, 1.0], 3.0)],
///     vec![(vec![6.6], vec![10.9, 1.0], 7.0), (vec![-19.4], vec![14.4, 1.0], 3.0)],
/// ])?;
/// let h = g.zoh(1.0)?;
/// assert_eq!(h.element(1, 0).delay(), 8); // 7 min of dead time and the hold's sample
/// let sys = h.to_ss()?;
/// assert_eq!((sys.n_outputs(), sys.n_inputs(), sys.n_states()), (2, 2, 14));
/// assert!((h.dc_gain()[(0, 1)] + 18.9).abs() < 1e-12);
/// # Ok::<(), nomsens_lti::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousTfm {
    grid: Grid<ContinuousTf>,
}

impl ContinuousTfm {
    /// A transfer matrix from its rows of elements.
    ///
    /// Fails with [`Error::EmptyTransferMatrix`] when there is no row or no column,
    /// [`Error::RaggedTransferMatrix`] when rows differ in length, and
    /// [`Error::InvalidElement`] wrapping [`Error::Improper`] for an improper element
    /// (coefficients and dead times are already valid in a [`ContinuousTf`]).
    pub fn new(rows: Vec<Vec<ContinuousTf>>) -> Result<Self> {
        let (n_outputs, n_inputs, elements) = flatten(rows)?;
        for (index, g) in elements.iter().enumerate() {
            if !g.is_proper() {
                return Err(at(index / n_inputs, index % n_inputs)(Error::Improper {
                    num_degree: g.num().len() - 1,
                    den_degree: g.order(),
                }));
            }
        }
        Ok(Self {
            grid: Grid {
                n_outputs,
                n_inputs,
                elements,
            },
        })
    }

    /// A transfer matrix from raw parts: element (i, j) is `(num, den, dead_time)`,
    /// descending powers of s, dead time in seconds.
    ///
    /// Every check of [`ContinuousTf::new`] and [`ContinuousTf::with_dead_time`] is made per
    /// element, and a failure is [`Error::InvalidElement`] with the element's row and
    /// column and the SISO error as `source` (for example [`Error::NonFinite`],
    /// [`Error::ZeroPolynomial`], [`Error::InvalidDeadTime`]); then as [`ContinuousTfm::new`].
    pub fn from_parts(rows: Vec<Vec<ContinuousElement>>) -> Result<Self> {
        flatten(
            rows.iter()
                .map(|r| r.iter().collect())
                .collect::<Vec<Vec<_>>>(),
        )?;
        Self::new(build(rows, |(num, den, dead_time)| {
            ContinuousTf::new(num, den)?.with_dead_time(dead_time)
        })?)
    }

    /// (outputs, inputs) = (p, m).
    pub fn shape(&self) -> (usize, usize) {
        (self.grid.n_outputs, self.grid.n_inputs)
    }
    /// Number of outputs p (rows).
    pub fn n_outputs(&self) -> usize {
        self.grid.n_outputs
    }
    /// Number of inputs m (columns).
    pub fn n_inputs(&self) -> usize {
        self.grid.n_inputs
    }

    /// Element (i, j): from input j to output i.
    ///
    /// # Panics
    /// When i ≥ p or j ≥ m (an index out of [`ContinuousTfm::shape`] is a bug).
    #[track_caller]
    pub fn element(&self, i: usize, j: usize) -> &ContinuousTf {
        self.grid.get(i, j)
    }

    /// The elements row-major: (0, 0), (0, 1), …
    pub fn elements(&self) -> &[ContinuousTf] {
        &self.grid.elements
    }

    /// The steady-state gain matrix G(0), p × m (infinite entries for integrators).
    pub fn dc_gain(&self) -> DMatrix<f64> {
        self.grid.matrix(|element| element.dc_gain())
    }

    /// Exact ZOH discretisation element by element ([`ContinuousTf::zoh`]), fractional
    /// dead times included; an element's failure is [`Error::InvalidElement`], an invalid
    /// sample time [`Error::InvalidSampleTime`] itself.
    pub fn zoh(&self, sample_time: f64) -> Result<DiscreteTfm> {
        let domain = Discrete::new(sample_time)?;
        Ok(DiscreteTfm {
            grid: self.grid.try_map(|g| g.zoh(sample_time))?,
            domain,
        })
    }
}

impl TryFrom<ContinuousTf> for ContinuousTfm {
    type Error = Error;
    /// The 1 × 1 matrix; fails when the transfer function is improper.
    fn try_from(g: ContinuousTf) -> Result<Self> {
        Self::new(vec![vec![g]])
    }
}

/// A discrete transfer matrix H(z): p outputs × m inputs, element (i, j) a [`DiscreteTf`]
/// z^(−d_ij)·num_ij(z⁻¹)/den_ij(z⁻¹) with its own whole-sample delay d_ij, all at one
/// sample time.
///
/// Elements are stored row-major; a SISO [`DiscreteTf`] is the 1 × 1 case
/// (`DiscreteTfm::from(h)`).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteTfm {
    grid: Grid<DiscreteTf>,
    domain: Discrete,
}

impl DiscreteTfm {
    /// A transfer matrix from its rows of elements.
    ///
    /// Fails with [`Error::EmptyTransferMatrix`], [`Error::RaggedTransferMatrix`], and
    /// [`Error::InvalidElement`] wrapping [`Error::SampleTimeMismatch`] (against element
    /// (0, 0)) or [`Error::DelayTooLongSamples`] (above [`MAX_DELAY_SAMPLES`]).
    pub fn new(rows: Vec<Vec<DiscreteTf>>) -> Result<Self> {
        let (n_outputs, n_inputs, elements) = flatten(rows)?;
        let domain = elements[0].domain();
        for (index, h) in elements.iter().enumerate() {
            let err = at(index / n_inputs, index % n_inputs);
            if h.sample_time() != domain.sample_time() {
                return Err(err(Error::SampleTimeMismatch {
                    left: domain.sample_time(),
                    right: h.sample_time(),
                }));
            }
            if h.delay() > MAX_DELAY_SAMPLES {
                return Err(err(Error::DelayTooLongSamples {
                    delay: h.delay(),
                    max: MAX_DELAY_SAMPLES,
                }));
            }
        }
        Ok(Self {
            grid: Grid {
                n_outputs,
                n_inputs,
                elements,
            },
            domain,
        })
    }

    /// A compact realisation: each nonzero element realised ([`DiscreteTfm::to_ss`] of it
    /// alone) and reduced ([`StateSpace::minreal`] at `tol` / 2), each row's reduced
    /// elements side by side and reduced again at `tol` / 2, and the rows' states side by
    /// side (C block-diagonal by rows). Element by element, so that no realisation holds
    /// more than one element's states: an FIR element of N coefficients (a DMC's
    /// step-response model) has N of its own, which [`DiscreteTfm::to_ss`] would hold
    /// for every element of a row. The impulse response of each row stays within about
    /// `tol` (ℓ1, relative) of the row's.
    ///
    /// A row with an integrating element (one pole at z = 1, [`DiscreteTf::rate`]) is
    /// realised as its rates, (1 − z⁻¹) times each element (an integrating element's rate,
    /// another's numerator differenced), reduced as above, followed by one integrator of
    /// the row's output: the reduction then works on a stable row, and the row's one
    /// integrator is exact.
    ///
    /// # Errors
    /// As [`StateSpace::minreal`] per element and per row ([`Error::InvalidTolerance`],
    /// [`Error::OrderTooHigh`] for an element above [`MAX_DENSE_ORDER`] states).
    pub fn compact_ss(&self, tol: f64) -> Result<DiscreteSs> {
        let (p, m) = self.shape();
        let half = tol / 2.0;
        // The states of one-output `parts` side by side, over `inputs` inputs and `outputs`
        // outputs: each part's inputs the columns listed, its output the row given.
        let stack = |parts: &[(DiscreteSs, Vec<usize>, usize)], inputs: usize, outputs: usize| {
            let n: usize = parts.iter().map(|(ss, _, _)| ss.n_states()).sum();
            let (mut a, mut b, mut c) = (
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, inputs),
                DMatrix::zeros(outputs, n),
            );
            let mut at = 0;
            for (ss, columns, row) in parts {
                let k = ss.n_states();
                a.view_mut((at, at), (k, k)).copy_from(ss.a());
                for (from, &to) in columns.iter().enumerate() {
                    b.view_mut((at, to), (k, 1)).copy_from(&ss.b().column(from));
                }
                c.view_mut((*row, at), (1, k)).copy_from(&ss.c().row(0));
                at += k;
            }
            StateSpace::new(a, b, c, DMatrix::zeros(outputs, inputs), self.domain)
        };
        let integrating: Vec<bool> = (0..p)
            .map(|i| (0..m).any(|j| self.element(i, j).rate().is_some()))
            .collect();
        let rated = self.with_rates(&integrating);
        let mut rows = Vec::with_capacity(p);
        for i in 0..p {
            let integrating = integrating[i];
            let mut elements = Vec::with_capacity(m);
            for j in 0..m {
                let g = rated.element(i, j);
                if g.num().iter().all(|&v| v == 0.0) {
                    continue;
                }
                let element = Self::new(vec![vec![g.clone()]])?.to_ss()?.minreal(half)?;
                elements.push((element, vec![j], 0));
            }
            let row = stack(&elements, m, 1)?.minreal(half)?;
            let row = match integrating {
                true => with_output_integrator(&row)?,
                false => row,
            };
            rows.push((row, (0..m).collect::<Vec<usize>>(), i));
        }
        stack(&rows, m, p)
    }

    /// A transfer matrix from raw parts: element (i, j) is `(num, den, delay)`, ascending
    /// powers of z⁻¹, delay in samples, all at `sample_time` seconds.
    ///
    /// Every check of [`DiscreteTf::new`] is made per element, and a failure is
    /// [`Error::InvalidElement`] with the element's row and column and the SISO error as
    /// `source`; then as [`DiscreteTfm::new`]. An invalid sample time is
    /// [`Error::InvalidSampleTime`] itself.
    pub fn from_parts(rows: Vec<Vec<DiscreteElement>>, sample_time: f64) -> Result<Self> {
        Discrete::new(sample_time)?;
        flatten(
            rows.iter()
                .map(|r| r.iter().collect())
                .collect::<Vec<Vec<_>>>(),
        )?;
        Self::new(build(rows, |(num, den, delay)| {
            if delay > MAX_DELAY_SAMPLES {
                return Err(Error::DelayTooLongSamples {
                    delay,
                    max: MAX_DELAY_SAMPLES,
                });
            }
            Ok(DiscreteTf::new(num, den, sample_time)?.with_delay(delay))
        })?)
    }

    /// (outputs, inputs) = (p, m).
    pub fn shape(&self) -> (usize, usize) {
        (self.grid.n_outputs, self.grid.n_inputs)
    }
    /// Number of outputs p (rows).
    pub fn n_outputs(&self) -> usize {
        self.grid.n_outputs
    }
    /// Number of inputs m (columns).
    pub fn n_inputs(&self) -> usize {
        self.grid.n_inputs
    }
    /// The sample time in seconds, common to all elements.
    pub fn sample_time(&self) -> f64 {
        self.domain.sample_time()
    }
    /// The time domain.
    pub fn domain(&self) -> Discrete {
        self.domain
    }

    /// Element (i, j): from input j to output i.
    ///
    /// # Panics
    /// When i ≥ p or j ≥ m (an index out of [`DiscreteTfm::shape`] is a bug).
    #[track_caller]
    pub fn element(&self, i: usize, j: usize) -> &DiscreteTf {
        self.grid.get(i, j)
    }

    /// The rows marked in `rows` (one flag per output) as their rates, (1 − z⁻¹) times
    /// each element: an integrating element's [`DiscreteTf::rate`], another's numerator
    /// differenced ([`DiscreteTf::differenced`]); the other rows as they are. A level's
    /// row in its rates settles.
    pub fn with_rates(&self, rows: &[bool]) -> Self {
        let mut out = self.clone();
        let m = self.shape().1;
        for (k, element) in out.grid.elements.iter_mut().enumerate() {
            if rows.get(k / m).copied().unwrap_or(false) {
                *element = element.rate().unwrap_or_else(|| element.differenced());
            }
        }
        out
    }

    /// The elements row-major: (0, 0), (0, 1), …
    pub fn elements(&self) -> &[DiscreteTf] {
        &self.grid.elements
    }

    /// The steady-state gain matrix H(1), p × m (infinite entries for integrators).
    pub fn dc_gain(&self) -> DMatrix<f64> {
        self.grid.matrix(|element| element.dc_gain())
    }

    /// The inverse ZOH element by element ([`DiscreteTf::d2c`]); an element's failure is
    /// [`Error::InvalidElement`].
    pub fn d2c(&self) -> Result<ContinuousTfm> {
        Ok(ContinuousTfm {
            grid: self.grid.try_map(DiscreteTf::d2c)?,
        })
    }

    /// Simulates element by element from rest: `u` has one row per sample and one column
    /// per input, the result one row per sample and one column per output,
    /// y_i = Σ_j H_ij·u_j, each element by [`DiscreteTf::filter_into`] (delay by shifting,
    /// no allocation per sample).
    pub fn filter(&self, u: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        if u.ncols() != self.grid.n_inputs {
            return Err(Error::ShapeMismatch {
                field: "u",
                expected: (u.nrows(), self.grid.n_inputs),
                found: u.shape(),
            });
        }
        crate::error::check_finite("u", u.as_slice())?;
        let n = u.nrows();
        let mut y = DMatrix::zeros(n, self.grid.n_outputs);
        let mut part = vec![0.0; n];
        let mut state = Vec::new();
        for i in 0..self.grid.n_outputs {
            for j in 0..self.grid.n_inputs {
                let h = self.element(i, j);
                state.clear();
                state.resize(h.order(), 0.0);
                h.filter_into(u.column(j).as_slice(), &mut part, &mut state)?;
                let mut yi = y.column_mut(i);
                for (acc, v) in yi.iter_mut().zip(&part) {
                    *acc += v;
                }
            }
        }
        Ok(y)
    }

    /// The compact realisation as one [`DiscreteSs`] (p outputs, m inputs, D = H(∞)).
    ///
    /// # Structure
    /// Per input j one shift register, shared by every element of column j (per
    /// manipulated variable, not per element): r₁(k+1) = u_j(k), r_l(k+1) = r_(l−1)(k), so
    /// r_l(k) = u_j(k − l). Element (i, j), normalised (leading numerator zeros in the
    /// delay), with n_b numerator and n_a denominator coefficients and delay d, is realised
    /// in observer form ([`DiscreteTf::to_observer_ss`]) with t = min(d, n_a − n_b) samples
    /// of its delay inside (free: that realisation has n_a − 1 states either way) and reads
    /// the register at tap d − t (u_j itself at tap 0). The observer form's A and C depend
    /// on the denominator alone, so the elements of one row with the same denominator
    /// share one block when their realisations have the same order (y_i = x₁ + Σ_j D_ij·u_j, each element adding its B column from its
    /// own tap): a row whose elements share a time constant costs its order once, not
    /// once per input. The register of column j is as long as its deepest tap; zero
    /// elements get no states. The states are the registers, column by column, then the
    /// blocks, row by row.
    ///
    /// So the order is Σ_j max_i (d_ij − t_ij) + Σ_i Σ_(distinct den in row i) (n_a − 1)
    /// for strictly proper dynamic elements: the delay common to a column costs its length
    /// once, and whatever extra delay one element has over the column's shortest costs no
    /// more than that element's own delay line would. Fails with [`Error::OrderTooHigh`]
    /// above [`MAX_DENSE_ORDER`] states.
    pub fn to_ss(&self) -> Result<DiscreteSs> {
        let (p, m) = self.shape();
        let mut registers = vec![0usize; m];
        // Per row, blocks of (realisation of the first element, members (column, tap, B, D)).
        let mut rows: Vec<Vec<RowBlock>> = Vec::with_capacity(p);
        for i in 0..p {
            let mut blocks: Vec<RowBlock> = Vec::new();
            for j in 0..m {
                let h = self.element(i, j).normalized();
                if h.num().iter().all(|&c| c == 0.0) {
                    continue;
                }
                let (nb, na) = (h.num().len(), h.den().len());
                let inside = h.delay().min(na.saturating_sub(nb));
                let tap = h.delay() - inside;
                registers[j] = registers[j].max(tap);
                let rational = DiscreteTf::new(h.num().to_vec(), h.den().to_vec(), h.sample_time())
                    .map_err(at(i, j))?
                    .with_delay(inside);
                let sys = rational.to_observer_ss().map_err(at(i, j))?;
                let member = (j, tap, sys.b().clone(), sys.d()[(0, 0)]);
                // A numerator longer than the denominator (an FIR element) sets its own order.
                let same = |block: &&mut RowBlock| {
                    block.den == h.den() && block.a.nrows() == sys.n_states()
                };
                match blocks.iter_mut().find(same) {
                    Some(block) => block.members.push(member),
                    None => blocks.push(RowBlock {
                        den: h.den().to_vec(),
                        a: sys.a().clone(),
                        c: sys.c().clone(),
                        members: vec![member],
                    }),
                }
            }
            rows.push(blocks);
        }
        let n_register: usize = registers
            .iter()
            .fold(0usize, |acc, r| acc.saturating_add(*r));
        let n = rows
            .iter()
            .flatten()
            .fold(n_register, |acc, block| acc.saturating_add(block.a.nrows()));
        check_order("a transfer-matrix realisation", n, MAX_DENSE_ORDER)?;
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, m);
        let mut c = DMatrix::zeros(p, n);
        let mut d = DMatrix::zeros(p, m);
        let mut register_start = vec![0usize; m];
        let mut offset = 0;
        for (j, &register) in registers.iter().enumerate() {
            register_start[j] = offset;
            if register > 0 {
                b[(offset, j)] = 1.0;
                for l in 1..register {
                    a[(offset + l, offset + l - 1)] = 1.0;
                }
            }
            offset += register;
        }
        for (i, blocks) in rows.iter().enumerate() {
            for block in blocks {
                let ne = block.a.nrows();
                a.view_mut((offset, offset), (ne, ne)).copy_from(&block.a);
                c.view_mut((i, offset), (1, ne)).copy_from(&block.c);
                for (j, tap, be, de) in &block.members {
                    if *tap == 0 {
                        b.view_mut((offset, *j), (ne, 1)).copy_from(be);
                        d[(i, *j)] += de;
                    } else {
                        // The register state r_tap = u_j(k − tap) is the element's input.
                        let source = register_start[*j] + tap - 1;
                        a.view_mut((offset, source), (ne, 1)).copy_from(be);
                        c[(i, source)] += de;
                    }
                }
                offset += ne;
            }
        }
        StateSpace::new(a, b, c, d, self.domain)
    }
}

/// The elements of one row that share a denominator, realised by one observer-form block
/// (A and C from the denominator; per member its column, tap, B column and D).
struct RowBlock {
    den: Vec<f64>,
    a: DMatrix<f64>,
    c: DMatrix<f64>,
    members: Vec<(usize, usize, DMatrix<f64>, f64)>,
}

impl From<DiscreteTf> for DiscreteTfm {
    /// The 1 × 1 matrix.
    fn from(h: DiscreteTf) -> Self {
        Self {
            domain: h.domain(),
            grid: Grid {
                n_outputs: 1,
                n_inputs: 1,
                elements: vec![h],
            },
        }
    }
}

/// (1 − z⁻¹)⁻¹ after the one-output, strictly proper `row`: y(t) = w(t) + y′(t) with
/// w(t + 1) = w(t) + y′(t), y′ = C·x the row's output, so states [x; w].
fn with_output_integrator(row: &DiscreteSs) -> Result<DiscreteSs> {
    let (n, m) = (row.n_states(), row.n_inputs());
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n)).copy_from(row.a());
    a.view_mut((n, 0), (1, n)).copy_from(row.c());
    a[(n, n)] = 1.0;
    let mut b = DMatrix::zeros(n + 1, m);
    b.view_mut((0, 0), (n, m)).copy_from(row.b());
    let mut c = DMatrix::zeros(1, n + 1);
    c.view_mut((0, 0), (1, n)).copy_from(row.c());
    c[(0, n)] = 1.0;
    StateSpace::new(a, b, c, DMatrix::zeros(1, m), row.domain())
}
