//! The step control on the multipliers. The continuation's own step control follows the orbit;
//! a branch whose orbit barely moves (a trivial orbit of a parametrically excited system, a
//! stiff linear range) can still have multipliers that turn by several radians per step, and a
//! test function that dips across zero and back inside one step shows the same sign at both
//! ends. After a branch's points are analysed, every step across which
//!
//! - the unwrapped angle of a multiplier near the unit circle turns by more than
//!   [`MultiplierSteps::rotation`] with the change of the period
//!   ([`StabilityReport::rotations`]: a multiplier's angle `Im(lambda) T` grows with the
//!   period `T` of the orbit, by several turns per step where the orbit itself barely moves),
//! - the modulus of a multiplier near the unit circle changes by more than the factor
//!   `exp(`[`MultiplierSteps::modulus`]`)` and by at least its distance from the circle
//!   (in `ln |mu|`),
//! - a test function turns towards zero so that the parabola through the step's ends and a
//!   neighbour reaches zero, or comes within half the ends' values of it, inside the step (it
//!   may change sign twice), or
//! - the number of multipliers outside the unit circle changes while no test function changes
//!   sign,
//!
//! is cut in two at its middle (one corrector step along the first point's tangent), the new
//! point analysed, until no step is cut, a step has been halved
//! [`MultiplierSteps::halvings`] times, or the branch has used its budget of new points
//! (`2 n + 256` for `n` points). Steps still cut then are returned, with their reason, for the
//! diagram's notes.
//!
//! [`StabilityReport::rotations`]: crate::stability::StabilityReport::rotations

use super::test_functions::{self, tests_of};
use super::BranchPoint;

/// Bounds of the multipliers' motion per step.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MultiplierSteps {
    /// Largest turn of the unwrapped angle of a multiplier near the unit circle (rad).
    pub rotation: f64,
    /// Largest change of `ln |mu|` of a multiplier with `|ln |mu|| <= 0.5`.
    pub modulus: f64,
    /// Halvings of one continuation step at most.
    pub halvings: u32,
}

impl Default for MultiplierSteps {
    /// Half a radian, the factor 1.65 in modulus, steps down to 1/4096 of the continuation's.
    fn default() -> Self {
        Self {
            rotation: 0.5,
            modulus: 0.5,
            halvings: 12,
        }
    }
}

/// Why a step is cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Cut {
    /// The unwrapped angle of a multiplier near the unit circle turned by this much (rad).
    Rotation(f64),
    /// `ln |mu|` of a multiplier near the unit circle changed by this much.
    Modulus(f64),
    /// The named test function may change sign twice inside the step.
    Turn(&'static str),
    /// The number of multipliers outside the unit circle changes with no test function
    /// changing sign.
    Count,
}

impl Cut {
    pub(super) fn describe(self) -> String {
        match self {
            Cut::Rotation(r) => format!("a multiplier's angle turns by {r:.3} rad"),
            Cut::Modulus(m) => format!("a multiplier's modulus changes by the factor {:.4}", m.exp()),
            Cut::Turn(name) => format!("the {name} test function may change sign twice"),
            Cut::Count => {
                "the number of multipliers outside the unit circle changes with no test function changing sign"
                    .into()
            }
        }
    }
}

/// The multipliers near enough to the unit circle for the modulus bound.
const NEAR: f64 = 0.5;

/// Whether a test function reaching `vertex` between ends of values `ga`, `gb` (same sign)
/// could cross zero there: the vertex has the other sign, or lies within half the nearer end's
/// distance from zero.
fn could_cross(ga: f64, gb: f64, vertex: f64) -> bool {
    let s = ga.signum();
    s * vertex < 0.5 * (s * ga).min(s * gb)
}

/// The vertex of the parabola through three points `(x, g)` when it lies strictly between
/// `lo` and `hi`: its value.
fn vertex_between(p: [(f64, f64); 3], lo: f64, hi: f64) -> Option<f64> {
    let [(x0, g0), (x1, g1), (x2, g2)] = p;
    let d01 = (g1 - g0) / (x1 - x0);
    let d12 = (g2 - g1) / (x2 - x1);
    let c = (d12 - d01) / (x2 - x0);
    if !(c.is_finite() && c != 0.0) {
        return None;
    }
    // g = g1 + d (x - x1) + c (x - x1)^2 with d the slope at x1.
    let d = d01 + c * (x1 - x0);
    let xv = x1 - d / (2.0 * c);
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    (xv > lo && xv < hi).then(|| g1 - d * d / (4.0 * c))
}

/// A test function's value at a point and the size of its own error.
#[derive(Debug, Clone, Copy)]
struct Value {
    g: f64,
    noise: f64,
}

/// The smooth test functions of a point with their noise: the fold's `tau_lambda`, the
/// multiplier products `prod (mu + 1)` (PD) and `prod (mu - 1)` (a multiplier +1: a fold or a
/// branch point), and `ln |mu|` of each multiplier, the moduli in descending order (zero on the
/// circle), each with the first-order effect of the multipliers' error on it.
fn smooth_tests(p: &BranchPoint) -> Vec<(&'static str, Value)> {
    let m = &p.stability.multipliers.values;
    let err = p
        .stability
        .accurate_error
        .unwrap_or(0.0)
        .max(p.stability.method_difference.unwrap_or(0.0))
        .max(1e-14);
    let product = |shift: f64| {
        let g = if shift > 0.0 {
            test_functions::det_m_plus_i(m)
        } else {
            test_functions::det_m_minus_i(m)
        };
        // d g / d mu_i = prod_{j != i} (mu_j + shift): the first-order error.
        let noise = m
            .iter()
            .map(|mu| {
                let others = m
                    .iter()
                    .filter(|x| !std::ptr::eq(*x, mu))
                    .fold(1.0, |acc, x| acc * (x + shift).norm());
                others * err
            })
            .sum::<f64>();
        Value { g, noise }
    };
    let mut moduli: Vec<f64> = m.iter().map(|mu| mu.norm()).collect();
    moduli.sort_by(|x, y| y.total_cmp(x));
    let mut out = vec![
        (
            "fold",
            Value {
                g: p.point.tangent_lambda(),
                noise: 1e-11,
            },
        ),
        ("period-doubling", product(1.0)),
        ("multiplier +1", product(-1.0)),
    ];
    out.extend(moduli.into_iter().map(|r| {
        let v = Value {
            g: r.ln(),
            noise: err / r,
        };
        ("modulus", v)
    }));
    out
}

/// The largest change of `ln |mu|` between the multipliers of `a` and `b` near the unit circle,
/// the moduli compared in order (the `k`-th largest of `a` with the `k`-th largest of `b`: a
/// continuous function of the parameter, also where a complex pair becomes a real one). A
/// change counts where it could reach the circle: at least the distance of the nearer
/// of the two from it.
fn modulus_change(a: &BranchPoint, b: &BranchPoint) -> f64 {
    let moduli = |p: &BranchPoint| -> Vec<f64> {
        let mut m: Vec<f64> = p
            .stability
            .multipliers
            .values
            .iter()
            .map(|m| m.norm().ln())
            .collect();
        m.sort_by(|x, y| y.total_cmp(x));
        m
    };
    moduli(a)
        .iter()
        .zip(moduli(b))
        .filter(|(x, y)| x.abs().min(y.abs()) <= NEAR)
        .map(|(x, y)| {
            let change = (x - y).abs();
            if change >= x.abs().min(y.abs()) {
                change
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

/// How far the unwrapped angles turn between `a` and `b` by the change of the period: the
/// largest unwrapped angle `Im(lambda) T` of the two points times the relative change of the
/// orbit's period `|T_b - T_a| / T` (the angles' own change with the exponents is left to the
/// multipliers: the averaged system's exponents need not be continuous where a contact opens).
fn rotation_change(a: &BranchPoint, b: &BranchPoint) -> f64 {
    let most = |p: &BranchPoint| p.stability.rotations.last().copied().unwrap_or(0.0);
    let (ta, tb) = (a.orbit.duration(), b.orbit.duration());
    most(a).max(most(b)) * (tb - ta).abs() / ta.min(tb)
}

/// Why the step from `a` to `b` is to be cut, with the points before `a` and after `b` for
/// the test functions' parabolas; `None` when it is resolved. Only between converged
/// multipliers; `tolerance` is theirs (the acceptance rule's).
pub(super) fn cut(
    before: Option<&BranchPoint>,
    a: &BranchPoint,
    b: &BranchPoint,
    after: Option<&BranchPoint>,
    bounds: &MultiplierSteps,
    tolerance: f64,
) -> Option<Cut> {
    if !(a.stability.converged && b.stability.converged) {
        return None;
    }
    let r = rotation_change(a, b);
    if r > bounds.rotation {
        return Some(Cut::Rotation(r));
    }
    // A step across which a test function changes sign holds a special point, which its
    // location finds; the modulus and count bounds are for the steps that look quiet (an NS
    // test between pairs of unit product on both sides is rounding: a conservative system's).
    let (sa, sb) = (tests_of(a), tests_of(b));
    let (ma, mb) = (&a.stability.multipliers, &b.stability.multipliers);
    let rounding = test_functions::ns_at_rounding(ma, mb, tolerance);
    let quiet = !(sa.fold * sb.fold < 0.0
        || sa.bp * sb.bp < 0.0
        || sa.pd * sb.pd < 0.0
        || (sa.ns * sb.ns < 0.0 && !rounding));
    let m = modulus_change(a, b);
    if quiet && m > bounds.modulus {
        return Some(Cut::Modulus(m));
    }
    let (ta, tb) = (smooth_tests(a), smooth_tests(b));
    let x = |p: &BranchPoint| p.point.arclength;
    let (tn, tm) = (before.map(smooth_tests), after.map(smooth_tests));
    for k in 0..ta.len().min(tb.len()) {
        let (name, va, vb) = (ta[k].0, ta[k].1, tb[k].1);
        let far = name == "modulus" && va.g.abs().min(vb.g.abs()) > NEAR;
        if va.g * vb.g <= 0.0 || far {
            continue;
        }
        let third = [(before, &tn), (after, &tm)]
            .into_iter()
            .filter_map(|(n, t)| {
                let (n, t) = (n?, t.as_ref()?);
                (n.stability.converged && t.len() == ta.len()).then(|| (x(n), t[k].1))
            });
        for (xn, vn) in third {
            // Within its own error (ten times its first-order estimate) a test function has
            // no sign to change.
            let noise = 10.0 * va.noise.max(vb.noise).max(vn.noise);
            let (lo, hi) = (va.g.min(vb.g).min(vn.g), va.g.max(vb.g).max(vn.g));
            // ... nor a shape when its three values agree within it; and a step with an end
            // at its noise has no sign to keep.
            let at_noise = va.g.abs().min(vb.g.abs()) <= noise;
            if lo.abs().max(hi.abs()) <= noise || hi - lo <= noise || at_noise {
                continue;
            }
            let mut pts = [(x(a), va.g), (x(b), vb.g), (xn, vn.g)];
            pts.sort_by(|p, q| p.0.total_cmp(&q.0));
            if let Some(v) = vertex_between(pts, x(a), x(b)) {
                if could_cross(va.g, vb.g, v) {
                    log::trace!("{name}: {pts:?} noise {noise:.2e}: vertex {v:.3e}");
                    return Some(Cut::Turn(name));
                }
            }
        }
    }
    // A multiplier on the circle at an end (a branch's birth at a period-doubling point, where
    // its multiplier is +1) leaves the count undecided there, whatever the step.
    let count = test_functions::outside(ma) != test_functions::outside(mb);
    if quiet && count && !test_functions::on_circle(ma) && !test_functions::on_circle(mb) {
        return Some(Cut::Count);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parabola's vertex: `g = (x - 1)^2 - 0.25` through 0, 0.5 and 3 has its vertex -0.25
    /// at 1, between 0.5 and 3 but not between 0 and 0.5.
    #[test]
    fn the_vertex_of_a_parabola_through_three_points() {
        let g = |x: f64| (x - 1.0) * (x - 1.0) - 0.25;
        let p = [(0.0, g(0.0)), (0.5, g(0.5)), (3.0, g(3.0))];
        let v = vertex_between(p, 0.5, 3.0).unwrap();
        assert!((v + 0.25).abs() < 1e-14, "{v}");
        assert!(vertex_between(p, 0.0, 0.5).is_none());
        // Ends of the same sign (0.75 and 3.75 at -0.5 and 3) around a negative vertex: two
        // crossings; around a positive one far below the ends' values, too; near them, not.
        assert!(could_cross(0.75, 3.75, -0.25));
        assert!(could_cross(0.75, 3.75, 0.1));
        assert!(!could_cross(0.75, 3.75, 0.5));
        assert!(could_cross(-0.75, -3.75, 0.25));
    }
}
