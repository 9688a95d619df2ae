//! The two systems the method needs: the controller's nominal model G0 and the nominal
//! output sensitivity S0.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm, MimoSimulator, StateSpace};

use crate::error::{Error, Result, check_len, check_same_sample_time};

/// Systems up to this order given in state space are also converted to a transfer
/// function here (for the cascade kernel); higher orders are converted, and checked
/// against the realisation's impulse response, only when the one-pass filter is built.
const TRANSFER_MAX_ORDER: usize = crate::nominal_output::CASCADE_MAX_ORDER;

/// Transfer functions up to this order (delay included) are also realised in state space
/// (for the fixed-size two-input recursion and for [`NominalModel::state_space`]); higher
/// ones, and any long delay, run as transfer functions with a delay line, never as dense
/// matrices.
pub(crate) const REALISED_MAX_ORDER: usize = 64;

fn low_order_transfer(system: &DiscreteSs) -> Option<DiscreteTf> {
    if system.n_states() > TRANSFER_MAX_ORDER {
        return None;
    }
    system.to_tf().ok()
}

/// The dense realisation of a transfer function, when it is small enough to have one.
fn small_realisation(tf: &DiscreteTf) -> Result<Option<DiscreteSs>> {
    if tf.order() > REALISED_MAX_ORDER {
        return Ok(None);
    }
    Ok(Some(tf.to_observer_ss()?))
}

/// A SISO system as the method holds it: a transfer function (simulated in direct form
/// with its delay as a delay line, with a dense realisation too when it is small), or a
/// state-space realisation (with its transfer function when it is small).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Siso {
    /// Given as a transfer function.
    Transfer {
        tf: DiscreteTf,
        realised: Option<DiscreteSs>,
    },
    /// Given as a realisation.
    Realised {
        ss: DiscreteSs,
        transfer: Option<DiscreteTf>,
    },
}

impl Siso {
    fn from_ss(ss: DiscreteSs) -> Self {
        let transfer = low_order_transfer(&ss);
        Self::Realised { ss, transfer }
    }

    fn from_tf(tf: &DiscreteTf) -> Result<Self> {
        if tf.delay() > nomsens_lti::MAX_DELAY_SAMPLES {
            return Err(nomsens_lti::Error::DelayTooLongSamples {
                delay: tf.delay(),
                max: nomsens_lti::MAX_DELAY_SAMPLES,
            }
            .into());
        }
        Ok(Self::Transfer {
            realised: small_realisation(tf)?,
            tf: tf.clone(),
        })
    }

    /// The transfer function, when given as one or of low order.
    pub(crate) fn transfer(&self) -> Option<&DiscreteTf> {
        match self {
            Self::Transfer { tf, .. } => Some(tf),
            Self::Realised { transfer, .. } => transfer.as_ref(),
        }
    }

    /// The dense realisation, when given as one or small enough.
    pub(crate) fn system(&self) -> Option<&DiscreteSs> {
        match self {
            Self::Transfer { realised, .. } => realised.as_ref(),
            Self::Realised { ss, .. } => Some(ss),
        }
    }

    fn sample_time(&self) -> f64 {
        match self {
            Self::Transfer { tf, .. } => tf.sample_time(),
            Self::Realised { ss, .. } => ss.sample_time(),
        }
    }

    /// The samples after which the impulse response has spent all but `fraction` of its
    /// ℓ1 norm over the first `horizon` samples, the direct term excluded.
    fn memory(&self, fraction: f64, horizon: usize) -> Result<usize> {
        let mut pulse = vec![0.0; horizon.max(1)];
        pulse[0] = 1.0;
        let mut response = vec![0.0; pulse.len()];
        self.simulate_into(&pulse, &mut response)?;
        let total: f64 = response[1..].iter().map(|v| v.abs()).sum();
        let mut tail = total;
        for (k, v) in response.iter().enumerate().skip(1) {
            if tail <= fraction * total {
                return Ok(k - 1);
            }
            tail -= v.abs();
        }
        Ok(if total == 0.0 { 0 } else { horizon })
    }

    /// Runs `input` into `output` (equally long) from zero state through `nomsens-lti`:
    /// transfer functions in direct form with a delay line, realisations by its simulation
    /// (lifted where its growth guard admits it).
    fn simulate_into(&self, input: &[f64], output: &mut [f64]) -> Result<()> {
        check_len("output", output.len(), "input", input.len())?;
        match self {
            Self::Transfer { tf, .. } => {
                nomsens_lti::TfSimulator::new(tf)?.run(input, output)?;
            }
            Self::Realised { ss, .. } => {
                ss.simulate_into(input, output, &mut vec![0.0; ss.n_states()])?;
            }
        }
        Ok(())
    }
}

/// A system of any shape as the method holds it: SISO in the forms of [`Siso`], or a
/// multivariable realisation (simulated by `nomsens-lti`'s [`MimoSimulator`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Form {
    /// One input, one output.
    Siso(Siso),
    /// Several inputs or outputs, in state space.
    Mimo(DiscreteSs),
    /// Several inputs or outputs, element by element: each output the sum of its row's
    /// SISO transfer functions (an FIR per channel for a DMC's step-response model, which
    /// a realisation would hold as a state per coefficient), `elements[i·m + j]` from
    /// input j to output i.
    Elements {
        elements: Vec<Siso>,
        shape: (usize, usize),
    },
}

impl Form {
    fn from_ss(ss: DiscreteSs) -> Self {
        if ss.n_inputs() == 1 && ss.n_outputs() == 1 {
            Self::Siso(Siso::from_ss(ss))
        } else {
            Self::Mimo(ss)
        }
    }

    fn siso(&self) -> Option<&Siso> {
        match self {
            Self::Siso(siso) => Some(siso),
            Self::Mimo(_) | Self::Elements { .. } => None,
        }
    }

    fn transfer(&self) -> Option<&DiscreteTf> {
        self.siso().and_then(Siso::transfer)
    }

    fn system(&self) -> Option<&DiscreteSs> {
        match self {
            Self::Siso(siso) => siso.system(),
            Self::Mimo(ss) => Some(ss),
            Self::Elements { .. } => None,
        }
    }

    fn sample_time(&self) -> f64 {
        match self {
            Self::Siso(siso) => siso.sample_time(),
            Self::Mimo(ss) => ss.sample_time(),
            Self::Elements { elements, .. } => elements[0].sample_time(),
        }
    }

    fn shape(&self) -> (usize, usize) {
        match self {
            Self::Siso(_) => (1, 1),
            Self::Mimo(ss) => (ss.n_outputs(), ss.n_inputs()),
            Self::Elements { shape, .. } => *shape,
        }
    }

    fn require_siso(&self, system: &'static str) -> Result<&Siso> {
        let (n_outputs, n_inputs) = self.shape();
        self.siso().ok_or(Error::NotSiso {
            system,
            n_inputs,
            n_outputs,
        })
    }

    /// The largest memory over the input channels: each input's impulse response, all
    /// outputs together (see [`Siso::memory`]).
    fn memory(&self, fraction: f64, horizon: usize) -> Result<usize> {
        if let Self::Siso(siso) = self {
            return siso.memory(fraction, horizon);
        }
        let m = self.shape().1;
        let horizon = horizon.max(1);
        let mut longest = 0;
        for j in 0..m {
            let mut pulse = vec![vec![0.0; horizon]; m];
            pulse[j][0] = 1.0;
            let inputs: Vec<&[f64]> = pulse.iter().map(Vec::as_slice).collect();
            let response = self.simulate_channels(&inputs, "impulse", "impulse response")?;
            let magnitude: Vec<f64> = (0..horizon)
                .map(|k| response.iter().map(|r| r[k].abs()).sum())
                .collect();
            let total: f64 = magnitude[1..].iter().sum();
            let mut tail = total;
            let mut memory = if total == 0.0 { 0 } else { horizon };
            for (k, v) in magnitude.iter().enumerate().skip(1) {
                if tail <= fraction * total {
                    memory = k - 1;
                    break;
                }
                tail -= v;
            }
            longest = longest.max(memory);
        }
        Ok(longest)
    }

    /// Runs the channels `inputs` into new output channels from zero state.
    fn simulate_channels(
        &self,
        inputs: &[&[f64]],
        input_name: &'static str,
        output_name: &'static str,
    ) -> Result<Vec<Vec<f64>>> {
        let (p, m) = self.shape();
        let n = inputs.first().map_or(0, |c| c.len());
        crate::channels::check_channels(input_name, inputs, m, "the system's inputs", n)?;
        let mut outputs = vec![vec![0.0; n]; p];
        match self {
            Self::Siso(siso) => siso.simulate_into(inputs[0], &mut outputs[0])?,
            Self::Mimo(ss) => crate::channels::run_channels(
                &mut MimoSimulator::new(ss),
                inputs,
                &mut outputs,
                input_name,
                output_name,
            )?,
            Self::Elements { elements, .. } => {
                crate::channels::check_finite_channels(input_name, inputs)?;
                let mut part = vec![0.0; n];
                for (i, output) in outputs.iter_mut().enumerate() {
                    for (j, input) in inputs.iter().enumerate() {
                        elements[i * m + j].simulate_into(input, &mut part)?;
                        output.iter_mut().zip(&part).for_each(|(y, v)| *y += v);
                    }
                }
            }
        }
        Ok(outputs)
    }
}

fn require_siso(system: &'static str, ss: &DiscreteSs) -> Result<()> {
    if ss.n_inputs() == 1 && ss.n_outputs() == 1 {
        Ok(())
    } else {
        Err(Error::NotSiso {
            system,
            n_inputs: ss.n_inputs(),
            n_outputs: ss.n_outputs(),
        })
    }
}

/// The controller's nominal model G0, discrete, with m inputs (MVs) and p outputs (CVs),
/// used to simulate ŷ = G0·u from the measured input (zero initial state).
///
/// The model need not be stable (an integrating model is a valid MPC model). A SISO model
/// given in state space is kept so, so that high orders are simulated without polynomial
/// arithmetic; one given as a transfer function is simulated as one, its delay as a delay
/// line (O(d) memory, no time per sample), so that any delay up to
/// [`nomsens_lti::MAX_DELAY_SAMPLES`] runs. A multivariable model is a realisation (a
/// transfer matrix through [`DiscreteTfm::to_ss`], whose delays are shift registers per
/// input), simulated by `nomsens-lti`'s [`MimoSimulator`], or element by element
/// ([`NominalModel::from_elements`], for FIR models); a SISO model is its 1 × 1 case.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalModel {
    inner: Form,
}

impl NominalModel {
    /// A nominal model from a discrete state-space system of any shape (m inputs, p
    /// outputs).
    pub fn from_ss(system: DiscreteSs) -> Result<Self> {
        Ok(Self {
            inner: Form::from_ss(system),
        })
    }

    /// A nominal model from a discrete transfer function. Fails when its delay exceeds
    /// [`nomsens_lti::MAX_DELAY_SAMPLES`].
    pub fn from_tf(model: &DiscreteTf) -> Result<Self> {
        Ok(Self {
            inner: Form::Siso(Siso::from_tf(model)?),
        })
    }

    /// A nominal model from a discrete transfer matrix simulated element by element: each
    /// output the sum of its row's transfer functions, each run in direct form with its
    /// delay line ([`nomsens_lti::TfSimulator`]); the 1 × 1 case is
    /// [`NominalModel::from_tf`]. For a matrix of FIRs (a DMC's step-response model: one
    /// coefficient per sample of each channel), which a realisation would hold as a state
    /// per coefficient and a dense simulation would pay for squared; such a model has no
    /// [`NominalModel::state_space`].
    pub fn from_elements(model: &DiscreteTfm) -> Result<Self> {
        let (p, m) = model.shape();
        if (p, m) == (1, 1) {
            return Self::from_tf(model.element(0, 0));
        }
        let elements = (0..p)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| Siso::from_tf(model.element(i, j)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            inner: Form::Elements {
                elements,
                shape: (p, m),
            },
        })
    }

    /// A nominal model from a discrete transfer matrix (p × m, a delay per element): its
    /// element as a transfer function when 1 × 1, else its compact realisation.
    pub fn from_tfm(model: &DiscreteTfm) -> Result<Self> {
        if model.shape() == (1, 1) {
            return Self::from_tf(model.element(0, 0));
        }
        Self::from_ss(model.to_ss()?)
    }

    /// The identity of `channels` channels at `sample_time`: y0 = y − S0·(y − ŷ) is the
    /// one-pass filter with this "model" run on (ŷ, y), which is how a record with a given
    /// ŷ reaches the kernels.
    pub(crate) fn unit(channels: usize, sample_time: f64) -> Result<Self> {
        if channels == 1 {
            return Self::from_tf(&DiscreteTf::gain(1.0, sample_time)?);
        }
        let domain = nomsens_lti::Discrete::new(sample_time)?;
        Self::from_ss(StateSpace::gain(
            DMatrix::identity(channels, channels),
            domain,
        )?)
    }

    /// The system in the form it was given, when SISO.
    pub(crate) fn siso(&self) -> Option<&Siso> {
        self.inner.siso()
    }

    /// The transfer function, when the model is SISO and was given as one or is of low
    /// order.
    pub(crate) fn transfer_function(&self) -> Option<&DiscreteTf> {
        self.inner.transfer()
    }

    /// The model's state-space realisation: the one given, or the observer canonical form
    /// of a SISO transfer function of order (delay included) at most 64; `None` for a
    /// higher one, which is never realised densely.
    pub fn state_space(&self) -> Option<&DiscreteSs> {
        self.inner.system()
    }

    /// The number of inputs m (MVs).
    pub fn n_inputs(&self) -> usize {
        self.inner.shape().1
    }

    /// The number of outputs p (CVs).
    pub fn n_outputs(&self) -> usize {
        self.inner.shape().0
    }

    /// The sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.inner.sample_time()
    }

    /// ŷ = G0·u from zero initial state, for a SISO model; [`Error::NotSiso`] otherwise
    /// (use [`NominalModel::simulate_channels`]).
    pub fn simulate(&self, input: &[f64]) -> Result<Vec<f64>> {
        let mut model_output = vec![0.0; input.len()];
        self.simulate_into(input, &mut model_output)?;
        Ok(model_output)
    }

    /// ŷ = G0·u from zero initial state for a model of any shape: one input slice per MV
    /// (all equally long), one output per CV. Fails when the number of inputs is not the
    /// model's, their lengths differ, or a sample is not finite (naming the channel).
    pub fn simulate_channels(&self, inputs: &[&[f64]]) -> Result<Vec<Vec<f64>>> {
        self.inner
            .simulate_channels(inputs, "input", "model_output")
    }

    /// The samples after which G0's impulse response has spent all but `fraction` of its
    /// ℓ1 norm over the first `horizon` samples (its direct term excluded): the model's
    /// memory, delay included; the longest over the inputs of a multivariable model.
    /// `horizon` when it has not settled by then (an integrator).
    pub fn memory(&self, fraction: f64, horizon: usize) -> Result<usize> {
        self.inner.memory(fraction, horizon)
    }

    /// The largest input delay over the channels, in samples: for each channel (CV i,
    /// MV j) the first sample of its impulse response above 1e-12 of its largest value,
    /// looked for within `horizon` samples (`horizon` when none is found). A SISO model's
    /// is its delay nk; it sets how far the matched Ivar's FIR must reach
    /// ([`crate::EvidenceSettings::model_error_length_for`]).
    pub fn largest_delay(&self, horizon: usize) -> Result<usize> {
        let (p, m) = self.inner.shape();
        let horizon = horizon.max(1);
        let mut largest = 0;
        for j in 0..m {
            let mut pulse = vec![vec![0.0; horizon]; m];
            pulse[j][0] = 1.0;
            let inputs: Vec<&[f64]> = pulse.iter().map(Vec::as_slice).collect();
            let response = self.simulate_channels(&inputs)?;
            for channel in response.iter().take(p) {
                let peak = channel.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
                let first = channel
                    .iter()
                    .position(|v| v.abs() > 1e-12 * peak)
                    .unwrap_or(horizon);
                largest = largest.max(first);
            }
        }
        Ok(largest)
    }

    /// ŷ = G0·u from zero initial state, written into `model_output`, for a SISO model.
    ///
    /// Fails with [`Error::LengthMismatch`] when `model_output` is not as long as `input`,
    /// and with [`Error::NotSiso`] for a multivariable model.
    pub fn simulate_into(&self, input: &[f64], model_output: &mut [f64]) -> Result<()> {
        self.inner
            .require_siso("nominal model")?
            .simulate_into(input, model_output)
    }
}

/// The nominal output sensitivity S0: the response of y to an additive output disturbance
/// in the nominal loop (controller with its own model as the plant), p × p.
///
/// For a two-degree-of-freedom linear controller u = C_r·r − C_y·y it is
/// S0 = (I + G0·C_y)⁻¹ (see `docs/method.md`); for a one-degree-of-freedom SISO controller
/// (C_r = C_y) it equals the paper's 1 − T0 (eq. 4). It must be stable, since the nominal
/// output is S0 applied to y − ŷ. Given in state space it is kept so; given as a transfer
/// function it is kept as one (its stability by the Schur–Cohn test, its delay as a
/// delay line).
#[derive(Debug, Clone, PartialEq)]
pub struct NominalSensitivity {
    pub(crate) inner: Form,
    spectral_radius: f64,
    /// Per CV, whether it integrates (module `integrating`); empty when none does.
    pub(crate) integrating: Vec<bool>,
}

impl NominalSensitivity {
    /// S0 from a square discrete state-space system (p × p, SISO the 1 × 1 case); fails
    /// unless it is stable (and above [`nomsens_lti::MAX_ROOT_ORDER`] states, whose poles
    /// are not computed).
    pub fn from_ss(system: DiscreteSs) -> Result<Self> {
        if system.n_inputs() != system.n_outputs() {
            return Err(Error::NotSquare {
                system: "nominal sensitivity",
                n_inputs: system.n_inputs(),
                n_outputs: system.n_outputs(),
            });
        }
        let spectral_radius = system.spectral_radius()?;
        if spectral_radius.is_nan() || spectral_radius >= 1.0 {
            return Err(Error::Unstable {
                system: "nominal sensitivity",
                spectral_radius,
            });
        }
        Ok(Self {
            inner: Form::from_ss(system),
            spectral_radius,
            integrating: Vec::new(),
        })
    }

    /// S0 from a discrete transfer function. Fails unless its denominator passes the
    /// Schur–Cohn test, and above delay [`nomsens_lti::MAX_DELAY_SAMPLES`]. No roots are
    /// computed (the spectral radius is [`nomsens_lti::poly::schur_spectral_radius`]), so
    /// the order has no bound beyond memory: a loop's S0 of order thousands in polynomial
    /// form is filtered at O(order) per sample.
    pub fn from_tf(sensitivity: &DiscreteTf) -> Result<Self> {
        let spectral_radius = nomsens_lti::poly::schur_spectral_radius(sensitivity.den());
        if !nomsens_lti::poly::is_schur_stable(sensitivity.den()) {
            return Err(Error::Unstable {
                system: "nominal sensitivity",
                spectral_radius,
            });
        }
        Ok(Self {
            inner: Form::Siso(Siso::from_tf(sensitivity)?),
            // Roots within rounding of the circle may pass the test and round to 1 here.
            spectral_radius: spectral_radius.min(1.0 - f64::EPSILON / 2.0),
            integrating: Vec::new(),
        })
    }

    /// The system in the form it was given, when SISO.
    pub(crate) fn siso(&self) -> Option<&Siso> {
        self.inner.siso()
    }

    /// The transfer function, when S0 is SISO and was given as one or is of low order.
    pub(crate) fn transfer_function(&self) -> Option<&DiscreteTf> {
        self.inner.transfer()
    }

    /// S0 from coefficients in ascending powers of z⁻¹ (as `lfilter` takes them).
    pub fn from_coefficients(num: Vec<f64>, den: Vec<f64>, sample_time: f64) -> Result<Self> {
        Self::from_tf(&DiscreteTf::new(num, den, sample_time)?)
    }

    /// S0 = 1 − T0 from the nominal complementary sensitivity T0 (the paper's eq. 4).
    ///
    /// This is the output sensitivity only for one-degree-of-freedom controllers; for a
    /// controller with set-point preview or a disturbance observer use
    /// [`NominalSensitivity::from_loop`] or an output-disturbance experiment instead.
    pub fn from_complementary_tf(complementary: &DiscreteTf) -> Result<Self> {
        Self::from_tf(&complementary.one_minus()?)
    }

    /// S0 = I − T0 from a state-space T0 (see [`NominalSensitivity::from_complementary_tf`]).
    pub fn from_complementary_ss(complementary: &DiscreteSs) -> Result<Self> {
        if complementary.n_inputs() != complementary.n_outputs() {
            return Err(Error::NotSquare {
                system: "nominal complementary sensitivity",
                n_inputs: complementary.n_inputs(),
                n_outputs: complementary.n_outputs(),
            });
        }
        Self::from_ss(complementary.one_minus()?)
    }

    /// The exact S0 = 1/(1 + G0·C_y) from a SISO model and the feedback part C_y of a
    /// linear controller u = C_r·r − C_y·y (see `docs/method.md`). For a multivariable
    /// controller, `nomsens-mpc`'s `LinearController::nominal_loop` gives S0.
    ///
    /// Fails when the model has no dense realisation (order above 64, delay included):
    /// give the loop's S0 as a transfer function or a realisation instead.
    pub fn from_loop(model: &NominalModel, feedback_controller: &DiscreteSs) -> Result<Self> {
        require_siso("feedback controller", feedback_controller)?;
        model.inner.require_siso("nominal model")?;
        check_same_sample_time(
            "nominal model",
            model.sample_time(),
            "feedback controller",
            feedback_controller.sample_time(),
        )?;
        let Some(model_ss) = model.state_space() else {
            return Err(nomsens_lti::Error::OrderTooHigh {
                operation: "the loop's S0 from a realised model",
                order: model.transfer_function().map_or(0, DiscreteTf::order),
                max: REALISED_MAX_ORDER,
            }
            .into());
        };
        let loop_gain = model_ss.series(feedback_controller)?;
        let unity = StateSpace::gain(DMatrix::from_element(1, 1, 1.0), loop_gain.domain())?;
        Self::from_ss(unity.feedback(&loop_gain)?)
    }

    /// The exact S0 from a transfer-function feedback part C_y (see [`NominalSensitivity::from_loop`]).
    pub fn from_loop_tf(model: &NominalModel, feedback_controller: &DiscreteTf) -> Result<Self> {
        Self::from_loop(model, &feedback_controller.to_observer_ss()?)
    }

    /// The state-space realisation of S0: the one given, or that of a SISO transfer
    /// function of order at most 64 (delay included); `None` for a higher one.
    pub fn state_space(&self) -> Option<&DiscreteSs> {
        self.inner.system()
    }

    /// The number of channels p (S0 is p × p).
    pub fn n_channels(&self) -> usize {
        self.inner.shape().0
    }

    /// The samples after which S0's impulse response has spent all but `fraction` of its
    /// ℓ1 norm over the first `horizon` samples (its direct term excluded): the nominal
    /// loop's memory (the longest over the channels). `horizon` when it has not settled by
    /// then; 0 for a static S0.
    pub fn memory(&self, fraction: f64, horizon: usize) -> Result<usize> {
        self.inner.memory(fraction, horizon)
    }

    /// One stateful filter per input channel k of S0: the response of all p outputs to
    /// input k alone, continued from call to call (see [`ColumnFilter`]).
    pub(crate) fn column_filters(&self) -> Result<Vec<ColumnFilter>> {
        match &self.inner {
            Form::Siso(Siso::Transfer { tf, .. }) => Ok(vec![ColumnFilter::Transfer(
                nomsens_lti::TfSimulator::new(tf)?,
            )]),
            Form::Siso(Siso::Realised { ss, .. }) => Ok(vec![ColumnFilter::realised(ss)]),
            Form::Elements { shape, .. } => Err(Error::NotSiso {
                system: "nominal sensitivity given element by element (S0 is a realisation)",
                n_inputs: shape.1,
                n_outputs: shape.0,
            }),
            Form::Mimo(ss) => (0..ss.n_inputs())
                .map(|k| {
                    let column = StateSpace::new(
                        ss.a().clone(),
                        ss.b().columns(k, 1).into_owned(),
                        ss.c().clone(),
                        ss.d().columns(k, 1).into_owned(),
                        ss.domain(),
                    )?;
                    Ok(ColumnFilter::realised(&column))
                })
                .collect(),
        }
    }

    /// S0 applied to p channels from zero state (any p, SISO included).
    pub fn filter_channels(&self, inputs: &[&[f64]]) -> Result<Vec<Vec<f64>>> {
        self.inner
            .simulate_channels(inputs, "sensitivity input", "sensitivity output")
    }

    /// The largest pole modulus of S0 (below 1).
    pub fn spectral_radius(&self) -> f64 {
        self.spectral_radius
    }

    /// The sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.inner.sample_time()
    }
}

/// One input channel of a system, filtered with its state kept between calls: how the
/// matched Ivar filters long records chunk by chunk. A
/// transfer function runs in direct form with its delay line, a realisation through
/// [`MimoSimulator`] (lifted where its cost rule says so).
#[derive(Debug, Clone)]
pub(crate) enum ColumnFilter {
    /// A SISO transfer function.
    Transfer(nomsens_lti::TfSimulator),
    /// A single-input realisation and its state.
    Realised {
        simulator: Box<MimoSimulator>,
        state: Vec<f64>,
    },
}

impl ColumnFilter {
    pub(crate) fn realised(ss: &DiscreteSs) -> Self {
        Self::Realised {
            simulator: Box::new(MimoSimulator::new(ss)),
            state: vec![0.0; ss.n_states()],
        }
    }

    /// Runs `input` into `output` (sample-major, `input.len()` × the outputs),
    /// continuing from the state the previous call left. Allocates nothing.
    pub(crate) fn run(&mut self, input: &[f64], output: &mut [f64]) -> Result<()> {
        match self {
            Self::Transfer(simulator) => simulator.run(input, output)?,
            Self::Realised { simulator, state } => simulator.run(input, output, state)?,
        }
        Ok(())
    }

    /// The outputs per sample.
    pub(crate) fn n_outputs(&self) -> usize {
        match self {
            Self::Transfer(_) => 1,
            Self::Realised { simulator, .. } => simulator.n_outputs(),
        }
    }

    /// Sets the state to zero.
    pub(crate) fn reset(&mut self) {
        match self {
            Self::Transfer(simulator) => simulator.reset(),
            Self::Realised { state, .. } => state.fill(0.0),
        }
    }
}
