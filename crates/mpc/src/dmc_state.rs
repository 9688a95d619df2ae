//! The mutable part of a running DMC, [`MimoDmcState`].

use crate::feedforward::DvMemory;
use crate::qp::QpProblem;
use crate::window_products::ProductsAhead;

/// The mutable part of a running [`crate::MimoDmc`]: past moves per input, the held inputs,
/// the filtered-bias estimates and, for a constrained controller, the QP solver. Made by
/// [`crate::MimoDmc::new_state`].
#[derive(Debug)]
pub struct MimoDmcState {
    /// Per input j a doubled ring buffer of its N − 1 past moves at
    /// `j·2(N−1) + head ..`, Δu_j(k−1) first, contiguous so that no product wraps around.
    pub(crate) past_moves: Vec<f64>,
    pub(crate) n_past: usize,
    pub(crate) head: usize,
    pub(crate) input: Vec<f64>,
    pub(crate) input_move: Vec<f64>,
    pub(crate) step_idx: usize,
    /// The filtered bias's d(k−1) per CV (zero for the plain bias).
    pub(crate) disturbance: Vec<f64>,
    /// Workspace: the level each prediction starts from (ny).
    pub(crate) level: Vec<f64>,
    /// Workspace: the truncated model's output ŷ(k) of the filtered bias (ny).
    pub(crate) model_output: Vec<f64>,
    /// Workspace: the past-move term Σ_j Σ_n g_j(n)·Δu_j(k−n) of the law (nu).
    pub(crate) past_term: Vec<f64>,
    /// The next step's past-move term (nu) and truncated model output (ny, with the
    /// filtered bias) without their newest moves, computed ahead.
    pub(crate) past_term_ahead: ProductsAhead,
    pub(crate) model_output_ahead: ProductsAhead,
    pub(crate) qp: Option<QpProblem>,
    /// The free response and the target over the horizon (P·ny, output index fastest),
    /// of a constrained step or a zone step.
    pub(crate) free_response: Vec<f64>,
    pub(crate) target: Vec<f64>,
    /// With preview, r(k+1..k+P) (P·ny, sample by sample); empty without.
    pub(crate) reference: Vec<f64>,
    /// The measured disturbances' memory (empty without DVs).
    pub(crate) dv: DvMemory,
}

impl MimoDmcState {
    /// A state at rest with the given sizes.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        nu: usize,
        ny: usize,
        n_past: usize,
        past_term_ahead: ProductsAhead,
        model_output_ahead: ProductsAhead,
        qp: Option<QpProblem>,
        stacked: usize,
        reference: usize,
    ) -> Self {
        Self {
            past_moves: vec![0.0; nu * 2 * n_past],
            n_past,
            head: 0,
            input: vec![0.0; nu],
            input_move: vec![0.0; nu],
            step_idx: 0,
            disturbance: vec![0.0; ny],
            level: vec![0.0; ny],
            model_output: vec![0.0; ny],
            past_term: vec![0.0; nu],
            past_term_ahead,
            model_output_ahead,
            qp,
            free_response: vec![0.0; stacked],
            target: vec![0.0; stacked],
            reference: vec![0.0; reference],
            dv: DvMemory::default(),
        }
    }

    /// The state with the DVs' memory `dv`.
    pub(crate) fn with_disturbances(mut self, dv: DvMemory) -> Self {
        self.dv = dv;
        self
    }

    /// Whether this state has the sizes of a controller with `n_past` past moves, `nu`
    /// inputs, `ny` outputs and a preview of `reference` values, and a QP exactly when
    /// `constrained`.
    #[inline]
    pub(crate) fn fits(
        &self,
        n_past: usize,
        nu: usize,
        ny: usize,
        reference: usize,
        constrained: bool,
    ) -> bool {
        self.n_past == n_past
            && self.input.len() == nu
            && self.level.len() == ny
            && self.reference.len() == reference
            && self.qp.is_some() == constrained
    }

    /// The inputs held now, u(k−1) before a step and u(k) after it.
    pub fn input(&self) -> &[f64] {
        &self.input
    }
    /// The moves Δu(k) of the last step.
    pub fn last_move(&self) -> &[f64] {
        &self.input_move
    }
    /// The filtered bias's estimate d(k−1) per CV (zeros for the plain bias).
    pub fn disturbance_estimate(&self) -> &[f64] {
        &self.disturbance
    }
    /// Steps taken.
    pub fn n_steps(&self) -> usize {
        self.step_idx
    }
    /// The interior-point iterations of the last step's QP solve: zero when no solve was
    /// needed (the unconstrained plan was feasible, or the last active set was certified
    /// optimal), `None` for an unconstrained controller or before the first step.
    pub fn qp_iterations(&self) -> Option<u32> {
        self.qp
            .as_ref()
            .filter(|_| self.step_idx > 0)
            .map(QpProblem::iterations)
    }

    /// Applies the moves Δu(k) in `input_move`: u(k) = u(k−1) + Δu(k), and Δu(k) becomes
    /// the newest past move.
    #[inline]
    pub(crate) fn push_moves(&mut self) {
        let len = self.n_past;
        if len > 0 {
            self.head = if self.head == 0 {
                len - 1
            } else {
                self.head - 1
            };
        }
        for (j, &input_move) in self.input_move.iter().enumerate() {
            self.input[j] += input_move;
            if len > 0 {
                let base = j * 2 * len + self.head;
                self.past_moves[base] = input_move;
                self.past_moves[base + len] = input_move;
            }
        }
    }

    /// Replaces the inputs the last step applied by the recorded ones (controller replay):
    /// for each MV whose recorded u_j(k) (`recorded`) differs from the computed one,
    /// u_j(k) = recorded and Δu_j(k) = recorded − `recorded_previous` (the recorded
    /// u_j(k−1)), so that the next step starts from the memory of the recorded inputs.
    ///
    /// An MV whose recorded input equals the computed one is left as it is: the move the
    /// step stored is kept bit for bit, which makes a replay of the controller's own data
    /// exact rather than exact to rounding. The filtered-bias estimate d(k) is not
    /// touched: the step formed it from ŷ(k), which depends on the inputs up to k − 1 only.
    pub(crate) fn overwrite_last_input(&mut self, recorded_previous: &[f64], recorded: &[f64]) {
        let len = self.n_past;
        for j in 0..self.input.len() {
            if recorded[j] == self.input[j] {
                continue;
            }
            let input_move = recorded[j] - recorded_previous[j];
            if len > 0 {
                let base = j * 2 * len + self.head;
                self.past_moves[base] = input_move;
                self.past_moves[base + len] = input_move;
            }
            self.input[j] = recorded[j];
            self.input_move[j] = input_move;
        }
    }
}
