//! The one place that builds the constrained DMC's QP for clarabel.
//!
//! Decision variables z = [u(k), …, u(k+M−1), ε]: the planned inputs themselves, the slack
//! ε only when the output is bounded. Writing the plan in inputs rather than moves makes the
//! input bounds single-entry rows and the rate bounds two-entry rows (instead of dense
//! cumulative sums), which keeps clarabel's KKT factor sparse. With the difference matrix D
//! (ones on the diagonal, −1 below), Δu = D·u − e₁·u(k−1), Ã = A·D (its columns are impulse
//! responses), the prediction ŷ = g + Ã·u with g = f − a₀·u(k−1) (f the free response plus
//! the offset, a₀ the first column of A) and e = r − g, the cost
//! q‖e − Ãu‖² + λ‖Du − e₁u(k−1)‖² + ρε² equals, up to a constant, 2·(½ zᵀ P z + cᵀ z) with
//! P = blockdiag(q ÃᵀÃ + λ DᵀD, ρ) and c = [−q Ãᵀe − λ e₁ u(k−1), 0]; the factor 2 does not
//! move the minimiser. The first move is Δu(k) = u(k) − u(k−1).
//!
//! Constraints are rows of A_qp z + s = b, s ≥ 0 (one nonnegative cone, rows in this order):
//! input max (u_j ≤ u_max), input min, rate max (u_0 ≤ u(k−1) + Δu_max, u_j − u_{j−1} ≤ Δu_max),
//! rate min, output max ((Ãu)_i − ε ≤ y_max − g_i), output min, and ε ≥ 0. Only finite bounds
//! get rows, so the sparsity pattern is fixed at set-up; per step only c and b change,
//! through `update_q` and `update_b` with presolve off.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::config::Constraints;
use nalgebra::DMatrix;

use crate::dmc::{Dmc, dot};
use crate::{Error, Result};

/// Row offsets of each constraint block; `None` for an absent block.
#[derive(Debug, Clone, Copy)]
struct RowLayout {
    input_max: Option<usize>,
    input_min: Option<usize>,
    rate_max: Option<usize>,
    rate_min: Option<usize>,
    output_max: Option<usize>,
    output_min: Option<usize>,
    slack: Option<usize>,
    n_rows: usize,
}

impl RowLayout {
    fn new(constraints: &Constraints, m: usize, p: usize) -> Self {
        let mut next = 0;
        let mut block = |present: bool, len: usize| {
            if present {
                let start = next;
                next += len;
                Some(start)
            } else {
                None
            }
        };
        let input_max = block(constraints.input.has_max(), m);
        let input_min = block(constraints.input.has_min(), m);
        let rate_max = block(constraints.rate.has_max(), m);
        let rate_min = block(constraints.rate.has_min(), m);
        let output_max = block(constraints.output.has_max(), p);
        let output_min = block(constraints.output.has_min(), p);
        let slack = block(constraints.output.is_bounded(), 1);
        Self {
            input_max,
            input_min,
            rate_max,
            rate_min,
            output_max,
            output_min,
            slack,
            n_rows: next,
        }
    }
}

/// The QP of one constrained DMC, set up once and updated in place at each control step.
pub(crate) struct QpProblem {
    solver: DefaultSolver<f64>,
    constraints: Constraints,
    layout: RowLayout,
    /// q·Ãᵀ, M rows of length P (row-major), for the linear term.
    weighted_input_dynamic_transpose: Vec<f64>,
    /// a₀, the first column of the dynamic matrix (the step response s_1..s_P).
    first_column: Vec<f64>,
    /// λ, for the linear term's u(k−1) part.
    move_weight: f64,
    /// (q AᵀA + λI)⁻¹ q Aᵀ, M rows of length P (row-major): the unconstrained plan's moves.
    full_gain: Vec<f64>,
    /// The dynamic matrix A, P rows of length M (row-major), for the plan's predictions.
    dynamic_rows: Vec<f64>,
    plan: Vec<f64>,
    iterations: u32,
    /// Free-response matrix Φ, P rows of length N−1 (row-major): Φ[i−1][n−1] = s_{min(n+i,N)} − s_n.
    free_response_matrix: Vec<f64>,
    linear_term: Vec<f64>,
    rhs: Vec<f64>,
    error: Vec<f64>,
    offset: Vec<f64>,
}

impl std::fmt::Debug for QpProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpProblem")
            .field("constraints", &self.constraints)
            .field("n_variables", &self.linear_term.len())
            .field("n_rows", &self.layout.n_rows)
            .finish_non_exhaustive()
    }
}

impl QpProblem {
    pub(crate) fn new(dmc: &Dmc, constraints: &Constraints) -> Result<Self> {
        let p = dmc.prediction_horizon();
        let m = dmc.control_horizon();
        let n_moves = dmc.model_horizon() - 1;
        let layout = RowLayout::new(constraints, m, p);
        let has_slack = layout.slack.is_some();
        let n_vars = m + usize::from(has_slack);
        let a = dmc.dynamic_matrix();
        let q = dmc.cv_weight_effective();

        // Ã = A·D: column j is A_j − A_{j+1}, the last column A_{M−1}.
        let input_dynamic = DMatrix::from_fn(p, m, |i, j| {
            if j + 1 < m {
                a[(i, j)] - a[(i, j + 1)]
            } else {
                a[(i, j)]
            }
        });
        let lambda = dmc.move_weight_effective();
        let mut difference = DMatrix::<f64>::identity(m, m);
        for j in 1..m {
            difference[(j, j - 1)] = -1.0;
        }
        let h = input_dynamic.transpose() * &input_dynamic * q
            + difference.transpose() * &difference * lambda;

        // P: upper triangle of blockdiag(H, ρ), column by column.
        let mut p_colptr = vec![0];
        let mut p_rowval = Vec::new();
        let mut p_nzval = Vec::new();
        for j in 0..m {
            for i in 0..=j {
                if h[(i, j)] != 0.0 {
                    p_rowval.push(i);
                    p_nzval.push(h[(i, j)]);
                }
            }
            p_colptr.push(p_rowval.len());
        }
        if has_slack {
            p_rowval.push(m);
            p_nzval.push(constraints.output_slack_weight);
            p_colptr.push(p_rowval.len());
        }
        let p_matrix = CscMatrix::new(n_vars, n_vars, p_colptr, p_rowval, p_nzval);

        // A_qp column by column, rows ascending within each column.
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..m {
            let mut push = |row: usize, value: f64| {
                rowval.push(row);
                nzval.push(value);
            };
            if let Some(start) = layout.input_max {
                push(start + j, 1.0);
            }
            if let Some(start) = layout.input_min {
                push(start + j, -1.0);
            }
            for (start, sign) in [(layout.rate_max, 1.0), (layout.rate_min, -1.0)] {
                if let Some(start) = start {
                    push(start + j, sign);
                    if j + 1 < m {
                        push(start + j + 1, -sign);
                    }
                }
            }
            for (start, sign) in [(layout.output_max, 1.0), (layout.output_min, -1.0)] {
                if let Some(start) = start {
                    for i in 0..p {
                        if input_dynamic[(i, j)] != 0.0 {
                            push(start + i, sign * input_dynamic[(i, j)]);
                        }
                    }
                }
            }
            colptr.push(rowval.len());
        }
        if has_slack {
            for start in [layout.output_max, layout.output_min].into_iter().flatten() {
                for i in 0..p {
                    rowval.push(start + i);
                    nzval.push(-1.0);
                }
            }
            rowval.push(
                layout
                    .slack
                    .expect("slack row exists with the slack variable"),
            );
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        let a_matrix = CscMatrix::new(layout.n_rows, n_vars, colptr, rowval, nzval);

        let weighted_input_dynamic_transpose = (0..m)
            .flat_map(|j| (0..p).map(move |i| (i, j)))
            .map(|(i, j)| q * input_dynamic[(i, j)])
            .collect();
        let first_column = (0..p).map(|i| a[(i, 0)]).collect();
        let free_response_matrix = (1..=p)
            .flat_map(|i| (1..=n_moves).map(move |lag| (i, lag)))
            .map(|(i, lag)| dmc.step_at(lag + i) - dmc.step_at(lag))
            .collect();

        let linear_term = vec![0.0; n_vars];
        let mut problem = Self {
            solver: {
                let settings = DefaultSettingsBuilder::default()
                    .verbose(false)
                    .presolve_enable(false)
                    // The KKT system has M + rows ≈ 40 unknowns and is solved directly to far
                    // better than the 1e-8 tolerances; refinement cost a third of each solve
                    // (80 → 56 µs) without changing the QP-vs-closed-form agreement (2e-9).
                    .iterative_refinement_enable(false)
                    .build()
                    .map_err(|e| Error::QpSetup {
                        message: e.to_string(),
                    })?;
                let cones = [SupportedConeT::NonnegativeConeT(layout.n_rows)];
                let rhs = vec![0.0; layout.n_rows];
                DefaultSolver::new(&p_matrix, &linear_term, &a_matrix, &rhs, &cones, settings)
                    .map_err(|e| Error::QpSetup {
                        message: e.to_string(),
                    })?
            },
            constraints: *constraints,
            layout,
            weighted_input_dynamic_transpose,
            first_column,
            move_weight: lambda,
            full_gain: {
                let h = a.transpose() * a * q + DMatrix::identity(m, m) * lambda;
                // Dmc::new factored the same Hessian, so this succeeds; the error is kept
                // rather than a panic should the two roundings ever differ.
                let gain = h
                    .cholesky()
                    .ok_or(Error::WeightsOutOfRange {
                        cv_weight_effective: q,
                        move_suppression_effective: lambda,
                    })?
                    .solve(&(a.transpose() * q));
                (0..m)
                    .flat_map(|j| (0..p).map(move |i| (j, i)))
                    .map(|(j, i)| gain[(j, i)])
                    .collect()
            },
            dynamic_rows: (0..p)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .map(|(i, j)| a[(i, j)])
                .collect(),
            plan: vec![0.0; m],
            iterations: 0,
            free_response_matrix,
            linear_term,
            rhs: vec![0.0; layout.n_rows],
            error: vec![0.0; p],
            offset: vec![0.0; p],
        };
        problem.fill_constant_rhs();
        Ok(problem)
    }

    /// Rows whose right-hand side never changes: the input bounds, the rate bounds beyond
    /// the first move, and ε ≥ 0.
    fn fill_constant_rhs(&mut self) {
        let m = self.weighted_input_dynamic_transpose.len() / self.error.len();
        let bounds = self.constraints;
        if let Some(start) = self.layout.input_max {
            self.rhs[start..start + m].fill(bounds.input.max);
        }
        if let Some(start) = self.layout.input_min {
            self.rhs[start..start + m].fill(-bounds.input.min);
        }
        if let Some(start) = self.layout.rate_max {
            self.rhs[start..start + m].fill(bounds.rate.max);
        }
        if let Some(start) = self.layout.rate_min {
            self.rhs[start..start + m].fill(-bounds.rate.min);
        }
        if let Some(start) = self.layout.slack {
            self.rhs[start] = 0.0;
        }
    }

    /// f_i = offset_level + Σ_n Φ[i][n]·Δu(k−n), i = 1..P: the prediction without new moves.
    pub(crate) fn predict_free_response(&self, window: &[f64], offset_level: f64, out: &mut [f64]) {
        let n_moves = window.len();
        for (i, free) in out.iter_mut().enumerate() {
            let row = &self.free_response_matrix[i * n_moves..(i + 1) * n_moves];
            *free = offset_level + dot(row, window);
        }
    }

    /// The unconstrained plan's first move when the whole plan (all M moves, their inputs and
    /// the P predicted outputs) satisfies every bound: it is then the QP's minimiser too (a
    /// feasible unconstrained minimiser of a convex problem is the constrained one, with
    /// ε = 0), so the law equals the unconstrained one exactly and no solve is needed.
    pub(crate) fn feasible_unconstrained_move(
        &mut self,
        target: &[f64],
        free_response: &[f64],
        previous_input: f64,
    ) -> Option<f64> {
        let p = target.len();
        let m = self.plan.len();
        for i in 0..p {
            self.error[i] = target[i] - free_response[i];
        }
        let bounds = self.constraints;
        let mut input = previous_input;
        for j in 0..m {
            let input_move = dot(&self.full_gain[j * p..(j + 1) * p], &self.error);
            input += input_move;
            let inside = input_move >= bounds.rate.min
                && input_move <= bounds.rate.max
                && input >= bounds.input.min
                && input <= bounds.input.max;
            if !inside {
                return None;
            }
            self.plan[j] = input_move;
        }
        if bounds.output.is_bounded() {
            for i in 0..p {
                let predicted =
                    free_response[i] + dot(&self.dynamic_rows[i * m..(i + 1) * m], &self.plan);
                if predicted.is_nan()
                    || predicted < bounds.output.min
                    || predicted > bounds.output.max
                {
                    return None;
                }
            }
        }
        self.iterations = 0;
        Some(self.plan[0])
    }

    /// Updates c and b for this step, solves, and returns the first move Δu(k).
    pub(crate) fn solve(
        &mut self,
        dmc: &Dmc,
        target: &[f64],
        free_response: &[f64],
        previous_input: f64,
        step_idx: usize,
    ) -> Result<f64> {
        let p = dmc.prediction_horizon();
        let m = dmc.control_horizon();
        // g = f − a₀·u(k−1) is the prediction's part that the plan u does not move.
        for i in 0..p {
            self.offset[i] = free_response[i] - self.first_column[i] * previous_input;
            self.error[i] = target[i] - self.offset[i];
        }
        for j in 0..m {
            let row = &self.weighted_input_dynamic_transpose[j * p..(j + 1) * p];
            self.linear_term[j] = -dot(row, &self.error);
        }
        self.linear_term[0] -= self.move_weight * previous_input;
        let bounds = self.constraints;
        if let Some(start) = self.layout.rate_max {
            self.rhs[start] = bounds.rate.max + previous_input;
        }
        if let Some(start) = self.layout.rate_min {
            self.rhs[start] = -bounds.rate.min - previous_input;
        }
        if let Some(start) = self.layout.output_max {
            for i in 0..p {
                self.rhs[start + i] = bounds.output.max - self.offset[i];
            }
        }
        if let Some(start) = self.layout.output_min {
            for i in 0..p {
                self.rhs[start + i] = self.offset[i] - bounds.output.min;
            }
        }
        let update_failed = |e: clarabel::solver::DataUpdateError| Error::QpSetup {
            message: e.to_string(),
        };
        self.solver
            .update_q(&self.linear_term)
            .map_err(update_failed)?;
        self.solver.update_b(&self.rhs).map_err(update_failed)?;
        self.solver.solve();
        let status = self.solver.solution.status;
        if status != SolverStatus::Solved {
            return Err(Error::QpFailed { step_idx, status });
        }
        self.iterations = self.solver.solution.iterations;
        Ok(self.solver.solution.x[0] - previous_input)
    }

    /// Iterations of the last step's solve (zero when the unconstrained plan was feasible).
    pub(crate) fn iterations(&self) -> u32 {
        self.iterations
    }
}
