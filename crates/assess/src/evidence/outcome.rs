//! What the evidence gives: the matched Ivar with its interval per CV, and the model
//! error it rests on.

use crate::diagnosis::MismatchEffect;
/// The matched Ivar with its interval (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    pub(super) index: f64,
    pub(super) lower: f64,
    pub(super) upper: f64,
    pub(super) raw_index: f64,
    pub(super) model_error_length: usize,
    pub(super) block_length: usize,
    pub(super) replicates: usize,
    pub(super) confidence: f64,
}

impl Evidence {
    /// The matched Ivar: the median of the bootstrap's θ* (module documentation), or the
    /// plug-in index var(a)/V(ĝ) when more than half the replicates are unbounded.
    pub fn index(&self) -> f64 {
        self.index
    }
    /// The interval's lower end (not below zero; zero when every replicate is unbounded).
    pub fn lower(&self) -> f64 {
        self.lower
    }
    /// The interval's upper end.
    pub fn upper(&self) -> f64 {
        self.upper
    }
    /// θ̂ = var(y − r)/var(y − r − Φ·ĝ) at the estimate itself.
    pub fn raw_index(&self) -> f64 {
        self.raw_index
    }
    /// L_g, the model error's FIR length used (shortened from the setting only by the work
    /// budget or the record's length).
    pub fn model_error_length(&self) -> usize {
        self.model_error_length
    }
    /// The bootstrap's block length.
    pub fn block_length(&self) -> usize {
        self.block_length
    }
    /// The replicates run.
    pub fn replicates(&self) -> usize {
        self.replicates
    }
    /// The interval's coverage.
    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// The verdict the interval supports against the thresholds `ivar_lower` ≤ 1 ≤
    /// `ivar_upper`: `Degrades` when the whole interval lies above `ivar_upper`, `Helps`
    /// below `ivar_lower`, `Negligible` within both, else `Inconclusive`.
    pub fn effect(&self, ivar_lower: f64, ivar_upper: f64) -> MismatchEffect {
        if self.lower > ivar_upper {
            MismatchEffect::Degrades
        } else if self.upper < ivar_lower {
            MismatchEffect::Helps
        } else if self.lower >= ivar_lower && self.upper <= ivar_upper {
            MismatchEffect::Negligible
        } else {
            MismatchEffect::Inconclusive
        }
    }
}

/// The model error ΔG = G − G0 estimated by [`crate::mismatch_evidence_channels`]: an FIR of
/// `length` coefficients per channel (CV i, input j), lags 1..=length, in the record's
/// units, plus a constant per CV (an operating-point error). The inputs are the MVs and
/// then the record's measured disturbances (DVs), if any; a DV that held still over
/// every segment has no estimate (zero error, harm one).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelErrorEstimate {
    pub(super) n_outputs: usize,
    /// The MVs and DVs.
    pub(super) n_inputs: usize,
    pub(super) n_disturbances: usize,
    /// The score window W: L_g, and the tail's window when there is a tail.
    pub(super) length: usize,
    pub(super) fir_length: usize,
    pub(super) tail_functions: usize,
    /// Channel (i, j)'s impulse response over W at `(i·m + j)·length ..`.
    pub(super) fir: Vec<f64>,
    pub(super) constant: Vec<f64>,
    /// tr Cov(Δŝ_ij) of channel (i, j) at `i·m + j`.
    pub(super) step_noise: Vec<f64>,
    /// The harm of channel (i, j) at `i·m + j` (see [`ModelErrorEstimate::harm`]).
    pub(super) harm: Vec<f64>,
    pub(super) input_condition: f64,
}

impl ModelErrorEstimate {
    /// The number of CVs p.
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }
    /// The number of inputs of the model: the MVs m and the DVs q, m + q.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }
    /// The number of DVs q, the last inputs.
    pub fn n_disturbances(&self) -> usize {
        self.n_disturbances
    }
    /// W, the window of [`ModelErrorEstimate::impulse`] in samples: L_g for an FIR
    /// alone; with a tail, L_g plus the samples that hold all but 1e-4 of every tail
    /// function's energy (module documentation).
    pub fn length(&self) -> usize {
        self.length
    }
    /// L_g, the FIR part's length.
    pub fn fir_length(&self) -> usize {
        self.fir_length
    }
    /// K, the Laguerre functions of the tail (0 for an FIR alone).
    pub fn tail_functions(&self) -> usize {
        self.tail_functions
    }
    /// The impulse response of ΔG from MV `input` to CV `output`, lags 1..=W: the FIR's
    /// L_g coefficients, then the tail's (zero without a tail).
    pub fn impulse(&self, output: usize, input: usize) -> &[f64] {
        let start = (output * self.n_inputs + input) * self.length;
        &self.fir[start..start + self.length]
    }
    /// The harm of channel (`output`, `input`): the matched Ivar its estimated error alone
    /// would give, on the CV where it is furthest from one (|ln|), V_c(ĝ − ĝ_ij)/V_c(ĝ) —
    /// the variance of CV c's nominal control error with every other channel's estimated
    /// error removed, over that with all removed. One for a channel whose error does
    /// nothing to control; the channel ranking of [`crate::localise_mismatch`].
    pub fn harm(&self, output: usize, input: usize) -> f64 {
        self.harm[output * self.n_inputs + input]
    }
    /// The constant of CV `output` (its residual's offset).
    pub fn constant(&self, output: usize) -> f64 {
        self.constant[output]
    }
    /// The estimation noise's expected share of ‖Δŝ_ij‖², tr Cov(Δŝ_ij), for Δŝ_ij the
    /// step response over lags 1..=W of the channel's [`ModelErrorEstimate::impulse`]
    /// (its running sum), in the record's units squared. The covariance is the block
    /// bootstrap's (module documentation): the mean of δ*·δ*ᵀ over the replicates'
    /// changes δ* of the channel's parameters, carried through the impulse expansion and
    /// the running sum. Since E‖Δŝ_ij‖² = ‖Δs_ij‖² + tr Cov(Δŝ_ij), it is what the noise
    /// adds to the squared norm on average.
    pub fn step_noise_variance(&self, output: usize, input: usize) -> f64 {
        self.step_noise[output * self.n_inputs + input]
    }
    /// The variance inflation 1/(1 − ρ²) of the worst-separated MV, ρ the largest
    /// canonical correlation between the lags of its set-point-driven part (the
    /// instruments) and the other MVs' (the constant partialled out): 1 for
    /// one MV or uncorrelated MVs, large when the set-points moved the MVs together so
    /// that the data cannot tell their channels apart (infinite when they moved as one).
    pub fn input_condition(&self) -> f64 {
        self.input_condition
    }
}

/// The matched Ivar of every CV of a record, and the model-error estimate it rests on.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEvidence {
    pub(super) evidence: Vec<Option<Evidence>>,
    pub(super) model_error: ModelErrorEstimate,
}

impl ChannelEvidence {
    /// Per CV, the matched Ivar with its interval; `None` for a CV whose set-point does
    /// not change (Ivar is not defined there) or whose control error is constant.
    pub fn evidence(&self) -> &[Option<Evidence>] {
        &self.evidence
    }
    /// The estimated model error ΔG, for localisation.
    pub fn model_error(&self) -> &ModelErrorEstimate {
        &self.model_error
    }
}
