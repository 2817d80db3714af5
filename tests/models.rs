//! The example model files of `data/models/`, each against something independent.

use cont::stability::{orbit_stability, StabilitySettings};
use hb_core::models::file::model_from_str;
use hb_core::models::{Bearing, BearingParams, Duffing, DuffingParams, Model};
use hb_core::{newton, Discretisation, FastPaths, HarmonicBalance, Preset, System};
use nalgebra::{Complex, DMatrix, DVector};

fn load(name: &str) -> Model {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/models")
        .join(name);
    let text = std::fs::read_to_string(&file).unwrap();
    // Matrix Market paths are relative to the model file.
    let dir = file.parent().unwrap().to_path_buf();
    let read = |p: &str| std::fs::read_to_string(dir.join(p)).map_err(|e| e.to_string());
    model_from_str(&text, &read).unwrap()
}

fn solve<S: System>(
    sys: S,
    disc: Discretisation,
    omega: f64,
    start: &[f64],
) -> (HarmonicBalance<S>, Vec<f64>) {
    let mut hb = HarmonicBalance::new(sys, 1, disc).unwrap();
    let lay = hb.layout();
    let mut u = vec![0.0; lay.len()];
    for (d, q) in start.iter().enumerate() {
        u[lay.mean(d)] = *q;
    }
    newton::solve(&mut hb, &mut u, omega, &Default::default()).unwrap();
    (hb, u)
}

/// The general-form bearing file, the six-field file and the dedicated model give the same
/// period-1 orbit (to round-off) at three speeds.
#[test]
fn bearing_file_in_general_form_equals_the_dedicated_model() {
    let general = load("bearing.json");
    let bearing = Bearing::new(BearingParams::default()).unwrap();
    let disc = Preset::Converged.discretisation(1);
    for omega in [500.0, 700.0, 950.0] {
        let x0 = bearing.static_deflection();
        let (_, a) = solve(general.clone(), disc, omega, &[x0, 0.0]);
        let (_, b) = solve(bearing.clone(), disc, omega, &[x0, 0.0]);
        let d = a
            .iter()
            .zip(&b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(d <= 1e-16, "Omega {omega}: max difference {d:e} m");
    }
}

/// The linear chain (Matrix Market stiffness, triplet damping, cos and sin forcing): the
/// harmonic balance is exact and equals `X = (K - W^2 M + i W C)^-1 (F_c - i F_s)`.
#[test]
fn linear_chain_matches_the_closed_form() {
    let m = load("linear-chain.json");
    let n = m.ndof();
    let (fc, fs) = ([0.0, 0.0, 0.2], [0.05, 0.0, 0.0]);
    for omega in [0.3, 0.9, 1.7] {
        let (hb, u) = solve(m.clone(), Discretisation::sampled(3, 16), omega, &[0.0; 3]);
        let lay = hb.layout();
        let a = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(
                m.stiffness().unwrap()[i * n + j] - omega * omega * m.mass()[i * n + j],
                omega * m.damping()[i * n + j],
            )
        });
        let f = DVector::from_fn(n, |i, _| Complex::new(fc[i], -fs[i]));
        let x = a.lu().solve(&f).unwrap();
        for d in 0..n {
            // q = Re(X e^{i W t}) = Re X cos - Im X sin.
            let (c, s) = (u[lay.cos(d, 1)], u[lay.sin(d, 1)]);
            assert!(
                (c - x[d].re).abs() < 1e-13 && (s + x[d].im).abs() < 1e-13,
                "dof {d} at {omega}: {c} {s} vs {}",
                x[d]
            );
            assert!(u[lay.mean(d)].abs() < 1e-15 && u[lay.cos(d, 2)].abs() < 1e-15);
        }
    }
}

/// The Duffing file is the dedicated Duffing model (whose folds match the closed-form
/// amplitude equation in `duffing.rs`): the same orbit at three frequencies.
#[test]
fn duffing_file_equals_the_dedicated_model() {
    let m = load("duffing.json");
    let d = Duffing::new(DuffingParams {
        mass: 1.0,
        damping: 0.05,
        stiffness: 1.0,
        cubic: 0.5,
        force: 0.1,
    })
    .unwrap();
    let disc = Discretisation::sampled(9, 64);
    for omega in [0.8, 1.0, 1.5] {
        let (_, a) = solve(m.clone(), disc, omega, &[0.0]);
        let (_, b) = solve(d.clone(), disc, omega, &[0.0]);
        let diff = a
            .iter()
            .zip(&b)
            .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(diff < 1e-12, "Omega {omega}: {diff:e}");
    }
}

/// `file` at `omega` in the time domain: the HB orbit is stable and the integration settles
/// on it (every dof to 1e-5 of the first dof's first-harmonic amplitude or of its own
/// value). Returns the model, the HB orbit, its stability and the settled Poincare sampling.
fn settles_on_the_hb_orbit(
    file: &str,
    omega: f64,
) -> (
    Model,
    hb_core::Orbit,
    cont::stability::StabilityReport,
    sim::Poincare,
) {
    let m = load(file);
    let n = m.ndof();
    let disc = Preset::Converged.discretisation(1);
    let (hb, u) = solve(m.clone(), disc, omega, &m.static_guess());
    let orbit = newton::orbit(&hb, &u, omega);
    let st = orbit_stability(&m, &orbit, &StabilitySettings::accurate()).unwrap();
    assert!(st.stable(), "{file}: the HB orbit at {omega} is stable");
    let mut s = sim::Simulator::new(&m, omega).unwrap();
    let mut y = m.static_guess();
    y.resize(2 * n, 0.0);
    let p = s.poincare(0.0, &y, 1024, 600, 200).unwrap();
    let pt = p.points.last().unwrap();
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    orbit.eval(0.0, &mut q, &mut qd);
    let amp = orbit.cos(0)[0].hypot(orbit.sin(0)[0]);
    for d in 0..n {
        assert!(
            (pt[d] - q[d]).abs() < 1e-5 * amp.max(q[d].abs()),
            "{file}: dof {d} {} vs HB {}",
            pt[d],
            q[d]
        );
    }
    (m, orbit, st, p)
}

/// `file` at `omega` against the time domain: the settled orbit, and its Lyapunov exponent
/// equals `ln|mu_1| / T` from the HB orbit's Floquet multipliers (within 3%).
fn agrees_with_the_time_domain(file: &str, omega: f64) {
    let (_, orbit, st, p) = settles_on_the_hb_orbit(file, omega);
    let floquet = st.multipliers.leading().norm().ln() / orbit.duration();
    let rel = (p.lyapunov - floquet).abs() / floquet.abs();
    assert!(
        rel < 0.03,
        "{file}: Lyapunov {} vs ln|mu_1|/T {floquet}",
        p.lyapunov
    );
}

/// Non-smooth examples against the time domain at stable points.
#[test]
fn non_smooth_examples_agree_with_the_time_domain() {
    for (file, omega) in [
        ("gear-pair.json", 0.9),
        ("gear-pair.json", 1.5),
        ("two-mass-unilateral.json", 0.55),
    ] {
        agrees_with_the_time_domain(file, omega);
    }
}

/// The general examples' Omega branches pass the model-agnostic branch checker (stability
/// against Hsu, Liouville from the model's matrices, special points on their test functions):
/// the Duffing file's two folds and the gear pair's softening folds from contact loss.
#[test]
fn example_branches_pass_the_checker() {
    use cont::branches::{diagram, BranchSettings, HbProblem, SpecialKind};
    for (file, folds) in [("duffing.json", 2), ("gear-pair.json", 2)] {
        let m = load(file);
        let (lo, hi) = m.omega_range.unwrap();
        let preset = Preset::Converged;
        let (hb, u) = solve(m.clone(), preset.discretisation(1), lo, &m.static_guess());
        let settings = BranchSettings::new(lo, hi).scales_for(&u, hb.layout());
        let d = diagram(
            HbProblem::in_omega(hb),
            &u,
            |p| preset.discretisation(p),
            1,
            &settings,
            &mut |_, _| {},
        )
        .unwrap();
        let b = &d.branches[0].branch;
        hbcont_tests::check_branch(file, &m, b, (lo, hi));
        let found: Vec<_> = b
            .specials
            .iter()
            .filter(|s| s.kind == SpecialKind::Fold)
            .collect();
        assert_eq!(
            found.len(),
            folds,
            "{file}: folds {:?}",
            found.iter().map(|s| s.omega).collect::<Vec<_>>()
        );
        for f in found {
            assert!(
                (f.multiplier - 1.0).norm() < 1e-2,
                "{file}: fold multiplier {}",
                f.multiplier
            );
        }
    }
}

/// The generated chains of two and five masses (`cargo xtask model chain --n N`: Matrix
/// Market matrices, the load on the first mass, the bearing on the last; 4 and 10 dofs)
/// against the time domain at a stable speed.
/// The leading multiplier is checked against the monodromy matrix of the settled orbit
/// integrated in the time domain (RK4, 1024 steps per period; its leading modulus to 1e-6):
/// a finite-time Lyapunov estimate is biased by the start's share of faster modes, which
/// five masses have many of (-173.8 against ln|mu_1|/T = -167.2 1/s over 200 periods).
#[test]
fn chains_of_two_and_five_masses_agree_with_the_time_domain() {
    for (file, dofs) in [("chain-2/chain-2.json", 4), ("chain-5/chain-5.json", 10)] {
        let omega = 600.0;
        let (m, _, st, p) = settles_on_the_hb_orbit(file, omega);
        assert_eq!(m.ndof(), dofs);
        let mut s = sim::Simulator::new(&m, omega).unwrap();
        let y = p.points.last().unwrap();
        let mono = s.monodromy(0.0, y, 1024, 1).unwrap();
        let leading = mono
            .complex_eigenvalues()
            .iter()
            .fold(0.0_f64, |a, v| a.max(v.norm()));
        let hb = st.multipliers.leading().norm();
        assert!(
            (leading - hb).abs() < 1e-6 * hb,
            "{file}: time-domain leading |mu| {leading} vs HB {hb}"
        );
    }
}

/// The large-model path (the balance condensed onto the bearing's dofs, the leading
/// multipliers by Arnoldi on the integrated monodromy action) on chains of 5 and 20 masses (10
/// and 40 dofs) at 600 rad/s against the time domain: the integration from the static guess
/// settles on the HB orbit (to 1e-5 of the bearing's first-harmonic amplitude, after 150 periods
/// of 1024 RK4 steps), and the HB
/// leading multiplier's modulus equals the leading eigenvalue modulus of the settled orbit's
/// monodromy matrix integrated by RK4 (1024 steps per period) to 1e-6.
#[test]
fn chains_on_the_large_model_path_agree_with_the_time_domain() {
    use hb_core::models::Chain;
    use hb_core::Condensed;
    let omega = 600.0;
    for masses in [5, 20] {
        let m = Chain { n: masses }.model();
        let n = m.ndof();
        let mut cond = Condensed::new(&m, 1, Preset::Converged.discretisation(1)).unwrap();
        let mut p = cond.cold_start().unwrap();
        newton::solve(&mut cond, &mut p, omega, &Default::default()).unwrap();
        let orbit = hb_core::Orbit {
            omega,
            period: 1,
            layout: cond.full_layout(),
            coeffs: cond.expand(&p, omega).unwrap(),
            rho: cond.local().rho(),
        };
        let lead = cont::large::leading_multipliers(&cond, &p, omega, &Default::default()).unwrap();
        assert!(lead.converged && lead.stability == floquet::Stability::Stable);
        let mut s = sim::Simulator::new(&m, omega).unwrap();
        let mut y = m.static_guess();
        y.resize(2 * n, 0.0);
        // 150 periods of plain RK4 (the slowest decay, |mu_1| = 0.82 per period, takes the
        // start's distance below 1e-12 of itself).
        let h = s.period() / 1024.0;
        s.rk4(0.0, &mut y, h, 150 * 1024).unwrap();
        let pt = &y;
        let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
        orbit.eval(0.0, &mut q, &mut qd);
        let bearing = n - 2;
        let amp = orbit.cos(bearing)[0].hypot(orbit.sin(bearing)[0]);
        for d in 0..n {
            assert!(
                (pt[d] - q[d]).abs() < 1e-5 * amp.max(q[d].abs()),
                "{masses} masses: dof {d} {} vs HB {}",
                pt[d],
                q[d]
            );
        }
        let mono = s.monodromy(0.0, pt, 1024, 1).unwrap();
        let leading = mono
            .complex_eigenvalues()
            .iter()
            .fold(0.0_f64, |a, v| a.max(v.norm()));
        let hb = lead.multipliers.leading().norm();
        assert!(
            (leading - hb).abs() < 1e-6 * hb,
            "{masses} masses: time-domain leading |mu| {leading} vs HB {hb}"
        );
    }
}

/// One residual-and-Jacobian assembly into `(R, R_u, R_Omega)`.
type Assembly<'a> = dyn FnMut(&mut [f64], &mut DMatrix<f64>, &mut [f64]) + 'a;

/// A model seen without its tangent pattern: every `n^2` entry projected (the dense path).
struct Dense(Model);

impl System for Dense {
    fn ndof(&self) -> usize {
        self.0.ndof()
    }
    fn mass(&self) -> &[f64] {
        self.0.mass()
    }
    fn damping(&self) -> &[f64] {
        self.0.damping()
    }
    fn stiffness(&self) -> Option<&[f64]> {
        self.0.stiffness()
    }
    fn gyroscopic(&self) -> Option<&[f64]> {
        self.0.gyroscopic()
    }
    fn has_omega_squared_excitation(&self) -> bool {
        self.0.has_omega_squared_excitation()
    }
    fn excitation_omega_squared(&self, phi: f64, f: &mut [f64]) {
        self.0.excitation_omega_squared(phi, f)
    }
    fn phase_period(&self) -> f64 {
        self.0.phase_period()
    }
    fn velocity_dependent(&self) -> bool {
        self.0.velocity_dependent()
    }
    fn switching_count(&self) -> usize {
        self.0.switching_count()
    }
    fn switching(&self, phi: f64, q: &[f64], out: &mut [f64]) {
        self.0.switching(phi, q, out)
    }
    fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.0.force(phi, q, qd, f)
    }
    fn excitation(&self, phi: f64, f: &mut [f64]) {
        self.0.excitation(phi, f)
    }
    fn force_and_tangents(
        &self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        self.0.force_and_tangents(phi, q, qd, f, kq, kqd)
    }
    fn fast_paths(&self) -> Option<&dyn FastPaths> {
        Some(self)
    }
}

/// The phase's sine and cosine as the event quadrature hands them.
impl FastPaths for Dense {
    fn switching_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], out: &mut [f64]) {
        self.0.switching_at(phi, sin_cos, q, out)
    }
    fn force_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.0.force_at(phi, sin_cos, q, qd, f)
    }
    fn force_and_tangents_at(
        &self,
        phi: f64,
        sin_cos: (f64, f64),
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        self.0
            .force_and_tangents_at(phi, sin_cos, q, qd, f, kq, kqd)
    }
}

/// The elements' tangent pattern (the bearing's dofs of chain-2; the unilateral spring's
/// one dof) gives the dense path's residual, Jacobian and `dR/dOmega` bit for bit at a
/// converged orbit, with the Galerkin projections of the other entries skipped.
#[test]
fn the_tangent_pattern_equals_the_dense_projection() {
    for (file, omega) in [
        ("chain-2/chain-2.json", 600.0),
        ("two-mass-unilateral.json", 0.55),
    ] {
        let m = load(file);
        let pattern = m.tangent_pattern().expect("a pattern").to_vec();
        assert!(pattern.len() < m.ndof() * m.ndof(), "{file}: {pattern:?}");
        let disc = Preset::Converged.discretisation(1);
        let (_, u) = solve(m.clone(), disc, omega, &m.static_guess());
        let len = u.len();
        let run = |hb: &mut Assembly| {
            let (mut r, mut j, mut w) = (vec![0.0; len], DMatrix::zeros(len, len), vec![0.0; len]);
            hb(&mut r, &mut j, &mut w);
            (r, j, w)
        };
        let mut sparse = HarmonicBalance::new(m.clone(), 1, disc).unwrap();
        let mut dense = HarmonicBalance::new(Dense(m.clone()), 1, disc).unwrap();
        let a = run(&mut |r, j, w| sparse.residual_and_jacobian(&u, omega, r, j, w));
        let b = run(&mut |r, j, w| dense.residual_and_jacobian(&u, omega, r, j, w));
        assert_eq!(a.0, b.0, "{file}: residual");
        assert_eq!(a.1, b.1, "{file}: Jacobian");
        assert_eq!(a.2, b.2, "{file}: dR/dOmega");
        assert!(a.1.iter().any(|v| *v != 0.0));
    }
}

/// The automatic discretisation of a model with a gap: where the sampled force's kinks keep the
/// sampling error above the target, the event-driven AFT is taken (it has none). At 0.6 the
/// two-mass chain's unilateral spring closes and opens once per period: the chosen
/// discretisation uses the event quadrature; its orbit equals the sampled AFT's at the same
/// harmonics and 2^16 samples (the sampled error there is far below the target); and the
/// sampled AFT, its samples doubled until its own estimate meets the target, needs more
/// samples than the event quadrature costs in samples ([`hb_core::preset::event_work`], whose
/// weights `cargo bench -p hb-core --bench hb -- aft-choice` measures). A smooth model and an
/// orbit whose gap never opens keep the sampled AFT.
#[test]
fn the_automatic_discretisation_takes_the_aft_that_costs_less() {
    use hb_core::preset::{event_work, AutoDiscretisation};
    use hb_core::Aft;
    let auto = AutoDiscretisation::default();
    let m = load("two-mass-unilateral.json");
    let omega = 0.6;
    let c = auto.choose(&m, omega, &m.static_guess()).unwrap();
    let disc = c.discretisation;
    assert_eq!(disc.aft, Aft::Events, "{disc:?}");
    let lay = hb_core::Layout {
        ndof: 2,
        harmonics: disc.harmonics,
    };
    let scale = c.solution.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut hb = HarmonicBalance::new(m.clone(), 1, disc).unwrap();
    let mut r = vec![0.0; lay.len()];
    hb.residual(&c.solution, omega, &mut r);
    let (events, nodes) = hb.event_quadrature().map(|(e, n)| (e.len(), n)).unwrap();
    assert_eq!(events, 2, "the gap closes and opens once");
    let fine = Discretisation::sampled(disc.harmonics, 1 << 16);
    let mut reference = HarmonicBalance::new(m.clone(), 1, fine).unwrap();
    let mut u = c.solution.clone();
    newton::solve(&mut reference, &mut u, omega, &Default::default()).unwrap();
    let diff = u
        .iter()
        .zip(&c.solution)
        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(diff < 1e-3 * auto.target * scale, "{diff:e} of {scale:e}");
    // The samples the sampled AFT needs at the target, by its own estimate.
    let mut samples = 8 * disc.harmonics;
    loop {
        let mut hb = HarmonicBalance::new(
            m.clone(),
            1,
            Discretisation::sampled(disc.harmonics, samples),
        )
        .unwrap();
        let mut v = c.solution.clone();
        newton::solve(&mut hb, &mut v, omega, &Default::default()).unwrap();
        let e = newton::error_estimate(&hb, &v, omega).unwrap();
        if e.absolute <= auto.target * scale || samples >= 1 << 16 {
            break;
        }
        samples *= 2;
    }
    let work = event_work(nodes, disc.harmonics);
    eprintln!(
        "H = {}: {nodes} nodes, {work:.0} samples' work, sampled needs {samples}",
        disc.harmonics
    );
    assert!(work < samples as f64, "{work} vs {samples}");
    // No switching functions, or a gap that stays shut along the orbit: sampled.
    let smooth = load("duffing.json");
    let c = auto.choose(&smooth, 1.0, &smooth.static_guess()).unwrap();
    assert_eq!(c.discretisation.aft, Aft::Sampled);
    let gear = load("gear-pair.json");
    let c = auto.choose(&gear, 0.9, &gear.static_guess()).unwrap();
    assert_eq!(c.discretisation.aft, Aft::Sampled);
}

/// A model replaced in an event-driven balance after an evaluation (continuation in a model
/// parameter, as `chart` and `branches --param` do): the quadrature's nodes outnumber the
/// excitation's samples, and the excitation is tabulated again on the samples alone; the
/// residual after the replacement by the same model is the same, bit for bit.
#[test]
fn an_event_driven_balance_takes_a_new_model_after_an_evaluation() {
    let m = load("gear-pair.json");
    let disc = Discretisation::sampled(4, 32).with_aft(hb_core::Aft::Events);
    let mut hb = HarmonicBalance::new(m.clone(), 1, disc).unwrap();
    let u = m.cold_start(hb.layout());
    let mut before = vec![0.0; u.len()];
    hb.residual(&u, 0.9, &mut before);
    assert!(hb.event_quadrature().unwrap().1 > disc.samples);
    hb.set_system(m);
    let mut after = vec![0.0; u.len()];
    hb.residual(&u, 0.9, &mut after);
    assert!(before
        .iter()
        .zip(&after)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
}
