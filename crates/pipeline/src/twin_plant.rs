//! The replay twin's closed loops (the DMC's, the LQ MPC's) and the plant they run on: G0
//! stepped one sample at a time. A transfer matrix
//! (a step-response table's FIR included) is stepped element by element, each a
//! [`TfSimulator`] (cost per sample: the elements' orders), not through a dense
//! realisation whose A would cost its order squared per sample; a model given in state
//! space is stepped as it is.

use nalgebra::DVector;
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm, TfSimulator};
use nomsens_mpc::{Bounds, LqMpc, MimoDmc};

use crate::error::{Error, Place, Result, lti_error};

use crate::controller::Channels;

/// What a twin runs under, in deviation variables: the set-points, each CV's zone (low,
/// high; a set-point CV's both its set-point) when the loop is zoned, the DVs and the
/// output disturbance shown.
pub(crate) type TwinSignals<'a> = (
    Channels<'a>,
    Option<(Channels<'a>, Channels<'a>)>,
    Channels<'a>,
    Channels<'a>,
);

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

/// The LQ MPC's twin: `lq` (in absolute units, its operating point `offsets`, its
/// clipping included) on y = C·x + shown, x(k+1) = A·x + B·(u − u_offset), from rest.
pub(crate) fn lq_twin_run(
    lq: &LqMpc,
    offsets: &(Vec<f64>, Vec<f64>),
    plant: &TwinPlant,
    (set_points, shown): (Channels<'_>, Channels<'_>),
) -> std::result::Result<Vec<Vec<f64>>, nomsens_mpc::Error> {
    let (u_offset, y_offset) = offsets;
    let n = set_points.first().map_or(0, |c| c.len());
    let (p, m) = (y_offset.len(), u_offset.len());
    let mut state = lq.new_state();
    let mut run = plant.start().map_err(twin_plant_error)?;
    // Preallocated: the twin's steps allocate nothing.
    let mut measured = vec![0.0; p];
    let mut inputs = vec![0.0; m];
    let (mut y, mut r, mut u) = (vec![0.0; p], vec![0.0; p], vec![0.0; m]);
    let mut out = vec![vec![0.0; n]; p];
    for k in 0..n {
        run.output(&mut measured);
        for i in 0..p {
            out[i][k] = measured[i] + shown[i][k];
            y[i] = out[i][k] + y_offset[i];
            r[i] = set_points[i][k] + y_offset[i];
        }
        lq.step(&state, &r, &mut u)?;
        lq.update(&mut state, &u, &y)?;
        for j in 0..m {
            inputs[j] = u[j] - u_offset[j];
        }
        run.advance(&inputs);
    }
    Ok(out)
}

/// The twin's plant could not be started: a delay beyond the simulator's limit, which a
/// checked G0 does not have.
fn twin_plant_error(error: Error) -> nomsens_mpc::Error {
    match error {
        Error::Lti { source, .. } => nomsens_mpc::Error::Lti(source),
        other => nomsens_mpc::Error::QpSetup {
            message: other.to_string(),
        },
    }
}

/// The twin's closed loop: `dmc` stepped on y = G0·[u; d] + shown, at the set-points or,
/// with `zones`, in each CV's zone.
pub(crate) fn twin_run(
    dmc: &MimoDmc,
    plant: &TwinPlant,
    (set_points, zones, disturbances, shown): TwinSignals<'_>,
) -> std::result::Result<Vec<Vec<f64>>, nomsens_mpc::Error> {
    let n = set_points.first().map_or(0, |c| c.len());
    let (p, m, q) = (dmc.n_outputs(), dmc.n_inputs(), dmc.n_disturbances());
    let mut state = dmc.new_state()?;
    let mut run = plant.start().map_err(twin_plant_error)?;
    // Preallocated: the twin's steps allocate nothing.
    let mut measured = vec![0.0; p];
    let mut inputs = vec![0.0; m + q];
    let (mut y, mut r, mut d) = (vec![0.0; p], vec![0.0; p], vec![0.0; q]);
    let mut bounds = vec![Bounds::UNBOUNDED; p];
    let mut out = vec![vec![0.0; n]; p];
    for k in 0..n {
        run.output(&mut measured);
        for i in 0..p {
            y[i] = measured[i] + shown[i][k];
            r[i] = set_points[i][k];
            out[i][k] = y[i];
        }
        for (v, d) in d.iter_mut().enumerate() {
            *d = disturbances[v][k];
        }
        let u = match zones {
            Some((low, high)) => {
                for (i, zone) in bounds.iter_mut().enumerate() {
                    *zone = Bounds::new(low[i][k], high[i][k]);
                }
                dmc.step_in_zones(&mut state, &y, &d, &bounds)?
            }
            None => dmc.step_measured(&mut state, &y, &d, &r)?,
        };
        inputs[..m].copy_from_slice(u);
        inputs[m..].copy_from_slice(&d);
        run.advance(&inputs);
    }
    Ok(out)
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
