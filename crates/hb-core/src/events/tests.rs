//! The event-driven AFT against the sampled AFT at its limit, closed forms and finite differences.

use super::*;

/// Several signals projected together give the same bits as each alone, and each alone
/// the plain weighted sums `2 sum w_i v_i cos(m tau_i)` to round-off; a Galerkin projection
/// after a residual's (the tables' upper rows built on demand) gives the same bits as on a
/// fresh plan.
#[test]
fn projections_in_groups_are_those_one_at_a_time() {
    let layout = Layout {
        ndof: 1,
        harmonics: 7,
    };
    let (h, mm) = (layout.harmonics, 2 * layout.harmonics + 1);
    let mut plan = EventPlan::new(layout);
    plan.place_at(&[0.4, 2.0, 5.1]);
    let m = plan.len();
    let mut seed = 7u64;
    let signals: Vec<Vec<f64>> = (0..5)
        .map(|_| (0..m).map(|_| crate::testing::lcg(&mut seed)).collect())
        .collect();
    let views: Vec<&[f64]> = signals.iter().map(Vec::as_slice).collect();
    let mut coeffs = vec![vec![0.0; 2 * h + 1]; 5];
    {
        let mut out: Vec<&mut [f64]> = coeffs.iter_mut().map(Vec::as_mut_slice).collect();
        plan.to_freq_many(&views, &mut out);
    }
    let mut ab = vec![vec![0.0; 2 * mm]; 5];
    {
        let mut out: Vec<&mut [f64]> = ab.iter_mut().map(Vec::as_mut_slice).collect();
        plan.galerkin_many(&views, &mut out);
    }
    let (tau, w) = (plan.nodes().to_vec(), plan.weights().to_vec());
    for (v, signal) in signals.iter().enumerate() {
        let mut fresh = EventPlan::new(layout);
        fresh.place_at(&[0.4, 2.0, 5.1]);
        let (mut a, mut b) = (vec![0.0; mm], vec![0.0; mm]);
        fresh.galerkin_coefficients(signal, &mut a, &mut b);
        let mut c = vec![0.0; 2 * h + 1];
        fresh.to_freq(signal, &mut c);
        let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&c),
            bits(&coeffs[v]),
            "signal {v}: Fourier coefficients"
        );
        assert_eq!(bits(&a), bits(&ab[v][..mm]), "signal {v}: a");
        assert_eq!(bits(&b), bits(&ab[v][mm..]), "signal {v}: b");
        for k in 0..mm {
            let sum = |f: fn(f64) -> f64| -> f64 {
                2.0 * (0..m)
                    .map(|i| w[i] * signal[i] * f(k as f64 * tau[i]))
                    .sum::<f64>()
            };
            let (ea, eb) = (sum(f64::cos), sum(f64::sin));
            assert!((a[k] - ea).abs() < 1e-14, "a_{k}: {} vs {ea}", a[k]);
            assert!((b[k] - eb).abs() < 1e-14, "b_{k}: {} vs {eb}", b[k]);
            if (1..=h).contains(&k) {
                assert_eq!(c[2 * k - 1].to_bits(), a[k].to_bits());
                assert_eq!(c[2 * k].to_bits(), b[k].to_bits());
            }
        }
    }
}

/// Several dofs' series at the nodes together give the bits of one dof at a time, and the
/// series and its derivative evaluated term by term at the nodes to round-off.
#[test]
fn series_of_several_dofs_are_those_one_at_a_time() {
    let layout = Layout {
        ndof: 3,
        harmonics: 7,
    };
    let bl = layout.block();
    let mut plan = EventPlan::new(layout);
    plan.place_at(&[0.4, 2.0, 5.1]);
    let m = plan.len();
    let mut seed = 11u64;
    let p: Vec<f64> = (0..layout.len())
        .map(|_| crate::testing::lcg(&mut seed))
        .collect();
    let (mut q, mut qd) = (vec![0.0; 3 * m], vec![0.0; 3 * m]);
    plan.series_to_nodes(&p, Some(&mut q), Some((1.7, &mut qd)));
    let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for d in 0..3 {
        let c = &p[d * bl..(d + 1) * bl];
        let (mut one, mut one_d) = (vec![0.0; m], vec![0.0; m]);
        plan.to_nodes(c, &mut one);
        plan.derivative_to_nodes(c, 1.7, &mut one_d);
        assert_eq!(bits(&one), bits(&q[d * m..(d + 1) * m]), "dof {d}");
        assert_eq!(
            bits(&one_d),
            bits(&qd[d * m..(d + 1) * m]),
            "dof {d}: d/dtau"
        );
        for (i, &t) in plan.nodes().iter().enumerate() {
            let (mut v, mut dv) = (c[0], 0.0);
            for k in 1..=7 {
                let (sn, cs) = (k as f64 * t).sin_cos();
                v += c[2 * k - 1] * cs + c[2 * k] * sn;
                dv += 1.7 * k as f64 * (c[2 * k] * cs - c[2 * k - 1] * sn);
            }
            assert!((v - one[i]).abs() < 1e-13 && (dv - one_d[i]).abs() < 1e-12);
        }
    }
}

/// The rule sizes cover every node count with at most 1/8 (or 3 nodes) more, are multiples
/// of 4 and never decrease; up to 2000 nodes there are 56 of them (against 500 multiples of 4).
#[test]
fn rule_sizes_are_a_coarse_ladder() {
    let mut sizes = std::collections::BTreeSet::new();
    let mut last = 0;
    for n in 1..=2000 {
        let r = rule_size(n);
        assert!(r >= n && r.is_multiple_of(4) && r >= last, "{n} -> {r}");
        assert!(r <= n + 3 || (r as f64) <= 1.125 * n as f64, "{n} -> {r}");
        sizes.insert(r);
        last = r;
    }
    assert_eq!(sizes.len(), 56);
}

/// The rule integrates polynomials up to degree `2n - 1` exactly, and its weights sum to 1.
#[test]
fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
    for n in [1usize, 2, 3, 5, 8, 17, 40, 101] {
        let (x, w) = gauss_legendre(n);
        assert!(x.windows(2).all(|p| p[0] < p[1]));
        for deg in 0..2 * n {
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
            let exact = 1.0 / (deg as f64 + 1.0);
            assert!(
                (q - exact).abs() < 4e-15,
                "n {n} degree {deg}: {q} vs {exact}"
            );
        }
    }
}

/// Every rule of the ladder from [`BASE_NODES`] up: nodes ascending in `[0, 1]`, mirrored
/// about 1/2, weights
/// positive and summing to 1 (the map's own integral: its branch points outside `[0, 1]`
/// resolved at every size).
#[test]
fn piece_rules_are_symmetric_and_integrate_the_map() {
    let mut n = BASE_NODES;
    while n <= 2048 {
        let (x, w) = piece_rule(n);
        assert!(x[0] >= 0.0 && x[n - 1] <= 1.0, "{n}");
        assert!(x.windows(2).all(|p| p[0] < p[1]), "{n}: ascending");
        assert!(w.iter().all(|w| *w > 0.0), "{n}: positive weights");
        for i in 0..n {
            assert!((x[i] + x[n - 1 - i] - 1.0).abs() <= 1e-16, "{n}: mirror");
        }
        let sum: f64 = w.iter().sum();
        // Round-off of n weights and of their sum.
        let tol = 1e-15 * (n as f64).sqrt();
        assert!((sum - 1.0).abs() < tol, "n {n}: weights sum to {sum}");
        n = rule_size(n + 1);
    }
}

/// The pieces' rule integrates `max(cos tau - c, 0)^(3/2) cos(m tau)`, the kink of Hertz
/// contact, to round-off: against the same integral by adaptive Simpson on the contact
/// arc's closed-form ends, resolved far below the rule's error.
#[test]
fn hertz_kinks_are_integrated_to_round_off() {
    // A long contact arc (2.5 rad, pieces of some 40 and 30 nodes) and a short one
    // (0.2 rad: the base rule alone, where the map is widest).
    for c0 in [0.3, 0.995] {
        hertz_kink(c0);
    }
}

fn hertz_kink(c0: f64) {
    let layout = Layout {
        ndof: 1,
        harmonics: 16,
    };
    let mut plan = EventPlan::new(layout);
    let t0 = c0.acos();
    plan.place_at(&[t0, std::f64::consts::TAU - t0]);
    let f = |t: f64| (t.cos() - c0).max(0.0).powf(1.5);
    let values: Vec<f64> = plan.nodes().iter().map(|&t| f(t)).collect();
    let (mut a, mut b) = (vec![0.0; 33], vec![0.0; 33]);
    plan.galerkin_coefficients(&values, &mut a, &mut b);
    // Reference: (1 / pi) int_{-t0}^{t0} f cos(m t) by composite Gauss on a graded mesh.
    for m in [0usize, 1, 5, 16, 32] {
        let g = |t: f64| f(t) * (m as f64 * t).cos();
        let (x, w) = gauss_legendre(30);
        let mut s = 0.0;
        // Graded mesh t = t0 (1 - v^4): the endpoint singularity is resolved.
        let cells = 400;
        for c in 0..cells {
            let (v0, v1) = (c as f64 / cells as f64, (c + 1) as f64 / cells as f64);
            for (&u, &wu) in x.iter().zip(&w) {
                let v = v0 + (v1 - v0) * u;
                let t = t0 * (1.0 - v.powi(4));
                let dt = t0 * 4.0 * v.powi(3) * (v1 - v0);
                s += 2.0 * wu * g(t) * dt;
            }
        }
        let reference = s / std::f64::consts::PI;
        // Relative to the force's peak (0.59 on the long arc, 3.5e-4 on the short one).
        let tol = 2e-14 * (1.0 - c0).powf(1.5);
        assert!(
            (a[m] - reference).abs() < tol,
            "m {m}: {} vs {reference} ({:.2e})",
            a[m],
            a[m] - reference
        );
        assert!(b[m].abs() < tol, "odd part {}", b[m]);
    }
}
