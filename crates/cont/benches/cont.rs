//! Stability of one converged orbit (accurate method; Hsu with the published setting), and the
//! whole period-1 branch over 480..1000 rad/s with stability and located special points.

use cont::branches::{follow, BranchSettings};
use cont::stability::{orbit_stability, Method, StabilitySettings};
use criterion::{criterion_group, criterion_main, Criterion};
use hb_core::models::{Bearing, BearingParams};
use hb_core::{newton, HarmonicBalance, Preset};

fn bench(c: &mut Criterion) {
    let b = Bearing::new(BearingParams::default()).unwrap();
    let x0 = b.static_deflection();
    let mut hb = HarmonicBalance::new(b.clone(), 1, Preset::Converged.discretisation(1)).unwrap();
    let mut p = vec![0.0; hb.layout().len()];
    p[0] = x0;
    newton::solve(&mut hb, &mut p, 500.0, &Default::default()).unwrap();
    let orbit = newton::orbit(&hb, &p, 500.0);
    let acc = StabilitySettings {
        cross_check: false,
        ..StabilitySettings::accurate()
    };
    c.bench_function("stability/converged-orbit/magnus6", |bch| {
        bch.iter(|| orbit_stability(&b, &orbit, &acc).unwrap())
    });
    let hsu = StabilitySettings {
        method: Method::Hsu,
        cross_check: false,
        ..StabilitySettings::paper()
    };
    c.bench_function("stability/converged-orbit/hsu-published", |bch| {
        bch.iter(|| orbit_stability(&b, &orbit, &hsu).unwrap())
    });

    let mut u0 = vec![0.0; hb.layout().len()];
    u0[0] = x0;
    newton::solve(&mut hb, &mut u0, 480.0, &Default::default()).unwrap();
    let settings = BranchSettings::new(480.0, 1000.0);
    let mut g = c.benchmark_group("branch");
    g.sample_size(10);
    g.bench_function("p1-480-1000-converged", |bch| {
        bch.iter(|| {
            follow(
                cont::branches::HbProblem::in_omega(hb.clone()),
                &u0,
                480.0,
                1.0,
                &settings,
                &mut |_| {},
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
