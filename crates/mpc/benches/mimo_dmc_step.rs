//! One control step of the multivariable DMC (`MimoDmc::step`) on the Shell heavy-oil
//! fractionator (top 3 × 3 of the Shell Control Problem, Prett and García 1988: top and
//! side end points and bottoms reflux temperature against top draw, side draw and bottoms
//! reflux duty, gains, time constants and dead times in minutes), sampled every 4 min,
//! P = 30, M = 5, N = 120, unit weights. Each iteration runs the controller over the 300
//! measured outputs of `tests/data/shell_dmc_reference.json` (the loop of the Python
//! reference, so every step solves the QP the Python solvers solve), from a fresh state
//! made outside the timing:
//! - `unconstrained`: the closed form;
//! - `constrained`: |u| ≤ 0.5 and |Δu| ≤ 0.05 per MV (a bound binds on 146 of the 300
//!   steps), the unconstrained plan or the certified active set where they prove the
//!   optimum, else clarabel;
//! - `constrained_clarabel`: the same QP, clarabel at every step (`step_solving_qp`).
//!
//! `mimo_dmc_step_reference.py` beside this file times the same steps from Python: the
//! closed form in numpy, and OSQP and clarabel on the same QP. Run both:
//! ```text
//! nice -n 5 cargo bench -p nomsens-mpc --bench mimo_dmc_step -- --measurement-time 3
//! python3 crates/mpc/benches/mimo_dmc_step_reference.py
//! ```
//! Criterion reports time per iteration (300 steps) and steps/s; divide by 300 for µs/step.
//! On a shared machine whose speed drifts, `mimo_dmc_step_ratio.py` measures the
//! unconstrained ratio to numpy in one run: rounds alternating this bench and the numpy
//! loop, and the median of the rounds' ratios.

use std::hint::black_box;

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nomsens_lti::{ContinuousTf, ContinuousTfm};
use nomsens_mpc::{
    Bounds, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
};

const REFERENCE: &str = include_str!("../tests/data/shell_dmc_reference.json");

/// (gain, time constant, dead time) per element, the set-points and the measured outputs
/// of the constrained and unconstrained loops, sample-major.
struct Data {
    model: Vec<Vec<(f64, f64, f64)>>,
    setpoint: Vec<f64>,
    unconstrained: Vec<f64>,
    constrained: Vec<f64>,
}

fn data() -> Data {
    let v: serde_json::Value = serde_json::from_str(REFERENCE).unwrap();
    let flat = |x: &serde_json::Value| -> Vec<f64> {
        let rows: Vec<Vec<f64>> = serde_json::from_value(x.clone()).unwrap();
        rows.into_iter().flatten().collect()
    };
    Data {
        model: serde_json::from_value(v["model"].clone()).unwrap(),
        setpoint: flat(&v["setpoint"]),
        unconstrained: flat(&v["unconstrained"]["y"]),
        constrained: flat(&v["constrained"]["y"]),
    }
}

fn controller(data: &Data, constraints: Option<MimoConstraints>) -> MimoDmc {
    let rows = data
        .model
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
    let model = ContinuousTfm::new(rows).unwrap().zoh(4.0).unwrap();
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: ModelHorizon::Fixed(120),
            settling_tolerance: 1e-3,
            cv_weights: vec![1.0; 3],
            move_suppressions: vec![1.0; 3],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints,
        },
        &model,
    )
    .unwrap()
}

fn bench_step(c: &mut Criterion) {
    let data = data();
    let n_samples = data.setpoint.len() / 3;
    let bounds = MimoConstraints {
        input: vec![Bounds::symmetric(0.5); 3],
        rate: vec![Bounds::symmetric(0.05); 3],
        output: vec![Bounds::UNBOUNDED; 3],
        output_slack_weight: 1.0,
    };
    let unconstrained = controller(&data, None);
    let constrained = controller(&data, Some(bounds));
    let mut group = c.benchmark_group("mimo_dmc_step_shell");
    group.throughput(Throughput::Elements(n_samples as u64));
    let cases: [(&str, &MimoDmc, &[f64], bool); 3] = [
        ("unconstrained", &unconstrained, &data.unconstrained, false),
        ("constrained", &constrained, &data.constrained, false),
        (
            "constrained_clarabel",
            &constrained,
            &data.constrained,
            true,
        ),
    ];
    for (name, dmc, measured, always_solve) in cases {
        group.bench_with_input(BenchmarkId::from_parameter(name), &(), |b, ()| {
            b.iter_batched(
                || dmc.new_state().unwrap(),
                |mut state| {
                    for k in 0..n_samples {
                        let y = &measured[3 * k..3 * k + 3];
                        let r = &data.setpoint[3 * k..3 * k + 3];
                        let u = if always_solve {
                            dmc.step_solving_qp(&mut state, y, r)
                        } else {
                            dmc.step(&mut state, y, r)
                        };
                        black_box(u.unwrap());
                    }
                    state
                },
                BatchSize::SmallInput,
            );
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
