//! Residual plus Jacobian, and one Newton solve from a neighbouring solution, for both presets.

use criterion::{criterion_group, criterion_main, Criterion};
use hb_core::models::{Bearing, BearingParams};
use hb_core::{newton, HarmonicBalance, Preset};
use nalgebra::DMatrix;
use std::hint::black_box;

fn solved(preset: Preset, omega: f64) -> (HarmonicBalance<Bearing>, Vec<f64>) {
    let b = Bearing::new(BearingParams::default()).unwrap();
    let x0 = b.static_deflection();
    let mut hb = HarmonicBalance::new(b, 1, preset.discretisation(1)).unwrap();
    let mut p = vec![0.0; hb.layout().len()];
    p[0] = x0;
    newton::solve(&mut hb, &mut p, omega, &Default::default()).unwrap();
    (hb, p)
}

fn bench(c: &mut Criterion) {
    for preset in [Preset::Paper, Preset::Converged] {
        let (mut hb, p) = solved(preset, 500.0);
        let n = p.len();
        let (mut r, mut dw, mut j) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
        c.bench_function(&format!("residual+jacobian/{}", preset.name()), |b| {
            b.iter(|| hb.residual_and_jacobian(black_box(&p), 500.0, &mut r, &mut j, &mut dw))
        });
        c.bench_function(&format!("residual/{}", preset.name()), |b| {
            b.iter(|| hb.residual(black_box(&p), 500.0, &mut r))
        });
        // Newton at Omega = 501 from the solution at 500 (a continuation-sized step).
        c.bench_function(&format!("newton-from-neighbour/{}", preset.name()), |b| {
            b.iter(|| {
                let mut q = p.clone();
                newton::solve(&mut hb, &mut q, 501.0, &Default::default()).unwrap()
            })
        });
    }
}

/// The bearing through the general model (the path every command takes) against the
/// dedicated implementation: the generalisation's cost.
fn bench_general(c: &mut Criterion) {
    use hb_core::models::Model;
    let (_, p) = solved(Preset::Converged, 500.0);
    let n = p.len();
    let model = Model::from_bearing(&BearingParams::default());
    let mut hb = HarmonicBalance::new(model, 1, Preset::Converged.discretisation(1)).unwrap();
    let (mut r, mut dw, mut j) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
    c.bench_function("residual+jacobian/converged-general-model", |b| {
        b.iter(|| hb.residual_and_jacobian(black_box(&p), 500.0, &mut r, &mut j, &mut dw))
    });
    let events = Preset::Converged
        .discretisation(1)
        .with_aft(hb_core::Aft::Events);
    let mut hb =
        HarmonicBalance::new(Model::from_bearing(&BearingParams::default()), 1, events).unwrap();
    c.bench_function("residual+jacobian/converged-events", |b| {
        b.iter(|| hb.residual_and_jacobian(black_box(&p), 500.0, &mut r, &mut j, &mut dw))
    });
    c.bench_function("residual/converged-events", |b| {
        b.iter(|| hb.residual(black_box(&p), 500.0, &mut r))
    });
}

/// LU of the bordered corrector systems' sizes (period 1 and 2 of the converged bearing, and
/// the refined period-2 system): `hb_core::dense::Lu` against nalgebra's `LU` (the same bits).
fn bench_lu(c: &mut Criterion) {
    for n in [67usize, 131, 259] {
        let m = DMatrix::from_fn(n, n, |i, j| {
            ((i * 31 + j * 17) % 23) as f64 - 11.0 + if i == j { 40.0 } else { 0.0 }
        });
        c.bench_function(&format!("lu/{n}/nalgebra"), |b| {
            b.iter(|| black_box(m.clone()).lu())
        });
        c.bench_function(&format!("lu/{n}/blocked"), |b| {
            b.iter(|| hb_core::dense::Lu::new(black_box(m.clone())))
        });
    }
}

/// The weights of `hb_core::preset::event_work`: residual plus Jacobian with the event-driven
/// AFT against the sampled AFT at 1024 samples, at H = 4 to 32, on orbits whose contacts open
/// and close (the bearing at 500 rad/s, the two-mass chain's unilateral spring at 0.6). The
/// quadrature's node count is printed; a node's cost in samples is
/// `(events time / nodes) / (sampled time / 1024)`.
fn bench_aft_choice(c: &mut Criterion) {
    use hb_core::models::{file::model_from_str, Model};
    use hb_core::{Aft, Discretisation};
    let load = |name: &str| -> Model {
        let path = format!("{}/../../data/models/{name}", env!("CARGO_MANIFEST_DIR"));
        model_from_str(&std::fs::read_to_string(path).unwrap(), &|_| {
            Err("no files".into())
        })
        .unwrap()
    };
    for (name, omega) in [("bearing.json", 500.0), ("two-mass-unilateral.json", 0.6)] {
        let model = load(name);
        let reference = Discretisation::sampled(32, 256).with_aft(Aft::Events);
        let mut hb = HarmonicBalance::new(model.clone(), 1, reference).unwrap();
        let mut u = model.cold_start(hb.layout());
        newton::solve(&mut hb, &mut u, omega, &Default::default()).unwrap();
        let lay = hb.layout();
        for h in [4usize, 8, 16, 32] {
            for disc in [
                Discretisation::sampled(h, 1024),
                Discretisation::sampled(h, 8 * h).with_aft(Aft::Events),
            ] {
                let mut hb = HarmonicBalance::new(model.clone(), 1, disc).unwrap();
                let p = hb_core::layout::rebase(&u, lay, hb.layout(), 1);
                let n = p.len();
                let (mut r, mut dw, mut j) = (vec![0.0; n], vec![0.0; n], DMatrix::zeros(n, n));
                hb.residual_and_jacobian(&p, omega, &mut r, &mut j, &mut dw);
                let nodes = hb.event_quadrature().map_or(disc.samples, |(_, m)| m);
                eprintln!(
                    "aft-choice {name} H = {h} {}: {nodes} points",
                    disc.aft.name()
                );
                c.bench_function(
                    &format!("aft-choice/{name}/H{h}/{}", disc.aft.name()),
                    |b| {
                        b.iter(|| {
                            hb.residual_and_jacobian(black_box(&p), omega, &mut r, &mut j, &mut dw)
                        })
                    },
                );
            }
        }
    }
}

/// One evaluation of a 2-dof orbit's positions and velocities at 16 and 32 harmonics (what
/// the Floquet layer's `A(t)` costs per time besides the model's tangents).
fn bench_orbit(c: &mut Criterion) {
    for h in [16usize, 32] {
        let layout = hb_core::Layout {
            ndof: 2,
            harmonics: h,
        };
        let orbit = hb_core::Orbit {
            omega: 700.0,
            period: 1,
            layout,
            coeffs: (0..layout.len()).map(|i| 1e-6 / (1.0 + i as f64)).collect(),
            rho: 1.0,
        };
        let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
        c.bench_function(&format!("orbit-positions/H{h}"), |b| {
            b.iter(|| {
                orbit.eval_positions(black_box(1.234e-3), &mut q);
                black_box(q[0])
            })
        });
        c.bench_function(&format!("orbit-eval/H{h}"), |b| {
            b.iter(|| {
                orbit.eval(black_box(1.234e-3), &mut q, &mut qd);
                black_box(qd[0])
            })
        });
    }
}

criterion_group!(
    benches,
    bench,
    bench_general,
    bench_lu,
    bench_aft_choice,
    bench_orbit
);
criterion_main!(benches);
