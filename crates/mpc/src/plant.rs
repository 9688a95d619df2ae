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

/// A SISO state-space system stepped one sample at a time with preallocated buffers.
#[derive(Debug)]
pub(crate) struct SsStepper {
    n_states: usize,
    /// A in row-major order, so that each next-state entry is a contiguous dot product.
    a_rows: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    state: Vec<f64>,
    next: Vec<f64>,
}

impl SsStepper {
    pub(crate) fn new(ss: &DiscreteSs) -> Self {
        let n = ss.n_states();
        let a = ss.a();
        Self {
            n_states: n,
            a_rows: (0..n)
                .flat_map(|i| (0..n).map(move |j| a[(i, j)]))
                .collect(),
            b: ss.b().column(0).iter().copied().collect(),
            c: ss.c().row(0).iter().copied().collect(),
            state: vec![0.0; n],
            next: vec![0.0; n],
        }
    }

    /// y(k) = C x(k) (D = 0).
    pub(crate) fn output(&self) -> f64 {
        crate::dmc::dot(&self.c, &self.state)
    }

    /// x(k+1) = A x(k) + B u(k).
    pub(crate) fn advance(&mut self, input: f64) {
        let n = self.n_states;
        for i in 0..n {
            self.next[i] =
                crate::dmc::dot(&self.a_rows[i * n..(i + 1) * n], &self.state) + self.b[i] * input;
        }
        std::mem::swap(&mut self.state, &mut self.next);
    }
}
