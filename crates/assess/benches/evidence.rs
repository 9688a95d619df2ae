//! The matched Ivar (`mismatch_evidence`: ΔG by refined instrumental variables and the
//! joint block bootstrap of the product's settings) over 10⁵ and 10⁶ samples, in samples
//! per second, on the loop the CLI assesses most: the paper's model 3.04/(63.1 s + 1) at
//! 15 s under integral control, a plant with 40 % more gain, white measurement noise and a
//! square-wave set-point; `EvidenceSettings::default()`.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nomsens_assess::{EvidenceSettings, RecordedLoop, mismatch_evidence};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("mismatch_evidence");
    group.sample_size(10);
    for n in [100_000usize, 1_000_000] {
        let r: Vec<f64> = (0..n)
            .map(|k| if (k / 100) % 2 == 0 { 0.0 } else { 1.0 })
            .collect();
        let (u, y, model_output, y0, s0) = common::integral_loop(&r, 0.08, 1.4, 0.05, 5);
        let record = RecordedLoop::new(&r, &u, &y, &model_output).unwrap();
        let settings = EvidenceSettings::default();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| mismatch_evidence(&record, &y0, &[n], &s0, &settings).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
