//! Shared fixtures: random stable systems, random linear controllers, and a closed loop
//! simulated sample by sample with its own difference equations (independent of the
//! crate's realisations and of `nomsens-lti`'s simulation).
#![allow(dead_code)]

use nomsens_lti::DiscreteTf;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The sample time used throughout the tests (the paper's 15 s).
pub const TS: f64 = 15.0;

/// Polynomial product in ascending powers.
pub fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// A monic denominator in ascending powers of z⁻¹ with `order` random stable poles:
/// complex pairs of modulus in [0.2, 0.93] and real poles in [−0.5, 0.93].
pub fn random_stable_den(rng: &mut ChaCha8Rng, order: usize) -> Vec<f64> {
    let mut den = vec![1.0];
    let mut remaining = order;
    while remaining > 0 {
        if remaining >= 2 && rng.random_bool(0.5) {
            let modulus: f64 = rng.random_range(0.2..0.93);
            let angle: f64 = rng.random_range(0.1..2.5);
            den = poly_mul(
                &den,
                &[1.0, -2.0 * modulus * angle.cos(), modulus * modulus],
            );
            remaining -= 2;
        } else {
            let pole: f64 = rng.random_range(-0.5..0.93);
            den = poly_mul(&den, &[1.0, -pole]);
            remaining -= 1;
        }
    }
    den
}

/// A random stable, strictly proper plant or model of order 1–4 with a positive DC gain
/// in [0.5, 3] and an input delay of 1–3 samples (one from the hold).
pub fn random_plant(rng: &mut ChaCha8Rng) -> DiscreteTf {
    let order = rng.random_range(1..=4);
    let den = random_stable_den(rng, order);
    let n_num = rng.random_range(1..=order);
    let mut num: Vec<f64> = (0..n_num).map(|_| rng.random_range(-1.0..1.0)).collect();
    // Keep the DC gain away from zero so that integral control is meaningful.
    num[0] += if num.iter().sum::<f64>() >= 0.0 {
        0.5
    } else {
        -0.5
    };
    let gain = rng.random_range(0.5..3.0);
    let dc = num.iter().sum::<f64>() / den.iter().sum::<f64>();
    let num: Vec<f64> = num.iter().map(|c| c * gain / dc).collect();
    let delay = rng.random_range(1..=3);
    DiscreteTf::new(num, den, TS).unwrap().with_delay(delay)
}

/// A linear controller u = C_r·r − C_y·y with one denominator:
/// u = (N_r·r − N_y·y) / D_c, ascending powers of z⁻¹.
#[derive(Debug, Clone)]
pub struct Controller {
    pub num_r: Vec<f64>,
    pub num_y: Vec<f64>,
    pub den: Vec<f64>,
}

impl Controller {
    /// C_y as a transfer function.
    pub fn feedback_tf(&self) -> DiscreteTf {
        DiscreteTf::new(self.num_y.clone(), self.den.clone(), TS).unwrap()
    }
    /// True when C_r = C_y (a one-degree-of-freedom controller).
    pub fn is_one_dof(&self) -> bool {
        self.num_r == self.num_y
    }
}

/// A random controller: integral action with probability 3/4, a filter pole, a random
/// numerator for C_y scaled by `scale / dc_gain`, and for two degrees of freedom an
/// independent numerator for C_r with the same DC gain (so that the set point is met).
pub fn random_controller(
    rng: &mut ChaCha8Rng,
    dc_gain: f64,
    scale: f64,
    one_dof: bool,
) -> Controller {
    let pole: f64 = rng.random_range(0.0..0.8);
    let integral = rng.random_bool(0.75);
    let den = if integral {
        poly_mul(&[1.0, -1.0], &[1.0, -pole])
    } else {
        vec![1.0, -pole]
    };
    let n_num = rng.random_range(1..=3);
    let k = scale / dc_gain.abs();
    let mut num_y: Vec<f64> = (0..n_num)
        .map(|_| rng.random_range(-1.0..1.0) * k)
        .collect();
    // A positive DC part keeps the feedback negative for the positive-gain plants.
    num_y[0] += k;
    let num_r = if one_dof {
        num_y.clone()
    } else {
        let mut num_r: Vec<f64> = (0..rng.random_range(1..=3))
            .map(|_| rng.random_range(-1.0..1.0) * k)
            .collect();
        let shift = (num_y.iter().sum::<f64>() - num_r.iter().sum::<f64>()) / num_r.len() as f64;
        num_r.iter_mut().for_each(|c| *c += shift);
        num_r
    };
    Controller { num_r, num_y, den }
}

/// The largest closed-loop pole modulus of the plant with the feedback part C_y.
pub fn closed_loop_radius(plant: &DiscreteTf, controller: &Controller) -> f64 {
    let unity = DiscreteTf::gain(1.0, TS).unwrap();
    plant
        .series(&controller.feedback_tf())
        .unwrap()
        .feedback(&unity)
        .unwrap()
        .spectral_radius()
        .unwrap()
}

/// Direct form II transposed with one or two inputs and monic `den`, stepped one sample
/// at a time: out = Σ_m b_m[0] w_m + z[0].
#[derive(Debug, Clone)]
pub struct Df2t {
    nums: Vec<Vec<f64>>,
    den: Vec<f64>,
    z: Vec<f64>,
}

impl Df2t {
    pub fn new(nums: &[Vec<f64>], den: &[f64]) -> Self {
        let order = nums
            .iter()
            .map(|b| b.len())
            .chain([den.len()])
            .max()
            .unwrap()
            - 1;
        let pad = |p: &[f64]| {
            let mut p = p.to_vec();
            p.resize(order + 1, 0.0);
            p
        };
        Self {
            nums: nums.iter().map(|b| pad(b)).collect(),
            den: pad(den),
            z: vec![0.0; order],
        }
    }

    /// A SISO filter for a transfer function, its delay folded into the numerator.
    pub fn from_tf(tf: &DiscreteTf) -> Self {
        Self::new(&[tf.delayed_num().unwrap()], tf.den())
    }

    /// The output now, for a strictly proper filter (it does not depend on the input).
    pub fn strictly_proper_output(&self) -> f64 {
        assert!(self.nums.iter().all(|b| b[0] == 0.0));
        self.z.first().copied().unwrap_or(0.0)
    }

    /// Advances one sample with inputs `w`, returning the output.
    pub fn step(&mut self, w: &[f64]) -> f64 {
        let n = self.z.len();
        let mut out = self.z.first().copied().unwrap_or(0.0);
        for (b, &wm) in self.nums.iter().zip(w) {
            out += b[0] * wm;
        }
        for i in 0..n {
            let mut v = if i + 1 < n { self.z[i + 1] } else { 0.0 };
            for (b, &wm) in self.nums.iter().zip(w) {
                v += b[i + 1] * wm;
            }
            self.z[i] = v - self.den[i + 1] * out;
        }
        out
    }
}

/// One closed-loop record: r, u, y (with the disturbance), and the plant output alone.
#[derive(Debug, Clone)]
pub struct LoopRecord {
    pub set_point: Vec<f64>,
    pub input: Vec<f64>,
    pub output: Vec<f64>,
}

/// Simulates y = G·u + d with u(k) = C_r·r(k) − C_y·y(k): at sample k y(k) is measured,
/// then u(k) is computed and applied (`docs/method.md`, §1).
pub fn simulate_loop(
    plant: &DiscreteTf,
    controller: &Controller,
    set_point: &[f64],
    disturbance: &[f64],
) -> LoopRecord {
    let mut plant_filter = Df2t::from_tf(plant);
    let mut controller_filter = Df2t::new(
        &[
            controller.num_r.clone(),
            controller.num_y.iter().map(|c| -c).collect(),
        ],
        &controller.den,
    );
    let n = set_point.len();
    let (mut input, mut output) = (vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        output[k] = plant_filter.strictly_proper_output() + disturbance[k];
        input[k] = controller_filter.step(&[set_point[k], output[k]]);
        plant_filter.step(&[input[k]]);
    }
    LoopRecord {
        set_point: set_point.to_vec(),
        input,
        output,
    }
}

/// A random sequence of `n_steps` set-point steps at random times, amplitudes in [−2, 2].
pub fn random_steps(
    rng: &mut ChaCha8Rng,
    n_samples: usize,
    n_steps: usize,
    amplitude: f64,
) -> Vec<f64> {
    let mut signal = vec![0.0; n_samples];
    for _ in 0..n_steps {
        let start = rng.random_range(0..n_samples);
        let size = rng.random_range(-amplitude..amplitude);
        signal[start..].iter_mut().for_each(|v| *v += size);
    }
    signal
}

/// Random output disturbance: steps plus white noise of standard deviation `noise`.
pub fn random_disturbance(rng: &mut ChaCha8Rng, n_samples: usize, noise: f64) -> Vec<f64> {
    let mut d = random_steps(rng, n_samples, 2, 0.5);
    for v in &mut d {
        *v += noise * rng.random_range(-1.73..1.73);
    }
    d
}

/// max_k |a(k) − b(k)|.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// max_k |a(k)| over several signals, the scale for relative tolerances.
pub fn signal_scale(signals: &[&[f64]]) -> f64 {
    signals
        .iter()
        .flat_map(|s| s.iter())
        .map(|v| v.abs())
        .fold(0.0, f64::max)
}

/// The paper's controller model 3.04/(63.1 s + 1) at 15 s: y(k) = a y(k−1) + b u(k−1).
pub fn paper_model() -> DiscreteTf {
    nomsens_lti::ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(TS)
        .unwrap()
}

/// A DMC-like nominal loop in internal-model form, unreduced: the internal model is the
/// paper's model truncated to `n_coefficients` impulse coefficients (an FIR shift
/// register, as DMC's step-response model), the controller Q = (1 − α)(1 − a z⁻¹) /
/// (b (1 − α z⁻¹)) (the model inverse with a first-order filter, α = 0.8), and
/// S0 = 1 − G_fir·Q of order n_coefficients + 1. Returns (G_fir, S0) in state space.
pub fn dmc_like_loop(n_coefficients: usize) -> (nomsens_lti::DiscreteSs, nomsens_lti::DiscreteSs) {
    use nalgebra::DMatrix;
    let model = paper_model();
    let (a, b) = (-model.den()[1], model.num()[0]);
    let impulse = model.impulse(n_coefficients + 1);
    let domain = nomsens_lti::Discrete::new(TS).unwrap();
    let n = n_coefficients;
    // x(k+1) = [u(k), x_1(k), …, x_(n−1)(k)]: the last n inputs; y = Σ h_i u(k − i).
    let shift = DMatrix::from_fn(n, n, |i, j| if i == j + 1 { 1.0 } else { 0.0 });
    let input = DMatrix::from_fn(n, 1, |i, _| if i == 0 { 1.0 } else { 0.0 });
    let taps = DMatrix::from_fn(1, n, |_, j| impulse[j + 1]);
    let fir =
        nomsens_lti::StateSpace::new(shift, input, taps, DMatrix::zeros(1, 1), domain).unwrap();
    let alpha = 0.8;
    let q = DiscreteTf::new(
        vec![(1.0 - alpha) / b, -(1.0 - alpha) * a / b],
        vec![1.0, -alpha],
        TS,
    )
    .unwrap()
    .to_ss()
    .unwrap();
    let sensitivity = q.series(&fir).unwrap().one_minus().unwrap();
    (fir, sensitivity)
}

/// A loop for the diagnosis tests: the integral controller u(k) = u(k−1) + ki·(r(k) − y(k))
/// on the plant `gain`·b/(1 − a z⁻¹) (the paper's first-order model 3.04/(63.1 s + 1) at
/// 15 s when `gain` = 1), white measurement noise of σ `noise` from `seed`. Returns
/// (r, u, y, ŷ, y0, S0) with G0 the gain-1 plant, S0 = 1/(1 + G0·C) exact.
#[allow(dead_code)]
pub fn integral_loop(
    set_point: &[f64],
    ki: f64,
    gain: f64,
    noise: f64,
    seed: u64,
) -> (
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    nomsens_assess::NominalSensitivity,
) {
    use nomsens_assess::{NominalModel, NominalSensitivity, RecordedLoop};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let model_tf = paper_model();
    let model = NominalModel::from_tf(&model_tf).unwrap();
    let (a, b) = (-model_tf.den()[1], model_tf.num()[0]);
    let controller = DiscreteTf::new(vec![ki], vec![1.0, -1.0], model_tf.sample_time()).unwrap();
    let sensitivity = NominalSensitivity::from_loop_tf(&model, &controller).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let white = Normal::new(0.0, 1.0).unwrap();
    let n = set_point.len();
    let (mut x, mut u_prev) = (0.0, 0.0);
    let (mut y, mut u) = (vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        x = a * x + gain * b * u_prev;
        y[k] = x + noise * white.sample(&mut rng);
        u[k] = u_prev + ki * (set_point[k] - y[k]);
        u_prev = u[k];
    }
    let record = RecordedLoop::with_model(set_point, &u, &y, &model).unwrap();
    let model_output = record.model_output().to_vec();
    let nominal = record.nominal_output(&sensitivity).unwrap();
    (u, y, model_output, nominal, sensitivity)
}

/// The MIMO DMC of the Wood–Berry tests on `model`: P = 30, M = 5, unit CV weights, move
/// suppression 2 on each MV, linear weights, the output bias, its step model settled to
/// `settling_tolerance`.
pub fn wood_berry_dmc(
    model: &nomsens_lti::DiscreteTfm,
    settling_tolerance: f64,
) -> nomsens_mpc::MimoDmc {
    let config = nomsens_mpc::MimoDmcConfig {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: nomsens_mpc::ModelHorizon::Settled,
        settling_tolerance,
        cv_weights: vec![1.0, 1.0],
        move_suppressions: vec![2.0, 2.0],
        weight_convention: nomsens_mpc::WeightConvention::Linear,
        estimator: nomsens_mpc::MimoEstimator::Bias,
        preview: false,
        constraints: None,
    };
    nomsens_mpc::MimoDmc::new(config, model).unwrap()
}
