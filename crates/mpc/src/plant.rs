//! The plant of a closed-loop simulation: any strictly proper discrete SISO system.

use nomsens_lti::{DiscreteSs, DiscreteTf};

use crate::{Error, Result};

/// A plant given as a transfer function or in state space.
#[derive(Debug, Clone, Copy)]
pub enum Plant<'a> {
    /// A discrete transfer function (realised in controllable canonical form).
    Tf(&'a DiscreteTf),
    /// A discrete state-space system (SISO, D = 0).
    Ss(&'a DiscreteSs),
}

impl<'a> From<&'a DiscreteTf> for Plant<'a> {
    fn from(tf: &'a DiscreteTf) -> Self {
        Plant::Tf(tf)
    }
}

impl<'a> From<&'a DiscreteSs> for Plant<'a> {
    fn from(ss: &'a DiscreteSs) -> Self {
        Plant::Ss(ss)
    }
}

impl Plant<'_> {
    /// The plant as a checked state-space system: SISO, strictly proper (D = 0), so that
    /// y(k) depends on u(k−1) and earlier and the loop has no algebraic part.
    pub fn to_ss(&self) -> Result<DiscreteSs> {
        let ss = match self {
            Plant::Tf(tf) => {
                if !tf.is_strictly_proper() {
                    return Err(Error::InvalidPlant {
                        reason: "the transfer function has direct feedthrough",
                    });
                }
                tf.to_ss()?
            }
            Plant::Ss(ss) => (*ss).clone(),
        };
        if ss.n_inputs() != 1 || ss.n_outputs() != 1 {
            return Err(Error::InvalidPlant {
                reason: "the system is not SISO",
            });
        }
        if ss.d()[(0, 0)] != 0.0 {
            return Err(Error::InvalidPlant {
                reason: "D is not zero",
            });
        }
        Ok(ss)
    }
}
