//! Building a DMC's nominal loop (`MimoDmc::nominal_loop`: the low-order realisation, its
//! loop reduced by `minreal`, and the check against the truncated law's impulse responses),
//! from a validated controller:
//! - `wood_berry_149`, `wood_berry_294`: the Wood–Berry column (minutes, sampled every
//!   minute), P = 30, M = 5, unit CV weights, move suppression 0.5, N from a settling
//!   tolerance of 1e-3 and 1e-6;
//! - `paper_m2`, `paper_m3`: the paper's SISO DMC (model 3.04/(63.1 s + 1) at 15 s, P = 32,
//!   M = 8, q = 550, settling tolerance 1e-6, N = 59) with the fast tuning's move
//!   suppression as the reproduction calibrates it (M2F, M3F) and the slow one (50000);
//! - `slow_settled`, `slow_5000`: the slow process 3.04/(2000 s + 1), N ≈ 1850 and 5000.
//!
//! ```text
//! nice -n 5 cargo bench -p nomsens-mpc --bench nominal_loop
//! ```

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nomsens_lti::{ContinuousTf, ContinuousTfm};
use nomsens_mpc::{
    DmcConfig, Estimator, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, WeightConvention,
};

fn wood_berry(settling_tolerance: f64) -> MimoDmc {
    let fopdt = |k: f64, tau: f64, dead: f64| {
        ContinuousTf::new(vec![k], vec![tau, 1.0])
            .unwrap()
            .with_dead_time(dead)
            .unwrap()
    };
    let model = ContinuousTfm::new(vec![
        vec![fopdt(12.8, 16.7, 1.0), fopdt(-18.9, 21.0, 3.0)],
        vec![fopdt(6.6, 10.9, 7.0), fopdt(-19.4, 14.4, 3.0)],
    ])
    .unwrap()
    .zoh(1.0)
    .unwrap();
    MimoDmc::new(
        MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance,
            cv_weights: vec![1.0, 1.0],
            move_suppressions: vec![0.5, 0.5],
            weight_convention: WeightConvention::Linear,
            estimator: MimoEstimator::Bias,
            preview: false,
            constraints: None,
        },
        &model,
    )
    .unwrap()
}

fn siso(time_constant: f64, model_horizon: ModelHorizon, move_suppression: f64) -> MimoDmc {
    let model = ContinuousTf::new(vec![3.04], vec![time_constant, 1.0])
        .unwrap()
        .zoh(15.0)
        .unwrap();
    let config = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    };
    MimoDmc::siso(config, &model).unwrap()
}

fn nominal_loop(c: &mut Criterion) {
    let mut group = c.benchmark_group("nominal_loop");
    group.sample_size(20);
    let cases = [
        ("wood_berry_149", wood_berry(1e-3)),
        ("wood_berry_294", wood_berry(1e-6)),
        (
            "paper_m2",
            siso(63.1, ModelHorizon::Settled, 15_778.794_187_655_858),
        ),
        ("paper_m3", siso(63.1, ModelHorizon::Settled, 50_000.0)),
        ("slow_settled", siso(2000.0, ModelHorizon::Settled, 100.0)),
        ("slow_5000", siso(2000.0, ModelHorizon::Fixed(5000), 100.0)),
    ];
    for (name, dmc) in &cases {
        group.bench_with_input(BenchmarkId::from_parameter(name), dmc, |bench, dmc| {
            bench.iter(|| {
                let nominal = dmc.nominal_loop().unwrap();
                black_box((
                    nominal.output_sensitivity().n_states(),
                    nominal.spectral_radius(),
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, nominal_loop);
criterion_main!(benches);
