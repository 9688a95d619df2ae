//! Control steps per second of the SISO DMC (the 1 × 1 `MimoDmc`): the unconstrained
//! closed form, the constrained QP, and a whole closed-loop simulation of the paper's size.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    Bounds, Constraints, DmcConfig, Estimator, ExternalSignals, MimoDmc, MimoDmcState,
    ModelHorizon, WeightConvention, simulate_closed_loop,
};

const N_STEPS: usize = 1000;

fn model(gain: f64, time_constant: f64) -> DiscreteTf {
    ContinuousTf::new(vec![gain], vec![time_constant, 1.0])
        .unwrap()
        .zoh(15.0)
        .unwrap()
}

fn config(model_horizon: usize, constraints: Option<Constraints>) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Fixed(model_horizon),
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: 100.0,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints,
    }
}

/// A square-wave set-point between 0 and 2, switching every 50 samples: large enough steps
/// that the bounds below are active on most transients.
fn square_wave(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| if (k / 50) % 2 == 0 { 2.0 } else { 0.0 })
        .collect()
}

/// Runs `n` control steps against the first-order plant 4/(80 s + 1) stepped inline
/// (y(k+1) = a y(k) + b u(k)), so that the time is the controller's.
fn run_steps(dmc: &MimoDmc, state: &mut MimoDmcState, setpoint: &[f64], always_solve: bool) -> f64 {
    let a = (-15.0f64 / 80.0).exp();
    let b = 4.0 * (1.0 - a);
    let mut y = 0.0;
    for r in setpoint.chunks(1) {
        let u = if always_solve {
            dmc.step_solving_qp(state, &[y], r).unwrap()[0]
        } else {
            dmc.step(state, &[y], r).unwrap()[0]
        };
        y = a * y + b * u;
    }
    y
}

fn unconstrained_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("unconstrained_step");
    group.throughput(Throughput::Elements(N_STEPS as u64));
    let setpoint = square_wave(N_STEPS);
    for model_horizon in [60, 100] {
        let dmc = MimoDmc::siso(config(model_horizon, None), &model(3.04, 63.1)).unwrap();
        let mut state = dmc.new_state().unwrap();
        group.bench_with_input(
            BenchmarkId::from_parameter(model_horizon),
            &setpoint,
            |bench, setpoint| {
                bench.iter(|| black_box(run_steps(&dmc, &mut state, setpoint, false)))
            },
        );
    }
    group.finish();
}

/// Input box and rate bound, both binding on every set-point transient of the square wave.
fn active_constraints() -> Constraints {
    Constraints {
        input: Bounds::new(-0.2, 0.6),
        rate: Bounds::symmetric(0.1),
        output: Bounds::UNBOUNDED,
        output_slack_weight: 1.0,
    }
}

/// `n_steps` steps of the constrained controller (box and rate bounds of
/// [`active_constraints`]) on `setpoint`, for N = 60 and 100; `always_solve` forces a
/// clarabel solve at every step.
fn bench_constrained(c: &mut Criterion, name: &str, setpoint: &[f64], always_solve: bool) {
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(setpoint.len() as u64));
    for model_horizon in [60, 100] {
        let config = config(model_horizon, Some(active_constraints()));
        let dmc = MimoDmc::siso(config, &model(3.04, 63.1)).unwrap();
        let mut state = dmc.new_state().unwrap();
        group.bench_with_input(
            BenchmarkId::from_parameter(model_horizon),
            setpoint,
            |bench, setpoint| {
                bench.iter(|| black_box(run_steps(&dmc, &mut state, setpoint, always_solve)))
            },
        );
    }
    group.finish();
}

/// The constrained controller as it runs: the unconstrained plan where it satisfies every
/// bound; elsewhere (about a quarter of the steps of this wave, box and rate bounds
/// binding) the last step's active set, shifted and corrected, when it is certified optimal,
/// and a clarabel solve when it is not (on this wave: none after the first transient).
fn constrained_step(c: &mut Criterion) {
    bench_constrained(c, "constrained_step", &square_wave(200), false);
}

/// Steps with bounds binding at every sample: a set-point switching between ±5 every 10
/// samples, far beyond what the input box allows, so that the input ramps at the rate bound
/// from one end of the box to the other and holds there (the unconstrained plan is never
/// feasible). Each step is a constrained step: certified active set, or clarabel.
fn constrained_step_bounds_active(c: &mut Criterion) {
    let setpoint: Vec<f64> = (0..200)
        .map(|k| if (k / 10) % 2 == 0 { 5.0 } else { -5.0 })
        .collect();
    bench_constrained(c, "constrained_step_bounds_active", &setpoint, false);
}

/// One clarabel solve per step (8 moves, box and rate bounds, updated in place), whether
/// or not a bound binds, and no active-set certificate: the cost of the interior-point
/// solve itself.
fn constrained_qp_solve(c: &mut Criterion) {
    bench_constrained(c, "constrained_qp_solve", &square_wave(200), true);
}

fn closed_loop_simulation(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate_closed_loop");
    group.throughput(Throughput::Elements(N_STEPS as u64));
    let setpoint = square_wave(N_STEPS);
    let plant = model(4.0, 80.0);
    for model_horizon in [59, 100] {
        group.bench_with_input(
            BenchmarkId::from_parameter(model_horizon),
            &setpoint,
            |bench, setpoint| {
                bench.iter(|| {
                    // Building the controller is part of the cost a calibration search pays.
                    let dmc =
                        MimoDmc::siso(config(model_horizon, None), &model(3.04, 63.1)).unwrap();
                    let signals = ExternalSignals::setpoint_only(setpoint);
                    black_box(simulate_closed_loop(&dmc, &plant, &signals).unwrap())
                })
            },
        );
    }
    group.finish();
}

criterion_group!(
    benches,
    unconstrained_step,
    constrained_step,
    constrained_step_bounds_active,
    constrained_qp_solve,
    closed_loop_simulation
);
criterion_main!(benches);
