//! The validated record of one closed loop: set points, inputs, outputs and model outputs,
//! one channel per CV or MV (a SISO record has one of each).

use std::borrow::Cow;

use crate::channels::{check_channels, check_finite_channels};
use crate::error::{Error, Result};
use crate::nominal_output::NominalOutputFilter;
use crate::systems::{NominalModel, NominalSensitivity};

/// The fewest samples a record may have: a variance needs two.
pub const MIN_SAMPLES: usize = 2;

/// A recorded loop: set points r (one per CV), measured inputs u (one per MV), measured
/// outputs y (one per CV) and the model outputs ŷ = G0·u (one per CV), all equally long
/// and finite.
///
/// The record borrows the measured signals; ŷ is borrowed when given and owned when
/// computed from the model. The SISO accessors ([`RecordedLoop::set_point`] and its
/// siblings) give the first channel, which is the only one of a SISO record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedLoop<'a> {
    set_points: Vec<&'a [f64]>,
    inputs: Vec<&'a [f64]>,
    outputs: Vec<&'a [f64]>,
    model_outputs: Vec<Cow<'a, [f64]>>,
    /// The measured disturbances d (DVs), one per DV; none by default.
    disturbances: Vec<&'a [f64]>,
}

impl<'a> RecordedLoop<'a> {
    /// A SISO record with a given model output ŷ (for example the MPC's own prediction
    /// log).
    ///
    /// Fails when a signal is shorter or longer than `set_point`, when a sample is not
    /// finite, or when there are fewer than [`MIN_SAMPLES`] samples.
    pub fn new(
        set_point: &'a [f64],
        input: &'a [f64],
        output: &'a [f64],
        model_output: &'a [f64],
    ) -> Result<Self> {
        Self::validate_measured(&[set_point], &[input], &[output], (1, 1))?;
        Self::validate_model_outputs(&[model_output], set_point.len())?;
        Ok(Self {
            set_points: vec![set_point],
            inputs: vec![input],
            outputs: vec![output],
            model_outputs: vec![Cow::Borrowed(model_output)],
            disturbances: Vec::new(),
        })
    }

    /// A SISO record whose model output is simulated as ŷ = G0·u from zero initial state.
    pub fn with_model(
        set_point: &'a [f64],
        input: &'a [f64],
        output: &'a [f64],
        model: &NominalModel,
    ) -> Result<Self> {
        Self::multivariable(&[set_point], &[input], &[output], model)
    }

    /// A record of any shape whose model outputs are simulated as ŷ = G0·u from zero
    /// initial state: one set point and one output per CV (the model's outputs), one input
    /// per MV (its inputs), all as long as the first set point.
    ///
    /// Fails when a channel count is not the model's, a channel's length differs, a
    /// sample is not finite (naming the signal, its channel and the sample), or there are
    /// fewer than [`MIN_SAMPLES`] samples.
    pub fn multivariable(
        set_points: &[&'a [f64]],
        inputs: &[&'a [f64]],
        outputs: &[&'a [f64]],
        model: &NominalModel,
    ) -> Result<Self> {
        Self::simulated(set_points, (inputs, &[]), outputs, model)
    }

    /// The record whose model outputs G0·[u; d] are simulated from zero state, G0 with
    /// one input per MV and then per DV.
    fn simulated(
        set_points: &[&'a [f64]],
        (inputs, disturbances): (&[&'a [f64]], &[&'a [f64]]),
        outputs: &[&'a [f64]],
        model: &NominalModel,
    ) -> Result<Self> {
        let q = disturbances.len();
        Self::validate_measured(
            set_points,
            inputs,
            outputs,
            (model.n_outputs(), model.n_inputs().saturating_sub(q)),
        )?;
        let n = set_points[0].len();
        check_channels("disturbances", disturbances, q, "the model's DV inputs", n)?;
        check_finite_channels("disturbance", disturbances)?;
        let all: Vec<&[f64]> = inputs.iter().chain(disturbances).copied().collect();
        let simulated = model.simulate_channels(&all)?;
        // An unstable or badly scaled model can overflow even on finite input.
        let views: Vec<&[f64]> = simulated.iter().map(Vec::as_slice).collect();
        check_finite_channels("model_output", &views)?;
        Ok(Self {
            set_points: set_points.to_vec(),
            inputs: inputs.to_vec(),
            outputs: outputs.to_vec(),
            model_outputs: simulated.into_iter().map(Cow::Owned).collect(),
            disturbances: disturbances.to_vec(),
        })
    }

    /// A record of any shape with given model outputs ŷ, one per CV (see
    /// [`RecordedLoop::multivariable`]; the MV count is taken from `inputs`).
    pub fn multivariable_with_outputs(
        set_points: &[&'a [f64]],
        inputs: &[&'a [f64]],
        outputs: &[&'a [f64]],
        model_outputs: &[&'a [f64]],
    ) -> Result<Self> {
        Self::validate_measured(
            set_points,
            inputs,
            outputs,
            (set_points.len(), inputs.len()),
        )?;
        let n = set_points.first().map_or(0, |c| c.len());
        Self::validate_model_outputs(model_outputs, n)?;
        check_channels(
            "model_output",
            model_outputs,
            set_points.len(),
            "the set points' count",
            n,
        )?;
        Ok(Self {
            set_points: set_points.to_vec(),
            inputs: inputs.to_vec(),
            outputs: outputs.to_vec(),
            model_outputs: model_outputs.iter().map(|c| Cow::Borrowed(*c)).collect(),
            disturbances: Vec::new(),
        })
    }

    /// A record of any shape with measured disturbances (DVs, one signal per DV), whose
    /// model outputs are simulated as ŷ = G0·u + G0d·d from zero initial state: `model` has
    /// the MVs' inputs first and then the DVs' (p × (m + q)).
    ///
    /// Fails as [`RecordedLoop::multivariable`] does, and when a DV's length differs or a
    /// sample is not finite (named `disturbance` with its channel and sample).
    pub fn multivariable_with_disturbances(
        set_points: &[&'a [f64]],
        inputs: &[&'a [f64]],
        disturbances: &[&'a [f64]],
        outputs: &[&'a [f64]],
        model: &NominalModel,
    ) -> Result<Self> {
        let q = disturbances.len();
        if model.n_inputs() <= q {
            return Err(Error::ChannelCount {
                what: "model inputs",
                expected: inputs.len() + q,
                found: model.n_inputs(),
                reason: "one per MV and one per DV",
            });
        }
        Self::simulated(set_points, (inputs, disturbances), outputs, model)
    }

    /// The record with the measured disturbances `disturbances` (DVs, one signal per DV)
    /// beside its inputs: the model outputs given must then hold their effect,
    /// ŷ = G0·u + G0d·d. The model error's estimate takes each DV as a regressor and as its
    /// own instrument (docs/method.md §2).
    ///
    /// Fails when a DV's length is not the record's or a sample is not finite.
    pub fn with_disturbances(mut self, disturbances: &[&'a [f64]]) -> Result<Self> {
        let n = self.n_samples();
        check_channels(
            "disturbances",
            disturbances,
            disturbances.len(),
            "the record's samples",
            n,
        )?;
        check_finite_channels("disturbance", disturbances)?;
        self.disturbances = disturbances.to_vec();
        Ok(self)
    }

    fn validate_model_outputs(model_outputs: &[&[f64]], n: usize) -> Result<()> {
        if model_outputs.len() == 1 && model_outputs[0].len() != n {
            return Err(Error::LengthMismatch {
                signal: "model_output",
                reference: "set_point",
                expected: n,
                found: model_outputs[0].len(),
            });
        }
        check_finite_channels("model_output", model_outputs)
    }

    fn validate_measured(
        set_points: &[&[f64]],
        inputs: &[&[f64]],
        outputs: &[&[f64]],
        (p, m): (usize, usize),
    ) -> Result<()> {
        if p == 0 || m == 0 {
            return Err(Error::ChannelCount {
                what: if p == 0 { "set_points" } else { "inputs" },
                expected: 1,
                found: 0,
                reason: "a loop has at least one CV and one MV",
            });
        }
        let n = set_points.first().map_or(0, |c| c.len());
        if (p, m) == (1, 1) && set_points.len() == 1 && inputs.len() == 1 && outputs.len() == 1 {
            // The SISO names of the signals, as a SISO user knows them.
            for (signal, values) in [("input", inputs[0]), ("output", outputs[0])] {
                if values.len() != n {
                    return Err(Error::LengthMismatch {
                        signal,
                        reference: "set_point",
                        expected: n,
                        found: values.len(),
                    });
                }
            }
        }
        check_channels("set_points", set_points, p, "the model's outputs", n)?;
        check_channels("outputs", outputs, p, "the model's outputs", n)?;
        check_channels("inputs", inputs, m, "the model's inputs", n)?;
        if n < MIN_SAMPLES {
            return Err(Error::TooFewSamples {
                purpose: "a recorded loop",
                required: MIN_SAMPLES,
                found: n,
            });
        }
        check_finite_channels("set_point", set_points)?;
        check_finite_channels("input", inputs)?;
        check_finite_channels("output", outputs)
    }

    /// The set point r (the first CV's).
    pub fn set_point(&self) -> &[f64] {
        self.set_points[0]
    }
    /// The measured input u (the first MV's).
    pub fn input(&self) -> &[f64] {
        self.inputs[0]
    }
    /// The measured output y (the first CV's).
    pub fn output(&self) -> &[f64] {
        self.outputs[0]
    }
    /// The model output ŷ = G0·u (the first CV's).
    pub fn model_output(&self) -> &[f64] {
        &self.model_outputs[0]
    }
    /// The set points, one per CV.
    pub fn set_points(&self) -> &[&'a [f64]] {
        &self.set_points
    }
    /// The measured inputs, one per MV.
    pub fn inputs(&self) -> &[&'a [f64]] {
        &self.inputs
    }
    /// The measured outputs, one per CV.
    pub fn outputs(&self) -> &[&'a [f64]] {
        &self.outputs
    }
    /// The model outputs ŷ, one per CV.
    pub fn model_outputs(&self) -> Vec<&[f64]> {
        self.model_outputs.iter().map(|c| c.as_ref()).collect()
    }
    /// The measured disturbances d, one per DV (none unless given).
    pub fn disturbances(&self) -> &[&'a [f64]] {
        &self.disturbances
    }
    /// The number of DVs q.
    pub fn n_disturbances(&self) -> usize {
        self.disturbances.len()
    }
    /// The number of CVs p.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }
    /// The number of MVs m.
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }
    /// Whether the record has one CV and one MV.
    pub fn is_siso(&self) -> bool {
        self.n_outputs() == 1 && self.n_inputs() == 1
    }
    /// The number of samples.
    pub fn n_samples(&self) -> usize {
        self.set_points[0].len()
    }

    /// Fails with [`Error::TooFewSamples`] unless the record has at least `required` samples.
    pub(crate) fn require_samples(&self, required: usize, purpose: &'static str) -> Result<()> {
        if self.n_samples() >= required {
            Ok(())
        } else {
            Err(Error::TooFewSamples {
                purpose,
                required,
                found: self.n_samples(),
            })
        }
    }

    /// Fails with [`Error::NotSiso`] unless the record is SISO.
    pub(crate) fn require_siso(&self, purpose: &'static str) -> Result<()> {
        if self.is_siso() {
            Ok(())
        } else {
            Err(Error::NotSiso {
                system: purpose,
                n_inputs: self.n_inputs(),
                n_outputs: self.n_outputs(),
            })
        }
    }

    /// The measured control error y − r (the first CV's).
    pub fn control_error(&self) -> Vec<f64> {
        self.output()
            .iter()
            .zip(self.set_point())
            .map(|(y, r)| y - r)
            .collect()
    }

    /// The model error y − ŷ (the first CV's), which S0 turns into y − y0.
    pub fn model_error(&self) -> Vec<f64> {
        self.output()
            .iter()
            .zip(self.model_output())
            .map(|(y, y_hat)| y - y_hat)
            .collect()
    }

    /// The nominal output y0 = y − S0·(y − ŷ) (eq. 4, with S0 the output sensitivity) of a
    /// SISO record; [`Error::NotSiso`] otherwise (see [`RecordedLoop::nominal_outputs`]).
    ///
    /// It runs the one-pass kernels of [`NominalOutputFilter`] on (ŷ, y) with a unit-gain
    /// model, so that every nominal output is computed one way, by the kernels the benches
    /// measure. Fails when y0 is not finite (finite data that overflow).
    pub fn nominal_output(&self, sensitivity: &NominalSensitivity) -> Result<Vec<f64>> {
        self.require_siso("a record's SISO nominal output")?;
        Ok(self.nominal_outputs(sensitivity)?.remove(0))
    }

    /// The nominal outputs y0 = y − S0·(y − ŷ), one per CV, with the p × p S0 (eq. 4; a
    /// SISO record gives one).
    pub fn nominal_outputs(&self, sensitivity: &NominalSensitivity) -> Result<Vec<Vec<f64>>> {
        let unit = NominalModel::unit(self.n_outputs(), sensitivity.sample_time())?;
        let model_outputs = self.model_outputs();
        NominalOutputFilter::new(sensitivity, &unit)?
            .nominal_output_channels(&model_outputs, &self.outputs)
    }
}
