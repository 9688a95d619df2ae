//! `nomsens discretize`: a continuous model's ZOH discretisation as JSON, so a user can
//! check the model nomsens will use before assessing with it.

use nomsens_lti::ContinuousTf;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::model::TfJson;

/// The JSON `discretize` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Discretized {
    /// The discrete model z^(−delay)·num(z⁻¹)/den(z⁻¹).
    #[serde(flatten)]
    pub tf: TfJson,
    /// Steady-state gain; `null` for an integrator.
    pub dc_gain: Option<f64>,
    /// Whether every pole lies strictly inside the unit circle.
    pub stable: bool,
}

/// The ZOH discretisation of num(s)/den(s)·e^(−dead_time·s) at `sample_time` seconds.
pub fn discretize(
    num: &[f64],
    den: &[f64],
    dead_time: f64,
    sample_time: f64,
) -> Result<Discretized> {
    let lti = |source| Error::Lti {
        path: "nomsens discretize".into(),
        what: "the model".to_string(),
        source,
    };
    let continuous = ContinuousTf::new(num.to_vec(), den.to_vec())
        .and_then(|g| g.with_dead_time(dead_time))
        .map_err(lti)?;
    if !continuous.is_proper() {
        return Err(Error::InvalidSetting {
            path: "nomsens discretize".into(),
            field: "num".to_string(),
            requirement: format!(
                "has degree {} above den's {}: an improper model has no ZOH discretisation (coefficients are in descending powers of s)",
                num.len() - 1,
                den.len() - 1
            ),
        });
    }
    let discrete = continuous.zoh(sample_time).map_err(lti)?;
    let dc_gain = discrete.dc_gain();
    Ok(Discretized {
        tf: TfJson::from_tf(&discrete),
        dc_gain: dc_gain.is_finite().then_some(dc_gain),
        stable: discrete.is_stable().map_err(lti)?,
    })
}
