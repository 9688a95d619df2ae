//! Loops simulated here for the pipeline's tests: the Wood–Berry column (1-min samples)
//! under its multivariable DMC, and the paper's 1 × 1 loop under its DMC, both by
//! `nomsens-mpc`'s closed-loop simulations (independent of the pipeline), in deviation
//! variables, with optional seeded measurement noise.
#![allow(dead_code)]

use nalgebra::DMatrix;
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use nomsens_mpc::{
    MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
    simulate_mimo_closed_loop,
};
use nomsens_pipeline::{
    ControllerSpec, DmcEstimator, DmcSpec, Domain, LoopSpec, ModelSpec, Names, NominalSpec,
    Provenance, Record, Report, Settings, SettingsSpec, System, TimeRange, TimeStamp, TimeUnit,
    TransferElement,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// (gain, time constant, dead time) per element, rows = CVs; minutes.
pub const WOOD_BERRY: [[(f64, f64, f64); 2]; 2] = [
    [(12.8, 16.7, 1.0), (-18.9, 21.0, 3.0)],
    [(6.6, 10.9, 7.0), (-19.4, 14.4, 3.0)],
];

/// The DMC's tuning: P = 30, M = 5, weights 1 and 1, move suppression `lambda` per MV.
pub fn tuning(lambda: [f64; 2]) -> DmcSpec {
    DmcSpec {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-3,
        cv_weights: vec![1.0, 1.0],
        move_suppressions: lambda.to_vec(),
        weight_convention: WeightConvention::Linear,
        estimator: DmcEstimator::Bias,
        preview: false,
        du_max: None,
    }
}

/// The model as the pipeline takes it (continuous, minutes).
pub fn model_spec(table: [[(f64, f64, f64); 2]; 2]) -> ModelSpec {
    ModelSpec::Transfer {
        elements: table
            .iter()
            .map(|row| {
                row.iter()
                    .map(|&(k, tau, dead)| TransferElement {
                        num: vec![k],
                        den: vec![tau, 1.0],
                        dead_time: dead,
                    })
                    .collect()
            })
            .collect(),
        domain: Domain::Continuous,
    }
}

/// The Wood–Berry loop's spec with `offsets` (None: not given).
pub fn wood_berry(lambda: [f64; 2], offsets: Option<([f64; 2], [f64; 2])>) -> LoopSpec {
    LoopSpec {
        model: model_spec(WOOD_BERRY),
        n_disturbances: 0,
        u_offset: offsets.map(|o| o.0.to_vec()),
        y_offset: offsets.map(|o| o.1.to_vec()),
        d_offset: None,
        limits: None,
        nominal: NominalSpec::Controller(ControllerSpec::Dmc(tuning(lambda))),
    }
}

/// The ZOH at 1 min of a table.
pub fn discrete(table: [[(f64, f64, f64); 2]; 2]) -> DiscreteTfm {
    let rows = table
        .iter()
        .map(|row| {
            row.iter()
                .map(|&(k, tau, dead)| {
                    ContinuousTf::new(vec![k], vec![tau, 1.0])
                        .unwrap()
                        .with_dead_time(dead)
                        .unwrap()
                })
                .collect()
        })
        .collect();
    ContinuousTfm::new(rows).unwrap().zoh(1.0).unwrap()
}

/// Set-points in deviation variables: at rest for `rest` samples, then steps of both
/// CVs at different periods.
pub fn set_points(n: usize, rest: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, 2, |k, i| {
        if k < rest {
            0.0
        } else if i == 0 {
            [1.0, 0.0, -0.5, 0.5][((k - rest) / 120) % 4]
        } else {
            [0.0, 0.5, 0.5, -0.5, 0.0][((k - rest) / 170) % 5]
        }
    })
}

/// A simulated record: r, u, y per channel (deviation variables), the DMC of `lambda` on
/// `plant`, with white measurement noise of σ `noise` from `seed`.
pub struct Simulated {
    pub r: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
    pub y: Vec<Vec<f64>>,
}

pub fn simulate(
    plant: [[(f64, f64, f64); 2]; 2],
    lambda: [f64; 2],
    setpoint: &DMatrix<f64>,
    noise: f64,
    seed: u64,
) -> Simulated {
    let model = discrete(WOOD_BERRY);
    let config = MimoDmcConfig {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-3,
        cv_weights: vec![1.0, 1.0],
        move_suppressions: lambda.to_vec(),
        weight_convention: WeightConvention::Linear,
        estimator: MimoEstimator::Bias,
        preview: false,
        constraints: None,
    };
    let dmc = MimoDmc::new(config, &model).unwrap();
    let n = setpoint.nrows();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let white = Normal::new(0.0, 1.0).unwrap();
    let v = DMatrix::from_fn(n, 2, |_, _| noise * white.sample(&mut rng));
    let run =
        simulate_mimo_closed_loop(&dmc, &discrete(plant).to_ss().unwrap(), setpoint, Some(&v))
            .unwrap();
    let columns = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.ncols())
            .map(|j| m.column(j).iter().copied().collect())
            .collect()
    };
    Simulated {
        r: columns(&run.setpoint),
        u: columns(&run.input),
        y: columns(&run.output),
    }
}

impl Simulated {
    /// The record shifted to engineering units: u + `u0`, y + `y0`, r + `y0`.
    pub fn shifted(mut self, u0: [f64; 2], y0: [f64; 2]) -> Self {
        for j in 0..2 {
            self.u[j].iter_mut().for_each(|v| *v += u0[j]);
        }
        for i in 0..2 {
            self.y[i].iter_mut().for_each(|v| *v += y0[i]);
            self.r[i].iter_mut().for_each(|v| *v += y0[i]);
        }
        self
    }

    /// The samples `range` of each channel.
    pub fn cut(&self, range: std::ops::Range<usize>) -> Self {
        let part = |c: &[Vec<f64>]| c.iter().map(|v| v[range.clone()].to_vec()).collect();
        Self {
            r: part(&self.r),
            u: part(&self.u),
            y: part(&self.y),
        }
    }

    /// This record followed by `other`, as two segments.
    pub fn then(&self, other: &Self) -> Self {
        let join = |a: &[Vec<f64>], b: &[Vec<f64>]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| x.iter().chain(y).copied().collect())
                .collect()
        };
        Self {
            r: join(&self.r, &other.r),
            u: join(&self.u, &other.u),
            y: join(&self.y, &other.y),
        }
    }

    /// The record with the segments `lengths`.
    pub fn record(&self, lengths: Vec<usize>) -> Record {
        let n = self.r[0].len();
        Record::new(
            Names {
                cvs: vec!["XD".into(), "XB".into()],
                mvs: vec!["R".into(), "S".into()],
                set_points: vec!["XD.SP".into(), "XB.SP".into()],
            },
            (0..n).map(|k| k as f64).collect(),
            self.r.clone(),
            self.u.clone(),
            self.y.clone(),
            lengths,
        )
        .unwrap()
    }
}

/// Where a test record comes from.
pub fn provenance(n: usize) -> Provenance {
    Provenance {
        config: "<test>".into(),
        data: "<simulated>".into(),
        time_unit: TimeUnit::Minutes,
        time_range: TimeRange {
            first: TimeStamp::Number(0.0),
            last: TimeStamp::Number(n.saturating_sub(1) as f64),
            from_column: false,
        },
        warnings: Vec::new(),
    }
}

/// The settings of the tests: 30 lags, 200 replicates (the default), the default seed.
pub fn settings() -> Settings {
    Settings::new(SettingsSpec::default()).unwrap()
}

/// Assesses `record` with the loop of `spec`.
pub fn assess(spec: &LoopSpec, record: Record) -> Report {
    let system = System::new(spec, 1.0).unwrap();
    let n = record.n_samples();
    nomsens_pipeline::assess(record, &system, &settings(), provenance(n)).unwrap()
}

/// Whether any warning contains every fragment.
pub fn warned(report: &Report, fragments: &[&str]) -> bool {
    report
        .warnings
        .iter()
        .any(|w| fragments.iter().all(|f| w.contains(f)))
}
