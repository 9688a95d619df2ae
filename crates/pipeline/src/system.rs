//! The loop assessed: the controller's model G0, the nominal loop (S0 and the controller
//! it comes from), the operating point and the MV limits.

use crate::controller::Limits;
use crate::error::{Result, invalid};
use crate::model::{Model, ModelSpec};
use crate::nominal::{Nominal, NominalSpec};

/// A loop as described (a config's `[model]` and `[nominal]` tables).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopSpec {
    /// The controller's model G0: p × (m + q), the MVs' columns first, then the measured
    /// disturbances' (DVs').
    pub model: ModelSpec,
    /// The number of measured disturbances (DVs) q, G0's last inputs (0 without DVs).
    pub n_disturbances: usize,
    /// The MVs' operating point (m values), when known: the model sees u − u_offset.
    pub u_offset: Option<Vec<f64>>,
    /// The CVs' operating point (p values), when known: the model sees y − y_offset and
    /// r − y_offset.
    pub y_offset: Option<Vec<f64>>,
    /// The DVs' operating point (q values), when known: the model sees d − d_offset.
    pub d_offset: Option<Vec<f64>>,
    /// The MV limits, when known: the saturation check, and the limits a DMC's QP holds
    /// and the LQ MPC clips to (the replay twin then gives the matched Ivar).
    pub limits: Option<Limits>,
    /// Where S0 comes from.
    pub nominal: NominalSpec,
}

/// A loop ready to assess records of: G0, S0 and what the checks need.
#[derive(Debug, Clone)]
pub struct System {
    pub(crate) model: Model,
    pub(crate) nominal: Nominal,
    pub(crate) u_offset: Option<Vec<f64>>,
    pub(crate) y_offset: Option<Vec<f64>>,
    pub(crate) d_offset: Option<Vec<f64>>,
    pub(crate) limits: Option<Limits>,
}

impl System {
    /// Builds the loop of `spec` at `sample_time` (in the time unit of its dead times):
    /// G0 first, then S0 from its source.
    ///
    /// Fails as [`Model::new`], [`Nominal::new`] and [`System::from_parts`] do.
    pub fn new(spec: &LoopSpec, sample_time: f64) -> Result<Self> {
        let model = Model::new(&spec.model, sample_time)?.with_disturbances(spec.n_disturbances)?;
        let nominal = Nominal::new(
            &spec.nominal,
            &model,
            (spec.u_offset.as_deref(), spec.y_offset.as_deref()),
            spec.limits.as_ref(),
        )?;
        Self::from_parts(
            model,
            nominal,
            spec.u_offset.clone(),
            spec.y_offset.clone(),
            spec.limits.clone(),
        )?
        .with_disturbance_offset(spec.d_offset.clone())
    }

    /// The loop with the DVs' operating point `d_offset` (one finite value per DV).
    ///
    /// Fails when the list does not have one finite value per DV.
    pub fn with_disturbance_offset(mut self, d_offset: Option<Vec<f64>>) -> Result<Self> {
        let q = self.model.n_disturbances();
        if let Some(values) = &d_offset {
            if values.len() != q {
                return Err(invalid(
                    "model.d_offset",
                    format!("must list {q} values (one per DV), got {}", values.len()),
                ));
            }
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(invalid(
                    "model.d_offset",
                    format!("has a non-finite value at position {}", index + 1),
                ));
            }
        }
        self.d_offset = d_offset;
        Ok(self)
    }

    /// A loop from a built model and nominal loop.
    ///
    /// Fails when S0 is not p × p for G0's p CVs, or an offset or limit list does not have
    /// one finite value per channel (limits may be infinite, u_min ≤ u_max).
    pub fn from_parts(
        model: Model,
        mut nominal: Nominal,
        u_offset: Option<Vec<f64>>,
        y_offset: Option<Vec<f64>>,
        limits: Option<Limits>,
    ) -> Result<Self> {
        let (p, m) = (model.n_outputs(), model.n_manipulated());
        if nominal.n_outputs() == p {
            // A level is judged on its rate, whichever front end built the loop.
            nominal = nominal.with_integrating_outputs(&model.integrating_outputs())?;
        } else {
            let q = nominal.n_outputs();
            return Err(invalid(
                "nominal",
                format!(
                    "gives S0 of {q} × {q}, but the model G0 has {p} CVs: S0 must be {p} × {p}"
                ),
            ));
        }
        for (key, values, count, what) in [
            ("model.u_offset", &u_offset, m, "MV"),
            ("model.y_offset", &y_offset, p, "CV"),
        ] {
            if let Some(values) = values {
                if values.len() != count {
                    return Err(invalid(
                        key,
                        format!(
                            "must list {count} values (one per {what}), got {}",
                            values.len()
                        ),
                    ));
                }
                if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                    return Err(invalid(
                        key,
                        format!("has a non-finite value at position {}", index + 1),
                    ));
                }
            }
        }
        if let Some(limits) = &limits {
            for (key, values) in [("u_min", &limits.u_min), ("u_max", &limits.u_max)] {
                if values.len() != m {
                    return Err(invalid(
                        key,
                        format!("must list {m} values (one per MV), got {}", values.len()),
                    ));
                }
                if let Some(index) = values.iter().position(|v| v.is_nan()) {
                    return Err(invalid(
                        key,
                        format!("is not a number at position {}", index + 1),
                    ));
                }
            }
            if let Some(j) = (0..m).find(|&j| limits.u_min[j] > limits.u_max[j]) {
                return Err(invalid(
                    "u_min",
                    format!(
                        "is above u_max for MV {} ({} > {}); each lower limit must be at most its upper limit",
                        j + 1,
                        nomsens_lti::number_text(limits.u_min[j]),
                        nomsens_lti::number_text(limits.u_max[j])
                    ),
                ));
            }
        }
        Ok(Self {
            model,
            nominal,
            u_offset,
            y_offset,
            d_offset: None,
            limits,
        })
    }

    /// G0.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The nominal loop.
    pub fn nominal(&self) -> &Nominal {
        &self.nominal
    }

    /// The number of CVs p.
    pub fn n_outputs(&self) -> usize {
        self.model.n_outputs()
    }

    /// The number of MVs m.
    pub fn n_inputs(&self) -> usize {
        self.model.n_manipulated()
    }

    /// The number of measured disturbances (DVs) q.
    pub fn n_disturbances(&self) -> usize {
        self.model.n_disturbances()
    }
}
