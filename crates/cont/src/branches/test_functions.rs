//! The test functions whose sign changes mark special points, and the critical multiplier of
//! each kind.

use floquet::Multipliers;
use nalgebra::Complex;

use super::{BranchPoint, SpecialKind};

/// Test functions of one point: fold, branch point (sign), PD, NS.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tests {
    pub(super) fold: f64,
    pub(super) bp: f64,
    pub(super) pd: f64,
    pub(super) ns: f64,
}

/// The period-doubling test function `det(M + I) = prod (mu + 1)` of the multipliers
/// `values`: real, and it changes sign when a real multiplier crosses -1. Branches, the PD
/// curves of `codim2` and the chart's fold-flip test all use it.
pub fn det_m_plus_i(values: &[Complex<f64>]) -> f64 {
    shifted_product(values, 1.0)
}

/// `det(M - I) = Re prod (mu - 1)`: changes sign where a real multiplier crosses +1.
pub(super) fn det_m_minus_i(values: &[Complex<f64>]) -> f64 {
    shifted_product(values, -1.0)
}

/// `Re prod (mu + shift)`.
fn shifted_product(values: &[Complex<f64>], shift: f64) -> f64 {
    values
        .iter()
        .fold(Complex::new(1.0, 0.0), |p, mu| p * (mu + shift))
        .re
}

/// Whether a sign change of the NS test function between points with the multipliers `a` and
/// `b` is rounding: both have a pair of unit product within `tolerance`
/// ([`unit_product_gap`]), as a conservative system has at every point (its complex pairs on
/// the unit circle, its real pairs `mu, 1/mu`), which zeroes the bialternate product.
pub(super) fn ns_at_rounding(a: &Multipliers, b: &Multipliers, tolerance: f64) -> bool {
    unit_product_gap(a) <= tolerance && unit_product_gap(b) <= tolerance
}

pub(super) fn multiplier_tests(m: &Multipliers) -> (f64, f64) {
    let pd = det_m_plus_i(&m.values);
    // The bialternate product up to sign, prod_{i<j} (1 - mu_i mu_j): vanishes when a pair has
    // unit product, in particular when a complex pair crosses the unit circle. Written with
    // `1 - mu_i mu_j`, a multiplier of small modulus adds factors near 1, so the sign does not
    // depend on how many of the small ones are in the set (the leading multipliers of a large
    // model: a trailing conjugate pair is never cut, so their count varies).
    let mut ns = Complex::new(1.0, 0.0);
    for i in 0..m.values.len() {
        for j in i + 1..m.values.len() {
            ns *= 1.0 - m.values[i] * m.values[j];
        }
    }
    (pd, ns.re)
}

/// How many multipliers lie outside the unit circle by more than 1e-6.
pub(super) fn outside(m: &Multipliers) -> usize {
    m.values.iter().filter(|m| m.norm() > 1.0 + 1e-6).count()
}

/// Whether a multiplier lies within 1e-5 of the unit circle: the count [`outside`] is
/// undecided there (a switched branch's first point, whose multiplier is the parent's -1
/// squared).
pub(super) fn on_circle(m: &Multipliers) -> bool {
    m.values.iter().any(|m| (m.norm() - 1.0).abs() <= 1e-5)
}

/// How far the pair of multipliers whose product is nearest 1 lies from unit product
/// (`min |1 - mu_i mu_j|`, the smallest factor of the bialternate product); infinite for
/// fewer than two multipliers. A conjugate pair on the unit circle and a real pair `mu, 1/mu`
/// (a conservative system's) both have it zero.
pub(super) fn unit_product_gap(m: &Multipliers) -> f64 {
    let v = &m.values;
    let mut gap = f64::INFINITY;
    for i in 0..v.len() {
        for j in i + 1..v.len() {
            gap = gap.min((1.0 - v[i] * v[j]).norm());
        }
    }
    gap
}

impl Tests {
    /// Whether any test function changes sign between `self` and `other` (a step that may hold
    /// a special point).
    pub(super) fn any_sign_change(&self, other: &Tests) -> bool {
        self.fold * other.fold < 0.0
            || self.bp * other.bp < 0.0
            || self.pd * other.pd < 0.0
            || self.ns * other.ns < 0.0
    }
}

pub(super) fn tests_of(p: &BranchPoint) -> Tests {
    let (pd, ns) = multiplier_tests(&p.stability.multipliers);
    Tests {
        fold: p.point.tangent_lambda(),
        bp: p.point.det_sign,
        pd,
        ns,
    }
}

/// The critical multiplier of a special point: nearest `-1` (PD), nearest `+1` (fold, branch
/// point), the upper one of the complex pair nearest the unit circle (NS; the first
/// multiplier when none is complex).
pub fn critical(kind: SpecialKind, m: &Multipliers) -> Complex<f64> {
    let target = match kind {
        SpecialKind::PeriodDoubling => Complex::new(-1.0, 0.0),
        SpecialKind::Fold | SpecialKind::BranchPoint => Complex::new(1.0, 0.0),
        SpecialKind::NeimarkSacker => {
            return *m
                .values
                .iter()
                .filter(|v| v.im > 0.0)
                .min_by(|a, b| (a.norm() - 1.0).abs().total_cmp(&(b.norm() - 1.0).abs()))
                .unwrap_or(&m.values[0]);
        }
    };
    *m.values
        .iter()
        .min_by(|a, b| (*a - target).norm().total_cmp(&(*b - target).norm()))
        .expect("multipliers")
}
