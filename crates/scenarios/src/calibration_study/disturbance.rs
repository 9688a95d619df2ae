//! The disturbance classes of the calibration study: what plants have besides white
//! noise. Every class adds white measurement noise; the disturbance itself enters at the
//! outputs, so the nominal twin (the same controller on the model) can face the very same
//! realisation.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::loops::StudyLoop;
use crate::error::Result;

/// The standard deviation of the measurement noise, in the set-points' units (their
/// levels lie in [−1, 1]).
pub const MEASUREMENT_NOISE: f64 = 0.02;

/// The standard deviation of a stationary disturbance at the outputs (open loop).
pub const DISTURBANCE_SIZE: f64 = 0.1;

/// A class of unmeasured disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DisturbanceClass {
    /// White noise of [`DISTURBANCE_SIZE`] / 2 per CV (fast process noise).
    White,
    /// A first-order autoregressive output disturbance per CV of [`DISTURBANCE_SIZE`],
    /// whose correlation time is this many closed-loop settling times.
    Ar1(u32),
    /// One unmeasured load (first-order autoregressive, correlation time three settling
    /// times) through the plant's disturbance path ([`StudyLoop::disturbance_path`]),
    /// scaled to [`DISTURBANCE_SIZE`] on its largest output: the CVs' disturbances are
    /// correlated, as a feed disturbance's are.
    ThroughGd,
    /// A random walk per CV whose increments move it by [`DISTURBANCE_SIZE`] (in standard
    /// deviation) over ten settling times.
    Drift,
    /// Occasional load steps per CV (on average eight a week, sizes of standard deviation
    /// 1.5·[`DISTURBANCE_SIZE`]) through a lag of the plant's slowest time constant.
    Steps,
    /// A measured disturbance (a DV: [`measured_disturbance`]) through the plant's
    /// disturbance path ([`StudyLoop::disturbance_path`]), which the DMC's model holds and
    /// its prediction uses (feedforward); beside it an unmeasured first-order
    /// autoregressive output disturbance per CV of [`DISTURBANCE_SIZE`] / 2 and a
    /// correlation time of three settling times. Only the DMC loops run it.
    Measured,
    /// The controller holding MV limits ([`crate::calibration_study::Controller::constrained`]:
    /// the DMC's QP, the LQ MPC's clipping), set where the loop's own MVs sit at a limit for
    /// about a fifth of the week, under an unmeasured first-order autoregressive output
    /// disturbance per CV of [`DISTURBANCE_SIZE`] and a correlation time of three settling
    /// times. The matched Ivar is the replay twin's (the controller run on G0). The DMC
    /// loops and the LQ MPC's run it.
    Constrained,
    /// Zone control: the DMC keeps its first ⌈p/2⌉ CVs within zones ([`ZONE_HALF_WIDTH`]
    /// either side of a centre that steps as the set-points do, about 30 times a week) and
    /// the others at their set-points, under an unmeasured first-order autoregressive
    /// output disturbance per CV of [`DISTURBANCE_SIZE`] and a correlation time of three
    /// settling times. A zone CV's true index is the variance of its zone violation over
    /// the nominal twin's (the same zone controller on the model's plant under the same
    /// disturbance); the assessment's is the replay twin's. Only the DMC loops run it.
    Zone,
    /// Integrating CVs: the loops with a level ([`StudyLoop::has_integrating`], which run
    /// only this class). A level's disturbance is an unmeasured inflow (first-order
    /// autoregressive, correlation time three settling times) through its disturbance
    /// path and integrated, from rest, scaled so that its change over one settling time
    /// has a standard deviation of [`DISTURBANCE_SIZE`]: a disturbance that ramps. The
    /// other CVs have a first-order autoregressive one of [`DISTURBANCE_SIZE`] and the
    /// same correlation time.
    Integrating,
}

/// Half the width of a zone of the class [`DisturbanceClass::Zone`]: about the
/// disturbance's own size, so that a zone CV spends part of the week outside its zone.
pub const ZONE_HALF_WIDTH: f64 = 0.5 * DISTURBANCE_SIZE;

impl DisturbanceClass {
    /// Every class, in table order.
    pub const ALL: [Self; 11] = [
        Self::White,
        Self::Ar1(1),
        Self::Ar1(3),
        Self::Ar1(10),
        Self::ThroughGd,
        Self::Drift,
        Self::Steps,
        Self::Measured,
        Self::Constrained,
        Self::Zone,
        Self::Integrating,
    ];

    /// The name in tables and in `calibration.json`.
    pub fn name(self) -> String {
        match self {
            Self::White => "white".to_string(),
            Self::Ar1(k) => format!("ar1_{k}x"),
            Self::ThroughGd => "gd".to_string(),
            Self::Drift => "drift".to_string(),
            Self::Steps => "steps".to_string(),
            Self::Measured => "dv".to_string(),
            Self::Constrained => "constrained".to_string(),
            Self::Zone => "zone".to_string(),
            Self::Integrating => "integrating".to_string(),
        }
    }

    /// Whether the class runs on `study_loop`: a measured disturbance needs a controller
    /// with feedforward (the DMC loops), MV limits one that holds them in its law (the DMC
    /// loops' QP, the LQ MPC's clipping).
    pub fn runs_on(self, study_loop: StudyLoop) -> bool {
        // The loops with a level run the integrating class, and only it.
        if study_loop.has_integrating() || self == Self::Integrating {
            return study_loop.has_integrating() && self == Self::Integrating;
        }
        match self {
            Self::Measured | Self::Zone => matches!(
                study_loop,
                StudyLoop::SisoDmc | StudyLoop::WoodBerryDmc | StudyLoop::ShellDmc
            ),
            Self::Constrained => study_loop != StudyLoop::SisoPi,
            _ => true,
        }
    }

    /// The class named `name` ([`DisturbanceClass::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// A first-order autoregressive sequence of stationary standard deviation `size` and
/// correlation time `tau` samples, started in its stationary distribution.
fn ar1(rng: &mut ChaCha8Rng, n: usize, tau: f64, size: f64) -> Vec<f64> {
    let a = (-1.0 / tau.max(1e-9)).exp();
    let innovation = Normal::new(0.0, size * (1.0 - a * a).sqrt()).expect("a finite size");
    let mut x = Normal::new(0.0, size).expect("a finite size").sample(rng);
    (0..n)
        .map(|_| {
            x = a * x + innovation.sample(rng);
            x
        })
        .collect()
}

/// `input` through gain·e^(−dead·s)/(τ·s + 1) sampled at `ts` (exact ZOH, the dead time
/// rounded to whole samples).
fn lag(input: &[f64], (gain, tau, dead): (f64, f64, f64), ts: f64) -> Vec<f64> {
    let a = (-ts / tau).exp();
    let delay = (dead / ts).round() as usize;
    let mut state = 0.0;
    let mut out = vec![0.0; input.len()];
    for (k, slot) in out.iter_mut().enumerate() {
        *slot = state;
        let u = if k >= delay { input[k - delay] } else { 0.0 };
        state = a * state + gain * (1.0 - a) * u;
    }
    out
}

/// The disturbance of `class` for `study_loop` over `n` samples (samples × CVs), the
/// measurement noise included, from `seed`; `settling` is the nominal loop's settling
/// time in samples.
pub fn disturbance(
    class: DisturbanceClass,
    study_loop: StudyLoop,
    n: usize,
    settling: usize,
    seed: u64,
) -> Result<DMatrix<f64>> {
    let (p, _) = study_loop.shape();
    let ts = study_loop.sample_time();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let settling = settling.max(1) as f64;
    let mut v = DMatrix::zeros(n, p);
    match class {
        DisturbanceClass::White => {
            let normal = Normal::new(0.0, DISTURBANCE_SIZE / 2.0).expect("a finite size");
            v.iter_mut().for_each(|x| *x = normal.sample(&mut rng));
        }
        DisturbanceClass::Constrained | DisturbanceClass::Zone => {
            for i in 0..p {
                let d = ar1(&mut rng, n, 3.0 * settling, DISTURBANCE_SIZE);
                v.column_mut(i).copy_from_slice(&d);
            }
        }
        DisturbanceClass::Integrating => {
            let integrating = study_loop.integrating_rows();
            let paths = study_loop.disturbance_path();
            let span = (settling as usize).max(1);
            for i in 0..p {
                let d = if integrating[i] {
                    let inflow = ar1(&mut rng, n, 3.0 * settling, 1.0);
                    let mut level = 0.0;
                    let integrated: Vec<f64> = lag(&inflow, paths[i], ts)
                        .iter()
                        .map(|x| {
                            let before = level;
                            level += x;
                            before
                        })
                        .collect();
                    // Its change over one settling time of the class's size.
                    let changes: Vec<f64> = (span..n)
                        .map(|k| integrated[k] - integrated[k - span])
                        .collect();
                    let mean = changes.iter().sum::<f64>() / changes.len().max(1) as f64;
                    let spread = (changes.iter().map(|c| (c - mean).powi(2)).sum::<f64>()
                        / changes.len().max(1) as f64)
                        .sqrt();
                    let scale = if spread > 0.0 {
                        DISTURBANCE_SIZE / spread
                    } else {
                        0.0
                    };
                    integrated.iter().map(|x| scale * x).collect()
                } else {
                    ar1(&mut rng, n, 3.0 * settling, DISTURBANCE_SIZE)
                };
                v.column_mut(i).copy_from_slice(&d);
            }
        }
        DisturbanceClass::Measured => {
            for i in 0..p {
                let d = ar1(&mut rng, n, 3.0 * settling, DISTURBANCE_SIZE / 2.0);
                v.column_mut(i).copy_from_slice(&d);
            }
        }
        DisturbanceClass::Ar1(multiple) => {
            for i in 0..p {
                let d = ar1(&mut rng, n, multiple as f64 * settling, DISTURBANCE_SIZE);
                v.column_mut(i).copy_from_slice(&d);
            }
        }
        DisturbanceClass::ThroughGd => {
            // A load of unit size; its outputs scaled so that the largest has the class's
            // size (the run-in of 5 settling times discarded, so the record starts with
            // the disturbance in its stationary state).
            let run_in = (5.0 * settling) as usize;
            let load = ar1(&mut rng, n + run_in, 3.0 * settling, 1.0);
            let outputs: Vec<Vec<f64>> = study_loop
                .disturbance_path()
                .iter()
                .map(|&path| lag(&load, path, ts)[run_in..].to_vec())
                .collect();
            let spread = |d: &[f64]| {
                let mean = d.iter().sum::<f64>() / d.len() as f64;
                (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
            };
            let largest = outputs.iter().map(|d| spread(d)).fold(0.0, f64::max);
            let scale = if largest > 0.0 {
                DISTURBANCE_SIZE / largest
            } else {
                0.0
            };
            for (i, d) in outputs.iter().enumerate() {
                for (k, x) in d.iter().enumerate() {
                    v[(k, i)] = scale * x;
                }
            }
        }
        DisturbanceClass::Drift => {
            let step = DISTURBANCE_SIZE / (10.0 * settling).sqrt();
            let normal = Normal::new(0.0, step).expect("a finite size");
            for i in 0..p {
                let mut level = 0.0;
                for k in 0..n {
                    level += normal.sample(&mut rng);
                    v[(k, i)] = level;
                }
            }
        }
        DisturbanceClass::Steps => {
            let rate = 8.0 / study_loop.week() as f64;
            let size = Normal::new(0.0, 1.5 * DISTURBANCE_SIZE).expect("a finite size");
            let slowest = study_loop
                .elements()
                .iter()
                .flatten()
                .map(|e| e.1)
                .fold(0.0, f64::max);
            for i in 0..p {
                let mut level = 0.0;
                let mut load = vec![0.0; n];
                for slot in load.iter_mut() {
                    if rng.random_bool(rate.min(1.0)) {
                        level += size.sample(&mut rng);
                    }
                    *slot = level;
                }
                let d = lag(&load, (1.0, slowest, 0.0), ts);
                v.column_mut(i).copy_from_slice(&d);
            }
        }
    }
    let noise = Normal::new(0.0, MEASUREMENT_NOISE).expect("a finite size");
    v.iter_mut().for_each(|x| *x += noise.sample(&mut rng));
    Ok(v)
}

/// The measured disturbance d of the class [`DisturbanceClass::Measured`] over `n`
/// samples, from `seed`: load steps (on average eight a week, sizes of unit standard
/// deviation) on a slow wander (first-order autoregressive, correlation time three
/// settling times, standard deviation 0.3), from zero at the first sample, scaled so that its largest open-loop effect
/// through the plant's disturbance path has a standard deviation of 3·[`DISTURBANCE_SIZE`]:
/// a feed that moves the CVs more than the unmeasured disturbance does, as the feeds that
/// plants measure do.
pub fn measured_disturbance(
    study_loop: StudyLoop,
    n: usize,
    settling: usize,
    seed: u64,
) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let settling = settling.max(1) as f64;
    let rate = 8.0 / study_loop.week() as f64;
    let size = Normal::new(0.0, 1.0).expect("a unit size");
    let wander = ar1(&mut rng, n, 3.0 * settling, 0.3);
    let mut level = 0.0;
    let mut d: Vec<f64> = wander
        .iter()
        .map(|w| {
            if rng.random_bool(rate.min(1.0)) {
                level += size.sample(&mut rng);
            }
            level + w
        })
        .collect();
    let ts = study_loop.sample_time();
    let spread = |x: &[f64]| {
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
    };
    let largest = study_loop
        .disturbance_path()
        .iter()
        .map(|&path| spread(&lag(&d, path, ts)))
        .fold(0.0, f64::max);
    // From rest, as the controller and the model start.
    let first = d.first().copied().unwrap_or(0.0);
    let scale = if largest > 0.0 {
        3.0 * DISTURBANCE_SIZE / largest
    } else {
        0.0
    };
    d.iter_mut().for_each(|x| *x = scale * (*x - first));
    d
}
