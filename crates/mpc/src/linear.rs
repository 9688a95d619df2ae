//! The unconstrained DMC as a linear system, and the loops it closes.
//!
//! The controller realisation maps (w, y) to u. Its states, in order, are
//! the N−1 past moves Δu(k−1), …, Δu(k−N+1); the held input u(k−1); the filtered-bias
//! estimate d(k−1) (only for [`Estimator::FilteredBias`](crate::Estimator)); and, with
//! preview, the P−1 past values of w. Without preview w(k) = r(k). With preview the law at
//! sample k needs r(k+1), …, r(k+P), which no causal system can take from r(k); the
//! realisation therefore takes w(k) = r(k+P), the set-point P samples ahead, and keeps
//! w(k−1), …, w(k−P+1) = r(k+P−1), …, r(k+1) in its states. A set-point sequence is fed as
//! w(k) = r(min(k + P, n − 1)) ([`Dmc::realisation_setpoint`]), which is what the closed-loop
//! simulation does by holding the last set-point beyond the end of the sequence. From zero
//! state the realisation assumes w(k) = 0 for k < 0, that is r(1), …, r(P−1) = 0: a
//! set-point that moves within the first P samples needs those states initialised (or a
//! zero lead-in of P samples) to match a simulation that saw it from the start.

use nalgebra::DMatrix;
use nomsens_lti::{Complex, DiscreteSs, StateSpace};

use crate::dmc::Dmc;
use crate::plant::Plant;
use crate::{Error, Result};

impl Dmc {
    /// The unconstrained law as a discrete state-space system with inputs (w, y) and output
    /// u (2 inputs, 1 output; see the module documentation for w and the state order).
    ///
    /// For a constrained controller this is the law it follows while no constraint is active.
    pub fn linear_realisation(&self) -> Result<DiscreteSs> {
        let n_moves = self.model_horizon() - 1;
        let p = self.prediction_horizon();
        let filter_gain = self.estimator_gain();
        let preview = self.config().preview;
        let input_idx = n_moves;
        let disturbance_idx = filter_gain.map(|_| n_moves + 1);
        let preview_start = n_moves + 1 + usize::from(filter_gain.is_some());
        let n_preview = if preview { p - 1 } else { 0 };
        let n_states = preview_start + n_preview;

        let gain = self.gain();
        let gain_sum = self.gain_sum();
        let settled = self.settled_step();
        let weights = self.model_output_weights();
        // Δu(k) = move_row·ξ + move_w·w + move_y·y.
        let mut move_row = vec![0.0; n_states];
        for (lag, coefficient) in self.past_move_gain().iter().enumerate() {
            move_row[lag] = -coefficient;
        }
        let move_y = match filter_gain {
            None => -gain_sum,
            Some(alpha) => {
                // Δu = … − ΣK·[(1−α)(s_N u(k−1) + h·moves) + (1−α) d(k−1) + α y].
                let leak = gain_sum * (1.0 - alpha);
                for (lag, h) in weights.iter().enumerate() {
                    move_row[lag] -= leak * h;
                }
                move_row[input_idx] -= leak * settled;
                move_row[disturbance_idx.expect("filtered bias has a state")] -= leak;
                -gain_sum * alpha
            }
        };
        let move_w = if preview {
            // r(k+i) for i < P is w(k−(P−i)), the preview state P−i−1.
            for i in 1..p {
                move_row[preview_start + (p - i - 1)] += gain[i - 1];
            }
            gain[p - 1]
        } else {
            gain_sum
        };

        let mut a = DMatrix::zeros(n_states, n_states);
        let mut b = DMatrix::zeros(n_states, 2);
        let set_move_row = |a: &mut DMatrix<f64>, b: &mut DMatrix<f64>, row: usize| {
            for (j, &v) in move_row.iter().enumerate() {
                a[(row, j)] += v;
            }
            b[(row, 0)] += move_w;
            b[(row, 1)] += move_y;
        };
        if n_moves > 0 {
            set_move_row(&mut a, &mut b, 0);
            for lag in 1..n_moves {
                a[(lag, lag - 1)] = 1.0;
            }
        }
        // u(k) = u(k−1) + Δu(k).
        set_move_row(&mut a, &mut b, input_idx);
        a[(input_idx, input_idx)] += 1.0;
        if let (Some(alpha), Some(idx)) = (filter_gain, disturbance_idx) {
            // d(k) = (1−α) d(k−1) + α (y(k) − s_N u(k−1) − h·moves).
            a[(idx, idx)] = 1.0 - alpha;
            a[(idx, input_idx)] = -alpha * settled;
            for (lag, h) in weights.iter().enumerate() {
                a[(idx, lag)] = -alpha * h;
            }
            b[(idx, 1)] = alpha;
        }
        if n_preview > 0 {
            b[(preview_start, 0)] = 1.0;
            for m in 1..n_preview {
                a[(preview_start + m, preview_start + m - 1)] = 1.0;
            }
        }
        let mut c = DMatrix::from_row_slice(1, n_states, &move_row);
        c[(0, input_idx)] += 1.0;
        let d = DMatrix::from_row_slice(1, 2, &[move_w, move_y]);
        Ok(StateSpace::new(a, b, c, d, self.model().domain())?)
    }

    /// The realisation's set-point input for a set-point sequence: r itself without preview,
    /// r advanced by P samples (the last value held) with preview.
    pub fn realisation_setpoint(&self, setpoint: &[f64]) -> Vec<f64> {
        let n = setpoint.len();
        let lead = if self.config().preview {
            self.prediction_horizon()
        } else {
            0
        };
        (0..n).map(|k| setpoint[(k + lead).min(n - 1)]).collect()
    }

    /// The nominal loop: this controller around its own model.
    pub fn nominal_loop(&self) -> Result<LinearLoop> {
        LinearLoop::new(self, self.model())
    }
}

/// A plant under the unconstrained DMC law, as linear systems.
///
/// States are [plant states; controller states]. Inputs are w (the set-point, advanced by P
/// samples with preview; see the module documentation) and v, an additive output
/// disturbance (the measured output is y = G·u + v, which the controller sees). With the
/// controller's own model as the plant, [`LinearLoop::complementary_sensitivity`] is the
/// nominal T0 (w → y) and [`LinearLoop::output_sensitivity`] the nominal S0 (v → y,
/// METHOD.md §2: y − y0 = S0·(y − ŷ) for any linear controller).
#[derive(Debug, Clone)]
pub struct LinearLoop {
    system: DiscreteSs,
    complementary_sensitivity: DiscreteSs,
    output_sensitivity: DiscreteSs,
    setpoint_to_input: DiscreteSs,
    disturbance_to_input: DiscreteSs,
    n_feedback_states: usize,
}

impl LinearLoop {
    /// Closes the loop of `plant` (strictly proper SISO) under the unconstrained law of `dmc`.
    pub fn new<'p>(dmc: &Dmc, plant: impl Into<Plant<'p>>) -> Result<Self> {
        let plant = plant.into().to_ss()?;
        check_sample_times(dmc, &plant)?;
        let controller = dmc.linear_realisation()?;
        let n_preview = if dmc.config().preview {
            dmc.prediction_horizon() - 1
        } else {
            0
        };
        let n_plant = plant.n_states();
        let n_controller = controller.n_states();
        let n = n_plant + n_controller;
        let (ap, bp, cp) = (plant.a(), plant.b(), plant.c());
        let (ac, bc, cc, dc) = (
            controller.a(),
            controller.b(),
            controller.c(),
            controller.d(),
        );
        let (dw, dy) = (dc[(0, 0)], dc[(0, 1)]);
        let bcw = bc.column(0);
        let bcy = bc.column(1);
        // u = Cc ξ + dw w + dy (Cp x + v); x⁺ = Ap x + Bp u; ξ⁺ = Ac ξ + Bcw w + Bcy (Cp x + v).
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (n_plant, n_plant))
            .copy_from(&(ap + bp * cp * dy));
        a.view_mut((0, n_plant), (n_plant, n_controller))
            .copy_from(&(bp * cc));
        a.view_mut((n_plant, 0), (n_controller, n_plant))
            .copy_from(&(bcy * cp));
        a.view_mut((n_plant, n_plant), (n_controller, n_controller))
            .copy_from(ac);
        let mut b = DMatrix::zeros(n, 2);
        b.view_mut((0, 0), (n_plant, 1)).copy_from(&(bp * dw));
        b.view_mut((0, 1), (n_plant, 1)).copy_from(&(bp * dy));
        b.view_mut((n_plant, 0), (n_controller, 1)).copy_from(&bcw);
        b.view_mut((n_plant, 1), (n_controller, 1)).copy_from(&bcy);
        let mut c = DMatrix::zeros(2, n);
        c.view_mut((0, 0), (1, n_plant)).copy_from(cp);
        c.view_mut((1, 0), (1, n_plant)).copy_from(&(cp * dy));
        c.view_mut((1, n_plant), (1, n_controller)).copy_from(cc);
        let d = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, dw, dy]);
        let system = StateSpace::new(a, b, c, d, plant.domain())?;
        Ok(Self {
            complementary_sensitivity: channel(&system, 0, 0)?,
            output_sensitivity: channel(&system, 1, 0)?,
            setpoint_to_input: channel(&system, 0, 1)?,
            disturbance_to_input: channel(&system, 1, 1)?,
            system,
            n_feedback_states: n - n_preview,
        })
    }

    /// The whole loop: inputs (w, v), outputs (y, u).
    pub fn system(&self) -> &DiscreteSs {
        &self.system
    }
    /// T: set-point w → measured output y (T0 for the nominal loop).
    pub fn complementary_sensitivity(&self) -> &DiscreteSs {
        &self.complementary_sensitivity
    }
    /// S: additive output disturbance v → measured output y (S0 for the nominal loop).
    pub fn output_sensitivity(&self) -> &DiscreteSs {
        &self.output_sensitivity
    }
    /// Set-point w → input u.
    pub fn setpoint_to_input(&self) -> &DiscreteSs {
        &self.setpoint_to_input
    }
    /// Output disturbance v → input u.
    pub fn disturbance_to_input(&self) -> &DiscreteSs {
        &self.disturbance_to_input
    }

    /// The closed-loop poles.
    ///
    /// The preview states form a shift register that the loop does not feed back into, so
    /// the state matrix is block triangular and they contribute P−1 poles at exactly zero;
    /// only the feedback block goes through the eigenvalue solver, which keeps the
    /// defective zero poles of the shift register from being smeared by rounding.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        let n = self.n_feedback_states;
        let block = self.system.a().view((0, 0), (n, n)).into_owned();
        let probe = StateSpace::new(
            block,
            DMatrix::zeros(n, 1),
            DMatrix::zeros(1, n),
            DMatrix::zeros(1, 1),
            self.system.domain(),
        )?;
        let mut poles = probe.poles()?;
        poles.resize(self.system.n_states(), Complex::new(0.0, 0.0));
        Ok(poles)
    }

    /// The largest closed-loop pole modulus; the loop is stable when it is below one.
    pub fn spectral_radius(&self) -> Result<f64> {
        Ok(self.poles()?.iter().map(|p| p.norm()).fold(0.0, f64::max))
    }
}

/// The SISO channel from input `input` to output `output` of a MIMO system.
fn channel(system: &DiscreteSs, input: usize, output: usize) -> Result<DiscreteSs> {
    Ok(StateSpace::new(
        system.a().clone(),
        system.b().columns(input, 1).into_owned(),
        system.c().rows(output, 1).into_owned(),
        DMatrix::from_element(1, 1, system.d()[(output, input)]),
        system.domain(),
    )?)
}

pub(crate) fn check_sample_times(dmc: &Dmc, plant: &DiscreteSs) -> Result<()> {
    let model = dmc.model().sample_time();
    let plant_ts = plant.sample_time();
    if (model - plant_ts).abs() <= 1e-12 * model.abs().max(plant_ts.abs()) {
        Ok(())
    } else {
        Err(Error::SampleTimeMismatch {
            model,
            plant: plant_ts,
        })
    }
}
