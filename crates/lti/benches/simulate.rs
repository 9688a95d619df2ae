//! Simulation throughput of discrete systems of order 2, 8 and 60 over 1e6 samples.
//!
//! Anchors measured on this machine (scipy 1.17): `scipy.signal.lfilter` about 230, 165
//! and 25 million samples/s at these orders; `scipy.signal.dlsim` about 0.3 million.
//! The order-60 systems have their 60 poles evenly spread on a circle of radius 0.9, so
//! that the direct-form coefficients stay benign (den = 1 − 0.9⁶⁰ z⁻⁶⁰ plus a low-order
//! part) and the transfer-function route is well defined at that order.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nomsens_lti::{Complex, DiscreteTf, poly};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_SAMPLES: usize = 1_000_000;

/// A stable system of the given order with poles on a circle of radius 0.9 (a fixed
/// pattern) and a numerator of random coefficients from a stored seed.
fn system(order: usize) -> DiscreteTf {
    let mut rng = ChaCha8Rng::seed_from_u64(order as u64);
    let poles: Vec<Complex<f64>> = (0..order)
        .map(|k| {
            let angle = std::f64::consts::PI * (2.0 * k as f64 + 1.0) / order as f64;
            Complex::from_polar(0.9, angle)
        })
        .collect();
    let den = poly::from_roots(&poles);
    let num: Vec<f64> = (0..=order).map(|_| rng.random_range(-1.0..1.0)).collect();
    DiscreteTf::new(num, den, 1.0).unwrap()
}

fn input() -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..N_SAMPLES)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect()
}

fn bench_tf_filter(c: &mut Criterion) {
    let u = input();
    let mut y = vec![0.0; N_SAMPLES];
    let mut group = c.benchmark_group("tf_filter_into");
    group.throughput(Throughput::Elements(N_SAMPLES as u64));
    for order in [2usize, 8, 60] {
        let sys = system(order);
        let mut state = vec![0.0; sys.order()];
        group.bench_function(BenchmarkId::from_parameter(order), |b| {
            b.iter(|| {
                state.iter_mut().for_each(|s| *s = 0.0);
                sys.filter_into(&u, &mut y, &mut state).unwrap();
            })
        });
    }
    group.finish();
}

fn bench_ss_simulate(c: &mut Criterion) {
    let u = input();
    let mut y = vec![0.0; N_SAMPLES];
    let mut group = c.benchmark_group("ss_simulate_into");
    group.throughput(Throughput::Elements(N_SAMPLES as u64));
    for order in [2usize, 8, 60] {
        let sys = system(order).to_ss().unwrap();
        let mut state = vec![0.0; sys.n_states()];
        group.bench_function(BenchmarkId::from_parameter(order), |b| {
            b.iter(|| {
                state.iter_mut().for_each(|s| *s = 0.0);
                sys.simulate_into(&u, &mut y, &mut state).unwrap();
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_tf_filter, bench_ss_simulate);
criterion_main!(benches);
