//! The whole nominal-output computation (ŷ = G0·u, then y0 = y − S0·(y − ŷ), eq. 4) over
//! 10⁶ and 10⁷ samples, in samples per second, into caller-provided buffers.
//!
//! Systems: the paper's model 3.04/(63.1 s + 1) at 15 s under integral control (S0 of
//! order 2, three states with the model); a DMC-like internal-model loop with 60 FIR
//! coefficients, unreduced (S0 of order 61; with its FIR model, 121 states), also with
//! the first-order model; and the paper's DMC itself from `nomsens-mpc` (N = 60, P = 32,
//! M = 8: S0 of order 61 with a 61st-order denominator). The high-order cases run the
//! rational kernel, on the machine's threads (parallel segments) and on one thread. The
//! one-pass filter is measured against the three-pass pipeline through `nomsens-lti`.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nomsens_assess::{NominalModel, NominalOutputFilter, NominalSensitivity, RecordedLoop};
use nomsens_lti::{DiscreteSs, DiscreteTf};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIZES: [usize; 2] = [1_000_000, 10_000_000];

fn signals(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(85);
    let u = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    (u, y)
}

fn paper_second_order() -> (NominalModel, NominalSensitivity) {
    let model = NominalModel::from_tf(&common::paper_model()).unwrap();
    let controller = DiscreteTf::new(vec![0.08], vec![1.0, -1.0], common::TS).unwrap();
    let sensitivity = NominalSensitivity::from_loop_tf(&model, &controller).unwrap();
    (model, sensitivity)
}

fn dmc60() -> (NominalModel, NominalSensitivity) {
    let (fir, sensitivity) = common::dmc_like_loop(60);
    (
        NominalModel::from_ss(fir).unwrap(),
        NominalSensitivity::from_ss(sensitivity).unwrap(),
    )
}

fn dmc60_first_order_model() -> (NominalModel, NominalSensitivity) {
    let (_, sensitivity) = common::dmc_like_loop(60);
    (
        NominalModel::from_tf(&common::paper_model()).unwrap(),
        NominalSensitivity::from_ss(sensitivity).unwrap(),
    )
}

/// The paper's DMC itself (`nomsens-mpc`): P = 32, M = 8, model horizon N = 60 on the
/// paper's model, its exact S0 from its truncated realisation's loop (about 60 states, a
/// genuine high-order denominator), with the first-order G0.
fn dmc60_controller() -> (NominalModel, NominalSensitivity) {
    use nomsens_mpc::{DmcConfig, Estimator, MimoDmc, ModelHorizon, WeightConvention};
    let config = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Fixed(60),
        settling_tolerance: 1e-5,
        cv_weight: 550.0,
        move_suppression: 1.5779e4,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    };
    let dmc = MimoDmc::siso(config, &common::paper_model()).unwrap();
    let sensitivity = dmc
        .truncated_linear_controller()
        .unwrap()
        .nominal_loop(&common::paper_model().to_ss().unwrap())
        .unwrap()
        .output_sensitivity()
        .clone();
    assert!(sensitivity.n_states() >= 59);
    (
        NominalModel::from_tf(&common::paper_model()).unwrap(),
        NominalSensitivity::from_ss(sensitivity).unwrap(),
    )
}

fn one_pass(c: &mut Criterion, name: &str, systems: (NominalModel, NominalSensitivity)) {
    one_pass_on(c, name, systems, None);
}

/// The same on a one-thread pool: what one core does (the rational kernel's parallel
/// segments then run one after the other).
fn one_pass_one_thread(c: &mut Criterion, name: &str, systems: (NominalModel, NominalSensitivity)) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    one_pass_on(c, name, systems, Some(&pool));
}

fn one_pass_on(
    c: &mut Criterion,
    name: &str,
    systems: (NominalModel, NominalSensitivity),
    pool: Option<&rayon::ThreadPool>,
) {
    let (model, sensitivity) = systems;
    let filter = NominalOutputFilter::new(&sensitivity, &model).unwrap();
    let mut group = c.benchmark_group(name);
    for n in SIZES {
        let (u, y) = signals(n);
        let mut y0 = vec![0.0; n];
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let mut run = || filter.nominal_output_into(&u, &y, &mut y0).unwrap();
                match pool {
                    Some(pool) => pool.install(run),
                    None => run(),
                }
            })
        });
    }
    group.finish();
}

/// The product's path: a record with its ŷ (as the CLI builds it, ŷ simulated once for
/// the report), then `RecordedLoop::nominal_output`, which runs S0's stage of the same
/// one-pass kernels on (ŷ, y) and allocates y0.
fn record_path(c: &mut Criterion, name: &str, systems: (NominalModel, NominalSensitivity)) {
    let (model, sensitivity) = systems;
    let mut group = c.benchmark_group(name);
    for n in SIZES {
        let (u, y) = signals(n);
        let r = vec![0.0; n];
        let y_hat = model.simulate(&u).unwrap();
        let data = RecordedLoop::new(&r, &u, &y, &y_hat).unwrap();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| data.nominal_output(&sensitivity).unwrap())
        });
    }
    group.finish();
}

/// The textbook pipeline on `nomsens-lti`: simulate ŷ, form y − ŷ, filter by S0, subtract;
/// every buffer allocated once outside the loop.
fn three_pass(c: &mut Criterion, name: &str, systems: (NominalModel, NominalSensitivity)) {
    let (model, sensitivity) = systems;
    let (g0, s0): (&DiscreteSs, &DiscreteSs) = (
        model.state_space().unwrap(),
        sensitivity.state_space().unwrap(),
    );
    let mut group = c.benchmark_group(name);
    for n in SIZES {
        let (u, y) = signals(n);
        let (mut y_hat, mut filtered) = (vec![0.0; n], vec![0.0; n]);
        let (mut xg, mut xs) = (vec![0.0; g0.n_states()], vec![0.0; s0.n_states()]);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                xg.iter_mut().for_each(|v| *v = 0.0);
                xs.iter_mut().for_each(|v| *v = 0.0);
                g0.simulate_into(&u, &mut y_hat, &mut xg).unwrap();
                y_hat.iter_mut().zip(&y).for_each(|(h, y)| *h = y - *h);
                s0.simulate_into(&y_hat, &mut filtered, &mut xs).unwrap();
                filtered.iter_mut().zip(&y).for_each(|(f, y)| *f = y - *f);
            })
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    one_pass(c, "y0_one_pass_second_order", paper_second_order());
    one_pass(c, "y0_one_pass_dmc60", dmc60());
    one_pass(
        c,
        "y0_one_pass_dmc60_first_order_model",
        dmc60_first_order_model(),
    );
    one_pass(c, "y0_one_pass_dmc60_controller", dmc60_controller());
    one_pass_one_thread(c, "y0_one_pass_one_thread_dmc60", dmc60());
    one_pass_one_thread(
        c,
        "y0_one_pass_one_thread_dmc60_first_order_model",
        dmc60_first_order_model(),
    );
    one_pass_one_thread(
        c,
        "y0_one_pass_one_thread_dmc60_controller",
        dmc60_controller(),
    );
    record_path(c, "y0_record_second_order", paper_second_order());
    record_path(c, "y0_record_dmc60_controller", dmc60_controller());
    three_pass(c, "y0_lti_three_pass_second_order", paper_second_order());
    three_pass(c, "y0_lti_three_pass_dmc60", dmc60());
}

criterion_group!(nominal_output, benches);
criterion_main!(nominal_output);
