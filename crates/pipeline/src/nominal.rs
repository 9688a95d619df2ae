//! S0, the nominal output sensitivity, with what the assessment needs of the loop it
//! comes from: from the controller's realisation (exact), identified from a nominal
//! closed-loop simulation (S0 = 1 − T0), or given as coefficients.

use nomsens_assess::{NominalSensitivity, T0Orders, T0Structure};
use nomsens_ident::{ArxOrders, FirOrders};
use nomsens_lti::{DiscreteSs, DiscreteTf};
use serde::Serialize;

use crate::controller::{Controller, ControllerSpec, Limits};
use crate::error::{Error, Place, Result, invalid};
use crate::model::{Model, TfReport};

/// The model structure fitted to a nominal closed-loop simulation; orders left out are
/// selected automatically, nk defaults to the model's delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdentifyStructure {
    /// ARX r → y with (na, nb).
    Arx {
        /// (na, nb), or automatic.
        orders: Option<(usize, usize)>,
        /// The input delay, or the model's.
        nk: Option<usize>,
    },
    /// FIR r → y.
    Fir {
        /// The number of coefficients, or automatic.
        length: Option<usize>,
        /// The input delay, or the model's.
        nk: Option<usize>,
    },
}

/// A nominal closed-loop simulation (the controller on its own model) to identify T0 from.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifySpec {
    /// Where the simulation comes from, for the report.
    pub origin: String,
    /// Its set-point r.
    pub set_point: Vec<f64>,
    /// Its output y.
    pub output: Vec<f64>,
    /// The model structure and its orders.
    pub structure: IdentifyStructure,
    /// The largest order tried by automatic selection.
    pub max_order: usize,
}

/// Whether given coefficients are T0 or S0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GivenKind {
    /// The nominal complementary sensitivity; S0 = 1 − T0.
    Complementary,
    /// The nominal output sensitivity itself.
    Sensitivity,
}

/// S0 or T0 as coefficients in ascending powers of z⁻¹ at the sample time.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenSpec {
    /// T0 or S0.
    pub kind: GivenKind,
    /// Numerator.
    pub num: Vec<f64>,
    /// Denominator.
    pub den: Vec<f64>,
    /// Whole-sample input delay.
    pub delay: usize,
}

/// Where S0 comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum NominalSpec {
    /// The controller's linear realisation around its model (exact); the controller is
    /// also replayed on the record.
    Controller(ControllerSpec),
    /// S0 = 1 − T0, T0 identified from a nominal simulation (a 1 × 1 loop).
    Identify(IdentifySpec),
    /// Given coefficients (a 1 × 1 loop).
    Given(GivenSpec),
}

impl NominalSpec {
    /// The source's name as a config spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Controller(spec) => spec.name(),
            Self::Identify(_) => "identify",
            Self::Given(_) => "given",
        }
    }
}

/// The nominal loop as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NominalReport {
    /// `dmc`, `offset_free_lq`, `controller`, `identify` or `given`.
    pub source: String,
    /// How S0 was obtained, in words.
    pub description: String,
    /// The largest pole modulus of S0 (of the nominal loop, for a controller).
    pub spectral_radius: f64,
    /// States of S0 as filtered.
    pub s0_order: usize,
    /// States of T_r (null when S0 is not from a controller).
    pub t_r_order: Option<usize>,
    /// Model states plus controller states (null when S0 is not from a controller).
    pub full_order: Option<usize>,
    /// The coefficients of a 1 × 1 S0 (null for a larger one).
    pub s0: Option<TfReport>,
}

/// S0 ready for filtering, with what the assessment knows of the loop it comes from.
#[derive(Debug, Clone)]
pub struct Nominal {
    pub(crate) sensitivity: NominalSensitivity,
    /// S0's transfer function (1 × 1), as computed (not trimmed).
    pub(crate) tf: Option<DiscreteTf>,
    /// S0 and T_r as the nominal loop realises them, when S0 comes from a controller.
    pub(crate) realisations: Option<(DiscreteSs, DiscreteSs)>,
    pub(crate) report: NominalReport,
    pub(crate) innovation_filter: Option<DiscreteSs>,
    pub(crate) controller: Option<Controller>,
}

impl Nominal {
    /// S0 from its source, for `model`, with the loop's operating point and limits (which
    /// the LQ MPC uses).
    pub fn new(
        spec: &NominalSpec,
        model: &Model,
        offsets: (Option<&[f64]>, Option<&[f64]>),
        limits: Option<&Limits>,
    ) -> Result<Self> {
        match spec {
            NominalSpec::Controller(spec) => {
                Controller::new(spec, model, offsets, limits)?.nominal()
            }
            NominalSpec::Identify(spec) => identified(spec, model),
            NominalSpec::Given(spec) => given(spec, model),
        }
    }

    /// The same loop for a model whose CVs `integrating[i]` integrate: S0's rate form for
    /// the matched Ivar (`nomsens_assess::NominalSensitivity::with_integrating_outputs`).
    ///
    /// Fails when S0 does not vanish at z = 1 on an integrating CV.
    pub(crate) fn with_integrating_outputs(mut self, integrating: &[bool]) -> Result<Self> {
        if integrating.iter().any(|&b| b) {
            self.sensitivity = self
                .sensitivity
                .with_integrating_outputs(integrating)
                .map_err(|source| Error::Assess {
                    place: Place::Config,
                    what: "the nominal sensitivity of the integrating CVs".to_string(),
                    source,
                })?;
        }
        Ok(self)
    }

    /// S0 given as such (a p × p state space, or a transfer function), with `description`
    /// saying where it comes from; no controller to replay.
    pub fn from_sensitivity(
        sensitivity: NominalSensitivity,
        tf: Option<&DiscreteTf>,
        source: &str,
        description: String,
    ) -> Self {
        let s0_order = sensitivity
            .state_space()
            .map(DiscreteSs::n_states)
            .or(tf.map(DiscreteTf::order))
            .unwrap_or(0);
        Self {
            report: NominalReport {
                source: source.to_string(),
                description,
                spectral_radius: sensitivity.spectral_radius(),
                s0_order,
                t_r_order: None,
                full_order: None,
                s0: tf.map(TfReport::from_tf_trimmed),
            },
            tf: tf.cloned(),
            realisations: None,
            sensitivity,
            innovation_filter: None,
            controller: None,
        }
    }

    /// S0 as `nomsens-assess` filters it.
    pub fn sensitivity(&self) -> &NominalSensitivity {
        &self.sensitivity
    }

    /// The nominal loop as reported.
    pub fn report(&self) -> &NominalReport {
        &self.report
    }

    /// S0's transfer function, when S0 is 1 × 1.
    pub fn transfer_function(&self) -> Option<&DiscreteTf> {
        self.tf.as_ref()
    }

    /// S0 (the output disturbance to y, D = I) as the nominal loop realises it, when S0
    /// comes from a controller.
    pub fn output_sensitivity(&self) -> Option<&DiscreteSs> {
        self.realisations.as_ref().map(|(s0, _)| s0)
    }

    /// T_r (the set-point to y) of the nominal loop as configured, when S0 comes from a
    /// controller.
    pub fn set_point_response(&self) -> Option<&DiscreteSs> {
        self.realisations.as_ref().map(|(_, t_r)| t_r)
    }

    /// The controller, when S0 comes from one.
    pub fn controller(&self) -> Option<&Controller> {
        self.controller.as_ref()
    }

    /// The innovations filter of a controller with a Kalman predictor ([u; y] in
    /// deviation variables to the one-step prediction errors).
    pub fn innovation_filter(&self) -> Option<&DiscreteSs> {
        self.innovation_filter.as_ref()
    }

    /// The number of CVs p (S0 is p × p).
    pub fn n_outputs(&self) -> usize {
        self.sensitivity.n_channels()
    }
}

/// The model's transfer function, for the sources that take a 1 × 1 loop.
fn siso_model<'m>(model: &'m Model, source: &str) -> Result<&'m DiscreteTf> {
    model.siso_tf().ok_or_else(|| {
        invalid(
            "nominal.source",
            format!(
                "= \"{source}\" takes a 1 × 1 loop given as a transfer function (one r, u and y column, num and den); for a multivariable loop use \"offset_free_lq\", \"controller\" or \"dmc\""
            ),
        )
    })
}

fn given(spec: &GivenSpec, model: &Model) -> Result<Nominal> {
    siso_model(model, "given")?;
    let (name, what) = match spec.kind {
        GivenKind::Complementary => ("T0", "[nominal.given] (T0, S0 = 1 − T0)"),
        GivenKind::Sensitivity => ("S0", "[nominal.given] (S0)"),
    };
    let lti = |source| Error::Lti {
        place: Place::Config,
        what: what.to_string(),
        source,
    };
    let given = DiscreteTf::new(spec.num.clone(), spec.den.clone(), model.sample_time())
        .map_err(lti)?
        .with_delay(spec.delay);
    let tf = match spec.kind {
        GivenKind::Complementary => given.one_minus().map_err(lti)?,
        GivenKind::Sensitivity => given,
    };
    let sensitivity = NominalSensitivity::from_tf(&tf).map_err(|source| Error::Assess {
        place: Place::Config,
        what: what.to_string(),
        source,
    })?;
    Ok(Nominal::from_sensitivity(
        sensitivity,
        Some(&tf),
        "given",
        format!("given: {name} coefficients from the config"),
    ))
}

fn identified(spec: &IdentifySpec, model: &Model) -> Result<Nominal> {
    let g0 = siso_model(model, "identify")?;
    // T0 = G0·Q has the model's delay: Q passes r(k) to u(k) without delay.
    let model_nk = g0.delay() + usize::from(g0.num().first().is_none_or(|&b| b == 0.0));
    let structure = match spec.structure {
        IdentifyStructure::Arx { orders, nk } => T0Structure::Arx {
            orders: orders.map(|(na, nb)| ArxOrders {
                na,
                nb,
                nk: nk.unwrap_or(model_nk),
            }),
        },
        IdentifyStructure::Fir { length, nk } => T0Structure::Fir {
            orders: length.map(|length| FirOrders {
                length,
                nk: nk.unwrap_or(model_nk),
            }),
        },
    };
    let identified = nomsens_assess::identify_sensitivity_from_set_point(
        &spec.set_point,
        &spec.output,
        g0,
        structure,
        spec.max_order,
    )
    .map_err(|source| Error::Assess {
        place: Place::NominalSimulation,
        what: format!("T0 identified from {}", spec.origin),
        source,
    })?;
    let how = if identified.automatic() {
        ", selected automatically"
    } else {
        ""
    };
    let description = match identified.orders() {
        T0Orders::Arx(o) => format!(
            "identify: ARX r → y (na = {}, nb = {}, nk = {}{how}), S0 = 1 − T0",
            o.na, o.nb, o.nk
        ),
        T0Orders::Fir(o) => format!(
            "identify: FIR r → y (length = {}, nk = {}{how}), S0 = 1 − T0",
            o.length, o.nk
        ),
        _ => "identify: S0 = 1 − T0".to_string(),
    };
    Ok(Nominal::from_sensitivity(
        identified.sensitivity().clone(),
        Some(identified.transfer()),
        "identify",
        format!(
            "{description}; fit {:.2} % on {}",
            identified.fit_percent(),
            spec.origin
        ),
    ))
}
