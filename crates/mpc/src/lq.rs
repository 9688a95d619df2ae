//! The offset-free linear-quadratic MPC (the TCLab controller of Kuntz and Rawlings 2024).
//!
//! - Model, in deviation variables: x(k+1) = A·x(k) + B·u(k), y(k) = C·x(k).
//! - Disturbance model: [x; d] with x(k+1) = A·x + B·u + Bd·d, d(k+1) = d,
//!   y = C·x + Cd·d; augmented (Aa, Ba, Ca).
//! - Estimator, predictor form: x̂a(k+1) = Aa·x̂a(k) + Ba·u(k) + K·(y(k) − Ca·x̂a(k)).
//! - Target: [I − A, −B; C, 0]·[xs; us] = [Bd·d̂; r − Cd·d̂] when the model is square
//!   (m = p). With more outputs than inputs (p > m) no input reaches every set-point, and
//!   the target is the steady state whose outputs are nearest to them in the output
//!   weight, min ‖C·xs + Cd·d̂ − r‖²_Qs; with more inputs than outputs (m > p) many reach
//!   them, and the target is the one with the smallest inputs in the input weight,
//!   min ‖us‖²_Rs subject to C·xs + Cd·d̂ = r. Both need I − A invertible (no integrator)
//!   and the steady-state gain G = C(I − A)⁻¹B of full rank; the loop is then offset-free
//!   in that sense (exactly for m ≥ p).
//! - LQR gain K_lqr from the DARE with state weight Cᵀ·Qs·C and input weight Rs;
//!   u(k) = us − K_lqr·(x̂(k) − xs), clipped to [u_min, u_max].
//!
//! u(k) depends on x̂a(k), which has seen y up to k − 1. Writing the target as
//! [xs; us] = M⁻¹·[Bd·d̂; r − Cd·d̂] with M⁻¹ = [M11, M12; M21, M22] (block columns n and p;
//! for a non-square model the least-squares or minimum-norm solution above, still linear
//! in the right-hand side),
//! the unclipped law is u = −K_lqr·x̂ + N_d·d̂ + N_r·r with N_r = M22 + K_lqr·M12 and
//! N_d = (M21 + K_lqr·M11)·Bd − N_r·Cd, a [`LinearController`] with states x̂a:
//! c = [−K_lqr, N_d], d_r = N_r, d_y = 0, a = Aa − K·Ca + Ba·c, b_r = Ba·N_r, b_y = K.

use nalgebra::DMatrix;
use nomsens_lti::{Discrete, DiscreteSs, StateSpace};

use crate::checks::{check_length, check_matrix, check_vector};
use crate::dare::{check_symmetric_psd, kalman_predictor_gain, lqr_gain};
use crate::error::check_finite_signal;
use crate::linear_controller::{LinearController, NominalLoop};
use crate::{Error, Result};

/// Where the estimator's gain comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum KalmanGain {
    /// The predictor-form gain K ((n + nd) × p), as recorded with a controller.
    Given(DMatrix<f64>),
    /// Computed by [`kalman_predictor_gain`] on the augmented model from the covariances.
    FromCovariances {
        /// Process noise covariance on the augmented state ((n + nd) × (n + nd), PSD).
        process: DMatrix<f64>,
        /// Measurement noise covariance (p × p, positive definite).
        measurement: DMatrix<f64>,
    },
}

/// The offset-free LQ MPC's data as recorded (module documentation: the law). Plain data,
/// validated by [`LqMpc::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct LqMpcConfig {
    /// A (n × n).
    pub a: DMatrix<f64>,
    /// B (n × m).
    pub b: DMatrix<f64>,
    /// C (p × n).
    pub c: DMatrix<f64>,
    /// Bd (n × nd).
    pub bd: DMatrix<f64>,
    /// Cd (p × nd).
    pub cd: DMatrix<f64>,
    /// The estimator's gain.
    pub kalman_gain: KalmanGain,
    /// Qs (p × p, symmetric positive semidefinite): the output weight.
    pub output_weight: DMatrix<f64>,
    /// Rs (m × m, symmetric positive definite): the input weight.
    pub input_weight: DMatrix<f64>,
    /// Added to the computed u for absolute units (m).
    pub u_offset: Vec<f64>,
    /// Subtracted from y and r for absolute units (p).
    pub y_offset: Vec<f64>,
    /// Lower input limits in absolute units (m); `f64::NEG_INFINITY` for none.
    pub u_min: Vec<f64>,
    /// Upper input limits in absolute units (m); `f64::INFINITY` for none.
    pub u_max: Vec<f64>,
    /// The sample time in seconds.
    pub sample_time: f64,
}

/// A validated offset-free LQ MPC: the estimator, the target and LQR gains, and its unclipped
/// law as a [`LinearController`].
///
/// # Example
/// A 2 × 2 model with output disturbances, the Kalman gain from covariances:
/// ```
/// use nalgebra::DMatrix;
/// use nomsens_mpc::{KalmanGain, LqMpc, LqMpcConfig};
///
/// let mpc = LqMpc::new(LqMpcConfig {
///     a: DMatrix::from_row_slice(2, 2, &[0.95, 0.01, 0.02, 0.9]),
///     b: DMatrix::from_row_slice(2, 2, &[0.05, 0.0, 0.01, 0.08]),
///     c: DMatrix::identity(2, 2),
///     bd: DMatrix::zeros(2, 2),
///     cd: DMatrix::identity(2, 2),
///     kalman_gain: KalmanGain::FromCovariances {
///         process: DMatrix::identity(4, 4) * 0.01,
///         measurement: DMatrix::identity(2, 2),
///     },
///     output_weight: DMatrix::identity(2, 2),
///     input_weight: DMatrix::identity(2, 2) * 0.1,
///     u_offset: vec![50.0, 50.0],
///     y_offset: vec![20.0, 20.0],
///     u_min: vec![0.0, 0.0],
///     u_max: vec![100.0, 100.0],
///     sample_time: 1.0,
/// })?;
/// // S0 and T_r of the nominal loop, from the one general linear controller.
/// let nominal = mpc.nominal_loop()?;
/// assert!(nominal.spectral_radius() < 1.0);
/// assert_eq!(nominal.output_sensitivity().n_inputs(), 2);
/// // On data: u(k) from the estimate, then the estimate sees the applied u(k) and y(k).
/// let mut state = mpc.new_state();
/// let mut u = [0.0; 2];
/// mpc.step(&state, &[20.0, 20.0], &mut u)?;
/// assert_eq!(u, [50.0, 50.0]); // at the offsets, nothing to do
/// mpc.update(&mut state, &u, &[20.5, 20.0])?;
/// # Ok::<(), nomsens_mpc::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct LqMpc {
    model: DiscreteSs,
    aa: DMatrix<f64>,
    ba: DMatrix<f64>,
    ca: DMatrix<f64>,
    kalman_gain: DMatrix<f64>,
    lqr_gain: DMatrix<f64>,
    controller: LinearController,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
}

/// What changes per step: the augmented estimate x̂a = [x̂; d̂] and a work buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct LqMpcState {
    estimate: Vec<f64>,
    work: Vec<f64>,
}

impl LqMpcState {
    /// The augmented estimate x̂a(k) = [x̂; d̂] in deviation variables.
    pub fn estimate(&self) -> &[f64] {
        &self.estimate
    }
}

impl LqMpc {
    /// Validates the data and computes the gains: the LQR gain by [`lqr_gain`], the Kalman
    /// gain when given covariances, the target's M⁻¹ (its least-squares or minimum-norm
    /// form for a non-square model, module documentation).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] naming the field, [`Error::NonFiniteEntry`],
    /// [`Error::NotPositiveDefinite`] for `output_weight`, `input_weight` or covariances,
    /// [`Error::InvalidBounds`] for u_min > u_max, [`Error::SingularTargetSystem`],
    /// [`Error::NoStabilisingSolution`], [`Error::Lti`] for a bad sample time.
    pub fn new(config: LqMpcConfig) -> Result<Self> {
        let LqMpcConfig {
            a,
            b,
            c,
            bd,
            cd,
            kalman_gain,
            output_weight,
            input_weight,
            u_offset,
            y_offset,
            u_min,
            u_max,
            sample_time,
        } = config;
        let n = a.nrows();
        check_matrix("a", &a, (n, n))?;
        let m = b.ncols();
        check_matrix("b", &b, (n, m))?;
        let p = c.nrows();
        check_matrix("c", &c, (p, n))?;
        let nd = bd.ncols();
        check_matrix("bd", &bd, (n, nd))?;
        check_matrix("cd", &cd, (p, nd))?;
        check_matrix("output_weight", &output_weight, (p, p))?;
        check_matrix("input_weight", &input_weight, (m, m))?;
        check_symmetric_psd("output_weight", &output_weight, false)?;
        check_symmetric_psd("input_weight", &input_weight, true)?;
        check_vector("u_offset", &u_offset, m)?;
        check_vector("y_offset", &y_offset, p)?;
        check_bounds(&u_min, &u_max, m)?;
        let domain = Discrete::new(sample_time)?;
        let model = StateSpace::new(
            a.clone(),
            b.clone(),
            c.clone(),
            DMatrix::zeros(p, m),
            domain,
        )?;

        let na = n + nd;
        let mut aa = DMatrix::identity(na, na);
        aa.view_mut((0, 0), (n, n)).copy_from(&a);
        aa.view_mut((0, n), (n, nd)).copy_from(&bd);
        let mut ba = DMatrix::zeros(na, m);
        ba.view_mut((0, 0), (n, m)).copy_from(&b);
        let mut ca = DMatrix::zeros(p, na);
        ca.view_mut((0, 0), (p, n)).copy_from(&c);
        ca.view_mut((0, n), (p, nd)).copy_from(&cd);
        let kalman_gain = match kalman_gain {
            KalmanGain::Given(k) => {
                check_matrix("kalman_gain", &k, (na, p))?;
                k
            }
            KalmanGain::FromCovariances {
                process,
                measurement,
            } => {
                check_matrix("kalman_gain.process", &process, (na, na))?;
                check_matrix("kalman_gain.measurement", &measurement, (p, p))?;
                // Covariances: the Riccati solver itself accepts any symmetric pair.
                check_symmetric_psd("kalman_gain.process", &process, false)?;
                check_symmetric_psd("kalman_gain.measurement", &measurement, true)?;
                kalman_predictor_gain(&aa, &ca, &process, &measurement)?
            }
        };

        let target_inverse = target_matrix(&a, &b, &c, &output_weight, &input_weight)?;
        let state_weight = c.transpose() * &output_weight * &c;
        let k_lqr = lqr_gain(&a, &b, &state_weight, &input_weight)?;
        let m11 = target_inverse.view((0, 0), (n, n));
        let m12 = target_inverse.view((0, n), (n, p));
        let m21 = target_inverse.view((n, 0), (m, n));
        let m22 = target_inverse.view((n, n), (m, p));
        let n_r = m22 + &k_lqr * m12;
        let n_d = (m21 + &k_lqr * m11) * &bd - &n_r * &cd;
        let mut c_law = DMatrix::zeros(m, na);
        c_law.view_mut((0, 0), (m, n)).copy_from(&(-&k_lqr));
        c_law.view_mut((0, n), (m, nd)).copy_from(&n_d);
        let a_law = &aa - &kalman_gain * &ca + &ba * &c_law;
        let b_r = &ba * &n_r;
        let controller = LinearController::new(
            a_law,
            b_r,
            kalman_gain.clone(),
            c_law,
            n_r,
            DMatrix::zeros(m, p),
        )?
        .with_offsets(u_offset, y_offset)?;
        Ok(Self {
            model,
            aa,
            ba,
            ca,
            kalman_gain,
            lqr_gain: k_lqr,
            controller,
            u_min,
            u_max,
        })
    }

    /// The model G0 = (A, B, C, 0) in deviation variables.
    pub fn model(&self) -> &DiscreteSs {
        &self.model
    }
    /// The estimator's predictor-form gain K ((n + nd) × p).
    pub fn kalman_gain(&self) -> &DMatrix<f64> {
        &self.kalman_gain
    }
    /// The LQR gain K_lqr (m × n).
    pub fn lqr_gain(&self) -> &DMatrix<f64> {
        &self.lqr_gain
    }
    /// The unclipped law as the general linear controller (states x̂a, offsets included).
    pub fn linear_controller(&self) -> &LinearController {
        &self.controller
    }

    /// The nominal loop with the controller's own model: S0 and T_r
    /// ([`LinearController::nominal_loop`]).
    ///
    /// # Errors
    /// [`Error::UnstableLoop`] with the spectral radius when the controller does not
    /// stabilise its model.
    pub fn nominal_loop(&self) -> Result<NominalLoop> {
        self.controller.nominal_loop(&self.model)
    }

    /// The estimator's one-step prediction errors as a filter: inputs [u; y] (m + p, in
    /// deviation variables, u as applied), output the innovations
    /// ν(k) = y(k) − Ca·x̂a(k) (p), from x̂a(0) = 0. Its realisation is the predictor's,
    /// x̂a(k+1) = (Aa − K·Ca)·x̂a(k) + Ba·u(k) + K·y(k), ν(k) = −Ca·x̂a(k) + y(k). With a
    /// right model and disturbance model the innovations are white.
    ///
    /// # Errors
    /// [`Error::Lti`] from building the system (it cannot fail on a validated controller).
    pub fn innovation_filter(&self) -> Result<DiscreteSs> {
        let (n, m, p) = (self.aa.nrows(), self.ba.ncols(), self.ca.nrows());
        let a = &self.aa - &self.kalman_gain * &self.ca;
        let mut b = DMatrix::zeros(n, m + p);
        b.view_mut((0, 0), (n, m)).copy_from(&self.ba);
        b.view_mut((0, m), (n, p)).copy_from(&self.kalman_gain);
        let mut d = DMatrix::zeros(p, m + p);
        d.view_mut((0, m), (p, p)).fill_with_identity();
        Ok(nomsens_lti::StateSpace::new(
            a,
            b,
            -&self.ca,
            d,
            self.model.domain(),
        )?)
    }

    /// A state with x̂a = 0: the model at its offsets.
    pub fn new_state(&self) -> LqMpcState {
        LqMpcState {
            estimate: vec![0.0; self.aa.nrows()],
            work: vec![0.0; self.aa.nrows()],
        }
    }

    /// u(k) in absolute units from x̂a(k) and the set-point r(k) (absolute, p values),
    /// clipped to the limits, written to `u` (m values). Allocates nothing.
    ///
    /// Fails with [`Error::LengthMismatch`] when `setpoint`, `u` or the state do not have
    /// this controller's sizes, and [`Error::NonFiniteSample`] for a non-finite set-point.
    pub fn step(&self, state: &LqMpcState, setpoint: &[f64], u: &mut [f64]) -> Result<()> {
        let ctl = &self.controller;
        check_length("setpoint", ctl.n_setpoints(), setpoint.len())?;
        check_length("u", ctl.n_inputs(), u.len())?;
        check_length("state", self.aa.nrows(), state.estimate.len())?;
        check_finite_signal("setpoint", setpoint)?;
        let (c, d_r) = (ctl.c(), ctl.d_r());
        for i in 0..u.len() {
            let mut v = ctl.u_offset()[i];
            for j in 0..state.estimate.len() {
                v += c[(i, j)] * state.estimate[j];
            }
            for j in 0..setpoint.len() {
                v += d_r[(i, j)] * (setpoint[j] - ctl.y_offset()[j]);
            }
            u[i] = v.clamp(self.u_min[i], self.u_max[i]);
        }
        Ok(())
    }

    /// The estimator update x̂a(k+1) = Aa·x̂a(k) + Ba·u(k) + K·(y(k) − Ca·x̂a(k)) with the
    /// input actually applied (absolute, m values) and the measured output (absolute,
    /// p values). Allocates nothing.
    ///
    /// Fails as [`LqMpc::step`] does, for the lengths and for non-finite samples.
    pub fn update(
        &self,
        state: &mut LqMpcState,
        applied_input: &[f64],
        measured_output: &[f64],
    ) -> Result<()> {
        let ctl = &self.controller;
        check_length("applied_input", ctl.n_inputs(), applied_input.len())?;
        check_length("measured_output", ctl.n_outputs(), measured_output.len())?;
        check_length("state", self.aa.nrows(), state.estimate.len())?;
        check_finite_signal("applied_input", applied_input)?;
        check_finite_signal("measured_output", measured_output)?;
        let LqMpcState { estimate, work } = state;
        let na = estimate.len();
        for i in 0..na {
            let mut v = 0.0;
            for j in 0..na {
                v += self.aa[(i, j)] * estimate[j];
            }
            for j in 0..applied_input.len() {
                v += self.ba[(i, j)] * (applied_input[j] - ctl.u_offset()[j]);
            }
            work[i] = v;
        }
        for l in 0..measured_output.len() {
            let mut innovation = measured_output[l] - ctl.y_offset()[l];
            for j in 0..na {
                innovation -= self.ca[(l, j)] * estimate[j];
            }
            for i in 0..na {
                work[i] += self.kalman_gain[(i, l)] * innovation;
            }
        }
        estimate.copy_from_slice(work);
        Ok(())
    }
}

fn check_bounds(u_min: &[f64], u_max: &[f64], m: usize) -> Result<()> {
    for (field, v) in [("u_min", u_min), ("u_max", u_max)] {
        if v.len() != m {
            return Err(Error::ShapeMismatch {
                field,
                expected: (m, 1),
                found: (v.len(), 1),
            });
        }
    }
    for (&min, &max) in u_min.iter().zip(u_max) {
        if min.is_nan() || max.is_nan() || min > max {
            return Err(Error::InvalidBounds {
                field: "input",
                min,
                max,
            });
        }
    }
    Ok(())
}

/// The reciprocal condition number (smallest over largest singular value) of `t`; NaN
/// when an entry is not finite or the SVD fails (refused as singular).
fn rcond(t: &DMatrix<f64>) -> f64 {
    let (max, min) = nomsens_lti::singular_value_extremes(t);
    if max > 0.0 {
        min / max
    } else if max == 0.0 {
        0.0
    } else {
        f64::NAN
    }
}

/// The target's matrix M, [xs; us] = M·[Bd·d̂; r − Cd·d̂] ((n + m) × (n + p); module
/// documentation). Square (m = p): the inverse of [I − A, −B; C, 0], refused when its
/// reciprocal condition number is below 1e-13. Otherwise, with I − A invertible (refused
/// likewise) and the steady-state gain G = C(I − A)⁻¹B: us = L·(r − Cd·d̂ − C(I − A)⁻¹Bd·d̂)
/// and xs = (I − A)⁻¹(B·us + Bd·d̂), L the weighted least-squares inverse (GᵀQsG)⁻¹GᵀQs for
/// more outputs than inputs and the weighted minimum-norm inverse Rs⁻¹Gᵀ(GRs⁻¹Gᵀ)⁻¹ for
/// more inputs than outputs, each refused when the matrix it inverts is singular to 1e-13.
fn target_matrix(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    output_weight: &DMatrix<f64>,
    input_weight: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let singular = |rcond| Error::SingularTargetSystem {
        n_outputs: p,
        n_inputs: m,
        rcond,
    };
    let invert = |t: DMatrix<f64>, matrix: &'static str| -> Result<DMatrix<f64>> {
        if t.iter().any(|v| !v.is_finite()) {
            return Err(Error::TargetNotFinite { matrix });
        }
        let r = rcond(&t);
        if r.is_nan() || r <= 1e-13 {
            return Err(singular(r));
        }
        t.try_inverse().ok_or_else(|| singular(r))
    };
    let i_minus_a = DMatrix::identity(n, n) - a;
    if m == p {
        let mut t = DMatrix::zeros(n + m, n + m);
        t.view_mut((0, 0), (n, n)).copy_from(&i_minus_a);
        t.view_mut((0, n), (n, m)).copy_from(&(-b));
        t.view_mut((n, 0), (p, n)).copy_from(c);
        return invert(t, "[I − A, −B; C, 0]");
    }
    let ia_inv = invert(i_minus_a, "I − A")?;
    let gain = c * &ia_inv * b;
    let l = if p > m {
        let weighted = gain.transpose() * output_weight;
        invert(&weighted * &gain, "Gᵀ·Qs·G")? * weighted
    } else {
        let r_inv = invert(input_weight.clone(), "Rs")?;
        let spread = &r_inv * gain.transpose();
        &spread * invert(&gain * &spread, "G·Rs⁻¹·Gᵀ")?
    };
    let m21 = -(&l * c * &ia_inv);
    let ia_b = &ia_inv * b;
    let mut target = DMatrix::zeros(n + m, n + p);
    target
        .view_mut((0, 0), (n, n))
        .copy_from(&(&ia_inv + &ia_b * &m21));
    target.view_mut((0, n), (n, p)).copy_from(&(&ia_b * &l));
    target.view_mut((n, 0), (m, n)).copy_from(&m21);
    target.view_mut((n, n), (m, p)).copy_from(&l);
    Ok(target)
}
