//! Controller replay throughput (samples per second): the paper's fast tuning replayed on
//! a recorded loop, unconstrained and with bounds that bind on most transients.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::DMatrix;
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    Bounds, Constraints, DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, Replay,
    WeightConvention, gaussian_noise, simulate_closed_loop,
};

fn config(constraints: Option<Constraints>) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Fixed(60),
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 100.0,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints,
    }
}

fn replay(c: &mut Criterion) {
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(15.0)
        .unwrap();
    let plant = ContinuousTf::new(vec![4.0], vec![80.0, 1.0])
        .unwrap()
        .zoh(15.0)
        .unwrap();
    let bounds = Constraints {
        input: Bounds::new(-0.2, 0.55),
        rate: Bounds::symmetric(0.08),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    };
    let mut group = c.benchmark_group("replay");
    for (name, constraints) in [("unconstrained", None), ("constrained", Some(bounds))] {
        let dmc = MimoDmc::siso(config(constraints), &model).unwrap();
        for n in [10_000usize, 100_000] {
            let setpoint: Vec<f64> = (0..n)
                .map(|k| if (k / 50) % 2 == 0 { 2.0 } else { 0.0 })
                .collect();
            let noise = gaussian_noise(n, 0.01, 1).unwrap();
            let signals = ExternalSignals {
                setpoint: &setpoint,
                output_disturbance: None,
                measurement_noise: Some(&noise),
            };
            let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
            let column = |v: &[f64]| DMatrix::from_column_slice(n, 1, v);
            let (r, y, u) = (
                column(&run.setpoint),
                column(&run.output),
                column(&run.input),
            );
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| black_box(dmc.replay(&r, &y, &u).unwrap()[(n - 1, 0)]))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, replay);
criterion_main!(benches);
