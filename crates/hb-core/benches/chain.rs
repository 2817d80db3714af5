//! The chain of masses with the bearing on the last (issue 10's benchmark) at 10, 100 and
//! 1000 dofs, 16 harmonics and 1024 samples (the converged preset): one Newton step of the
//! condensed balance (the linear part factorised at a new Omega, the residual, the Jacobian and
//! the condensed solve) and a converged point from the cold start. At 10 dofs, the same Newton
//! step on the full dense balance, the path small models take.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hb_core::models::Chain;
use hb_core::{newton, Condensed, HarmonicBalance, Preset};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let disc = Preset::Converged.discretisation(1);
    let mut group = c.benchmark_group("chain");
    group.sample_size(10);
    for masses in [5, 50, 500] {
        let dofs = 2 * masses;
        let model = Chain { n: masses }.model();
        let mut cond = Condensed::new(&model, 1, disc).unwrap();
        let mut p = cond.cold_start().unwrap();
        newton::solve(&mut cond, &mut p, 600.0, &Default::default()).unwrap();
        let n = p.len();
        let (mut r, mut dw, mut j) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
        let mut omega = 600.0;
        group.bench_function(BenchmarkId::new("newton-step", dofs), |b| {
            b.iter(|| {
                // A new Omega each time, as along a branch: D_LL is factorised again.
                omega = if omega == 600.0 { 600.5 } else { 600.0 };
                cond.try_residual_and_jacobian(black_box(&p), omega, &mut r, &mut j, &mut dw)
                    .unwrap();
                j.clone().lu().solve(&DVector::from_column_slice(&r))
            })
        });
        group.bench_function(BenchmarkId::new("solve-from-cold-start", dofs), |b| {
            b.iter(|| {
                let mut cond = Condensed::new(&model, 1, disc).unwrap();
                let mut q = cond.cold_start().unwrap();
                newton::solve(&mut cond, &mut q, 600.0, &Default::default()).unwrap();
                let u = cond.expand(&q, 600.0).unwrap();
                black_box(u)
            })
        });
        if dofs == 10 {
            let mut full = HarmonicBalance::new(model.clone(), 1, disc).unwrap();
            let u = cond.expand(&p, 600.0).unwrap();
            let n = u.len();
            let (mut r, mut dw, mut j) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
            group.bench_function(BenchmarkId::new("dense-newton-step", dofs), |b| {
                b.iter(|| {
                    full.residual_and_jacobian(black_box(&u), 600.0, &mut r, &mut j, &mut dw);
                    j.clone().lu().solve(&DVector::from_column_slice(&r))
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
