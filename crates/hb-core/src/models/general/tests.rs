//! The general model against the dedicated models, finite differences and its own sums.

use super::*;
use crate::models::{Bearing, BearingParams};

/// A model with every element law, modulation and friction: tangents against central
/// differences (positions and velocities), at states on both sides of every gap.
#[test]
fn element_tangents_match_central_differences() {
    let n = 3;
    let dir = |a: f64, b: f64, c: f64| vec![(0, a), (1, b), (2, c)];
    let laws = [
        Law::Linear { stiffness: 2.0 },
        Law::Unilateral {
            gap: 0.1,
            stiffness: 30.0,
        },
        Law::Hertz {
            gap: -0.05,
            stiffness: 40.0,
            exponent: 1.5,
        },
        Law::DeadZone {
            gap: 0.2,
            stiffness: 15.0,
        },
        Law::Cubic { stiffness: 5.0 },
        Law::TanhFriction {
            limit: 0.7,
            velocity_scale: 0.3,
        },
    ];
    let elements: Vec<Element> = laws
        .iter()
        .enumerate()
        .map(|(i, l)| Element::Directional {
            direction: dir(1.0, -0.5 * i as f64, 0.3),
            law: l.clone(),
            modulation: if i % 2 == 0 {
                vec![(1.0, 0.2, -0.1), (3.0, 0.05, 0.0)]
            } else {
                vec![]
            },
        })
        .chain([Element::ball_bearing(0, 2, 7, 0.01, 100.0, 1.7)])
        .collect();
    let model = Model::new(ModelParts {
        dofs: vec!["a".into(), "b".into(), "c".into()],
        mass: crate::models::Matrix::from(vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        damping: crate::models::Matrix::from(vec![0.0; 9]),
        constant: vec![0.0; 3],
        elements,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(model.period_order(), 1);
    assert!(model.velocity_dependent());
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for _ in 0..200 {
        let phi = 6.0 * rnd();
        let q: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let qd: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let (mut f, mut kq, mut kqd) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
        model.force_and_tangents(phi, &q, &qd, &mut f, &mut kq, &mut kqd);
        let mut f2 = vec![0.0; n];
        model.force(phi, &q, &qd, &mut f2);
        assert_eq!(f, f2);
        let h = 1e-7;
        for j in 0..n {
            for (vel, k) in [(false, &kq), (true, &kqd)] {
                let (mut ap, mut am) = (q.clone(), q.clone());
                let (mut vp, mut vm) = (qd.clone(), qd.clone());
                if vel {
                    vp[j] += h;
                    vm[j] -= h;
                } else {
                    ap[j] += h;
                    am[j] -= h;
                }
                let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
                model.force(phi, &ap, &vp, &mut fp);
                model.force(phi, &am, &vm, &mut fm);
                for i in 0..n {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    // A kink within h of the state (unilateral, dead zone) makes the
                    // central difference a mean of the two sides: allow the jump there.
                    let tol = 1e-5 * (1.0 + k[i * n + j].abs());
                    let near_kink = (fd - k[i * n + j]).abs() > tol;
                    if near_kink {
                        let mut sw = vec![0.0; model.switching_count()];
                        model.switching(phi, &q, &mut sw);
                        let close = sw.iter().any(|s| s.abs() < 4.0 * h);
                        assert!(
                            close,
                            "dF{i}/d{}{j}: {} vs fd {fd}",
                            if vel { "v" } else { "q" },
                            k[i * n + j]
                        );
                    }
                }
            }
        }
    }
}

/// The general form of the bearing gives the same force, tangents, switching functions and
/// excitation as the dedicated model, bit for bit.
#[test]
fn bearing_in_general_form_is_identical() {
    let p = BearingParams::default();
    let (b, g) = (Bearing::new(p).unwrap(), Model::from_bearing(&p));
    assert_eq!(b.phase_period(), g.phase_period());
    let mut seed = 3u64;
    for _ in 0..500 {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let r = |s: u64, k: u32| ((s >> k) & 0xffff) as f64 / 65536.0;
        let (phi, x, y) = (
            7.0 * r(seed, 0),
            2.6e-5 * r(seed, 16),
            2e-5 * (r(seed, 32) - 0.5),
        );
        let (mut f1, mut k1, mut d1) = ([0.0; 2], [0.0; 4], [0.0; 4]);
        let (mut f2, mut k2, mut d2) = ([0.0; 2], [0.0; 4], [0.0; 4]);
        b.force_and_tangents(phi, &[x, y], &[0.0; 2], &mut f1, &mut k1, &mut d1);
        g.force_and_tangents(phi, &[x, y], &[0.0; 2], &mut f2, &mut k2, &mut d2);
        assert_eq!((f1, k1), (f2, k2));
        let (mut s1, mut s2) = (vec![0.0; 9], vec![0.0; 9]);
        b.switching(phi, &[x, y], &mut s1);
        g.switching(phi, &[x, y], &mut s2);
        assert_eq!(s1, s2);
        let (mut e1, mut e2) = ([0.0; 2], [0.0; 2]);
        b.excitation(phi, &mut e1);
        g.excitation(phi, &mut e2);
        assert_eq!(e1, e2);
    }
    let q = g.static_guess();
    assert_eq!(q, vec![b.static_deflection(), 0.0]);
}
