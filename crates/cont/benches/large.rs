//! The chain of masses with the bearing on the last (issue 10's benchmark) at 10, 100 and
//! 1000 dofs with the converged preset (16 harmonics, 1024 samples): one converged point with
//! its leading multipliers, from the cold start (condensed Newton, then Arnoldi on the
//! integrated monodromy action), the multipliers alone, and a branch of 50 points in Omega from
//! 600 rad/s by the continuation engine on the condensed balance (with the leading multipliers
//! at every point up to 100 dofs; at 1000 dofs, 50 times the point's multipliers, about 80 s,
//! is measured once by `branch-50-with-multipliers/1000` under `--profile-time`).

use cont::engine::{Continuation, Settings, StepOutcome};
use cont::large::{leading_multipliers, LargeProblem, LargeStability};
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
        let scale = p.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let branch = |with_multipliers: bool| {
            let engine = Settings {
                ds: 1.0,
                ds_max: 2.0,
                u_scale: scale,
                ..Settings::default()
            };
            let problem = LargeProblem::new(cond.clone());
            let mut c = Continuation::new(problem, &p, 600.0, 1.0, engine).unwrap();
            let mut points = 0;
            while points < 50 {
                let StepOutcome::Point(pt) = c.step().unwrap() else {
                    panic!("the branch ended early")
                };
                if with_multipliers {
                    black_box(
                        leading_multipliers(&c.problem().cond, &pt.u, pt.lambda, &settings)
                            .unwrap(),
                    );
                }
                points += 1;
            }
            c.current().lambda
        };
        group.bench_function(BenchmarkId::new("branch-50", dofs), |b| {
            b.iter(|| black_box(branch(false)))
        });
        if dofs <= 100 || std::env::var_os("HBCONT_LONG_BENCH").is_some() {
            group.bench_function(BenchmarkId::new("branch-50-with-multipliers", dofs), |b| {
                b.iter(|| black_box(branch(true)))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
