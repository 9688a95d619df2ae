//! The one place that builds a constrained DMC's QP for clarabel, for any number of
//! outputs and inputs.
//!
//! With ny outputs, nu inputs, horizons P and M, the moves stacked move by move (input
//! index fastest, column l·nu + j) and the predictions sample by sample (output index
//! fastest, row (t−1)·ny + i), the dynamic matrix A is P·ny × M·nu. Decision variables
//! z = [u(k), …, u(k+M−1), ε]: the planned inputs themselves (nu per move), the slack ε only
//! when an output is bounded. Writing the plan in inputs rather than moves makes the input
//! bounds single-entry rows and the rate bounds two-entry rows (instead of dense cumulative
//! sums), which keeps clarabel's KKT factor sparse. With the block difference matrix D
//! (ones on the diagonal, −1 one move below, for each input), Δu = D·u − E·u(k−1) (E the
//! first nu columns of the identity), Ã = A·D (its columns are impulse responses), the
//! prediction ŷ = g + Ã·u with g = f − A·E·u(k−1) (f the free response plus the offset) and
//! e = r − g, the cost ‖e − Ãu‖²_Q + ‖Du − E u(k−1)‖²_Λ + ρε² (Q = diag of the CV weights
//! over the horizon, Λ = diag of the move suppressions over the moves) equals, up to a
//! constant, 2·(½ zᵀ P z + cᵀ z) with P = blockdiag(ÃᵀQÃ + DᵀΛD, ρ) and
//! c = [−ÃᵀQe − EΛu(k−1), 0]; the factor 2 does not move the minimiser. The first moves are
//! Δu(k) = u(k) − u(k−1).
//!
//! Constraints are rows of A_qp z + s = b, s ≥ 0 (one nonnegative cone). The rows come in
//! blocks, in this order: input max (u_j ≤ u_max,j), input min, rate max
//! (u_j(k) ≤ u_j(k−1) + Δu_max,j, u_j(k+l) − u_j(k+l−1) ≤ Δu_max,j), rate min, output max
//! ((Ãu)_i − ε ≤ y_max,i − g_i), output min, and ε ≥ 0; within a block move by move (or
//! prediction by prediction), channel by channel. Only finite bounds get rows, so the
//! sparsity pattern is fixed at set-up; per step only c and b change, through `update_q`
//! and `update_b` with presolve off.
//!
//! Before a step calls clarabel it tries the last step's active set (module `active_set`),
//! which works with the Cholesky factor of the same Hessian.

use std::collections::HashMap;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;

use crate::active_set::ActiveSet;
use crate::checks::dot;
use crate::config::Bounds;
use crate::{Error, Result};

/// What a constrained DMC's QP is built from: the dynamic matrix in move coordinates, the
/// weights after the convention, and the bounds per channel.
pub(crate) struct QpSpec<'a> {
    /// A (P·ny × M·nu), A[(t−1)·ny + i, l·nu + j] = s_ij(t − l).
    pub(crate) dynamic_matrix: &'a DMatrix<f64>,
    /// The weight of each output's squared error (ny).
    pub(crate) cv_weights: &'a [f64],
    /// The weight of each input's squared move (nu).
    pub(crate) move_weights: &'a [f64],
    /// Hard bounds on each input (nu).
    pub(crate) input: &'a [Bounds],
    /// Hard bounds on each input's moves (nu).
    pub(crate) rate: &'a [Bounds],
    /// Soft bounds on each predicted output (ny), relaxed by one slack.
    pub(crate) output: &'a [Bounds],
    /// ρ, the slack's weight (used only when an output is bounded).
    pub(crate) output_slack_weight: f64,
}

/// The kind of a constraint row, in the order of the blocks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum RowKind {
    InputMax,
    InputMin,
    RateMax,
    RateMin,
    OutputMax,
    OutputMin,
    Slack,
}

/// One constraint row: its kind, the move l (or the prediction t − 1) and the channel it
/// bounds, and the bound's value (the right-hand side before the per-step part).
#[derive(Debug, Clone, Copy)]
struct Row {
    kind: RowKind,
    position: usize,
    channel: usize,
    bound: f64,
}

/// The rows of the QP with finite bounds, in block order (module documentation).
fn constraint_rows(spec: &QpSpec<'_>, m: usize, p: usize) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut block = |kind: RowKind, positions: usize, bounds: &[Bounds]| {
        for position in 0..positions {
            for (channel, b) in bounds.iter().enumerate() {
                let bound = match kind {
                    RowKind::InputMax | RowKind::RateMax | RowKind::OutputMax => b.max,
                    _ => b.min,
                };
                if bound.is_finite() {
                    rows.push(Row {
                        kind,
                        position,
                        channel,
                        bound,
                    });
                }
            }
        }
    };
    block(RowKind::InputMax, m, spec.input);
    block(RowKind::InputMin, m, spec.input);
    block(RowKind::RateMax, m, spec.rate);
    block(RowKind::RateMin, m, spec.rate);
    block(RowKind::OutputMax, p, spec.output);
    block(RowKind::OutputMin, p, spec.output);
    if spec.output.iter().any(Bounds::is_bounded) {
        rows.push(Row {
            kind: RowKind::Slack,
            position: 0,
            channel: 0,
            bound: 0.0,
        });
    }
    rows
}

/// The QP of one constrained DMC, set up once and updated in place at each control step.
pub(crate) struct QpProblem {
    solver: DefaultSolver<f64>,
    rows: Vec<Row>,
    n_outputs: usize,
    n_inputs: usize,
    control_horizon: usize,
    /// Per input its bounds (for the unconstrained plan's check).
    input: Vec<Bounds>,
    rate: Vec<Bounds>,
    /// Per output its bounds.
    output: Vec<Bounds>,
    /// ÃᵀQ, M·nu rows of length P·ny (row-major), for the linear term.
    weighted_input_dynamic_transpose: Vec<f64>,
    /// A·E, the first nu columns of the dynamic matrix, P·ny rows of nu (row-major).
    first_columns: Vec<f64>,
    /// Λ per input, for the linear term's u(k−1) part.
    move_weights: Vec<f64>,
    /// (AᵀQA + Λ)⁻¹AᵀQ, M·nu rows of length P·ny (row-major): the unconstrained plan's
    /// moves.
    full_gain: Vec<f64>,
    /// The dynamic matrix A, P·ny rows of length M·nu (row-major), for the plan's
    /// predictions.
    dynamic_rows: Vec<f64>,
    plan: Vec<f64>,
    /// The first moves Δu(k) of the last step (nu).
    first_moves: Vec<f64>,
    iterations: u32,
    linear_term: Vec<f64>,
    rhs: Vec<f64>,
    error: Vec<f64>,
    offset: Vec<f64>,
    /// The optimal active set of the last step, tried first at the next one (`None` when
    /// H could not be factored at set-up).
    active: Option<ActiveSet>,
}

impl std::fmt::Debug for QpProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpProblem")
            .field("n_outputs", &self.n_outputs)
            .field("n_inputs", &self.n_inputs)
            .field("n_variables", &self.linear_term.len())
            .field("n_rows", &self.rows.len())
            .finish_non_exhaustive()
    }
}

impl QpProblem {
    /// Sets the QP up for `spec`. The shapes are the caller's (validated) ones.
    pub(crate) fn new(spec: &QpSpec<'_>) -> Result<Self> {
        let (ny, nu) = (spec.cv_weights.len(), spec.move_weights.len());
        let a = spec.dynamic_matrix;
        let (p, m) = (a.nrows() / ny, a.ncols() / nu);
        let rows = constraint_rows(spec, m, p);
        let has_slack = rows.last().is_some_and(|r| r.kind == RowKind::Slack);
        let slack_weight = has_slack.then_some(spec.output_slack_weight);
        let input_dynamic = input_dynamic_matrix(a, nu);
        let q_rows: Vec<f64> = (0..p * ny).map(|row| spec.cv_weights[row % ny]).collect();
        let lambda: Vec<f64> = (0..m * nu).map(|col| spec.move_weights[col % nu]).collect();
        let hessian = input_hessian(&input_dynamic, &q_rows, &lambda, nu, slack_weight);
        let a_matrix = constraint_matrix(&rows, &input_dynamic, nu, ny, has_slack);
        let (shift, is_last_of_block) = row_succession(&rows, m, p);
        // The certificate is an optimisation: where H in input coordinates does not factor
        // (weights far apart), every step that needs it goes to clarabel.
        let active = ActiveSet::new(&hessian, &a_matrix, shift, is_last_of_block);
        let linear_term = vec![0.0; hessian.nrows()];
        let n_rows = rows.len();
        let mut problem = Self {
            solver: clarabel_solver(&hessian, &a_matrix, n_rows, &linear_term)?,
            rows,
            n_outputs: ny,
            n_inputs: nu,
            control_horizon: m,
            input: spec.input.to_vec(),
            rate: spec.rate.to_vec(),
            output: spec.output.to_vec(),
            weighted_input_dynamic_transpose: (0..m * nu)
                .flat_map(|j| (0..p * ny).map(move |i| (i, j)))
                .map(|(i, j)| q_rows[i] * input_dynamic[(i, j)])
                .collect(),
            first_columns: (0..p * ny)
                .flat_map(|i| (0..nu).map(move |j| (i, j)))
                .map(|(i, j)| a[(i, j)])
                .collect(),
            move_weights: spec.move_weights.to_vec(),
            full_gain: unconstrained_plan_gain(a, &q_rows, &lambda)?,
            dynamic_rows: (0..p * ny)
                .flat_map(|i| (0..m * nu).map(move |j| (i, j)))
                .map(|(i, j)| a[(i, j)])
                .collect(),
            plan: vec![0.0; m * nu],
            first_moves: vec![0.0; nu],
            iterations: 0,
            linear_term,
            rhs: vec![0.0; n_rows],
            error: vec![0.0; p * ny],
            offset: vec![0.0; p * ny],
            active,
        };
        problem.fill_constant_rhs();
        Ok(problem)
    }

    /// Rows whose right-hand side never changes: the input bounds, the rate bounds beyond
    /// the first move, and ε ≥ 0.
    fn fill_constant_rhs(&mut self) {
        for (rhs, row) in self.rhs.iter_mut().zip(&self.rows) {
            *rhs = match row.kind {
                RowKind::InputMax | RowKind::RateMax => row.bound,
                RowKind::InputMin | RowKind::RateMin => -row.bound,
                RowKind::OutputMax | RowKind::OutputMin | RowKind::Slack => 0.0,
            };
        }
    }

    /// The first moves Δu(k) (nu) of the last step that returned `Some` or `Ok`.
    pub(crate) fn first_moves(&self) -> &[f64] {
        &self.first_moves
    }

    /// When the unconstrained plan (all M moves of every input, their inputs and the P
    /// predicted outputs) satisfies every bound, its first moves (in
    /// [`QpProblem::first_moves`]) and `true`: it is then the QP's minimiser too (a
    /// feasible unconstrained minimiser of a convex problem is the constrained one, with
    /// ε = 0), so the law equals the unconstrained one and no solve is needed.
    pub(crate) fn feasible_unconstrained_move(
        &mut self,
        target: &[f64],
        free_response: &[f64],
        previous_input: &[f64],
    ) -> bool {
        let n_rows = target.len();
        let (nu, m) = (self.n_inputs, self.control_horizon);
        for i in 0..n_rows {
            self.error[i] = target[i] - free_response[i];
        }
        for j in 0..nu {
            let (rate, bounds) = (self.rate[j], self.input[j]);
            // The input after each move: u(k−1) plus the moves so far.
            let mut input = previous_input[j];
            for l in 0..m {
                let col = l * nu + j;
                let input_move = dot(
                    &self.full_gain[col * n_rows..(col + 1) * n_rows],
                    &self.error,
                );
                input += input_move;
                let inside = input_move >= rate.min
                    && input_move <= rate.max
                    && input >= bounds.min
                    && input <= bounds.max;
                if !inside {
                    return false;
                }
                self.plan[col] = input_move;
            }
        }
        if self.output.iter().any(Bounds::is_bounded) {
            let width = m * nu;
            for row in 0..n_rows {
                let predicted = free_response[row]
                    + dot(
                        &self.dynamic_rows[row * width..(row + 1) * width],
                        &self.plan,
                    );
                let bounds = self.output[row % self.n_outputs];
                if predicted.is_nan() || predicted < bounds.min || predicted > bounds.max {
                    return false;
                }
            }
        }
        self.iterations = 0;
        // No row is active at this step's optimum.
        if let Some(active) = self.active.as_mut() {
            active.clear();
        }
        self.first_moves.copy_from_slice(&self.plan[..nu]);
        true
    }

    /// Updates c and b for this step and solves; the first moves Δu(k) are then in
    /// [`QpProblem::first_moves`].
    ///
    /// With `try_active_set`, the last step's active set is tried first (see
    /// [`ActiveSet`]): when it is certified optimal no interior-point solve runs; and after
    /// a solve, the active set of clarabel's solution is certified on this QP and, when it
    /// passes, its exact minimiser replaces clarabel's solution. Without it the moves are
    /// clarabel's as it returns them.
    pub(crate) fn solve(
        &mut self,
        target: &[f64],
        free_response: &[f64],
        previous_input: &[f64],
        step_idx: usize,
        try_active_set: bool,
    ) -> Result<()> {
        let n_rows = target.len();
        let nu = self.n_inputs;
        // g = f − A·E·u(k−1) is the prediction's part that the plan u does not move.
        for i in 0..n_rows {
            self.offset[i] =
                free_response[i] - dot(&self.first_columns[i * nu..(i + 1) * nu], previous_input);
            self.error[i] = target[i] - self.offset[i];
        }
        for (col, c) in self.linear_term[..self.plan.len()].iter_mut().enumerate() {
            let row = &self.weighted_input_dynamic_transpose[col * n_rows..(col + 1) * n_rows];
            *c = -dot(row, &self.error);
        }
        for j in 0..nu {
            self.linear_term[j] -= self.move_weights[j] * previous_input[j];
        }
        for (rhs, row) in self.rhs.iter_mut().zip(&self.rows) {
            let g = || self.offset[row.position * self.n_outputs + row.channel];
            match row.kind {
                RowKind::RateMax if row.position == 0 => {
                    *rhs = row.bound + previous_input[row.channel];
                }
                RowKind::RateMin if row.position == 0 => {
                    *rhs = -row.bound - previous_input[row.channel];
                }
                RowKind::OutputMax => *rhs = row.bound - g(),
                RowKind::OutputMin => *rhs = g() - row.bound,
                _ => {}
            }
        }
        if try_active_set
            && let Some(active) = self.active.as_mut()
            && active.certify(&self.linear_term, &self.rhs)
        {
            self.iterations = 0;
            for j in 0..nu {
                self.first_moves[j] = active.z[j] - previous_input[j];
            }
            return Ok(());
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
        let solution = &self.solver.solution;
        // Clarabel stops within its tolerances of the optimum; the exact minimiser of the
        // active set it found replaces its solution when the KKT conditions prove it
        // optimal, so that the step's moves are the QP's to rounding (and equal
        // controllers fed equal data agree to rounding, not to clarabel's tolerance).
        if let Some(active) = self.active.as_mut() {
            if try_active_set
                && active.polish(&self.linear_term, &self.rhs, &solution.s, &solution.z)
            {
                for j in 0..nu {
                    self.first_moves[j] = active.z[j] - previous_input[j];
                }
                return Ok(());
            }
            active.set_from_solution(&solution.s, &solution.z);
        }
        for j in 0..nu {
            self.first_moves[j] = solution.x[j] - previous_input[j];
        }
        Ok(())
    }

    /// Iterations of the last step's solve (zero when no solve ran: the unconstrained plan
    /// was feasible, or the last active set was certified optimal).
    pub(crate) fn iterations(&self) -> u32 {
        self.iterations
    }
}

/// Adds to `out[(t−1)·stride]`, t = 1..P (P = `out.len()` / `stride`, rounded up), the
/// free response Σ_{n=1}^{N−1} (s_{min(n+t,N)} − s_n)·Δu(k−n) of one channel, from its step
/// response `step_response` = s_0, s_1, …, s_N and its past moves `window` = Δu(k−1), …,
/// Δu(k−N+1): the prediction without new moves.
///
/// The sum splits into Σ_{n ≤ N−t} s_{n+t}·Δu(k−n), a dot product with a shifted slice
/// of the step response, plus s_N times the sum of the moves older than N − t (grown by
/// one move per t), minus Σ_n s_n·Δu(k−n), which does not depend on t.
pub(crate) fn add_free_response(
    step_response: &[f64],
    window: &[f64],
    out: &mut [f64],
    stride: usize,
) {
    let n_moves = window.len();
    let s = step_response;
    let settled = s[n_moves + 1];
    let common = dot(&s[1..=n_moves], window);
    let mut old_moves = 0.0;
    let mut previous_direct = n_moves;
    for (idx, free) in out.iter_mut().step_by(stride).enumerate() {
        let t = idx + 1;
        // Moves with n + t ≤ N: n = 1..=min(N − t, N − 1); one fewer for each t until none.
        let direct = n_moves.min((n_moves + 1).saturating_sub(t));
        if direct < previous_direct {
            old_moves += window[direct];
            previous_direct = direct;
        }
        // Beyond N (t > N, possible when P > N) no move is direct and the slice start
        // would pass the end of the step response.
        let direct_sum = if direct > 0 {
            dot(&s[1 + t..1 + t + direct], &window[..direct])
        } else {
            0.0
        };
        *free = (*free - common) + direct_sum + settled * old_moves;
    }
}

/// For each row, the row of the same bound and channel one move (or prediction) earlier,
/// where it is in the next step's plan (`None` for the first move and the slack row), and
/// whether it is the last move (or prediction) of its block, which also stays active when
/// the plan shifts.
fn row_succession(rows: &[Row], m: usize, p: usize) -> (Vec<Option<usize>>, Vec<bool>) {
    let index: HashMap<(RowKind, usize, usize), usize> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| ((r.kind, r.position, r.channel), i))
        .collect();
    let shift = rows
        .iter()
        .map(|r| match (r.kind, r.position) {
            (RowKind::Slack, _) | (_, 0) => None,
            (kind, position) => index.get(&(kind, position - 1, r.channel)).copied(),
        })
        .collect();
    let is_last = rows
        .iter()
        .map(|r| match r.kind {
            RowKind::Slack => true,
            RowKind::OutputMax | RowKind::OutputMin => r.position + 1 == p,
            _ => r.position + 1 == m,
        })
        .collect();
    (shift, is_last)
}

/// Ã = A·D, the dynamic matrix in input coordinates: column l·nu + j is A_{l,j} −
/// A_{l+1,j}, the last move's columns A_{M−1,j}.
fn input_dynamic_matrix(a: &DMatrix<f64>, nu: usize) -> DMatrix<f64> {
    let width = a.ncols();
    DMatrix::from_fn(a.nrows(), width, |i, j| {
        if j + nu < width {
            a[(i, j)] - a[(i, j + nu)]
        } else {
            a[(i, j)]
        }
    })
}

/// The QP's Hessian blockdiag(ÃᵀQÃ + DᵀΛD, ρ), the slack's entry only with a slack;
/// `q_rows` holds Q's diagonal (P·ny), `lambda` Λ's (M·nu).
fn input_hessian(
    input_dynamic: &DMatrix<f64>,
    q_rows: &[f64],
    lambda: &[f64],
    nu: usize,
    slack_weight: Option<f64>,
) -> DMatrix<f64> {
    let width = input_dynamic.ncols();
    let mut difference = DMatrix::<f64>::identity(width, width);
    for col in nu..width {
        difference[(col, col - nu)] = -1.0;
    }
    let mut weighted = input_dynamic.clone();
    for (row, mut r) in weighted.row_iter_mut().enumerate() {
        r *= q_rows[row];
    }
    let mut weighted_difference = difference.clone();
    for (row, mut r) in weighted_difference.row_iter_mut().enumerate() {
        r *= lambda[row];
    }
    let h = input_dynamic.transpose() * weighted + difference.transpose() * weighted_difference;
    let n_vars = width + usize::from(slack_weight.is_some());
    let mut hessian = DMatrix::zeros(n_vars, n_vars);
    hessian.view_mut((0, 0), (width, width)).copy_from(&h);
    if let Some(rho) = slack_weight {
        hessian[(width, width)] = rho;
    }
    hessian
}

/// The upper triangle of the Hessian in clarabel's compressed-column form.
fn upper_triangle(hessian: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = hessian.nrows();
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..n {
        for i in 0..=j {
            if hessian[(i, j)] != 0.0 {
                rowval.push(i);
                nzval.push(hessian[(i, j)]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// A_qp column by column, rows ascending within each column (see the module
/// documentation for the rows).
fn constraint_matrix(
    rows: &[Row],
    input_dynamic: &DMatrix<f64>,
    nu: usize,
    ny: usize,
    has_slack: bool,
) -> CscMatrix<f64> {
    let width = input_dynamic.ncols();
    let n_vars = width + usize::from(has_slack);
    let mut columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n_vars];
    for (idx, row) in rows.iter().enumerate() {
        let col = row.position * nu + row.channel;
        match row.kind {
            RowKind::InputMax => columns[col].push((idx, 1.0)),
            RowKind::InputMin => columns[col].push((idx, -1.0)),
            RowKind::RateMax | RowKind::RateMin => {
                let sign = if row.kind == RowKind::RateMax {
                    1.0
                } else {
                    -1.0
                };
                columns[col].push((idx, sign));
                if row.position > 0 {
                    columns[col - nu].push((idx, -sign));
                }
            }
            RowKind::OutputMax | RowKind::OutputMin => {
                let sign = if row.kind == RowKind::OutputMax {
                    1.0
                } else {
                    -1.0
                };
                let prediction = row.position * ny + row.channel;
                for (c, column) in columns.iter_mut().enumerate().take(width) {
                    let value = input_dynamic[(prediction, c)];
                    if value != 0.0 {
                        column.push((idx, sign * value));
                    }
                }
                columns[width].push((idx, -1.0));
            }
            RowKind::Slack => columns[width].push((idx, -1.0)),
        }
    }
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for mut column in columns {
        column.sort_by_key(|&(row, _)| row);
        for (row, value) in column {
            rowval.push(row);
            nzval.push(value);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), n_vars, colptr, rowval, nzval)
}

/// Clarabel set up once on the QP's fixed pattern; c and b change per step.
fn clarabel_solver(
    hessian: &DMatrix<f64>,
    a_matrix: &CscMatrix<f64>,
    n_rows: usize,
    linear_term: &[f64],
) -> Result<DefaultSolver<f64>> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        // The KKT system has M + rows ≈ 40 unknowns and is solved directly to far better
        // than the 1e-8 tolerances; refinement cost a third of each solve (80 → 56 µs)
        // without changing the QP-vs-closed-form agreement (2e-9).
        .iterative_refinement_enable(false)
        .build()
        .map_err(|e| Error::QpSetup {
            message: e.to_string(),
        })?;
    let cones = [SupportedConeT::NonnegativeConeT(n_rows)];
    let rhs = vec![0.0; n_rows];
    DefaultSolver::new(
        &upper_triangle(hessian),
        linear_term,
        a_matrix,
        &rhs,
        &cones,
        settings,
    )
    .map_err(|e| Error::QpSetup {
        message: e.to_string(),
    })
}

/// (AᵀQA + Λ)⁻¹AᵀQ by a Cholesky solve, M·nu rows of length P·ny (row-major): the
/// unconstrained plan's moves.
fn unconstrained_plan_gain(a: &DMatrix<f64>, q_rows: &[f64], lambda: &[f64]) -> Result<Vec<f64>> {
    let (n_rows, width) = a.shape();
    let mut weighted_t = a.transpose();
    for (col, mut column) in weighted_t.column_iter_mut().enumerate() {
        column *= q_rows[col];
    }
    let mut h = &weighted_t * a;
    for d in 0..width {
        h[(d, d)] += lambda[d];
    }
    // The controller factored the same Hessian, so this succeeds; the error is kept rather
    // than a panic should the two roundings ever differ.
    let gain = h
        .cholesky()
        .ok_or(Error::WeightsOutOfRange {
            cv_weight_effective: q_rows.iter().copied().fold(f64::NAN, f64::max),
            move_suppression_effective: lambda.iter().copied().fold(f64::NAN, f64::min),
        })?
        .solve(&weighted_t);
    Ok((0..width)
        .flat_map(|j| (0..n_rows).map(move |i| (j, i)))
        .map(|(j, i)| gain[(j, i)])
        .collect())
}
