//! The two systems the method needs: the controller's nominal model G0 and the nominal
//! output sensitivity S0.

use nalgebra::DMatrix;
use nomsens_lti::{DiscreteSs, DiscreteTf, StateSpace};

use crate::error::{Error, Result, check_same_sample_time};
use crate::realise::{
    MAX_LIFTING_GROWTH, lti_block_len, observer_canonical, power_growth, simulate_siso,
    simulate_siso_into,
};

/// Systems up to this order given in state space are also converted to a transfer
/// function here (for the cascade kernel); higher orders are converted, and checked
/// against the realisation's impulse response, only when the one-pass filter is built.
const TRANSFER_MAX_ORDER: usize = crate::nominal_output::CASCADE_MAX_ORDER;

fn low_order_transfer(system: &DiscreteSs) -> Option<DiscreteTf> {
    if system.n_states() > TRANSFER_MAX_ORDER {
        return None;
    }
    system.to_tf().ok()
}

/// Whether `nomsens-lti`'s blocked simulation is accurate for this realisation.
fn lifting_ok(system: &DiscreteSs) -> bool {
    system.n_states() < nomsens_lti::BLOCKED_MIN_STATES
        || power_growth(system.a(), lti_block_len(system.n_states())) <= MAX_LIFTING_GROWTH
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

/// The controller's nominal model G0, SISO and discrete, used to simulate ŷ = G0·u from
/// the measured input (zero initial state).
///
/// The model need not be stable (an integrating model is a valid MPC model); it is kept
/// in state space so that high orders are simulated without polynomial arithmetic.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalModel {
    system: DiscreteSs,
    transfer: Option<DiscreteTf>,
    lifting_ok: bool,
}

impl NominalModel {
    /// A nominal model from a SISO discrete state-space system.
    pub fn from_ss(system: DiscreteSs) -> Result<Self> {
        require_siso("nominal model", &system)?;
        let lifting_ok = lifting_ok(&system);
        let transfer = low_order_transfer(&system);
        Ok(Self {
            system,
            transfer,
            lifting_ok,
        })
    }

    /// A nominal model from a discrete transfer function (its observer canonical
    /// realisation, which is direct form II transposed; the delay absorbed into states).
    pub fn from_tf(model: &DiscreteTf) -> Result<Self> {
        let mut checked = Self::from_ss(observer_canonical(model)?)?;
        checked.transfer = Some(model.clone());
        Ok(checked)
    }

    /// The transfer function, when the model was given as one or is of low order.
    pub(crate) fn transfer_function(&self) -> Option<&DiscreteTf> {
        self.transfer.as_ref()
    }

    /// The model's state-space realisation.
    pub fn state_space(&self) -> &DiscreteSs {
        &self.system
    }

    /// The sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.system.sample_time()
    }

    /// ŷ = G0·u from zero initial state.
    pub fn simulate(&self, input: &[f64]) -> Vec<f64> {
        let mut model_output = vec![0.0; input.len()];
        self.simulate_into(input, &mut model_output);
        model_output
    }

    /// ŷ = G0·u from zero initial state, written into `model_output`.
    ///
    /// # Panics
    /// When `model_output` is not as long as `input` (a caller's shape bug).
    #[track_caller]
    pub fn simulate_into(&self, input: &[f64], model_output: &mut [f64]) {
        assert_eq!(input.len(), model_output.len(), "model_output length");
        simulate_siso_into(&self.system, self.lifting_ok, input, model_output);
    }
}

/// The nominal output sensitivity S0: the response of y to an additive output disturbance
/// in the nominal loop (controller with its own model as the plant).
///
/// For a two-degree-of-freedom linear controller u = C_r·r − C_y·y it is
/// S0 = 1/(1 + G0·C_y) (METHOD.md §2); for a one-degree-of-freedom controller (C_r = C_y)
/// it equals the paper's 1 − T0 (eq. 4). It is stored as a SISO discrete state-space
/// system and must be stable, since the nominal output is S0 applied to y − ŷ.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalSensitivity {
    system: DiscreteSs,
    transfer: Option<DiscreteTf>,
    spectral_radius: f64,
    lifting_ok: bool,
}

impl NominalSensitivity {
    /// S0 from a SISO discrete state-space system; fails unless it is stable.
    pub fn from_ss(system: DiscreteSs) -> Result<Self> {
        require_siso("nominal sensitivity", &system)?;
        let spectral_radius = system.spectral_radius()?;
        if spectral_radius >= 1.0 {
            return Err(Error::Unstable {
                system: "nominal sensitivity",
                spectral_radius,
            });
        }
        let lifting_ok = lifting_ok(&system);
        let transfer = low_order_transfer(&system);
        Ok(Self {
            system,
            transfer,
            spectral_radius,
            lifting_ok,
        })
    }

    /// S0 from a discrete transfer function (observer canonical realisation).
    pub fn from_tf(sensitivity: &DiscreteTf) -> Result<Self> {
        let mut checked = Self::from_ss(observer_canonical(sensitivity)?)?;
        checked.transfer = Some(sensitivity.clone());
        Ok(checked)
    }

    /// The transfer function, when S0 was given as one or is of low order.
    pub(crate) fn transfer_function(&self) -> Option<&DiscreteTf> {
        self.transfer.as_ref()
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
        Self::from_ss(observer_canonical(complementary)?.one_minus()?)
    }

    /// S0 = 1 − T0 from a state-space T0 (see [`NominalSensitivity::from_complementary_tf`]).
    pub fn from_complementary_ss(complementary: &DiscreteSs) -> Result<Self> {
        require_siso("nominal complementary sensitivity", complementary)?;
        Self::from_ss(complementary.one_minus()?)
    }

    /// The exact S0 = 1/(1 + G0·C_y) from the model and the feedback part C_y of a
    /// linear controller u = C_r·r − C_y·y (METHOD.md §2).
    pub fn from_loop(model: &NominalModel, feedback_controller: &DiscreteSs) -> Result<Self> {
        require_siso("feedback controller", feedback_controller)?;
        check_same_sample_time(
            "nominal model",
            model.sample_time(),
            "feedback controller",
            feedback_controller.sample_time(),
        )?;
        let loop_gain = model.state_space().series(feedback_controller)?;
        let unity = StateSpace::gain(DMatrix::from_element(1, 1, 1.0), loop_gain.domain())?;
        Self::from_ss(unity.feedback(&loop_gain)?)
    }

    /// The exact S0 from a transfer-function feedback part C_y (see [`NominalSensitivity::from_loop`]).
    pub fn from_loop_tf(model: &NominalModel, feedback_controller: &DiscreteTf) -> Result<Self> {
        Self::from_loop(model, &observer_canonical(feedback_controller)?)
    }

    /// The state-space realisation of S0.
    pub fn state_space(&self) -> &DiscreteSs {
        &self.system
    }

    /// The largest pole modulus of S0 (below 1).
    pub fn spectral_radius(&self) -> f64 {
        self.spectral_radius
    }

    /// The sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.system.sample_time()
    }

    /// S0 applied to `signal` from zero initial state.
    pub fn filter(&self, signal: &[f64]) -> Vec<f64> {
        simulate_siso(&self.system, self.lifting_ok, signal)
    }
}
