//! The controller's model G0: built from its description (a transfer matrix, continuous
//! or discrete, a discrete state space, or a DMC's step-response table; a transfer
//! function is the 1 × 1 matrix), checked to be usable for ŷ = G0·u, and reported.
//!
//! A step-response table s_ij(1..=N) is the model a DMC-type controller holds: the FIR
//! ŷ_i(t) = Σ_j Σ_(k=1..N) (s_ij(k) − s_ij(k − 1))·u_j(t − k), s_ij(0) = 0, whose step
//! response is the table up to N and holds s_ij(N) beyond, as the controller's own
//! prediction does. The DMC is built on that transfer matrix, so its step coefficients are
//! the table's; ŷ is simulated element by element, each channel's FIR in direct form
//! (`nomsens_assess::NominalModel::from_elements`), since a realisation would hold a
//! state per coefficient.

use nalgebra::DMatrix;
use nomsens_assess::NominalModel;
use nomsens_lti::{ContinuousTf, Discrete, DiscreteSs, DiscreteTf, DiscreteTfm, StateSpace};
use serde::Serialize;

use crate::error::{Place, Result, assess_error, invalid, lti_error};

mod integrating;

use integrating::{check_element, integrates, integrating_rows};

/// What the messages call the model.
pub(crate) const MODEL: &str = "[model] (the controller's model G0)";

/// Which variable a transfer matrix's coefficients are polynomials in.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// Descending powers of s; discretised by ZOH at the sample time.
    #[default]
    Continuous,
    /// Ascending powers of z⁻¹, at the sample time.
    Discrete,
}

/// One element of a transfer matrix as given.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferElement {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients.
    pub den: Vec<f64>,
    /// The dead time in the time unit (a whole number of samples' worth for a discrete
    /// model).
    pub dead_time: f64,
}

/// The controller's model G0 as described.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSpec {
    /// A p × m transfer matrix: element (i, j) from MV j to CV i (a transfer function is
    /// the 1 × 1 case).
    Transfer {
        /// The elements, rows CVs, columns MVs.
        elements: Vec<Vec<TransferElement>>,
        /// The variable the coefficients are in.
        domain: Domain,
    },
    /// A discrete state space x(k+1) = a·x + b·u, y = c·x + d·u at the sample time.
    StateSpace {
        /// n × n.
        a: DMatrix<f64>,
        /// n × m.
        b: DMatrix<f64>,
        /// p × n.
        c: DMatrix<f64>,
        /// p × m (must be zero: G0 is strictly proper).
        d: DMatrix<f64>,
    },
    /// A DMC's step-response model at the sample time: `steps[i][j]` holds s_ij(1..=N),
    /// the response of CV i to a unit step of MV j (applied at sample 0) at samples 1 to
    /// N; an empty list is a channel without effect.
    StepResponse {
        /// The coefficients, rows CVs, columns MVs.
        steps: Vec<Vec<Vec<f64>>>,
        /// Per CV, whether it integrates (a level): its channels' step responses ramp
        /// beyond the table's end at their last slope, s(N + k) = s(N) + k·(s(N) − s(N − 1)).
        integrating: Vec<bool>,
    },
}

/// The most coefficients a step-response table may have per channel: the DMC's largest
/// model horizon.
pub const MAX_STEP_COEFFICIENTS: usize = nomsens_mpc::MAX_MODEL_HORIZON;

/// The share of a channel's coefficients at its end over which its step response must
/// have settled (within [`STEP_SETTLED`] of its largest |s|) for no warning to be given.
const STEP_TAIL: f64 = 0.1;

/// How far (relative to the channel's largest |s|) a step response may still move over
/// its last [`STEP_TAIL`] of coefficients and count as settled.
const STEP_SETTLED: f64 = 0.01;

/// A discrete transfer function as reported: z^(−delay)·num(z⁻¹)/den(z⁻¹).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TfReport {
    /// Numerator, ascending powers of z⁻¹.
    pub num: Vec<f64>,
    /// Monic denominator, ascending powers of z⁻¹.
    pub den: Vec<f64>,
    /// Input delay in samples.
    pub delay: usize,
    /// Sample time in seconds.
    pub sample_time: f64,
}

/// Trailing coefficients below this, relative to the largest of num and den, are dropped
/// from a reported S0: a realisation converted to a transfer function keeps one
/// coefficient per state, and the surplus ones come out as rounding noise.
pub const NEGLIGIBLE_COEFFICIENT: f64 = 1e-12;

impl TfReport {
    /// The reported form of `tf`.
    pub fn from_tf(tf: &DiscreteTf) -> Self {
        Self {
            num: tf.num().to_vec(),
            den: tf.den().to_vec(),
            delay: tf.delay(),
            sample_time: tf.sample_time(),
        }
    }

    /// The reported form of `tf` without trailing coefficients below
    /// [`NEGLIGIBLE_COEFFICIENT`] (relative), keeping at least one in each polynomial.
    pub fn from_tf_trimmed(tf: &DiscreteTf) -> Self {
        let scale = tf
            .num()
            .iter()
            .chain(tf.den())
            .fold(0.0f64, |m, c| m.max(c.abs()));
        let trim = |p: &[f64]| -> Vec<f64> {
            let keep = p
                .iter()
                .rposition(|c| c.abs() > NEGLIGIBLE_COEFFICIENT * scale)
                .map_or(1, |last| last + 1);
            p[..keep].to_vec()
        };
        Self {
            num: trim(tf.num()),
            den: trim(tf.den()),
            delay: tf.delay(),
            sample_time: tf.sample_time(),
        }
    }
}

/// G0 as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    /// The states of G0's realisation (its delays included).
    pub order: usize,
    /// The discrete elements, rows CVs and columns MVs, when G0 was given as a transfer
    /// matrix (or function) or a step-response table (its FIRs); `None` for a state space.
    pub elements: Option<Vec<Vec<TfReport>>>,
    /// Per channel (rows CVs, columns MVs), the step-response table's summary, when G0
    /// was given as one; `None` otherwise.
    pub step_response: Option<Vec<Vec<StepReport>>>,
}

/// One channel of a step-response table as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepReport {
    /// The coefficients s(1..=N).
    pub coefficients: usize,
    /// s(N), the gain the controller holds beyond the table.
    pub gain: f64,
    /// The samples before the response first moves (N when it never does).
    pub dead_time: usize,
}

/// Notes on G0's channels, each with its (CV, MV).
type Notes = Vec<((usize, usize), String)>;

/// The controller's model G0, discrete, checked: stable, strictly proper, not
/// integrating.
#[derive(Debug, Clone)]
pub struct Model {
    nominal: NominalModel,
    transfer: Option<DiscreteTfm>,
    system: Option<DiscreteSs>,
    report: ModelReport,
    /// What the description's own checks found, per channel: a step response that has not
    /// settled.
    notes: Notes,
    /// How many of G0's inputs, the last ones, are measured disturbances (DVs).
    n_disturbances: usize,
    /// Per CV, whether a channel into it integrates (a level); empty when none does.
    integrating: Vec<bool>,
    /// With integrating CVs, G0 with those rows' rates, (1 − z⁻¹)·G0_i: the model the
    /// matched Ivar's estimate of ΔG is sized and localised against.
    rates: Option<NominalModel>,
}

impl Model {
    /// G0 from its description at `sample_time` (in the time unit of the description's
    /// dead times).
    ///
    /// Fails when an element is improper, has direct feedthrough, integrates or is
    /// unstable after discretisation, when a discrete dead time is not a whole number of
    /// samples, or when a state space has a nonzero `d`; the key is named.
    pub fn new(spec: &ModelSpec, sample_time: f64) -> Result<Self> {
        match spec {
            ModelSpec::Transfer { elements, domain } => {
                let (p, m) = (elements.len(), elements.first().map_or(0, Vec::len));
                let mut rows = Vec::with_capacity(p);
                for (i, row) in elements.iter().enumerate() {
                    let mut discrete = Vec::with_capacity(row.len());
                    for (j, element) in row.iter().enumerate() {
                        let key = |k: &str| element_key(k, (i, j), (p, m));
                        discrete.push(element_tf(element, *domain, sample_time, key)?);
                    }
                    rows.push(discrete);
                }
                let tfm = DiscreteTfm::new(rows).map_err(lti_error(Place::Config, MODEL))?;
                Self::from_tfm(tfm)
            }
            ModelSpec::StateSpace { a, b, c, d } => {
                if d.iter().any(|&v| v != 0.0) {
                    return Err(invalid(
                        "model.d",
                        "is not zero: y(k) would depend on u(k) (direct feedthrough); a controller's model must be strictly proper",
                    ));
                }
                let domain = Discrete::new(sample_time).map_err(lti_error(Place::Config, MODEL))?;
                let ss = StateSpace::new(a.clone(), b.clone(), c.clone(), d.clone(), domain)
                    .map_err(lti_error(Place::Config, MODEL))?;
                Self::from_ss(ss)
            }
            ModelSpec::StepResponse { steps, integrating } => {
                Self::from_steps(steps, integrating, sample_time)
            }
        }
    }

    /// G0 from a step-response table (`steps[i][j]` = s_ij(1..=N) at `sample_time`): the
    /// FIR transfer matrix whose step responses are the table (module documentation),
    /// simulated through each row's balanced truncation.
    ///
    /// Fails when the table is empty or ragged in its CVs and MVs, when a coefficient is
    /// not finite, or when no channel has an effect.
    pub fn from_steps(
        steps: &[Vec<Vec<f64>>],
        integrating: &[bool],
        sample_time: f64,
    ) -> Result<Self> {
        const KEY: &str = "model.step_response";
        let (p, m) = (steps.len(), steps.first().map_or(0, Vec::len));
        if p == 0 || m == 0 || steps.iter().any(|row| row.len() != m) {
            return Err(invalid(
                KEY,
                "must give the step responses of a p × m model (rows CVs, columns MVs, each row as long)",
            ));
        }
        if let Some(longest) = steps
            .iter()
            .flatten()
            .map(Vec::len)
            .max()
            .filter(|&l| l > MAX_STEP_COEFFICIENTS)
        {
            return Err(invalid(
                KEY,
                format!(
                    "has {longest} coefficients in a channel; a DMC's model horizon, and so a table, has at most {MAX_STEP_COEFFICIENTS}"
                ),
            ));
        }
        let mut notes = Vec::new();
        let mut rows = Vec::with_capacity(p);
        for (i, row) in steps.iter().enumerate() {
            let mut elements = Vec::with_capacity(m);
            for (j, s) in row.iter().enumerate() {
                let channel = || {
                    if (p, m) == (1, 1) {
                        "the step response".to_string()
                    } else {
                        format!("CV {}'s step response to MV {}", i + 1, j + 1)
                    }
                };
                if let Some(k) = s.iter().position(|v| !v.is_finite()) {
                    return Err(invalid(
                        KEY,
                        format!(
                            "{}: coefficient {} is {}, not a number",
                            channel(),
                            k + 1,
                            s[k]
                        ),
                    ));
                }
                let ramps = integrating.get(i).copied().unwrap_or(false);
                // The impulse response h(k) = s(k) − s(k − 1).
                let impulse: Vec<f64> = s
                    .iter()
                    .scan(0.0, |before, &v| {
                        let h = v - *before;
                        *before = v;
                        Some(h)
                    })
                    .collect();
                // A level's impulse response must settle (to the ramp's slope), another's
                // step response.
                if let Some(note) = unsettled(if ramps { &impulse } else { s }) {
                    notes.push(((i, j), note));
                }
                if ramps && s.iter().any(|&v| v != 0.0) {
                    // The ramp beyond N: h(k) = h(N) for k > N, so G = Δh/(1 − z⁻¹) with
                    // Δh(k) = h(k) − h(k − 1) for k = 1..N (the held h(N) has no term).
                    let dead = impulse.iter().position(|&h| h != 0.0).unwrap_or(0);
                    let held = &impulse[dead..];
                    let num: Vec<f64> = (0..held.len())
                        .map(|k| held[k] - if k > 0 { held[k - 1] } else { 0.0 })
                        .collect();
                    elements.push(
                        DiscreteTf::new(num, vec![1.0, -1.0], sample_time)
                            .map_err(lti_error(Place::Config, MODEL))?
                            .with_delay(1 + dead),
                    );
                    continue;
                }
                let mut impulse = impulse;
                let kept = impulse.iter().rposition(|&h| h != 0.0).map_or(1, |k| k + 1);
                impulse.truncate(kept);
                impulse.resize(kept.max(1), 0.0);
                // The samples before the response moves are the element's delay.
                let dead = impulse[..impulse.len() - 1]
                    .iter()
                    .position(|&h| h != 0.0)
                    .unwrap_or(impulse.len() - 1);
                elements.push(
                    DiscreteTf::new(impulse.split_off(dead), vec![1.0], sample_time)
                        .map_err(lti_error(Place::Config, MODEL))?
                        .with_delay(1 + dead),
                );
            }
            rows.push(elements);
        }
        let tfm = DiscreteTfm::new(rows).map_err(lti_error(Place::Config, MODEL))?;
        if steps.iter().flatten().all(|s| s.iter().all(|&v| v == 0.0)) {
            return Err(invalid(
                KEY,
                "has no channel with an effect: every coefficient is zero",
            ));
        }
        // ŷ element by element, each FIR in direct form: a realisation would hold a state
        // per coefficient of every channel.
        let nominal =
            NominalModel::from_elements(&tfm).map_err(assess_error(Place::Config, MODEL))?;
        let order = tfm.elements().iter().map(|g| g.order() + g.delay()).sum();
        let summaries = steps
            .iter()
            .map(|row| {
                row.iter()
                    .map(|s| StepReport {
                        coefficients: s.len(),
                        gain: s.last().copied().unwrap_or(0.0),
                        dead_time: s.iter().position(|&v| v != 0.0).unwrap_or(s.len()),
                    })
                    .collect()
            })
            .collect();
        Self::with_transfer(tfm, nominal, order, (notes, Some(summaries)))
    }

    /// G0 of the transfer matrix `tfm`, simulated as `nominal`, its realisation of
    /// `order` states, with the description's `notes`.
    fn with_transfer(
        tfm: DiscreteTfm,
        nominal: NominalModel,
        order: usize,
        (notes, step_response): (Notes, Option<Vec<Vec<StepReport>>>),
    ) -> Result<Self> {
        let integrating = integrating_rows(&tfm);
        let rates = match integrating.is_empty() {
            true => None,
            false => Some(
                NominalModel::from_elements(&tfm.with_rates(&integrating))
                    .map_err(assess_error(Place::Config, MODEL))?,
            ),
        };
        let (p, m) = tfm.shape();
        let elements = (0..p)
            .map(|i| {
                (0..m)
                    .map(|j| TfReport::from_tf(tfm.element(i, j)))
                    .collect()
            })
            .collect();
        Ok(Self {
            nominal,
            system: None,
            report: ModelReport {
                order,
                elements: Some(elements),
                step_response,
            },
            integrating,
            rates,
            transfer: Some(tfm),
            notes,
            n_disturbances: 0,
        })
    }

    /// G0 from a discrete transfer matrix, checked element by element.
    pub fn from_tfm(tfm: DiscreteTfm) -> Result<Self> {
        let (p, m) = tfm.shape();
        for i in 0..p {
            for j in 0..m {
                check_element(tfm.element(i, j), &element_key("model", (i, j), (p, m)))?;
            }
        }
        let nominal = NominalModel::from_tfm(&tfm).map_err(assess_error(Place::Config, MODEL))?;
        let order = if (p, m) == (1, 1) {
            let g = tfm.element(0, 0);
            g.order() + g.delay()
        } else {
            nominal.state_space().map_or(0, DiscreteSs::n_states)
        };
        Self::with_transfer(tfm, nominal, order, (Vec::new(), None))
    }

    /// G0 from a discrete state space (D must be zero), checked to be stable.
    pub fn from_ss(ss: DiscreteSs) -> Result<Self> {
        if ss.d().iter().any(|&v| v != 0.0) {
            return Err(invalid(
                "model.d",
                "is not zero: y(k) would depend on u(k) (direct feedthrough); a controller's model must be strictly proper",
            ));
        }
        let radius = ss
            .spectral_radius()
            .map_err(lti_error(Place::Config, MODEL))?;
        if radius.is_nan() || radius >= 1.0 {
            return Err(invalid(
                "model",
                format!(
                    "is unstable or integrating (largest pole modulus {radius:.6} ≥ 1); nomsens needs a stable G0 to simulate ŷ = G0·u over the record"
                ),
            ));
        }
        let nominal =
            NominalModel::from_ss(ss.clone()).map_err(assess_error(Place::Config, MODEL))?;
        Ok(Self {
            nominal,
            transfer: None,
            report: ModelReport {
                order: ss.n_states(),
                elements: None,
                step_response: None,
            },
            system: Some(ss),
            notes: Vec::new(),
            n_disturbances: 0,
            integrating: Vec::new(),
            rates: None,
        })
    }

    /// What looks wrong in G0 itself: a real pole with a negative real part (below
    /// −0.001) is a mode that changes sign every sample, which a sampled process rarely
    /// has, and is what continuous-time coefficients read as discrete ones give
    /// (den = [τ, 1] in z⁻¹ has its pole at −1/τ).
    ///
    /// Channels are named by `cvs` and `mvs` (the record's names) when given, else by
    /// their numbers.
    pub fn warnings(&self, names: Option<(&[String], &[String])>) -> Vec<String> {
        let (p, m) = (self.n_outputs(), self.n_inputs());
        let channel = |(i, j): (usize, usize)| match names {
            _ if (p, m) == (1, 1) => "G0".to_string(),
            Some((cvs, mvs)) => format!("G0's channel {} ← {}", cvs[i], mvs[j]),
            None => format!("G0's element from MV {} to CV {}", j + 1, i + 1),
        };
        let alternating = |poles: &[nomsens_lti::Complex<f64>]| {
            poles
                .iter()
                .find(|z| z.re < -1e-3 && z.im.abs() <= 1e-9 * z.re.abs().max(1.0))
                .map(|z| z.re)
        };
        let advice = "a mode that changes sign every sample, which a sampled process rarely has; if the coefficients are in s (continuous time), set domain = \"continuous\" in [model]";
        let mut out: Vec<String> = self
            .notes
            .iter()
            .map(|&(at, ref note)| format!("The step response of {} {note}", channel(at)))
            .collect();
        if let Some(tfm) = &self.transfer {
            let (p, m) = tfm.shape();
            for i in 0..p {
                for j in 0..m {
                    let Some(pole) = tfm.element(i, j).poles().ok().and_then(|z| alternating(&z))
                    else {
                        continue;
                    };
                    out.push(format!(
                        "{} has a pole at z = {pole:.4}: {advice}.",
                        channel((i, j))
                    ));
                }
            }
        } else if let Some(pole) = self
            .system
            .as_ref()
            .and_then(|ss| ss.poles().ok())
            .and_then(|z| alternating(&z))
        {
            out.push(format!(
                "model.a has an eigenvalue at z = {pole:.4}: {advice}."
            ));
        }
        out
    }

    /// The model as `nomsens-assess` simulates it.
    pub fn nominal(&self) -> &NominalModel {
        &self.nominal
    }

    /// The transfer matrix, when G0 was given as one.
    pub fn transfer(&self) -> Option<&DiscreteTfm> {
        self.transfer.as_ref()
    }

    /// The transfer function of a 1 × 1 model given as one.
    pub fn siso_tf(&self) -> Option<&DiscreteTf> {
        self.transfer
            .as_ref()
            .filter(|t| t.shape() == (1, 1))
            .map(|t| t.element(0, 0))
    }

    /// A state-space realisation (the one given, or the transfer matrix's compact one).
    pub fn state_space(&self) -> Result<DiscreteSs> {
        match (&self.system, &self.transfer) {
            (Some(ss), _) => Ok(ss.clone()),
            (None, Some(tfm)) => tfm.to_ss().map_err(lti_error(Place::Config, MODEL)),
            (None, None) => unreachable!("a model is built from one of the two"),
        }
    }

    /// The number of CVs p.
    pub fn n_outputs(&self) -> usize {
        self.nominal.n_outputs()
    }

    /// The number of G0's inputs: the MVs and the DVs, m + q.
    pub fn n_inputs(&self) -> usize {
        self.nominal.n_inputs()
    }

    /// The number of MVs m, G0's first inputs.
    pub fn n_manipulated(&self) -> usize {
        self.n_inputs() - self.n_disturbances
    }

    /// The number of measured disturbances (DVs) q, G0's last inputs.
    pub fn n_disturbances(&self) -> usize {
        self.n_disturbances
    }

    /// The model whose last `n_disturbances` inputs are measured disturbances (DVs): ŷ =
    /// G0·u + G0d·d, the DMC's feedforward comes from those columns.
    ///
    /// Fails when that leaves no MV.
    pub fn with_disturbances(mut self, n_disturbances: usize) -> Result<Self> {
        let total = self.n_inputs();
        if n_disturbances >= total {
            return Err(invalid(
                "data.d",
                format!(
                    "lists {n_disturbances} measured disturbances, but G0 has {total} inputs: its columns are the MVs of data.u and then one per DV, with at least one MV"
                ),
            ));
        }
        if let Some(tfm) = &self.transfer {
            let (p, m) = tfm.shape();
            for i in 0..p {
                for j in total - n_disturbances..m {
                    if integrates(tfm.element(i, j)) {
                        return Err(invalid(
                            element_key("model", (i, j), (p, m)),
                            "integrates, and it is a measured disturbance's channel (data.d): only an MV's channel into a CV may integrate (a level), since the DMC's feedforward predicts with a step response that settles",
                        ));
                    }
                }
            }
        }
        self.n_disturbances = n_disturbances;
        Ok(self)
    }

    /// G0 as the matched Ivar's estimate of ΔG sees it: with integrating CVs, their rows'
    /// rates (1 − z⁻¹)·G0_i (the estimate is the rates' error); else G0 itself.
    pub fn estimated_model(&self) -> &NominalModel {
        self.rates.as_ref().unwrap_or(&self.nominal)
    }

    /// Per CV, whether it integrates: a channel into it has a pole at z = 1 (a level).
    /// Its matched Ivar is then judged on its rate (`nomsens_assess`'s
    /// `NominalSensitivity::with_integrating_outputs`).
    pub fn integrating_outputs(&self) -> Vec<bool> {
        match self.integrating.is_empty() {
            true => vec![false; self.n_outputs()],
            false => self.integrating.clone(),
        }
    }

    /// The transfer matrix's columns `columns` (the MVs' or the DVs'), when G0 was given
    /// as one.
    pub(crate) fn transfer_columns(&self, columns: std::ops::Range<usize>) -> Option<DiscreteTfm> {
        let tfm = self.transfer.as_ref()?;
        let rows = (0..tfm.shape().0)
            .map(|i| columns.clone().map(|j| tfm.element(i, j).clone()).collect())
            .collect();
        DiscreteTfm::new(rows).ok()
    }

    /// The sample time in seconds.
    pub fn sample_time(&self) -> f64 {
        self.nominal.sample_time()
    }

    /// G0 as reported.
    pub fn report(&self) -> &ModelReport {
        &self.report
    }
}

/// `model.<key>` for a 1 × 1 model, `model.<key>[i][j]` (1-based) for a larger one.
fn element_key(key: &str, (i, j): (usize, usize), (p, m): (usize, usize)) -> String {
    let key = if key == "model" {
        "model".to_string()
    } else {
        format!("model.{key}")
    };
    if (p, m) == (1, 1) {
        key
    } else {
        format!("{key}[{}][{}]", i + 1, j + 1)
    }
}

/// Why a step response `s` has not settled, when it has not: it still moves by more than
/// [`STEP_SETTLED`] of its largest |s| over its last [`STEP_TAIL`] of coefficients (at
/// least two).
fn unsettled(s: &[f64]) -> Option<String> {
    let largest = s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let tail = ((s.len() as f64 * STEP_TAIL).ceil() as usize).max(2);
    if largest == 0.0 || s.len() < tail {
        return None;
    }
    let end = &s[s.len() - tail..];
    let (low, high) = end
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let moved = (high - low) / largest;
    (moved > STEP_SETTLED).then(|| {
        format!(
            "still moves by {:.1} % of its largest value over its last {tail} of {} coefficients: the controller holds it at s(N) beyond the table, and so does G0 here, so a ramping (integrating) CV is modelled as one that stops at N; a CV that integrates (a level) is listed in [model] integrating, whose channels ramp on at their last slope.",
            100.0 * moved,
            s.len()
        )
    })
}

/// One element of a transfer matrix, discrete at `sample_time`.
fn element_tf(
    element: &TransferElement,
    domain: Domain,
    sample_time: f64,
    key: impl Fn(&str) -> String,
) -> Result<DiscreteTf> {
    let lti = |source| crate::error::Error::Lti {
        place: Place::Config,
        what: MODEL.to_string(),
        source,
    };
    match domain {
        Domain::Continuous => {
            let continuous = ContinuousTf::new(element.num.clone(), element.den.clone())
                .and_then(|g| g.with_dead_time(element.dead_time))
                .map_err(lti)?;
            if !continuous.is_proper() {
                return Err(invalid(
                    key("num"),
                    format!(
                        "has degree {} above den's {}: an improper model cannot be simulated; check the order of the coefficients (descending powers of s)",
                        element.num.len().saturating_sub(1),
                        element.den.len().saturating_sub(1)
                    ),
                ));
            }
            continuous.zoh(sample_time).map_err(lti)
        }
        Domain::Discrete => {
            let samples = element.dead_time / sample_time;
            if (samples - samples.round()).abs() > 1e-9 * samples.max(1.0) {
                return Err(invalid(
                    key("dead_time"),
                    format!(
                        "= {} is not a whole number of samples of {sample_time}, which a discrete model needs",
                        element.dead_time
                    ),
                ));
            }
            Ok(
                DiscreteTf::new(element.num.clone(), element.den.clone(), sample_time)
                    .map_err(lti)?
                    .with_delay(samples.round() as usize),
            )
        }
    }
}

/// A continuous model's ZOH discretisation, as `nomsens discretize` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Discretized {
    /// The discrete model z^(−delay)·num(z⁻¹)/den(z⁻¹).
    #[serde(flatten)]
    pub tf: TfReport,
    /// Steady-state gain; `None` (null) for an integrator.
    pub dc_gain: Option<f64>,
    /// Whether every pole lies strictly inside the unit circle.
    pub stable: bool,
}

/// The ZOH discretisation of num(s)/den(s)·e^(−dead_time·s) at `sample_time` seconds.
///
/// Fails when the coefficients or the times are not usable, or the model is improper.
pub fn discretize(
    num: &[f64],
    den: &[f64],
    dead_time: f64,
    sample_time: f64,
) -> Result<Discretized> {
    let lti = lti_error(Place::Config, "the model");
    let continuous = match ContinuousTf::new(num.to_vec(), den.to_vec())
        .and_then(|g| g.with_dead_time(dead_time))
    {
        Ok(g) => g,
        Err(e) => return Err(lti(e)),
    };
    if !continuous.is_proper() {
        return Err(invalid(
            "num",
            format!(
                "has degree {} above den's {}: an improper model has no ZOH discretisation (coefficients are in descending powers of s)",
                num.len().saturating_sub(1),
                den.len().saturating_sub(1)
            ),
        ));
    }
    let discrete = continuous
        .zoh(sample_time)
        .map_err(lti_error(Place::Config, "the model"))?;
    let dc_gain = discrete.dc_gain();
    Ok(Discretized {
        tf: TfReport::from_tf(&discrete),
        dc_gain: dc_gain.is_finite().then_some(dc_gain),
        stable: discrete
            .is_stable()
            .map_err(lti_error(Place::Config, "the model"))?,
    })
}
