//! The nominal output in one pass: y0 = y − S0·(y − G0·u) as one two-input system.
//!
//! Expanding eq. 4 gives y0 = (1 − S0)·y + S0·G0·u, a system with inputs (u, y) whose
//! state is the model's state followed by the sensitivity's. Running it directly reads
//! u and y once and writes y0 once, where the textbook form needs three passes (ŷ, the
//! model error, the filter) and two temporary signals.
//!
//! Three kernels run it, chosen once when the filter is built:
//! - the cascade: when G0 and S0 are known as transfer functions of order at most
//!   [`CASCADE_MAX_ORDER`] (given as such, or converted from low-order state space), both
//!   run in direct form II transposed, fused per sample with the state in registers;
//! - the dense recursion: up to [`FIXED_MAX_STATES`] states, the two-input state-space
//!   recursion with a fixed-size kernel per order (and a dynamic one beyond, where
//!   lifting would be inaccurate);
//! - the rational kernel (`rational.rs`): above that, G0 and S0 as transfer functions
//!   (given as such, or converted from state space and accepted only when the impulse
//!   responses agree to 1e-12 in ℓ1), each a vectorised numerator FIR and a blocked
//!   denominator recursion, over cache-sized chunks; long records run in parallel
//!   segments, each started from zero state after a warm-up long enough for G0 and S0 to
//!   forget their initial state to rounding;
//! - the split kernel (`split.rs`): where the rational one cannot run (a high-order
//!   realisation that is not stable or fails the conversion check), G0 and S0 as two
//!   single-input stages over cache-sized chunks, each advancing `L` samples at a time with dense matrix products
//!   (the lifted system, as in `nomsens-lti`'s blocked simulation): the same arithmetic
//!   regrouped, bounded by multiply throughput rather than by the serial chain of n²
//!   operations per sample. A stage is lifted only when the powers of its A stay moderate
//!   (see `MAX_LIFTING_GROWTH`), since rounding in the lifted matrices grows with them.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteSs, StateSpace};

use crate::error::{Error, Result, check_len, check_same_sample_time};
use crate::rational::{self, Polynomial, Rational};
use crate::split::Split;
use crate::systems::{NominalModel, NominalSensitivity, Siso};

/// Combined orders up to this run the fixed-size recursion; higher ones the split kernel.
pub const FIXED_MAX_STATES: usize = 12;

/// Samples validated and filtered per chunk by the recursion kernels: small enough to
/// stay in the first-level cache between the finiteness check and the filter.
const CHUNK_SAMPLES: usize = 512;

/// The kernel a [`NominalOutputFilter`] runs (see the module's description of each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Kernel {
    /// G0 and S0 as transfer functions of order at most [`CASCADE_MAX_ORDER`], two direct
    /// forms fused per sample.
    Cascade,
    /// The two-input state-space recursion (up to [`FIXED_MAX_STATES`] states, or a
    /// high-order realisation that neither the rational nor the split kernel takes).
    Recursion,
    /// G0 and S0 as numerator FIRs and blocked denominators, vectorised.
    Rational {
        /// The warm-up, in samples, of the parallel segments: long records are cut into
        /// segments of 2¹⁷ samples that run in parallel, each from zero state after this
        /// many samples before it (enough for G0 and S0 to forget their initial state to
        /// rounding). `None` when records run in one pass (a model or sensitivity that
        /// forgets too slowly or never, such as an integrator).
        segment_warmup: Option<usize>,
    },
    /// G0 and S0 as two state-space stages, each lifted by `nomsens-lti` where accurate.
    Split,
    /// G0 and S0 one after the other through `nomsens-lti` (transfer functions with a
    /// delay line), for systems without a dense realisation that the rational kernel does
    /// not take.
    Stages,
    /// A multivariable loop: the combined realisation (inputs u and y, output y0) run by
    /// `nomsens-lti`'s `MimoSimulator` (direct or lifted by its cost rule) over
    /// cache-sized chunks of the channels.
    Multivariable,
}

/// The one-pass nominal-output filter built from S0 and G0.
///
/// It is the checked form of the pair: both SISO, S0 stable, the same sample time.
/// Its realisation is the two-input system (inputs u, y; output y0)
/// A = [[A_g, 0], [−B_s C_g, A_s]], B = [[B_g, 0], [−B_s D_g, B_s]],
/// C = [D_s C_g, −C_s], D = [D_s D_g, 1 − D_s].
#[derive(Debug, Clone)]
pub struct NominalOutputFilter {
    /// The shape (p CVs, m MVs).
    shape: (usize, usize),
    /// The multivariable kernel: the combined realisation, simulated by `nomsens-lti`.
    multivariable: Option<DiscreteSs>,
    /// A model simulated element by element ([`NominalModel::from_elements`]): ŷ is formed
    /// first, and `multivariable` then takes (ŷ, y) with a unit-gain model.
    elements: Option<NominalModel>,
    system: Option<DiscreteSs>,
    cascade: Option<Cascade>,
    rational: Option<Rational>,
    split: Option<Split>,
    stages: Option<Stages>,
}

impl NominalOutputFilter {
    /// The filter for the nominal sensitivity `sensitivity` and the model `model`.
    pub fn new(sensitivity: &NominalSensitivity, model: &NominalModel) -> Result<Self> {
        check_same_sample_time(
            "nominal sensitivity",
            sensitivity.sample_time(),
            "nominal model",
            model.sample_time(),
        )?;
        let (p, m) = (model.n_outputs(), model.n_inputs());
        if sensitivity.n_channels() != p {
            return Err(Error::ChannelCount {
                what: "nominal sensitivity",
                expected: p,
                found: sensitivity.n_channels(),
                reason: "the model's outputs",
            });
        }
        if (p, m) != (1, 1) {
            // A model without a realisation runs element by element, before S0.
            let unit;
            let (g, elements) = match model.state_space() {
                Some(g) => (g, None),
                None => {
                    unit = NominalModel::unit(p, model.sample_time())?;
                    let g = unit.state_space().ok_or(Error::NotSiso {
                        system: "nominal model",
                        n_inputs: m,
                        n_outputs: p,
                    })?;
                    (g, Some(model.clone()))
                }
            };
            let Some(s) = sensitivity.state_space() else {
                // Multivariable sensitivities are always realisations.
                return Err(Error::NotSiso {
                    system: "nominal sensitivity",
                    n_inputs: p,
                    n_outputs: p,
                });
            };
            return Ok(Self {
                shape: (p, m),
                multivariable: Some(combined_realisation(s, g)?),
                elements,
                system: None,
                cascade: None,
                rational: None,
                split: None,
                stages: None,
            });
        }
        let cascade = match (model.transfer_function(), sensitivity.transfer_function()) {
            (Some(g), Some(s)) => Cascade::new(g, s),
            _ => None,
        };
        // The two-input realisation exists when both systems have a dense one (transfer
        // functions of high order or with a long delay have none).
        let system = match (sensitivity.state_space(), model.state_space()) {
            (Some(s), Some(g)) if cascade.is_none() => Some(combined_realisation(s, g)?),
            _ => None,
        };
        let high_order = cascade.is_none()
            && system
                .as_ref()
                .is_none_or(|s| s.n_states() > FIXED_MAX_STATES);
        // The rational kernel needs both stages as accurate polynomial filters (given as
        // transfer functions, or converted and checked); the split kernel lifts its stages
        // only where that is both faster and accurate (see `MAX_LIFTING_GROWTH`); otherwise
        // the dense recursion runs, whatever the order, or, without a dense realisation,
        // the stages one after the other through `nomsens-lti`.
        let rational = if high_order {
            rational_stage(model.transfer_function(), model.state_space(), || {
                model.state_space()?.spectral_radius().ok()
            })
            .zip(rational_stage(
                sensitivity.transfer_function(),
                sensitivity.state_space(),
                || Some(sensitivity.spectral_radius()),
            ))
            .map(|(g, s)| Rational::new(g, s))
        } else {
            None
        };
        let split = match (model.state_space(), sensitivity.state_space()) {
            (Some(g), Some(s)) if high_order && rational.is_none() => Split::new(g, s),
            _ => None,
        };
        let stages = if high_order && rational.is_none() && split.is_none() && system.is_none() {
            Some(Stages::new(model, sensitivity)?)
        } else {
            None
        };
        Ok(Self {
            shape: (1, 1),
            multivariable: None,
            elements: None,
            system,
            cascade,
            rational,
            split,
            stages,
        })
    }

    /// Which kernel runs: chosen once, here, from the orders and forms of G0 and S0. It
    /// says what the filter costs per sample, for reports and performance diagnostics.
    pub fn kernel(&self) -> Kernel {
        if self.multivariable.is_some() {
            Kernel::Multivariable
        } else if self.cascade.is_some() {
            Kernel::Cascade
        } else if let Some(rational) = &self.rational {
            Kernel::Rational {
                segment_warmup: rational.warmup(),
            }
        } else if self.split.is_some() {
            Kernel::Split
        } else if self.stages.is_some() {
            Kernel::Stages
        } else {
            Kernel::Recursion
        }
    }

    /// y0 from the measured input u and output y, zero initial state.
    pub fn nominal_output(&self, input: &[f64], output: &[f64]) -> Result<Vec<f64>> {
        let mut nominal_output = vec![0.0; input.len()];
        self.nominal_output_into(input, output, &mut nominal_output)?;
        Ok(nominal_output)
    }

    /// The number of outputs (CVs) p and inputs (MVs) m the filter takes.
    pub fn shape(&self) -> (usize, usize) {
        self.shape
    }

    /// y0 for a loop of any shape: `inputs` one slice per MV, `outputs` one per CV, all
    /// equally long; one y0 channel per CV, zero initial state. The SISO kernels run the
    /// 1 × 1 case.
    ///
    /// Fails when the channel counts are not the model's, a channel's length differs from
    /// the first output's, a sample is not finite (naming the signal, channel and
    /// sample), or y0 overflows.
    pub fn nominal_output_channels(
        &self,
        inputs: &[&[f64]],
        outputs: &[&[f64]],
    ) -> Result<Vec<Vec<f64>>> {
        let (p, m) = self.shape;
        let n = outputs.first().map_or(0, |c| c.len());
        crate::channels::check_channels("output", outputs, p, "the model's outputs", n)?;
        crate::channels::check_channels("input", inputs, m, "the model's inputs", n)?;
        let Some(system) = &self.multivariable else {
            return Ok(vec![self.nominal_output(inputs[0], outputs[0])?]);
        };
        let model_outputs = match &self.elements {
            Some(model) => Some(model.simulate_channels(inputs)?),
            None => None,
        };
        let inputs: Vec<&[f64]> = match &model_outputs {
            Some(y_hat) => y_hat.iter().map(Vec::as_slice).collect(),
            None => inputs.to_vec(),
        };
        let signals: Vec<&[f64]> = inputs.iter().chain(outputs).copied().collect();
        let mut nominal = vec![vec![0.0; n]; p];
        let mut simulator = nomsens_lti::MimoSimulator::new(system);
        match crate::channels::run_channels(
            &mut simulator,
            &signals,
            &mut nominal,
            "input",
            "nominal_output",
        ) {
            // The simulator's inputs are u then y: name the signal the user passed.
            Err(Error::NonFiniteChannel {
                signal: "input",
                channel,
                sample,
                value,
            }) => Err(crate::channels::name_channel(
                channel,
                inputs.len(),
                sample,
                value,
            )),
            other => other.map(|()| nominal),
        }
    }

    /// y0 from u and y into the caller's buffer `nominal_output`, zero initial state.
    ///
    /// Fails when the three lengths differ, a sample of u or y is not finite, or y0 itself
    /// overflows (an unstable model on finite data); the input check
    /// runs chunk by chunk, interleaved with the filter, so it costs no extra pass over
    /// memory; on failure the buffer holds partial results).
    pub fn nominal_output_into(
        &self,
        input: &[f64],
        output: &[f64],
        nominal_output: &mut [f64],
    ) -> Result<()> {
        check_len("output", output.len(), "input", input.len())?;
        check_len("nominal_output", nominal_output.len(), "input", input.len())?;
        if self.multivariable.is_some() {
            return Err(Error::NotSiso {
                system: "nominal-output filter",
                n_inputs: self.shape.1,
                n_outputs: self.shape.0,
            });
        }
        if let Some(cascade) = &self.cascade {
            return cascade.run(input, output, nominal_output);
        }
        if let Some(rational) = &self.rational {
            if rational.has_delay() {
                // A delayed input sample reaches y0 later, or never: check the inputs.
                check_finite_pair(input, output, 0)?;
            }
            return rational.run(input, output, nominal_output, non_finite_in_chunk);
        }
        if let Some(stages) = &self.stages {
            return stages.run(input, output, nominal_output);
        }
        if let Some(split) = &self.split {
            split.run(input, output, nominal_output, check_finite_pair)?;
            // Finite u and y can still give a non-finite y0 (an unstable model overflows).
            return check_finite_chunk("nominal_output", nominal_output, 0);
        }
        match &self.system {
            Some(system) => {
                let mut state = vec![0.0; system.n_states()];
                run_recursion(system, input, output, nominal_output, &mut state)
            }
            // Every combination of systems selects a kernel above.
            None => Ok(()),
        }
    }
}

/// One stage of the rational kernel: the transfer function as given, or the realisation
/// converted and checked (stable realisations only; `radius` gives the spectral radius).
fn rational_stage(
    transfer: Option<&nomsens_lti::DiscreteTf>,
    system: Option<&DiscreteSs>,
    radius: impl FnOnce() -> Option<f64>,
) -> Option<Polynomial> {
    match (transfer, system) {
        (Some(tf), _) => Polynomial::from_tf(tf),
        (None, Some(system)) => rational::from_state_space(system, radius()?),
        (None, None) => None,
    }
}

/// The realisation of y0 = y − S0·(y − G0·u) with inputs (u, y) (m + p) and output y0
/// (p); see [`NominalOutputFilter`]. SISO is the 1 × 1 case.
fn combined_realisation(sensitivity: &DiscreteSs, model: &DiscreteSs) -> Result<DiscreteSs> {
    let (ng, ns) = (model.n_states(), sensitivity.n_states());
    let (m, p) = (model.n_inputs(), model.n_outputs());
    let n = ng + ns;
    let (ag, bg, cg, dg) = (model.a(), model.b(), model.c(), model.d());
    let (as_, bs, cs, ds) = (
        sensitivity.a(),
        sensitivity.b(),
        sensitivity.c(),
        sensitivity.d(),
    );
    let mut a = DMatrix::zeros(n, n);
    a.view_mut((0, 0), (ng, ng)).copy_from(ag);
    a.view_mut((ng, 0), (ns, ng)).copy_from(&(-(bs * cg)));
    a.view_mut((ng, ng), (ns, ns)).copy_from(as_);
    let mut b = DMatrix::zeros(n, m + p);
    b.view_mut((0, 0), (ng, m)).copy_from(bg);
    b.view_mut((ng, 0), (ns, m)).copy_from(&(-(bs * dg)));
    b.view_mut((ng, m), (ns, p)).copy_from(bs);
    let mut c = DMatrix::zeros(p, n);
    c.view_mut((0, 0), (p, ng)).copy_from(&(ds * cg));
    c.view_mut((0, ng), (p, ns)).copy_from(&(-cs));
    let mut d = DMatrix::zeros(p, m + p);
    d.view_mut((0, 0), (p, m)).copy_from(&(ds * dg));
    d.view_mut((0, m), (p, p))
        .copy_from(&(DMatrix::identity(p, p) - ds));
    Ok(StateSpace::new(a, b, c, d, model.domain())?)
}

/// True when every sample is finite, without a branch per sample: 0·v is 0 for finite v
/// and NaN otherwise, and eight accumulators let the sum vectorise (inlined into the
/// SIMD-dispatched kernels, it is compiled for their instruction set).
#[inline(always)]
pub(crate) fn all_finite(signal: &[f64]) -> bool {
    let mut acc = [0.0f64; 8];
    let mut blocks = signal.chunks_exact(8);
    for block in &mut blocks {
        for i in 0..8 {
            acc[i] += block[i] * 0.0;
        }
    }
    let tail: f64 = blocks.remainder().iter().map(|v| v * 0.0).sum();
    acc.iter().sum::<f64>() + tail == 0.0
}

/// Finds the first non-finite sample of `signal` (offset by `start`) without a branch per
/// sample: 0·v is 0 for finite v and NaN otherwise, and eight accumulators let the sum
/// vectorise; only a failed chunk is searched sample by sample.
fn check_finite_chunk(name: &'static str, signal: &[f64], start: usize) -> Result<()> {
    if all_finite(signal) {
        return Ok(());
    }
    // A NaN sum has a non-finite term, so this finds one.
    let Some(sample) = signal.iter().position(|v| !v.is_finite()) else {
        return Ok(());
    };
    Err(Error::NonFinite {
        signal: name,
        sample: start + sample,
        value: signal[sample],
    })
}

/// Names the first non-finite sample of a chunk whose output was found non-finite: in u or
/// y if there is one, else in y0 itself (an overflow of finite data).
fn non_finite_in_chunk(
    input: &[f64],
    output: &[f64],
    nominal_output: &[f64],
    start: usize,
) -> Result<()> {
    check_finite_pair(input, output, start)?;
    check_finite_chunk("nominal_output", nominal_output, start)
}

/// The first non-finite sample of u or y in a chunk, whichever comes first in time (u at
/// a tie), so that every kernel names the same sample whatever its chunk length.
fn check_finite_pair(input: &[f64], output: &[f64], start: usize) -> Result<()> {
    match (
        check_finite_chunk("input", input, start),
        check_finite_chunk("output", output, start),
    ) {
        (Ok(()), Ok(())) => Ok(()),
        (Err(e), Ok(())) | (Ok(()), Err(e)) => Err(e),
        (Err(a), Err(b)) => match (&a, &b) {
            (Error::NonFinite { sample: sa, .. }, Error::NonFinite { sample: sb, .. })
                if sb < sa =>
            {
                Err(b)
            }
            _ => Err(a),
        },
    }
}

/// Runs the per-sample recursion chunk by chunk, dispatching to a fixed-size kernel.
fn run_recursion(
    sys: &DiscreteSs,
    input: &[f64],
    output: &[f64],
    nominal_output: &mut [f64],
    state: &mut [f64],
) -> Result<()> {
    macro_rules! dispatch {
        ($($n:literal)*) => {
            match sys.n_states() {
                $($n => run_chunks(input, output, nominal_output, |u, y, out| {
                    recursion_fixed::<$n>(sys, u, y, out, state)
                }),)*
                _ => run_chunks(input, output, nominal_output, |u, y, out| {
                    recursion_dyn(sys, u, y, out, state)
                }),
            }
        };
    }
    dispatch!(0 1 2 3 4 5 6 7 8 9 10 11 12)
}

fn run_chunks(
    input: &[f64],
    output: &[f64],
    nominal_output: &mut [f64],
    mut kernel: impl FnMut(&[f64], &[f64], &mut [f64]),
) -> Result<()> {
    for (chunk_idx, ((u, y), out)) in input
        .chunks(CHUNK_SAMPLES)
        .zip(output.chunks(CHUNK_SAMPLES))
        .zip(nominal_output.chunks_mut(CHUNK_SAMPLES))
        .enumerate()
    {
        check_finite_pair(u, y, chunk_idx * CHUNK_SAMPLES)?;
        kernel(u, y, out);
        // Finite u and y can still give a non-finite y0 (an unstable model overflows); the
        // chunk is still in cache.
        check_finite_chunk("nominal_output", out, chunk_idx * CHUNK_SAMPLES)?;
    }
    Ok(())
}

/// The recursion with the state in registers.
///
/// Each new state component sums the input terms and the other components first and
/// adds its own term last: the self-loop, the shortest recurrence, then carries one
/// multiply-add of latency per sample instead of n.
#[inline(always)]
fn recursion_fixed<const N: usize>(
    sys: &DiscreteSs,
    input: &[f64],
    output: &[f64],
    nominal_output: &mut [f64],
    state: &mut [f64],
) {
    let a: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| sys.a()[(i, j)]));
    let bu: [f64; N] = std::array::from_fn(|i| sys.b()[(i, 0)]);
    let by: [f64; N] = std::array::from_fn(|i| sys.b()[(i, 1)]);
    let c: [f64; N] = std::array::from_fn(|i| sys.c()[(0, i)]);
    let (du, dy) = (sys.d()[(0, 0)], sys.d()[(0, 1)]);
    let mut x: [f64; N] = std::array::from_fn(|i| state[i]);
    for ((out, &uk), &yk) in nominal_output.iter_mut().zip(input).zip(output) {
        let mut acc = du * uk + dy * yk;
        for i in 0..N {
            acc += c[i] * x[i];
        }
        *out = acc;
        x = std::array::from_fn(|i| {
            let mut v = bu[i] * uk + by[i] * yk;
            for j in (0..N).rev() {
                if j != i {
                    v += a[i][j] * x[j];
                }
            }
            v + a[i][i] * x[i]
        });
    }
    state.copy_from_slice(&x);
}

/// The recursion for any order (where lifting would be inaccurate).
fn recursion_dyn(
    sys: &DiscreteSs,
    input: &[f64],
    output: &[f64],
    nominal_output: &mut [f64],
    x: &mut [f64],
) {
    let n = sys.n_states();
    let a = sys.a();
    let (du, dy) = (sys.d()[(0, 0)], sys.d()[(0, 1)]);
    let mut next = vec![0.0; n];
    for ((out, &uk), &yk) in nominal_output.iter_mut().zip(input).zip(output) {
        let mut acc = du * uk + dy * yk;
        for i in 0..n {
            acc += sys.c()[(0, i)] * x[i];
        }
        *out = acc;
        for i in 0..n {
            next[i] = sys.b()[(i, 0)] * uk + sys.b()[(i, 1)] * yk;
        }
        for j in 0..n {
            let xj = x[j];
            for (i, next_i) in next.iter_mut().enumerate() {
                *next_i += a[(i, j)] * xj;
            }
        }
        x.copy_from_slice(&next);
    }
}

/// Largest order of G0 and of S0 for the cascade kernel.
pub const CASCADE_MAX_ORDER: usize = 6;

/// The low-order kernel: G0 and S0 each in direct form II transposed (the observer
/// canonical form, x_i⁺ = x_(i+1) + c_i·w − a_i·x_0, output x_0 + b_0·w), fused per
/// sample: ŷ, e = y − ŷ, S0·e and y0 = y − S0·e without leaving registers. Its sparsity
/// (2n + 1 multiply-adds per system and sample, against (n_g + n_s)² for the dense
/// two-input recursion) and its short recurrence (one multiply and one add through x_0)
/// are what make a low-order y0 run near memory speed.
#[derive(Debug, Clone)]
struct Cascade {
    model: Direct,
    sensitivity: Direct,
}

/// One transfer function in observer canonical form: b_0, c_i = b_(i+1) − a_(i+1)·b_0 and a_i = a_(i+1).
#[derive(Debug, Clone)]
struct Direct {
    b0: f64,
    c: Vec<f64>,
    a: Vec<f64>,
}

impl Direct {
    /// The direct form of `tf`, `None` above [`CASCADE_MAX_ORDER`] (delay included).
    fn new(tf: &nomsens_lti::DiscreteTf) -> Option<Self> {
        if tf.order() > CASCADE_MAX_ORDER {
            return None;
        }
        let mut b = tf.delayed_num().ok()?;
        let mut a = tf.den().to_vec();
        let n = b.len().max(a.len()) - 1;
        b.resize(n + 1, 0.0);
        a.resize(n + 1, 0.0);
        Some(Self {
            b0: b[0],
            c: (1..=n).map(|i| b[i] - a[i] * b[0]).collect(),
            a: a[1..].to_vec(),
        })
    }

    fn order(&self) -> usize {
        self.a.len()
    }
}

/// One sample of a direct form in registers: returns the output for input `w` and
/// advances the state.
#[inline(always)]
fn direct_step<const N: usize>(
    x: &mut [f64; N],
    b0: f64,
    c: &[f64; N],
    a: &[f64; N],
    w: f64,
) -> f64 {
    if N == 0 {
        return b0 * w;
    }
    let x0 = x[0];
    let out = x0 + b0 * w;
    for i in 0..N - 1 {
        x[i] = (x[i + 1] + c[i] * w) - a[i] * x0;
    }
    x[N - 1] = c[N - 1] * w - a[N - 1] * x0;
    out
}

#[inline(always)]
fn cascade_fixed<const NG: usize, const NS: usize>(
    model: &Direct,
    sensitivity: &Direct,
    input: &[f64],
    output: &[f64],
    nominal_output: &mut [f64],
    xg: &mut [f64; NG],
    xs: &mut [f64; NS],
) {
    let gc: [f64; NG] = std::array::from_fn(|i| model.c[i]);
    let ga: [f64; NG] = std::array::from_fn(|i| model.a[i]);
    let sc: [f64; NS] = std::array::from_fn(|i| sensitivity.c[i]);
    let sa: [f64; NS] = std::array::from_fn(|i| sensitivity.a[i]);
    let (gb0, sb0) = (model.b0, sensitivity.b0);
    for ((out, &uk), &yk) in nominal_output.iter_mut().zip(input).zip(output) {
        let y_hat = direct_step(xg, gb0, &gc, &ga, uk);
        let filtered = direct_step(xs, sb0, &sc, &sa, yk - y_hat);
        *out = yk - filtered;
    }
}

impl Cascade {
    fn new(model: &nomsens_lti::DiscreteTf, sensitivity: &nomsens_lti::DiscreteTf) -> Option<Self> {
        let (model, sensitivity) = (Direct::new(model)?, Direct::new(sensitivity)?);
        Some(Self { model, sensitivity })
    }

    fn run(&self, input: &[f64], output: &[f64], nominal_output: &mut [f64]) -> Result<()> {
        macro_rules! inner {
            ($ng:literal; $($ns:literal)*) => {
                match self.sensitivity.order() {
                    $($ns => {
                        let mut xg = [0.0; $ng];
                        let mut xs = [0.0; $ns];
                        for (chunk_idx, ((u, y), out)) in input
                            .chunks(CHUNK_SAMPLES)
                            .zip(output.chunks(CHUNK_SAMPLES))
                            .zip(nominal_output.chunks_mut(CHUNK_SAMPLES))
                            .enumerate()
                        {
                            cascade_fixed::<$ng, $ns>(
                                &self.model, &self.sensitivity, u, y, out, &mut xg, &mut xs,
                            );
                            // A non-finite u(k) or y(k) always makes y0(k) non-finite
                            // (0·∞ and 0·NaN are NaN, and both enter y0(k) through at
                            // least a product with b_0), so checking the chunk of y0,
                            // still in cache, replaces checking both inputs.
                            if check_finite_chunk("nominal_output", out, 0).is_err() {
                                return non_finite_in_chunk(u, y, out, chunk_idx * CHUNK_SAMPLES);
                            }
                        }
                        Ok(())
                    })*
                    _ => unreachable!("orders are bounded by CASCADE_MAX_ORDER"),
                }
            };
        }
        macro_rules! outer {
            ($($ng:literal)*) => {
                match self.model.order() {
                    $($ng => inner!($ng; 0 1 2 3 4 5 6),)*
                    _ => unreachable!("orders are bounded by CASCADE_MAX_ORDER"),
                }
            };
        }
        outer!(0 1 2 3 4 5 6)
    }
}

/// One stage of the [`Stages`] kernel: a transfer function with its delay line, or a
/// realisation, both simulated by `nomsens-lti` with the state carried across chunks.
#[derive(Debug, Clone)]
enum Stage {
    Transfer(nomsens_lti::DiscreteTf),
    Realised(DiscreteSs),
}

/// The state of a [`Stage`] during one run.
enum StageState {
    Transfer(nomsens_lti::TfSimulator),
    Realised(Vec<f64>),
}

impl Stage {
    fn new(system: &Siso) -> Self {
        match system {
            Siso::Transfer { tf, .. } => Self::Transfer(tf.clone()),
            Siso::Realised { ss, .. } => Self::Realised(ss.clone()),
        }
    }

    fn start(&self) -> Result<StageState> {
        Ok(match self {
            Self::Transfer(tf) => StageState::Transfer(nomsens_lti::TfSimulator::new(tf)?),
            Self::Realised(ss) => StageState::Realised(vec![0.0; ss.n_states()]),
        })
    }

    fn run(&self, state: &mut StageState, input: &[f64], output: &mut [f64]) -> Result<()> {
        match (self, state) {
            (_, StageState::Transfer(sim)) => sim.run(input, output)?,
            (Self::Realised(ss), StageState::Realised(x)) => ss.simulate_into(input, output, x)?,
            (Self::Transfer(_), StageState::Realised(_)) => {}
        }
        Ok(())
    }
}

/// The kernel for systems without a dense realisation (transfer functions of high order
/// or with a long delay) that the rational kernel does not take (block matrices that
/// grow, as for strongly unstable models): G0 then S0 chunk by chunk through
/// `nomsens-lti`, each transfer function with its delay as a delay line.
#[derive(Debug, Clone)]
struct Stages {
    model: Stage,
    sensitivity: Stage,
}

/// Samples per chunk of the [`Stages`] kernel.
const STAGE_CHUNK_SAMPLES: usize = 4096;

impl Stages {
    fn new(model: &NominalModel, sensitivity: &NominalSensitivity) -> Result<Self> {
        let stages = Self {
            model: Stage::new(model.siso().ok_or(Error::NotSiso {
                system: "nominal model",
                n_inputs: model.n_inputs(),
                n_outputs: model.n_outputs(),
            })?),
            sensitivity: Stage::new(sensitivity.siso().ok_or(Error::NotSiso {
                system: "nominal sensitivity",
                n_inputs: sensitivity.n_channels(),
                n_outputs: sensitivity.n_channels(),
            })?),
        };
        // The delay lines are checked once here, not on every run.
        stages.model.start()?;
        stages.sensitivity.start()?;
        Ok(stages)
    }

    fn run(&self, input: &[f64], output: &[f64], nominal_output: &mut [f64]) -> Result<()> {
        let mut model = self.model.start()?;
        let mut sensitivity = self.sensitivity.start()?;
        let mut error = vec![0.0; STAGE_CHUNK_SAMPLES.min(input.len())];
        for (chunk_idx, ((u, y), out)) in input
            .chunks(STAGE_CHUNK_SAMPLES)
            .zip(output.chunks(STAGE_CHUNK_SAMPLES))
            .zip(nominal_output.chunks_mut(STAGE_CHUNK_SAMPLES))
            .enumerate()
        {
            let start = chunk_idx * STAGE_CHUNK_SAMPLES;
            // The delays carry a bad sample past the chunk: check the inputs themselves.
            check_finite_pair(u, y, start)?;
            let error = &mut error[..u.len()];
            self.model.run(&mut model, u, error)?;
            error.iter_mut().zip(y).for_each(|(e, y)| *e = y - *e);
            self.sensitivity.run(&mut sensitivity, error, out)?;
            out.iter_mut().zip(y).for_each(|(o, y)| *o = y - *o);
            check_finite_chunk("nominal_output", out, start)?;
        }
        Ok(())
    }
}
