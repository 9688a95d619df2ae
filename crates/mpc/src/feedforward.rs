//! The measured disturbances (DVs) of a DMC: their channels of the model and the
//! feedforward they give the law.
//!
//! A DV d_v is measured but not manipulated. With sd_iv(n) the step coefficients of the
//! channel from DV v to CV i (sd_iv(0) = 0, held at sd_iv(N) beyond N), its moves up to
//! and including the current one enter the free response as the MVs' past moves do,
//!
//! f_i(k+t) += Σ_v Σ_{n=0}^{N−1} (sd_iv(n+t) − sd_iv(n))·Δd_v(k−n),
//!
//! the newest move Δd_v(k) included, since d(k) is measured before u(k) is computed (the
//! future DV is held at d(k)). The unconstrained law's moves are (AᵀQA + Λ)⁻¹AᵀQ·(r − f),
//! so the feedforward subtracts
//!
//! Σ_v Σ_{n=0}^{N−1} gd_v(n)[a]·Δd_v(k−n),  gd_v(n)[a] = Σ_t Σ_i K[a, (t−1)·ny + i]·(sd_iv(n+t) − sd_iv(n)),
//!
//! from Δu_a(k); the filtered bias's truncated model output gains
//! Σ_v sd_iv(N)·d_v(k−1) + Σ_{n=1}^{N−1} (sd_iv(n) − sd_iv(N))·Δd_v(k−n).
//!
//! No path runs from y to the DVs' memory, so the feedforward leaves the feedback loop,
//! and with it S0 and T_r, as they are: the nominal loop of a DMC with DVs is that of the
//! DMC without them (docs/method.md §2). A DV in deviation variables starts at rest,
//! d(−1) = 0, as the MVs do.

use nalgebra::DMatrix;
use nomsens_lti::DiscreteTfm;

use crate::dmc_checks::step_table;

/// The DV channels' step coefficients and the law's feedforward gains.
#[derive(Debug, Clone)]
pub(crate) struct Feedforward {
    n_disturbances: usize,
    n_outputs: usize,
    n_inputs: usize,
    model_horizon: usize,
    prediction_horizon: usize,
    /// sd_iv(0..=N) at `(i·nd + v)·(N + 1) + n`.
    steps: Vec<f64>,
    /// gd_v(n)[a] at `(a·nd + v)·N + n`, n = 0..N − 1.
    law: Vec<f64>,
}

impl Feedforward {
    /// The feedforward of `model` (ny × nd, the DV channels) for a DMC of model horizon
    /// `model_horizon`, prediction horizon `prediction_horizon` and first-move gain `gain`
    /// (nu × P·ny).
    pub(crate) fn new(
        model: &DiscreteTfm,
        model_horizon: usize,
        prediction_horizon: usize,
        gain: &DMatrix<f64>,
    ) -> Self {
        let (ny, nd) = model.shape();
        let nu = gain.nrows();
        let n = model_horizon;
        let steps = step_table(model, n);
        let s = |i: usize, v: usize, idx: usize| steps[(i * nd + v) * (n + 1) + idx.min(n)];
        let mut law = vec![0.0; nu * nd * n];
        for a in 0..nu {
            for v in 0..nd {
                for lag in 0..n {
                    let mut acc = 0.0;
                    for t in 1..=prediction_horizon {
                        for i in 0..ny {
                            acc += gain[(a, (t - 1) * ny + i)] * (s(i, v, lag + t) - s(i, v, lag));
                        }
                    }
                    law[(a * nd + v) * n + lag] = acc;
                }
            }
        }
        Self {
            n_disturbances: nd,
            n_outputs: ny,
            n_inputs: nu,
            model_horizon: n,
            prediction_horizon,
            steps,
            law,
        }
    }

    /// The number of DVs.
    pub(crate) fn n_disturbances(&self) -> usize {
        self.n_disturbances
    }

    /// sd_iv(n).
    fn step(&self, output: usize, disturbance: usize, n: usize) -> f64 {
        let len = self.model_horizon + 1;
        self.steps[(output * self.n_disturbances + disturbance) * len + n.min(self.model_horizon)]
    }

    /// Takes d(k) into the memory: Δd(k) = d(k) − d(k−1) becomes the newest move.
    pub(crate) fn measure(&self, memory: &mut DvMemory, disturbance: &[f64]) {
        let n = self.model_horizon;
        memory.head = if memory.head == 0 {
            n - 1
        } else {
            memory.head - 1
        };
        for (v, &d) in disturbance.iter().enumerate() {
            memory.moves[v * n + memory.head] = d - memory.current[v];
            memory.previous[v] = memory.current[v];
            memory.current[v] = d;
        }
    }

    /// Takes d(k) = 0 for every DV into the memory (the nominal loop's realisation, whose
    /// DVs rest).
    pub(crate) fn measure_zero(&self, memory: &mut DvMemory) {
        let n = self.model_horizon;
        memory.head = if memory.head == 0 {
            n - 1
        } else {
            memory.head - 1
        };
        for v in 0..self.n_disturbances {
            memory.moves[v * n + memory.head] = -memory.current[v];
            memory.previous[v] = memory.current[v];
            memory.current[v] = 0.0;
        }
    }

    /// Δd_v(k − lag) from the memory after [`Feedforward::measure`] of d(k).
    fn past(&self, memory: &DvMemory, v: usize, lag: usize) -> f64 {
        let n = self.model_horizon;
        let at = memory.head + lag;
        memory.moves[v * n + if at >= n { at - n } else { at }]
    }

    /// Subtracts the feedforward Σ_v Σ_n gd_v(n)·Δd_v(k−n) from the moves `input_move`.
    pub(crate) fn subtract_from_moves(&self, memory: &DvMemory, input_move: &mut [f64]) {
        let (nd, n) = (self.n_disturbances, self.model_horizon);
        for (a, input_move) in input_move.iter_mut().enumerate().take(self.n_inputs) {
            let mut acc = 0.0;
            for v in 0..nd {
                let row = &self.law[(a * nd + v) * n..(a * nd + v + 1) * n];
                for (lag, &g) in row.iter().enumerate() {
                    acc += g * self.past(memory, v, lag);
                }
            }
            *input_move -= acc;
        }
    }

    /// Adds the DVs' part of the truncated model's output ŷ(k) to `model_output` (ny).
    pub(crate) fn add_to_model_output(&self, memory: &DvMemory, model_output: &mut [f64]) {
        let n = self.model_horizon;
        for (i, out) in model_output.iter_mut().enumerate().take(self.n_outputs) {
            for v in 0..self.n_disturbances {
                let settled = self.step(i, v, n);
                let mut acc = settled * memory.previous[v];
                for lag in 1..n {
                    acc += (self.step(i, v, lag) - settled) * self.past(memory, v, lag);
                }
                *out += acc;
            }
        }
    }

    /// Adds the DVs' moves to the free response over the horizon (P·ny, output index
    /// fastest).
    pub(crate) fn add_to_free_response(&self, memory: &DvMemory, free_response: &mut [f64]) {
        let ny = self.n_outputs;
        for t in 1..=self.prediction_horizon {
            for i in 0..ny {
                let mut acc = 0.0;
                for v in 0..self.n_disturbances {
                    for lag in 0..self.model_horizon {
                        let change = self.step(i, v, lag + t) - self.step(i, v, lag);
                        acc += change * self.past(memory, v, lag);
                    }
                }
                free_response[(t - 1) * ny + i] += acc;
            }
        }
    }

    /// A memory at rest.
    pub(crate) fn new_memory(&self) -> DvMemory {
        DvMemory {
            moves: vec![0.0; self.n_disturbances * self.model_horizon],
            head: 0,
            current: vec![0.0; self.n_disturbances],
            previous: vec![0.0; self.n_disturbances],
        }
    }
}

/// The DVs' memory in a running DMC: their last N moves and values.
#[derive(Debug, Clone, Default)]
pub(crate) struct DvMemory {
    /// Per DV a ring of N moves at `v·N ..`, Δd_v(k) at `head`, older ones after it.
    pub(crate) moves: Vec<f64>,
    pub(crate) head: usize,
    /// d(k) after the step's measurement.
    pub(crate) current: Vec<f64>,
    /// d(k − 1).
    pub(crate) previous: Vec<f64>,
}
