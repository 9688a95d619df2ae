//! The plant a replay twin runs on: G0 stepped one sample at a time. A transfer matrix
//! (a step-response table's FIR included) is stepped element by element, each a
//! [`TfSimulator`] (cost per sample: the elements' orders), not through a dense
//! realisation whose A would cost its order squared per sample; a model given in state
//! space is stepped as it is.

use nalgebra::DVector;
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm, TfSimulator};

use crate::error::{Place, Result, lti_error};

/// G0 as the twin steps it.
#[derive(Debug, Clone)]
pub(crate) enum TwinPlant {
    /// A state space, stepped by x(k+1) = A·x + B·u.
    Ss(DiscreteSs),
    /// A transfer matrix's elements (row-major, p × inputs), each with one sample of its
    /// delay taken off: the element run on u(k − 1) gives y(k) before u(k) is known.
    Elements {
        elements: Vec<Option<DiscreteTf>>,
        outputs: usize,
        inputs: usize,
    },
}

impl TwinPlant {
    /// The twin's plant for G0 given as `transfer` (preferred) or `ss`.
    ///
    /// # Errors
    /// A transfer matrix whose element has no delay (not strictly proper, which a
    /// checked G0 is not), or a delay beyond the simulator's limit.
    pub(crate) fn new(
        transfer: Option<&DiscreteTfm>,
        ss: impl FnOnce() -> Result<DiscreteSs>,
    ) -> Result<Self> {
        let Some(tfm) = transfer else {
            return Ok(Self::Ss(ss()?));
        };
        let (p, inputs) = tfm.shape();
        let mut elements = Vec::with_capacity(p * inputs);
        for i in 0..p {
            for j in 0..inputs {
                let element = tfm.element(i, j);
                if element.num().iter().all(|&b| b == 0.0) {
                    elements.push(None);
                    continue;
                }
                let shifted = match (element.delay(), element.num()) {
                    (0, [0.0, rest @ ..]) => DiscreteTf::new(
                        rest.to_vec(),
                        element.den().to_vec(),
                        element.sample_time(),
                    )
                    .map_err(lti_error(Place::Config, "the replay twin's plant G0"))?,
                    // Not strictly proper: the twin steps the state space instead.
                    (0, _) => return Ok(Self::Ss(ss()?)),
                    (delay, num) => {
                        DiscreteTf::new(num.to_vec(), element.den().to_vec(), element.sample_time())
                            .map_err(lti_error(Place::Config, "the replay twin's plant G0"))?
                            .with_delay(delay - 1)
                    }
                };
                elements.push(Some(shifted));
            }
        }
        Ok(Self::Elements {
            elements,
            outputs: p,
            inputs,
        })
    }

    /// A fresh run of the plant at rest.
    ///
    /// # Errors
    /// A delay beyond the simulator's limit.
    pub(crate) fn start(&self) -> Result<PlantRun<'_>> {
        Ok(match self {
            Self::Ss(ss) => PlantRun::Ss {
                ss,
                x: DVector::zeros(ss.n_states()),
                next: DVector::zeros(ss.n_states()),
                measured: DVector::zeros(ss.n_outputs()),
                input: DVector::zeros(ss.n_inputs()),
            },
            Self::Elements {
                elements,
                outputs,
                inputs,
            } => PlantRun::Elements {
                simulators: elements
                    .iter()
                    .map(|e| e.as_ref().map(TfSimulator::new).transpose())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(lti_error(Place::Config, "the replay twin's plant G0"))?,
                outputs: *outputs,
                previous: vec![0.0; *inputs],
            },
        })
    }
}

/// One run of a [`TwinPlant`]: [`PlantRun::output`] gives y(k) (G0·u over u up to k − 1),
/// then [`PlantRun::advance`] takes u(k). Allocates nothing per sample.
#[derive(Debug)]
pub(crate) enum PlantRun<'a> {
    Ss {
        ss: &'a DiscreteSs,
        x: DVector<f64>,
        next: DVector<f64>,
        measured: DVector<f64>,
        input: DVector<f64>,
    },
    Elements {
        simulators: Vec<Option<TfSimulator>>,
        outputs: usize,
        previous: Vec<f64>,
    },
}

impl PlantRun<'_> {
    /// y(k) into `out` (one value per CV).
    pub(crate) fn output(&mut self, out: &mut [f64]) {
        match self {
            Self::Ss {
                ss, x, measured, ..
            } => {
                measured.gemv(1.0, ss.c(), x, 0.0);
                out.copy_from_slice(measured.as_slice());
            }
            Self::Elements {
                simulators,
                outputs,
                previous,
            } => {
                let inputs = previous.len();
                let mut y = [0.0];
                for (i, out) in out.iter_mut().enumerate().take(*outputs) {
                    *out = 0.0;
                    for (j, &u) in previous.iter().enumerate() {
                        if let Some(simulator) = &mut simulators[i * inputs + j] {
                            // One sample in, one out: the lengths match.
                            let _ = simulator.run(&[u], &mut y);
                            *out += y[0];
                        }
                    }
                }
            }
        }
    }

    /// Takes u(k) (G0's inputs: the MVs', then the DVs') after [`PlantRun::output`].
    pub(crate) fn advance(&mut self, u: &[f64]) {
        match self {
            Self::Ss {
                ss, x, next, input, ..
            } => {
                input.as_mut_slice().copy_from_slice(u);
                next.gemv(1.0, ss.a(), x, 0.0);
                next.gemv(1.0, ss.b(), input, 1.0);
                std::mem::swap(x, next);
            }
            Self::Elements { previous, .. } => previous.copy_from_slice(u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The element-wise plant equals the realisation's, sample by sample, on a transfer
    /// matrix of lags, dead times and an FIR.
    #[test]
    fn the_elements_step_as_the_realisation() {
        let lag = |gain: f64, pole: f64, delay: usize| {
            DiscreteTf::new(vec![0.0, gain * (1.0 - pole)], vec![1.0, -pole], 1.0)
                .unwrap()
                .with_delay(delay)
        };
        let fir = DiscreteTf::new(vec![0.0, 0.3, 0.2, -0.1], vec![1.0], 1.0)
            .unwrap()
            .with_delay(2);
        let tfm = DiscreteTfm::new(vec![
            vec![lag(1.0, 0.8, 0), fir.clone(), lag(0.5, 0.3, 4)],
            vec![
                fir,
                lag(-0.7, 0.6, 1),
                DiscreteTf::new(vec![0.0], vec![1.0], 1.0).unwrap(),
            ],
        ])
        .unwrap();
        let elements = TwinPlant::new(Some(&tfm), || unreachable!()).unwrap();

        assert!(matches!(elements, TwinPlant::Elements { .. }));
        let ss = TwinPlant::Ss(tfm.to_ss().unwrap());
        let (mut a, mut b) = (elements.start().unwrap(), ss.start().unwrap());
        let (mut ya, mut yb) = ([0.0; 2], [0.0; 2]);
        for k in 0..200 {
            a.output(&mut ya);
            b.output(&mut yb);
            for i in 0..2 {
                assert!(
                    (ya[i] - yb[i]).abs() < 1e-12,
                    "k = {k}, CV {i}: {ya:?} vs {yb:?}"
                );
            }
            let u = [
                (k as f64 * 0.3).sin(),
                ((k * 7) % 5) as f64,
                (k as f64 * 0.05).cos(),
            ];
            a.advance(&u);
            b.advance(&u);
        }
    }
}
