//! The theorem in MIMO: for any linear controller around a plant G with model G0, the
//! nominal output y0 = y − S0·(y − ŷ), ŷ = G0·u, equals the nominal set-point response
//! T_r·r, whatever the mismatch and the output disturbances.
//!
//! Proptest, 256 accepted cases, fixed seed, every parameter a strategy (so a failure
//! shrinks): 2 × 2 and 3 × 2 plants and models as `DiscreteTfm` of first- and second-order
//! elements with dead times of 0–3 samples each, realised by `to_ss`; the model either
//! perturbs the plant element by element or is drawn on its own; the controller is either
//! the offset-free LQ MPC (`LqMpc`, run through `step`/`update` in absolute units, input
//! limits off; on 2 × 2 plants, and on 3 × 2 ones with its least-squares steady-state
//! target), the
//! multivariable DMC (`MimoDmc`, run through `step`, random horizons P and M and weights,
//! the plain or the filtered bias per CV, N from a settling tolerance, on 2 × 2 and 3 × 2
//! models), or an
//! observer-based state feedback (`LinearController::new`, current-estimator LQG on G0 with
//! random weights, so random stable closed-loop poles, and a random set-point feedforward).
//! Draws whose nominal or real loop is unstable are discarded. ŷ comes from the transfer
//! matrix itself (`DiscreteTfm::filter`), not from the realisation the controller sees.
//!
//! # Tolerance
//! In exact arithmetic y0 − T_r·r is zero for the S0 and T_r of the law that ran. Two
//! errors remain. (1) Rounding in the loop, in ŷ and in the two filters: a few hundred
//! operations per sample at ε ≈ 2.2e-16, amplified by the loops' ℓ1 gains (row sums of
//! the impulse responses' ℓ1 norms, median about 2 and at most about 20 for S0 and T_r
//! over this run's draws): 1e-13 of the scale or below, so 1e-9 of the scale (the largest
//! |r|, |v|, |y|, |ŷ| or |T_r·r|). (2) S0 and T_r come out of `nominal_loop` reduced, and
//! the loop states how far each is from the law's own: `output_sensitivity_error` e_S
//! and `setpoint_response_error` e_T, relative ℓ1 distances of the impulse responses
//! (lti's `minreal` tolerance 1e-10 for a general controller; for the DMC the distance of
//! its low-order realisation, the prediction in the model's state space, from the
//! truncated step-response law, here with N from a settling tolerance of 1e-9). A filter
//! whose impulse response moves by e·‖h‖₁ (‖h‖₁ summed over all channels) moves its
//! output by at most e·‖h‖₁·max|input|, so the test allows
//! 1e-9·scale + e_S·‖h_S0‖₁·max|y − ŷ| + e_T·‖h_Tr‖₁·max|r|: a bound, not a fit, and eight
//! orders of magnitude below any structural error (a wrong sign, a sample of
//! misalignment, an offset applied twice are all O(1) of the scale; a one-sample shift of
//! S0·(y − ŷ) fails at 5e-2).

mod common;

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{
    KalmanGain, LinearController, LqMpc, LqMpcConfig, MimoDmc, MimoDmcConfig, MimoEstimator,
    ModelHorizon, WeightConvention, lqr_gain, solve_discrete_are,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};

const N_SAMPLES: usize = 300;
const TOLERANCE: f64 = 1e-9;
const SAMPLE_TIME: f64 = 1.0;
const N_CASES: u32 = 256;

/// One SISO element: b·z^(−1−d)/(1 − a·z⁻¹), or a second-order section with poles
/// radius·e^(±i·angle) and numerator zero set by `zero_weight`, both with DC gain `gain`.
#[derive(Debug, Clone)]
struct Element {
    second_order: bool,
    radius: f64,
    angle: f64,
    gain: f64,
    zero_weight: f64,
    delay: usize,
}

impl Element {
    fn tf(&self) -> DiscreteTf {
        let (num, den) = if self.second_order {
            let den = vec![
                1.0,
                -2.0 * self.radius * self.angle.cos(),
                self.radius * self.radius,
            ];
            let g = self.gain * den.iter().sum::<f64>();
            (
                vec![0.0, g * self.zero_weight, g * (1.0 - self.zero_weight)],
                den,
            )
        } else {
            (
                vec![0.0, self.gain * (1.0 - self.radius)],
                vec![1.0, -self.radius],
            )
        };
        DiscreteTf::new(num, den, SAMPLE_TIME)
            .unwrap()
            .with_delay(self.delay)
    }
}

prop_compose! {
    fn element()(
        second_order in any::<bool>(),
        radius in 0.05f64..0.95,
        angle in 0.0f64..2.8,
        gain in prop_oneof![-2.0f64..-0.2, 0.2f64..2.0],
        zero_weight in 0.2f64..0.9,
        delay in 0usize..=3,
    ) -> Element {
        Element { second_order, radius, angle, gain, zero_weight, delay }
    }
}

/// How a model element differs from the plant's.
#[derive(Debug, Clone)]
enum Mismatch {
    /// The plant's element with its gain and pole radius scaled and its own dead time.
    Perturbed {
        gain_factor: f64,
        radius_factor: f64,
        delay: usize,
    },
    /// An element drawn on its own.
    Independent(Element),
}

impl Mismatch {
    fn apply(&self, plant: &Element) -> Element {
        match self {
            Mismatch::Perturbed {
                gain_factor,
                radius_factor,
                delay,
            } => Element {
                gain: plant.gain * gain_factor,
                radius: (plant.radius * radius_factor).min(0.95),
                delay: *delay,
                ..plant.clone()
            },
            Mismatch::Independent(e) => e.clone(),
        }
    }
}

fn mismatch() -> impl Strategy<Value = Mismatch> {
    prop_oneof![
        3 => (0.6f64..1.5, 0.8f64..1.2, 0usize..=3).prop_map(
            |(gain_factor, radius_factor, delay)| Mismatch::Perturbed {
                gain_factor,
                radius_factor,
                delay,
            }
        ),
        1 => element().prop_map(Mismatch::Independent),
    ]
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    /// `LqMpc` on a 2 × 2 plant.
    LqMpc,
    /// Observer-based state feedback on a 2 × 2 plant.
    Observer2x2,
    /// Observer-based state feedback on a 3 × 2 plant.
    Observer3x2,
    /// `MimoDmc` on a 2 × 2 plant.
    Dmc2x2,
    /// `MimoDmc` on a 3 × 2 plant.
    Dmc3x2,
    /// `LqMpc` on a 3 × 2 plant (its least-squares steady-state target).
    LqMpc3x2,
}

/// Positive scalars drawn on a log scale: 10^x.
fn log_uniform(low: f64, high: f64) -> impl Strategy<Value = f64> {
    (low.log10()..high.log10()).prop_map(|x| 10f64.powf(x))
}

/// Controller parameters, sized for the largest case (p = 3, m = 2) and used in part.
#[derive(Debug, Clone)]
struct Tuning {
    output_weight: Vec<f64>,
    input_weight: Vec<f64>,
    process_state: f64,
    process_disturbance: Vec<f64>,
    measurement: Vec<f64>,
    feedforward: Vec<f64>,
    u_offset: Vec<f64>,
    y_offset: Vec<f64>,
    /// The DMC's (P, M), M ≤ P.
    dmc_horizons: (usize, usize),
    /// The DMC's filtered-bias gains per CV, `None` for the plain bias.
    dmc_filter: Option<Vec<f64>>,
}

prop_compose! {
    fn tuning()(
        output_weight in prop::collection::vec(log_uniform(0.1, 10.0), 3),
        input_weight in prop::collection::vec(log_uniform(0.01, 10.0), 2),
        process_state in log_uniform(1e-3, 1.0),
        process_disturbance in prop::collection::vec(log_uniform(1e-3, 1.0), 3),
        measurement in prop::collection::vec(log_uniform(0.1, 10.0), 3),
        feedforward in prop::collection::vec(-1.0f64..1.0, 6),
        u_offset in prop::collection::vec(-50.0f64..50.0, 2),
        y_offset in prop::collection::vec(-50.0f64..50.0, 3),
        dmc_horizons in (6usize..=30).prop_flat_map(|p| (Just(p), 1usize..=p.min(5))),
        dmc_filter in prop::option::of(prop::collection::vec(0.05f64..=1.0, 3)),
    ) -> Tuning {
        Tuning {
            output_weight, input_weight, process_state, process_disturbance, measurement,
            feedforward, u_offset, y_offset, dmc_horizons, dmc_filter,
        }
    }
}

/// Per output channel: two set-point steps (time, size) and an output disturbance (a step
/// at a time with an amplitude, plus a sine of amplitude and frequency).
#[derive(Debug, Clone)]
struct Signals {
    setpoint_steps: Vec<((usize, f64), (usize, f64))>,
    disturbances: Vec<(usize, f64, f64, f64)>,
}

prop_compose! {
    fn signals()(
        setpoint_steps in prop::collection::vec(
            ((0..N_SAMPLES, -5.0f64..5.0), (0..N_SAMPLES, -5.0f64..5.0)), 3),
        disturbances in prop::collection::vec(
            (0..N_SAMPLES, -3.0f64..3.0, 0.0f64..1.0, 0.05f64..2.0), 3),
    ) -> Signals {
        Signals { setpoint_steps, disturbances }
    }
}

impl Signals {
    /// r and v, sample-major, p channels.
    fn draw(&self, p: usize) -> (Vec<f64>, Vec<f64>) {
        let mut r = vec![0.0; N_SAMPLES * p];
        let mut v = vec![0.0; N_SAMPLES * p];
        for k in 0..N_SAMPLES {
            for i in 0..p {
                let ((t1, s1), (t2, s2)) = self.setpoint_steps[i];
                r[k * p + i] = if k >= t1 { s1 } else { 0.0 } + if k >= t2 { s2 } else { 0.0 };
                let (t, step, sine, freq) = self.disturbances[i];
                v[k * p + i] = if k >= t { step } else { 0.0 } + sine * (freq * k as f64).sin();
            }
        }
        (r, v)
    }
}

#[derive(Debug, Clone)]
struct Case {
    kind: Kind,
    plant: Vec<Element>,
    model: Vec<Mismatch>,
    tuning: Tuning,
    signals: Signals,
}

fn case() -> impl Strategy<Value = Case> {
    (
        // The LQ MPC's real loops are discarded more often (integral action and an
        // aggressive tuning on a mismatched plant), so it is drawn twice as often.
        prop_oneof![
            2 => Just(Kind::LqMpc),
            1 => Just(Kind::Observer2x2),
            1 => Just(Kind::Observer3x2),
            1 => Just(Kind::Dmc2x2),
            1 => Just(Kind::Dmc3x2),
            1 => Just(Kind::LqMpc3x2),
        ],
        prop::collection::vec(element(), 6),
        prop::collection::vec(mismatch(), 6),
        tuning(),
        signals(),
    )
        .prop_map(|(kind, plant, model, tuning, signals)| Case {
            kind,
            plant,
            model,
            tuning,
            signals,
        })
}

impl Case {
    fn shape(&self) -> (usize, usize) {
        match self.kind {
            Kind::LqMpc | Kind::Observer2x2 | Kind::Dmc2x2 => (2, 2),
            Kind::Observer3x2 | Kind::Dmc3x2 | Kind::LqMpc3x2 => (3, 2),
        }
    }

    /// (G, G0) as transfer matrices.
    fn systems(&self) -> (DiscreteTfm, DiscreteTfm) {
        let (p, m) = self.shape();
        let rows = |f: &dyn Fn(usize) -> DiscreteTf| {
            (0..p)
                .map(|i| (0..m).map(|j| f(i * m + j)).collect())
                .collect()
        };
        let plant = DiscreteTfm::new(rows(&|e| self.plant[e].tf())).unwrap();
        let model = DiscreteTfm::new(rows(&|e| self.model[e].apply(&self.plant[e]).tf())).unwrap();
        (plant, model)
    }
}

/// The controller as it runs on data.
enum Controller {
    /// Through `LqMpc::step` and `LqMpc::update`, in absolute units.
    Lq(Box<LqMpc>),
    /// Through `MimoDmc::step`, with its realisation.
    Dmc(Box<MimoDmc>, Box<LinearController>),
    /// The realisation's equations, in deviation variables.
    Linear(Box<LinearController>),
}

impl Controller {
    fn linear(&self) -> &LinearController {
        match self {
            Controller::Lq(mpc) => mpc.linear_controller(),
            Controller::Dmc(_, ctl) | Controller::Linear(ctl) => ctl,
        }
    }
}

/// The multivariable DMC on the transfer matrix G0 itself: per-CV weights and per-MV move
/// suppressions from the tuning, its horizons, the plain or the filtered bias (random gains
/// per CV: a two-degree-of-freedom law), N where every element has settled to 1e-9.
fn mimo_dmc(model: &DiscreteTfm, t: &Tuning) -> MimoDmc {
    let (p, m) = model.shape();
    let (prediction_horizon, control_horizon) = t.dmc_horizons;
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon,
            control_horizon,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-9,
            cv_weights: t.output_weight[..p].to_vec(),
            move_suppressions: t.input_weight[..m].to_vec(),
            weight_convention: WeightConvention::Linear,
            estimator: match &t.dmc_filter {
                None => MimoEstimator::Bias,
                Some(gains) => MimoEstimator::FilteredBias {
                    gains: gains[..p].to_vec(),
                },
            },
            preview: false,
            constraints: None,
        },
        model,
    )
    .unwrap()
}

fn diagonal(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(values))
}

/// The offset-free LQ MPC on G0's realisation: output disturbance model (Bd = 0, Cd = I),
/// Kalman gain from covariances, limits off.
fn lq_mpc(model: &DiscreteSs, t: &Tuning) -> std::result::Result<LqMpc, nomsens_mpc::Error> {
    let (n, m, p) = (model.n_states(), model.n_inputs(), model.n_outputs());
    let mut process = DMatrix::identity(n + p, n + p) * t.process_state;
    for i in 0..p {
        process[(n + i, n + i)] = t.process_disturbance[i];
    }
    LqMpc::new(LqMpcConfig {
        a: model.a().clone(),
        b: model.b().clone(),
        c: model.c().clone(),
        bd: DMatrix::zeros(n, p),
        cd: DMatrix::identity(p, p),
        kalman_gain: KalmanGain::FromCovariances {
            process,
            measurement: diagonal(&t.measurement[..p]),
        },
        output_weight: diagonal(&t.output_weight[..p]),
        input_weight: diagonal(&t.input_weight[..m]),
        u_offset: t.u_offset[..m].to_vec(),
        y_offset: t.y_offset[..p].to_vec(),
        u_min: vec![f64::NEG_INFINITY; m],
        u_max: vec![f64::INFINITY; m],
        sample_time: SAMPLE_TIME,
    })
}

/// Current-estimator LQG on G0: x̂(k|k) = xc + M·(y − C·xc), u = −K·x̂(k|k) + N·r,
/// xc(k+1) = A·x̂(k|k) + B·u; LQR weights Cᵀ·Qy·C + q·I and R, filter covariances q·I and
/// V. d_y = −K·M ≠ 0.
fn observer(model: &DiscreteSs, t: &Tuning) -> LinearController {
    let (a, b, c) = (model.a(), model.b(), model.c());
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let q = c.transpose() * diagonal(&t.output_weight[..p]) * c
        + DMatrix::identity(n, n) * t.process_state;
    let k = lqr_gain(a, b, &q, &diagonal(&t.input_weight[..m])).unwrap();
    let w = DMatrix::identity(n, n) * t.process_state;
    let v = diagonal(&t.measurement[..p]);
    let pp = solve_discrete_are(&a.transpose(), &c.transpose(), &w, &v).unwrap();
    let s = c * &pp * c.transpose() + &v;
    let mg = &pp * c.transpose() * s.try_inverse().unwrap();
    let i_mc = DMatrix::identity(n, n) - &mg * c;
    let a_bk = a - b * &k;
    let n_r = DMatrix::from_row_slice(m, p, &t.feedforward[..m * p]);
    LinearController::new(
        &a_bk * &i_mc,
        b * &n_r,
        &a_bk * &mg,
        -(&k * &i_mc),
        n_r,
        -(&k * &mg),
    )
    .unwrap()
}

/// The real loop sample by sample: y(k) = C·x(k) + v(k) measured, u(k) computed and
/// applied, x(k+1) = A·x(k) + B·u(k). Returns (u, y) in deviation variables, sample-major.
fn real_loop(plant: &DiscreteSs, ctl: &Controller, r: &[f64], v: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (p, m) = (plant.n_outputs(), plant.n_inputs());
    let mut x = DVector::zeros(plant.n_states());
    let (mut us, mut ys) = (Vec::new(), Vec::new());
    match ctl {
        Controller::Lq(mpc) => {
            let lin = mpc.linear_controller();
            let (u_off, y_off) = (lin.u_offset(), lin.y_offset());
            let mut state = mpc.new_state();
            let (mut r_abs, mut y_abs, mut u_abs) = (vec![0.0; p], vec![0.0; p], vec![0.0; m]);
            for k in 0..N_SAMPLES {
                let y = plant.c() * &x + DVector::from_column_slice(&v[k * p..(k + 1) * p]);
                for i in 0..p {
                    r_abs[i] = r[k * p + i] + y_off[i];
                    y_abs[i] = y[i] + y_off[i];
                }
                mpc.step(&state, &r_abs, &mut u_abs).unwrap();
                mpc.update(&mut state, &u_abs, &y_abs).unwrap();
                let u = DVector::from_iterator(m, (0..m).map(|j| u_abs[j] - u_off[j]));
                x = plant.a() * &x + plant.b() * &u;
                us.extend(u.iter());
                ys.extend(y.iter());
            }
        }
        Controller::Dmc(dmc, _) => {
            let mut state = dmc.new_state().unwrap();
            for k in 0..N_SAMPLES {
                let y = plant.c() * &x + DVector::from_column_slice(&v[k * p..(k + 1) * p]);
                let u = dmc
                    .step(&mut state, y.as_slice(), &r[k * p..(k + 1) * p])
                    .unwrap();
                let u = DVector::from_column_slice(u);
                x = plant.a() * &x + plant.b() * &u;
                us.extend(u.iter());
                ys.extend(y.iter());
            }
        }
        Controller::Linear(lin) => {
            let mut xc = DVector::zeros(lin.n_states());
            for k in 0..N_SAMPLES {
                let rk = DVector::from_column_slice(&r[k * p..(k + 1) * p]);
                let y = plant.c() * &x + DVector::from_column_slice(&v[k * p..(k + 1) * p]);
                let u = lin.c() * &xc + lin.d_r() * &rk + lin.d_y() * &y;
                xc = lin.a() * &xc + lin.b_r() * &rk + lin.b_y() * &y;
                x = plant.a() * &x + plant.b() * &u;
                us.extend(u.iter());
                ys.extend(y.iter());
            }
        }
    }
    (us, ys)
}

fn simulate(sys: &DiscreteSs, u: &[f64]) -> Vec<f64> {
    let n_samples = u.len() / sys.n_inputs();
    let mut y = vec![0.0; n_samples * sys.n_outputs()];
    let mut x = vec![0.0; sys.n_states()];
    sys.simulate_mimo_into(u, &mut y, &mut x).unwrap();
    y
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Runs one case; `Ok(error / scale)` when it ran, `Err(reject)` when a loop is
/// unstable or the LQ MPC's target system is singular (a model with G0(1) not invertible).
fn check(case: &Case) -> std::result::Result<f64, TestCaseError> {
    let (p, m) = case.shape();
    let (plant_tfm, model_tfm) = case.systems();
    let (plant, model) = (plant_tfm.to_ss().unwrap(), model_tfm.to_ss().unwrap());
    let ctl = match case.kind {
        Kind::LqMpc | Kind::LqMpc3x2 => match lq_mpc(&model, &case.tuning) {
            Ok(mpc) => Controller::Lq(Box::new(mpc)),
            Err(nomsens_mpc::Error::SingularTargetSystem { .. }) => {
                return Err(TestCaseError::reject("G0(1) singular"));
            }
            Err(e) => panic!("LqMpc::new: {e}"),
        },
        Kind::Observer2x2 | Kind::Observer3x2 => {
            Controller::Linear(Box::new(observer(&model, &case.tuning)))
        }
        Kind::Dmc2x2 | Kind::Dmc3x2 => {
            let dmc = mimo_dmc(&model_tfm, &case.tuning);
            let linear = dmc.linear_controller().unwrap();
            Controller::Dmc(Box::new(dmc), Box::new(linear))
        }
    };
    // The LQ MPC's own entry point closes its law around the same realisation of G0.
    let nominal = match &ctl {
        Controller::Lq(mpc) => mpc.nominal_loop(),
        Controller::Dmc(dmc, _) => dmc.nominal_loop(),
        Controller::Linear(lin) => lin.nominal_loop(&model),
    };
    let nominal = match nominal {
        Ok(nominal) => nominal,
        Err(nomsens_mpc::Error::UnstableLoop { .. }) => {
            return Err(TestCaseError::reject("nominal loop unstable"));
        }
        Err(e) => panic!("nominal_loop: {e}"),
    };
    let real_radius = ctl.linear().nominal_spectral_radius(&plant).unwrap();
    if real_radius.is_nan() || real_radius >= 1.0 {
        return Err(TestCaseError::reject("real loop unstable"));
    }
    let (r, v) = case.signals.draw(p);
    let (u, y) = real_loop(&plant, &ctl, &r, &v);
    let y_hat_rows = model_tfm
        .filter(&DMatrix::from_row_slice(N_SAMPLES, m, &u))
        .unwrap();
    // Back to sample-major: row k of the filter's output is sample k.
    let y_hat: Vec<f64> = (0..N_SAMPLES * p)
        .map(|i| y_hat_rows[(i / p, i % p)])
        .collect();
    let residual: Vec<f64> = y.iter().zip(&y_hat).map(|(a, b)| a - b).collect();
    let s0_residual = simulate(nominal.output_sensitivity(), &residual);
    let t_r = simulate(nominal.setpoint_response(), &r);
    let error = y
        .iter()
        .zip(&s0_residual)
        .zip(&t_r)
        .fold(0.0_f64, |e, ((y, s), t)| e.max((y - s - t).abs()));
    let scale = [&r, &v, &y, &y_hat, &t_r]
        .iter()
        .fold(0.0_f64, |s, x| s.max(max_abs(x)));
    let reduction = common::reduction_bound(&nominal, max_abs(&residual), max_abs(&r));
    prop_assert!(
        error <= TOLERANCE * scale + reduction,
        "{:?}: |y0 − T_r·r| = {error:e}, scale {scale:e}, reduction bound {reduction:e}, \
         real radius {real_radius}",
        case.kind
    );
    Ok(if scale > 0.0 { error / scale } else { 0.0 })
}

// The summary (cases per kind, worst error, discards) is the run's record, read with
// `--nocapture`.
#[allow(clippy::print_stderr)]
#[test]
fn nominal_output_equals_setpoint_response_in_mimo() {
    let config = Config {
        cases: N_CASES,
        rng_seed: RngSeed::Fixed(0x7e0_2026),
        failure_persistence: None,
        max_global_rejects: 4 * N_CASES,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let (worst, n_run) = (Cell::new(0.0_f64), Cell::new(0u32));
    let kinds = Cell::new([0u32; 6]);
    let rejects = RefCell::new(BTreeMap::<String, u32>::new());
    let result = runner.run(&case(), |case| {
        let relative = match check(&case) {
            Ok(relative) => relative,
            Err(TestCaseError::Reject(reason)) => {
                *rejects
                    .borrow_mut()
                    .entry(reason.message().to_string())
                    .or_default() += 1;
                return Err(TestCaseError::Reject(reason));
            }
            Err(fail) => return Err(fail),
        };
        worst.set(worst.get().max(relative));
        n_run.set(n_run.get() + 1);
        let mut k = kinds.get();
        k[case.kind as usize] += 1;
        kinds.set(k);
        Ok(())
    });
    eprintln!(
        "theorem_mimo: {} cases passed (LqMpc, observer 2 × 2, observer 3 × 2, DMC 2 × 2, \
         DMC 3 × 2, LqMpc 3 × 2: {:?}), \
         worst |y0 − T_r·r| / scale = {:e}; discarded: {:?}",
        n_run.get(),
        kinds.get(),
        worst.get(),
        rejects.borrow()
    );
    result.unwrap();
    assert!(n_run.get() >= N_CASES);
}
