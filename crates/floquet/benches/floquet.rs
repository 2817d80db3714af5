//! Monodromy of the damped Mathieu equation over one period by both methods.

use criterion::{criterion_group, criterion_main, Criterion};
use floquet::{hsu, magnus, Hsu, Magnus};
use nalgebra::Matrix4;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    // Two uncoupled damped Mathieu oscillators as a 4x4 system (the bearing's state size).
    let a = |t: f64| {
        let k = 2.0 - 1.6 * (2.0 * t).cos();
        Matrix4::new(
            0.0,
            1.0,
            0.0,
            0.0,
            -k,
            -0.1,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            -1.3 * k,
            -0.1,
        )
    };
    c.bench_function("mathieu4/hsu-nj5-2222", |b| {
        b.iter(|| {
            hsu(
                a,
                black_box(std::f64::consts::PI),
                &Hsu {
                    terms: 5,
                    steps: 2222,
                },
            )
            .unwrap()
        })
    });
    c.bench_function("mathieu4/magnus6-1e-9", |b| {
        b.iter(|| {
            magnus(
                a,
                black_box(std::f64::consts::PI),
                &[],
                &Magnus {
                    tolerance: 1e-9,
                    ..Default::default()
                },
            )
            .unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
