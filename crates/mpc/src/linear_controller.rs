//! The general linear controller in state space, MIMO, and its nominal loop.
//!
//! Every linear controller this crate knows reduces to one realisation:
//!
//! xc(k+1) = a·xc(k) + b_r·r(k) + b_y·y(k),
//! u(k)    = c·xc(k) + d_r·r(k) + d_y·y(k),
//!
//! with the signs exactly as written (no implied minus: a law u = C_r·r − C_y·y has
//! d_y = −C_y's feedthrough). At sample k the output y(k) is measured, then u(k) is computed
//! and held; the plant is strictly proper, y(k) = C·x(k), so d_y ≠ 0 makes no algebraic loop.
//!
//! Closing it around a discrete model G0 = (A, B, C, 0) with an additive output disturbance
//! v (the measured output is y = C·x + v) gives, in the states [x; xc],
//!
//! A_cl = [A + B·d_y·C, B·c; b_y·C, a],  B_r = [B·d_r; b_r],  B_v = [B·d_y; b_y],
//! C_cl = [C, 0],  D_r = 0,  D_v = I,
//!
//! so T_r = (A_cl, B_r, C_cl, 0) maps r to y and S0 = (A_cl, B_v, C_cl, I) maps v to y
//! (S0 = (I + G0·C_y)⁻¹ for u = C_r·r − C_y·y). On any plant, with ŷ = G0·u from zero state,
//! the nominal output y − S0·(y − ŷ) equals T_r·r: the residual y − ŷ enters the nominal loop
//! exactly as an output disturbance.

use nalgebra::DMatrix;
use nomsens_lti::{Discrete, DiscreteSs, MINREAL_TOLERANCE, StateSpace};

use crate::checks::{check_length, check_matrix, check_vector};
use crate::error::check_finite_signal;
use crate::{Error, Result};

/// A general linear two-degree-of-freedom controller in state space (module documentation:
/// the equations and the signs), with optional offsets for data in absolute units.
///
/// Shapes: nc states, nr set-points, p measured outputs, m inputs; `a` nc × nc, `b_r`
/// nc × nr, `b_y` nc × p, `c` m × nc, `d_r` m × nr, `d_y` m × p. In absolute units the
/// controller sees y − y_offset and r − y_offset and applies u + u_offset.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearController {
    a: DMatrix<f64>,
    b_r: DMatrix<f64>,
    b_y: DMatrix<f64>,
    c: DMatrix<f64>,
    d_r: DMatrix<f64>,
    d_y: DMatrix<f64>,
    u_offset: Vec<f64>,
    y_offset: Vec<f64>,
}

impl LinearController {
    /// Builds the controller, checking every shape against `a` (states), `c` (inputs m),
    /// `b_r` (set-points) and `b_y` (outputs p), and that every entry is finite. Offsets are
    /// zero; see [`LinearController::with_offsets`].
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] naming the field with the expected and found shape,
    /// [`Error::NonFiniteEntry`].
    pub fn new(
        a: DMatrix<f64>,
        b_r: DMatrix<f64>,
        b_y: DMatrix<f64>,
        c: DMatrix<f64>,
        d_r: DMatrix<f64>,
        d_y: DMatrix<f64>,
    ) -> Result<Self> {
        let n = a.nrows();
        check_matrix("a", &a, (n, n))?;
        let n_setpoints = b_r.ncols();
        check_matrix("b_r", &b_r, (n, n_setpoints))?;
        let p = b_y.ncols();
        check_matrix("b_y", &b_y, (n, p))?;
        let m = c.nrows();
        check_matrix("c", &c, (m, n))?;
        check_matrix("d_r", &d_r, (m, n_setpoints))?;
        check_matrix("d_y", &d_y, (m, p))?;
        Ok(Self {
            a,
            b_r,
            b_y,
            c,
            d_r,
            d_y,
            u_offset: vec![0.0; m],
            y_offset: vec![0.0; p],
        })
    }

    /// The controller realised by a discrete system from (r, y) to u: its first
    /// `n_setpoints` inputs are r, the others y, so a = A, [b_r, b_y] = B, c = C,
    /// [d_r, d_y] = D.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] naming `"n_setpoints"` when it exceeds the system's inputs.
    pub fn from_state_space(sys: &DiscreteSs, n_setpoints: usize) -> Result<Self> {
        let (n, n_in) = (sys.n_states(), sys.n_inputs());
        if n_setpoints > n_in {
            return Err(Error::ShapeMismatch {
                field: "n_setpoints",
                expected: (n_in, 1),
                found: (n_setpoints, 1),
            });
        }
        let p = n_in - n_setpoints;
        let m = sys.n_outputs();
        Self::new(
            sys.a().clone(),
            sys.b().view((0, 0), (n, n_setpoints)).into_owned(),
            sys.b().view((0, n_setpoints), (n, p)).into_owned(),
            sys.c().clone(),
            sys.d().view((0, 0), (m, n_setpoints)).into_owned(),
            sys.d().view((0, n_setpoints), (m, p)).into_owned(),
        )
    }

    /// The same controller for data in absolute units: it sees y − `y_offset` and
    /// r − `y_offset` and applies u + `u_offset`.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] when `u_offset` is not m long or `y_offset` not p long,
    /// [`Error::NonFiniteEntry`]. `y_offset` is also subtracted from r, so it needs as
    /// many set-points as outputs when it is not zero.
    pub fn with_offsets(mut self, u_offset: Vec<f64>, y_offset: Vec<f64>) -> Result<Self> {
        check_vector("u_offset", &u_offset, self.n_inputs())?;
        check_vector("y_offset", &y_offset, self.n_outputs())?;
        if self.n_setpoints() != self.n_outputs() && y_offset.iter().any(|&v| v != 0.0) {
            return Err(Error::ShapeMismatch {
                field: "y_offset",
                expected: (self.n_setpoints(), 1),
                found: (y_offset.len(), 1),
            });
        }
        self.u_offset = u_offset;
        self.y_offset = y_offset;
        Ok(self)
    }

    /// The state matrix a (nc × nc).
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// The set-point input matrix b_r (nc × nr).
    pub fn b_r(&self) -> &DMatrix<f64> {
        &self.b_r
    }
    /// The measurement input matrix b_y (nc × p).
    pub fn b_y(&self) -> &DMatrix<f64> {
        &self.b_y
    }
    /// The output matrix c (m × nc).
    pub fn c(&self) -> &DMatrix<f64> {
        &self.c
    }
    /// The set-point feedthrough d_r (m × nr).
    pub fn d_r(&self) -> &DMatrix<f64> {
        &self.d_r
    }
    /// The measurement feedthrough d_y (m × p).
    pub fn d_y(&self) -> &DMatrix<f64> {
        &self.d_y
    }
    /// The input offset (m), added to the computed u in absolute units.
    pub fn u_offset(&self) -> &[f64] {
        &self.u_offset
    }
    /// The output offset (p), subtracted from y and r in absolute units.
    pub fn y_offset(&self) -> &[f64] {
        &self.y_offset
    }
    /// Controller states nc.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }
    /// Inputs m of the plant (outputs of the controller).
    pub fn n_inputs(&self) -> usize {
        self.c.nrows()
    }
    /// Measured outputs p.
    pub fn n_outputs(&self) -> usize {
        self.b_y.ncols()
    }
    /// Set-points nr.
    pub fn n_setpoints(&self) -> usize {
        self.b_r.ncols()
    }

    /// A state at rest, xc = 0.
    pub fn new_state(&self) -> LinearControllerState {
        LinearControllerState {
            state: vec![0.0; self.n_states()],
            work: vec![0.0; self.n_states()],
        }
    }

    /// u(k) in absolute units, c·xc(k) + d_r·(r(k) − y_offset) + d_y·(y(k) − y_offset) +
    /// u_offset, from the state and the set-point and measurement (absolute, nr and p
    /// values), written to `u` (m values). Allocates nothing; the state is not advanced
    /// ([`LinearController::update`] does that).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when a slice or the state does not have this controller's
    /// size, [`Error::NonFiniteSample`] for a non-finite set-point or measurement.
    pub fn step(
        &self,
        state: &LinearControllerState,
        setpoint: &[f64],
        measured_output: &[f64],
        u: &mut [f64],
    ) -> Result<()> {
        self.check_step(state, setpoint, measured_output)?;
        check_length("u", self.n_inputs(), u.len())?;
        for (i, u) in u.iter_mut().enumerate() {
            let mut v = self.u_offset[i];
            for (j, &x) in state.state.iter().enumerate() {
                v += self.c[(i, j)] * x;
            }
            for (j, (&r, &offset)) in setpoint.iter().zip(self.setpoint_offset()).enumerate() {
                v += self.d_r[(i, j)] * (r - offset);
            }
            for (j, (&y, &offset)) in measured_output.iter().zip(&self.y_offset).enumerate() {
                v += self.d_y[(i, j)] * (y - offset);
            }
            *u = v;
        }
        Ok(())
    }

    /// xc(k+1) = a·xc(k) + b_r·(r(k) − y_offset) + b_y·(y(k) − y_offset), the set-point and
    /// measurement absolute. The realisation's states depend on r and y only: it assumes
    /// that the input it computes is the one applied. Allocates nothing.
    ///
    /// # Errors
    /// As [`LinearController::step`].
    pub fn update(
        &self,
        state: &mut LinearControllerState,
        setpoint: &[f64],
        measured_output: &[f64],
    ) -> Result<()> {
        self.check_step(state, setpoint, measured_output)?;
        let LinearControllerState { state, work } = state;
        for (i, next) in work.iter_mut().enumerate() {
            let mut v = 0.0;
            for (j, &x) in state.iter().enumerate() {
                v += self.a[(i, j)] * x;
            }
            for (j, (&r, &offset)) in setpoint.iter().zip(self.setpoint_offset()).enumerate() {
                v += self.b_r[(i, j)] * (r - offset);
            }
            for (j, (&y, &offset)) in measured_output.iter().zip(&self.y_offset).enumerate() {
                v += self.b_y[(i, j)] * (y - offset);
            }
            *next = v;
        }
        state.copy_from_slice(work);
        Ok(())
    }

    /// The offset subtracted from the set-point: y_offset when there are as many
    /// set-points as outputs, else zeros (`with_offsets` refuses a non-zero one then).
    fn setpoint_offset(&self) -> impl Iterator<Item = &f64> {
        let zero = self.n_setpoints() != self.n_outputs();
        self.y_offset
            .iter()
            .map(move |v| if zero { &0.0 } else { v })
            .chain(std::iter::repeat(&0.0))
    }

    fn check_step(
        &self,
        state: &LinearControllerState,
        setpoint: &[f64],
        measured_output: &[f64],
    ) -> Result<()> {
        check_length("setpoint", self.n_setpoints(), setpoint.len())?;
        check_length("measured_output", self.n_outputs(), measured_output.len())?;
        check_length("state", self.n_states(), state.state.len())?;
        check_finite_signal("setpoint", setpoint)?;
        check_finite_signal("measured_output", measured_output)
    }

    /// The closed loop's state matrix with the model G0 (module documentation), after
    /// checking G0's shapes against the controller.
    fn closed_loop(&self, model: &DiscreteSs) -> Result<ClosedLoopMatrices> {
        if model.d().iter().any(|&v| v != 0.0) {
            return Err(Error::ModelNotStrictlyProper);
        }
        let (n, m, p) = (model.n_states(), model.n_inputs(), model.n_outputs());
        let nc = self.n_states();
        if m != self.n_inputs() {
            return Err(Error::ShapeMismatch {
                field: "c",
                expected: (m, nc),
                found: self.c.shape(),
            });
        }
        if p != self.n_outputs() {
            return Err(Error::ShapeMismatch {
                field: "b_y",
                expected: (nc, p),
                found: self.b_y.shape(),
            });
        }
        let (a0, b0, c0) = (model.a(), model.b(), model.c());
        let nt = n + nc;
        let mut a = DMatrix::zeros(nt, nt);
        let b_dy = b0 * &self.d_y;
        a.view_mut((0, 0), (n, n)).copy_from(&(a0 + &b_dy * c0));
        a.view_mut((0, n), (n, nc)).copy_from(&(b0 * &self.c));
        a.view_mut((n, 0), (nc, n)).copy_from(&(&self.b_y * c0));
        a.view_mut((n, n), (nc, nc)).copy_from(&self.a);
        let nr = self.n_setpoints();
        let mut b_r = DMatrix::zeros(nt, nr);
        b_r.view_mut((0, 0), (n, nr)).copy_from(&(b0 * &self.d_r));
        b_r.view_mut((n, 0), (nc, nr)).copy_from(&self.b_r);
        let mut b_v = DMatrix::zeros(nt, p);
        b_v.view_mut((0, 0), (n, p)).copy_from(&b_dy);
        b_v.view_mut((n, 0), (nc, p)).copy_from(&self.b_y);
        let mut c = DMatrix::zeros(p, nt);
        c.view_mut((0, 0), (p, n)).copy_from(c0);
        Ok(ClosedLoopMatrices { a, b_r, b_v, c })
    }

    /// The spectral radius of the loop closed around the model G0 (largest modulus of the
    /// eigenvalues of A_cl), stable or not.
    ///
    /// # Errors
    /// [`Error::ModelNotStrictlyProper`], [`Error::ShapeMismatch`] when G0's inputs or
    /// outputs do not match the controller, [`Error::Lti`] from the eigenvalue computation.
    pub fn nominal_spectral_radius(&self, model: &DiscreteSs) -> Result<f64> {
        let cl = self.closed_loop(model)?;
        spectral_radius(&cl.a, model.domain())
    }

    /// The nominal loop with the model G0 (`DiscreteSs`, p outputs, m inputs, strictly
    /// proper): its spectral radius, S0 (v → y, p × p) and T_r (r → y), each reduced by
    /// lti's `minreal` at [`NOMINAL_LOOP_TOLERANCE`]. This is the one route from a
    /// controller to its nominal loop; a DMC's ([`crate::MimoDmc::nominal_loop`]) runs it
    /// on the DMC's low-order realisation.
    ///
    /// # Errors
    /// As [`LinearController::nominal_spectral_radius`], and [`Error::UnstableLoop`] with
    /// the spectral radius when it is not below one.
    ///
    /// A loop whose modes reach the unit circle to rounding (radius within
    /// [`MARGINAL_ROUNDING`] of 1, on either side) is accepted when S0 and T_r, reduced,
    /// keep none of them: an
    /// MV direction the model's gain does not see (more MVs than CVs) holds its value
    /// after a transient, a mode at 1 that y does not show. Its spectral radius is then
    /// that of the reduced S0 and T_r, the modes the outputs see.
    pub fn nominal_loop(&self, model: &DiscreteSs) -> Result<NominalLoop> {
        let cl = self.closed_loop(model)?;
        let domain = model.domain();
        let spectral_radius = spectral_radius(&cl.a, domain)?;
        if spectral_radius.is_nan() || spectral_radius >= 1.0 + MARGINAL_ROUNDING {
            return Err(Error::UnstableLoop { spectral_radius });
        }
        let p = model.n_outputs();
        let nr = self.n_setpoints();
        let s0 = StateSpace::new(
            cl.a.clone(),
            cl.b_v,
            cl.c.clone(),
            DMatrix::identity(p, p),
            domain,
        )?;
        let t_r = StateSpace::new(cl.a, cl.b_r, cl.c, DMatrix::zeros(p, nr), domain)?;
        let full_order = s0.n_states();
        // S0 and T_r share A: its spectral radius is not computed again.
        let (s0, t_r) = (
            s0.minreal_with_spectral_radius(NOMINAL_LOOP_TOLERANCE, spectral_radius)?,
            t_r.minreal_with_spectral_radius(NOMINAL_LOOP_TOLERANCE, spectral_radius)?,
        );
        let spectral_radius = if spectral_radius < 1.0 - MARGINAL_ROUNDING {
            spectral_radius
        } else {
            let seen = s0.spectral_radius()?.max(t_r.spectral_radius()?);
            if seen.is_nan() || seen >= 1.0 {
                return Err(Error::UnstableLoop { spectral_radius });
            }
            seen
        };
        Ok(NominalLoop {
            spectral_radius,
            full_order,
            output_sensitivity: s0,
            setpoint_response: t_r,
            output_sensitivity_error: NOMINAL_LOOP_TOLERANCE,
            setpoint_response_error: NOMINAL_LOOP_TOLERANCE,
        })
    }
}

/// What changes per step of a [`LinearController`] run on data: its state xc.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearControllerState {
    state: Vec<f64>,
    work: Vec<f64>,
}

impl LinearControllerState {
    /// The state xc(k).
    pub fn state(&self) -> &[f64] {
        &self.state
    }
}

/// How far beyond the unit circle a computed eigenvalue of a nominal loop may lie and still
/// be taken for a mode on it (rounding of an eigenvalue at 1 of a loop with hundreds of
/// states): [`LinearController::nominal_loop`] then looks at the reduced S0 and T_r.
pub const MARGINAL_ROUNDING: f64 = 1e-9;

/// The tolerance of the reduction of S0 and T_r in [`LinearController::nominal_loop`]:
/// lti's `minreal` default, 1e-10 relative ℓ1 on the impulse response.
pub const NOMINAL_LOOP_TOLERANCE: f64 = MINREAL_TOLERANCE;

struct ClosedLoopMatrices {
    a: DMatrix<f64>,
    b_r: DMatrix<f64>,
    b_v: DMatrix<f64>,
    c: DMatrix<f64>,
}

fn spectral_radius(a: &DMatrix<f64>, domain: Discrete) -> Result<f64> {
    if a.nrows() == 0 {
        return Ok(0.0);
    }
    let n = a.nrows();
    let sys = StateSpace::new(
        a.clone(),
        DMatrix::zeros(n, 0),
        DMatrix::zeros(0, n),
        DMatrix::zeros(0, 0),
        domain,
    )?;
    Ok(sys.spectral_radius()?)
}

/// A stable nominal loop of a [`LinearController`] and a model G0: the paper's S0 and the
/// set-point response T_r, as state-space systems ready for filtering.
#[derive(Debug, Clone)]
pub struct NominalLoop {
    spectral_radius: f64,
    full_order: usize,
    output_sensitivity: DiscreteSs,
    setpoint_response: DiscreteSs,
    output_sensitivity_error: f64,
    setpoint_response_error: f64,
}

impl NominalLoop {
    /// The closed loop's spectral radius (below one); for a loop with a mode at 1 that
    /// neither S0 nor T_r keeps ([`LinearController::nominal_loop`]), that of S0 and T_r.
    pub fn spectral_radius(&self) -> f64 {
        self.spectral_radius
    }
    /// The order before reduction: model states plus controller states.
    pub fn full_order(&self) -> usize {
        self.full_order
    }
    /// S0: the additive output disturbance v → y (p × p, D = I).
    pub fn output_sensitivity(&self) -> &DiscreteSs {
        &self.output_sensitivity
    }
    /// T_r: the set-point r → y (p × nr, D = 0).
    pub fn setpoint_response(&self) -> &DiscreteSs {
        &self.setpoint_response
    }
    /// A bound on how far [`NominalLoop::output_sensitivity`] is from the S0 of the loop
    /// the controller makes: Σ_k Σ_ij |h_k − ĥ_k| ≤ bound·Σ_k Σ_ij |h_k| over their impulse
    /// responses. For [`LinearController::nominal_loop`] the reduction's tolerance
    /// [`NOMINAL_LOOP_TOLERANCE`] (lti's `minreal` accepts no cut beyond it); for a DMC the
    /// distance measured against its truncated law ([`crate::MimoDmc::nominal_loop`]), at
    /// most [`crate::REDUCED_LAW_MAX_ERROR`], or [`NOMINAL_LOOP_TOLERANCE`] when its truncated
    /// realisation's loop was reduced instead. So y − S0·(y − ŷ) moves by at most
    /// bound·‖h‖₁·max|y − ŷ| from what the exact S0 gives, ‖h‖₁ the sum above.
    pub fn output_sensitivity_error(&self) -> f64 {
        self.output_sensitivity_error
    }
    /// The same bound for [`NominalLoop::setpoint_response`].
    pub fn setpoint_response_error(&self) -> f64 {
        self.setpoint_response_error
    }

    /// The same loop with the reduction errors measured against a controller's exact law.
    pub(crate) fn with_errors(self, output_sensitivity: f64, setpoint_response: f64) -> Self {
        Self {
            output_sensitivity_error: output_sensitivity,
            setpoint_response_error: setpoint_response,
            ..self
        }
    }
}
