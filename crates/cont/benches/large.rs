//! The chain of masses with the bearing on the last (issue 10's benchmark) at 10, 100 and
//! 1000 dofs with the converged preset (16 harmonics, 1024 samples): one converged point with
//! its leading multipliers, from the cold start (condensed Newton, then Arnoldi on the
//! integrated monodromy action), and the multipliers alone.

use cont::large::{leading_multipliers, LargeStability};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hb_core::models::Chain;
use hb_core::{newton, Condensed, Preset};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let disc = Preset::Converged.discretisation(1);
    let mut group = c.benchmark_group("chain");
    group.sample_size(10);
    for masses in [5, 50, 500] {
        let dofs = 2 * masses;
        let model = Chain { n: masses }.model();
        let settings = LargeStability::default();
        group.bench_function(BenchmarkId::new("point-with-multipliers", dofs), |b| {
            b.iter(|| {
                let mut cond = Condensed::new(&model, 1, disc).unwrap();
                let mut p = cond.cold_start().unwrap();
                newton::solve(&mut cond, &mut p, 600.0, &Default::default()).unwrap();
                black_box(leading_multipliers(&cond, &p, 600.0, &settings).unwrap())
            })
        });
        let mut cond = Condensed::new(&model, 1, disc).unwrap();
        let mut p = cond.cold_start().unwrap();
        newton::solve(&mut cond, &mut p, 600.0, &Default::default()).unwrap();
        group.bench_function(BenchmarkId::new("multipliers", dofs), |b| {
            b.iter(|| black_box(leading_multipliers(&cond, &p, 600.0, &settings).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
