//! Benches of the least-squares estimators: FIR(200) from 1e5 and 1e6 samples, ARX(2,2)
//! from 1e6 samples, OE(3,3,0) from 1e4 samples.
//!
//! The data come from a counter-based generator (SplitMix64 of seed + index) rather than
//! ChaCha8, because `benches/numpy_lstsq.py` must rebuild exactly the same signals in
//! numpy to time `numpy.linalg.lstsq` and the normal equations on them; the seed is fixed.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nomsens_ident::{
    ArxOrders, FirOrders, IdData, LstsqSolver, OeOptions, OeOrders, arx, fir, fir_with_solver, oe,
};
use nomsens_lti::DiscreteTf;

/// SplitMix64 of `seed + (index + 1)·φ`, mapped to a uniform number in [−1, 1).
fn uniform(seed: u64, index: u64) -> f64 {
    let mut z = seed.wrapping_add((index + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    2.0 * ((z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0
}

fn signal(seed: u64, n: usize) -> Vec<f64> {
    (0..n as u64).map(|i| uniform(seed, i)).collect()
}

/// FIR(200) data: y = Σ b_i u(t−i) + 0.01·e, b_i = 0.97^i·cos(0.05 i), nk = 1.
fn fir_data(n: usize) -> (Vec<f64>, Vec<f64>) {
    let u = signal(1, n);
    let noise = signal(2, n);
    let b: Vec<f64> = (0..200)
        .map(|i| 0.97f64.powi(i) * (0.05 * i as f64).cos())
        .collect();
    let plant = DiscreteTf::new(b, vec![1.0], 1.0).unwrap().with_delay(1);
    let mut y = plant.filter(&u);
    for (yk, ek) in y.iter_mut().zip(&noise) {
        *yk += 0.01 * ek;
    }
    (u, y)
}

/// Rational-system data y = B/F·u(t−nk) + 0.01·e.
fn rational_data(n: usize, num: Vec<f64>, den: Vec<f64>, nk: usize) -> (Vec<f64>, Vec<f64>) {
    let u = signal(3, n);
    let noise = signal(4, n);
    let plant = DiscreteTf::new(num, den, 1.0).unwrap().with_delay(nk);
    let mut y = plant.filter(&u);
    for (yk, ek) in y.iter_mut().zip(&noise) {
        *yk += 0.01 * ek;
    }
    (u, y)
}

fn bench_fir(c: &mut Criterion) {
    let mut group = c.benchmark_group("fir200");
    group.sample_size(10);
    for n in [100_000usize, 1_000_000] {
        let (u, y) = fir_data(n);
        let data = IdData::new(&u, &y, 1.0).unwrap();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &data, |bench, data| {
            bench.iter(|| fir(black_box(data), FirOrders { length: 200, nk: 1 }).unwrap())
        });
    }
    group.finish();
}

/// The same FIR(200) problem forced through the streaming Householder QR (the fallback
/// path and the accuracy reference), for comparison with the default structured path.
fn bench_fir_qr(c: &mut Criterion) {
    let mut group = c.benchmark_group("fir200_householder_qr");
    group.sample_size(10);
    for n in [100_000usize, 1_000_000] {
        let (u, y) = fir_data(n);
        let data = IdData::new(&u, &y, 1.0).unwrap();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &data, |bench, data| {
            bench.iter(|| {
                fir_with_solver(
                    black_box(data),
                    FirOrders { length: 200, nk: 1 },
                    LstsqSolver::HouseholderQr,
                )
                .unwrap()
            })
        });
    }
    group.finish();
}

fn bench_arx(c: &mut Criterion) {
    let mut group = c.benchmark_group("arx22");
    group.sample_size(10);
    let n = 1_000_000usize;
    let (u, y) = rational_data(n, vec![0.5, 0.25], vec![1.0, -1.5, 0.7], 1);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    group.throughput(Throughput::Elements(n as u64));
    group.bench_with_input(BenchmarkId::from_parameter(n), &data, |bench, data| {
        bench.iter(|| {
            arx(
                black_box(data),
                ArxOrders {
                    na: 2,
                    nb: 2,
                    nk: 1,
                },
            )
            .unwrap()
        })
    });
    group.finish();
}

fn bench_oe(c: &mut Criterion) {
    let mut group = c.benchmark_group("oe330");
    let n = 10_000usize;
    let (u, y) = rational_data(n, vec![0.3, -0.1, 0.05], vec![1.0, -1.6, 0.89, -0.162], 0);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let options = OeOptions::default();
    group.throughput(Throughput::Elements(n as u64));
    group.bench_with_input(BenchmarkId::from_parameter(n), &data, |bench, data| {
        bench.iter(|| {
            oe(
                black_box(data),
                OeOrders {
                    nb: 3,
                    nf: 3,
                    nk: 0,
                },
                &options,
            )
            .unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_fir, bench_fir_qr, bench_arx, bench_oe);
criterion_main!(benches);
