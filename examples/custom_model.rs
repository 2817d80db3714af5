//! A model defined in code through the `System` trait, its frequency response followed by
//! continuation with stability and special points. Run with
//! `cargo run --release -p hbcont-examples --example custom_model`.
//!
//! The model: an oscillator that hits a soft stop, `x'' + 0.04 x' + x + 50 max(x - 0.5, 0) =
//! 0.2 cos(Omega t)`.

use cont::branches::{follow, BranchSettings, HbProblem};
use hb_core::{newton, Discretisation, HarmonicBalance, System};

#[derive(Debug, Clone)]
struct SoftStop;

impl System for SoftStop {
    fn ndof(&self) -> usize {
        1
    }
    fn mass(&self) -> &[f64] {
        &[1.0]
    }
    fn damping(&self) -> &[f64] {
        &[0.04]
    }
    fn stiffness(&self) -> Option<&[f64]> {
        Some(&[1.0])
    }
    fn phase_period(&self) -> f64 {
        std::f64::consts::TAU
    }
    fn force(&self, _phi: f64, q: &[f64], _qd: &[f64], f: &mut [f64]) {
        f[0] = 50.0 * (q[0] - 0.5).max(0.0);
    }
    fn excitation(&self, phi: f64, f: &mut [f64]) {
        f[0] = 0.2 * phi.cos();
    }
    fn force_and_tangents(
        &self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        _kqd: &mut [f64],
    ) {
        self.force(phi, q, qd, f);
        kq[0] = if q[0] > 0.5 { 50.0 } else { 0.0 };
    }
    // The stop is a kink: its switching function tells the Floquet integrator where.
    fn switching_count(&self) -> usize {
        1
    }
    fn switching(&self, _phi: f64, q: &[f64], out: &mut [f64]) {
        out[0] = q[0] - 0.5;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (lo, hi) = (0.6, 1.5);
    let mut hb = HarmonicBalance::new(SoftStop, 1, Discretisation::sampled(12, 512))?;
    let mut u = vec![0.0; hb.layout().len()];
    newton::solve(&mut hb, &mut u, lo, &Default::default())?;
    let settings = BranchSettings::new(lo, hi).scales_for(&u, hb.layout());
    let branch = follow(HbProblem::in_omega(hb), &u, lo, 1.0, &settings, &mut |_| {})?;
    println!("{} points, ended: {:?}", branch.points.len(), branch.end);
    for s in &branch.specials {
        println!(
            "{:>4} at Omega = {:.6}, multiplier {:.6}",
            s.kind.label(),
            s.omega,
            s.multiplier
        );
    }
    let peak = branch
        .points
        .iter()
        .map(|p| p.orbit.peak(0))
        .fold(f64::MIN, f64::max);
    println!("largest peak {peak:.4} (the stop is at 0.5)");
    Ok(())
}
