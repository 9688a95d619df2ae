//! The active-set certificate of a constrained DMC step: the last step's optimal active
//! set, shifted by one move and corrected by single-row changes, accepted only when the
//! QP's KKT conditions hold, so that most steps with active bounds need no interior-point
//! solve.
//!
//! H is used through its Cholesky factor L (H = L Lᵀ), computed once at set-up: with
//! y_j = L⁻¹ g_j for the working set's rows g_j, the Schur complement is
//! S = G_W H⁻¹ G_Wᵀ = YᵀY and H⁻¹ g_j = L⁻ᵀ y_j, so no inverse is formed and each step's
//! work is triangular solves into buffers reserved at set-up.

use clarabel::algebra::CscMatrix;
use nalgebra::DMatrix;

use crate::checks::dot;

/// The last step's active set and the dense data to certify it at the next step.
///
/// At an optimum of the convex QP min ½zᵀHz + cᵀz s.t. Gz ≤ b with active rows W, the
/// KKT conditions H z + c + G_Wᵀλ = 0, G_W z = b_W, λ ≥ 0 and G z ≤ b hold, and they are
/// sufficient: a z satisfying them is the minimiser (H is positive definite, so it is the
/// only one). Consecutive control steps mostly share their active set (an input held at a
/// bound over a transient), so solving that equality-constrained system for the last W
/// (k ≤ n unknowns, n = M·nu plus the slack, by the Schur complement G_W H⁻¹ G_Wᵀ) and
/// checking the conditions either proves the step's optimum without an interior-point
/// solve, or fails and the step goes to clarabel, whose solution then gives the next W.
pub(crate) struct ActiveSet {
    /// H and its lower Cholesky factor L (H = L Lᵀ), n × n row-major.
    hessian: Vec<f64>,
    cholesky: Vec<f64>,
    /// G, one row of n entries per constraint row (row-major).
    rows: Vec<f64>,
    n_vars: usize,
    /// Indices of the active rows (at most n; empty when unknown or degenerate).
    active: Vec<usize>,
    /// The working set while certifying.
    work: Vec<usize>,
    /// For each row, the row of the same bound one move (or prediction) earlier: where
    /// it is in the next step's plan; `None` for a block's first row and the slack row.
    shift: Vec<Option<usize>>,
    /// Whether a row is the last of its block (the last move or prediction), which also
    /// stays active when the plan shifts.
    is_last_of_block: Vec<bool>,
    /// Workspace: z, z0 = −H⁻¹c, Y = L⁻¹G_Wᵀ and H⁻¹G_Wᵀ (k columns of n each), the
    /// Schur complement's Cholesky factor (k × k), and λ.
    pub(crate) z: Vec<f64>,
    z0: Vec<f64>,
    forward: Vec<f64>,
    hinv_gt: Vec<f64>,
    schur: Vec<f64>,
    lambda: Vec<f64>,
}

/// Working-set changes tried before a step goes to clarabel.
const ACTIVE_SET_TRIES: usize = 12;

/// Primal feasibility of the certified point: G z ≤ b + this × (1 + |b|).
const CERTIFY_PRIMAL_TOLERANCE: f64 = 1e-10;
/// Dual feasibility: λ ≥ −this × max(1, max |λ|).
const CERTIFY_DUAL_TOLERANCE: f64 = 1e-10;

impl ActiveSet {
    /// The certificate's data, or `None` when H does not factor in floating point (the
    /// weights far apart): every step that needs a solve then goes to clarabel.
    pub(crate) fn new(
        hessian: &DMatrix<f64>,
        a_matrix: &CscMatrix<f64>,
        shift: Vec<Option<usize>>,
        is_last_of_block: Vec<bool>,
    ) -> Option<Self> {
        let n = hessian.nrows();
        let factor = hessian.clone().cholesky()?.l();
        let mut rows = vec![0.0; a_matrix.m * n];
        for col in 0..a_matrix.n {
            for idx in a_matrix.colptr[col]..a_matrix.colptr[col + 1] {
                rows[a_matrix.rowval[idx] * n + col] = a_matrix.nzval[idx];
            }
        }
        Some(Self {
            hessian: (0..n * n).map(|i| hessian[(i / n, i % n)]).collect(),
            cholesky: (0..n * n).map(|i| factor[(i / n, i % n)]).collect(),
            rows,
            n_vars: n,
            active: Vec::with_capacity(2 * n),
            work: Vec::with_capacity(4 * n + ACTIVE_SET_TRIES),
            shift,
            is_last_of_block,
            z: vec![0.0; n],
            z0: vec![0.0; n],
            forward: vec![0.0; n * n],
            hinv_gt: vec![0.0; n * n],
            schur: vec![0.0; n * n],
            lambda: vec![0.0; n],
        })
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.rows[i * self.n_vars..(i + 1) * self.n_vars]
    }

    /// Solves the equality-constrained QP on the working set (rows `self.work`) from the
    /// unconstrained minimiser `self.z0` = −H⁻¹c, dropping
    /// rows that depend on earlier ones (a degenerate vertex); z in `self.z`, λ in
    /// `self.lambda` (in working-set order). `false` when the system cannot be solved.
    fn solve_working_set(&mut self, b: &[f64]) -> bool {
        let n = self.n_vars;
        // y_j = L⁻¹ g_j and H⁻¹ g_j = L⁻ᵀ y_j. A row whose Cholesky pivot of
        // S = G_W H⁻¹ G_Wᵀ = YᵀY vanishes is a combination of the rows before it and is dropped.
        let mut j = 0;
        while j < self.work.len() {
            if j == n {
                // n independent rows fix z; any further row depends on them.
                self.work.truncate(n);
                break;
            }
            let row_j = self.work[j];
            let y_j = &mut self.forward[j * n..(j + 1) * n];
            y_j.copy_from_slice(&self.rows[row_j * n..(row_j + 1) * n]);
            solve_lower(&self.cholesky, y_j);
            let h_j = &mut self.hinv_gt[j * n..(j + 1) * n];
            h_j.copy_from_slice(y_j);
            solve_lower_transposed(&self.cholesky, h_j);
            // Row j of S's Cholesky factor (row-major, stride n): off-diagonal entries,
            // then the pivot, whose vanishing (relative to S_jj) marks a dependent row.
            let y_j = &self.forward[j * n..(j + 1) * n];
            for p in 0..j {
                let mut v = dot(&self.forward[p * n..(p + 1) * n], y_j);
                for q in 0..p {
                    v -= self.schur[j * n + q] * self.schur[p * n + q];
                }
                self.schur[j * n + p] = v / self.schur[p * n + p];
            }
            let diagonal = dot(y_j, y_j);
            let pivot = diagonal - (0..j).map(|q| self.schur[j * n + q].powi(2)).sum::<f64>();
            if pivot > 1e-10 * diagonal && pivot.is_finite() {
                self.schur[j * n + j] = pivot.sqrt();
                j += 1;
            } else {
                // Rows after j move up; their columns of Y and H⁻¹G_Wᵀ are recomputed.
                self.work.remove(j);
            }
        }
        let k = self.work.len();
        // S λ = G_W z0 − b_W by the two triangular solves.
        for a in 0..k {
            let row_a = self.work[a];
            let mut v = dot(&self.rows[row_a * n..(row_a + 1) * n], &self.z0) - b[row_a];
            for q in 0..a {
                v -= self.schur[a * n + q] * self.lambda[q];
            }
            self.lambda[a] = v / self.schur[a * n + a];
        }
        for a in (0..k).rev() {
            let mut v = self.lambda[a];
            for q in a + 1..k {
                v -= self.schur[q * n + a] * self.lambda[q];
            }
            self.lambda[a] = v / self.schur[a * n + a];
        }
        // z = z0 − H⁻¹G_Wᵀλ.
        self.z.copy_from_slice(&self.z0);
        for a in 0..k {
            let l = self.lambda[a];
            for i in 0..n {
                self.z[i] -= self.hinv_gt[a * n + i] * l;
            }
        }
        self.z
            .iter()
            .chain(&self.lambda[..k])
            .all(|v| v.is_finite())
    }

    /// The QP's minimiser for linear term `c` and right-hand side `b` (in `self.z`), found
    /// from the last step's active set shifted by one move and corrected by at most
    /// [`ACTIVE_SET_TRIES`] single-row changes (drop the most negative multiplier, else
    /// add the most violated row), and accepted only when it satisfies the KKT conditions
    /// (see [`ActiveSet`]); `false` sends the step to clarabel.
    pub(crate) fn certify(&mut self, c: &[f64], b: &[f64]) -> bool {
        // The plan one step later: move j's rows become move j − 1's, the last move's stay.
        self.work.clear();
        for &row in &self.active {
            if let Some(shifted) = self.shift[row] {
                self.work.push(shifted);
            }
            if self.is_last_of_block[row] {
                self.work.push(row);
            }
        }
        self.certify_working_set(c, b)
    }

    /// The QP's minimiser for `c` and `b` (in `self.z`) from the active set of an
    /// interior-point solution of this very QP (rows whose dual exceeds their slack),
    /// corrected and accepted as in [`ActiveSet::certify`]: the solution polished to the
    /// exact minimiser of its active set, where the interior point stops at its
    /// tolerance. `false` keeps the interior-point solution.
    pub(crate) fn polish(&mut self, c: &[f64], b: &[f64], slacks: &[f64], duals: &[f64]) -> bool {
        self.set_from_solution(slacks, duals);
        self.work.clear();
        self.work.extend_from_slice(&self.active);
        self.certify_working_set(c, b)
    }

    /// [`ActiveSet::certify`] from the working set in `self.work`.
    fn certify_working_set(&mut self, c: &[f64], b: &[f64]) -> bool {
        self.work.sort_unstable();
        self.work.dedup();
        // z0 = −H⁻¹c = −L⁻ᵀ L⁻¹ c.
        for (z, &ci) in self.z0.iter_mut().zip(c) {
            *z = -ci;
        }
        solve_lower(&self.cholesky, &mut self.z0);
        solve_lower_transposed(&self.cholesky, &mut self.z0);
        for _ in 0..ACTIVE_SET_TRIES {
            if !self.solve_working_set(b) {
                return false;
            }
            let k = self.work.len();
            let lambda_scale = self.lambda[..k].iter().fold(1.0f64, |m, l| m.max(l.abs()));
            let (most_negative, _) = self.lambda[..k].iter().enumerate().fold(
                (None, -CERTIFY_DUAL_TOLERANCE * lambda_scale),
                |best, (i, &l)| {
                    if l < best.1 { (Some(i), l) } else { best }
                },
            );
            if let Some(i) = most_negative {
                self.work.remove(i);
                continue;
            }
            let mut worst: Option<(usize, f64)> = None;
            for i in 0..b.len() {
                let excess = (dot(self.row(i), &self.z) - b[i]) / (1.0 + b[i].abs());
                if excess > CERTIFY_PRIMAL_TOLERANCE && worst.is_none_or(|(_, w)| excess > w) {
                    worst = Some((i, excess));
                }
            }
            match worst {
                None if self.residuals_small(c, b) => {
                    self.active.clear();
                    self.active.extend_from_slice(&self.work);
                    return true;
                }
                // (Within the capacity reserved at set-up: no allocation per step.)
                Some((i, _)) if self.work.len() < self.work.capacity() => {
                    let at = self.work.partition_point(|&r| r < i);
                    self.work.insert(at, i);
                }
                Some(_) | None => return false,
            }
        }
        false
    }

    /// The rest of the KKT conditions, checked directly rather than trusted to the solves
    /// through L and an S that may be ill conditioned: G_W z = b_W and H z + c + G_Wᵀλ = 0,
    /// each to the primal tolerance relative to its terms' size.
    fn residuals_small(&self, c: &[f64], b: &[f64]) -> bool {
        let n = self.n_vars;
        let equal = self.work.iter().all(|&i| {
            let gz = dot(self.row(i), &self.z);
            (gz - b[i]).abs() <= CERTIFY_PRIMAL_TOLERANCE * (1.0 + b[i].abs() + gz.abs())
        });
        equal
            && (0..n).all(|i| {
                let (mut v, mut size) = (c[i], c[i].abs());
                for (j, &hij) in self.hessian[i * n..(i + 1) * n].iter().enumerate() {
                    v += hij * self.z[j];
                    size += (hij * self.z[j]).abs();
                }
                for (a, &row) in self.work.iter().enumerate() {
                    let term = self.rows[row * n + i] * self.lambda[a];
                    v += term;
                    size += term.abs();
                }
                v.abs() <= CERTIFY_PRIMAL_TOLERANCE * (1.0 + size)
            })
    }

    /// The active set of an interior-point solution: the rows whose dual exceeds the slack
    /// (at a degenerate vertex more than n; the dependent ones are dropped when solving).
    pub(crate) fn set_from_solution(&mut self, slacks: &[f64], duals: &[f64]) {
        self.active.clear();
        for (i, (&s, &z)) in slacks.iter().zip(duals).enumerate() {
            if z > s && self.active.len() < 2 * self.n_vars {
                self.active.push(i);
            }
        }
    }

    /// Forgets the active set: no row is active at this step's optimum.
    pub(crate) fn clear(&mut self) {
        self.active.clear();
    }
}

/// Solves L x = b in place, L lower triangular, n × n row-major (n = b.len()).
fn solve_lower(l: &[f64], b: &mut [f64]) {
    let n = b.len();
    for i in 0..n {
        let row = &l[i * n..(i + 1) * n];
        let v = b[i] - dot(&row[..i], &b[..i]);
        b[i] = v / row[i];
    }
}

/// Solves Lᵀ x = b in place, L lower triangular, n × n row-major (n = b.len()).
fn solve_lower_transposed(l: &[f64], b: &mut [f64]) {
    let n = b.len();
    for i in (0..n).rev() {
        b[i] /= l[i * n + i];
        let v = b[i];
        // Column i of L below the diagonal is row i of Lᵀ right of it.
        for k in 0..i {
            b[k] -= l[i * n + k] * v;
        }
    }
}
