//! The one bracketing root finder of the workspace: the Illinois variant of regula falsi.
//!
//! On a bracket `[s_lo, s_hi]` with `g(s_lo) g(s_hi) < 0`, the next point is the secant root;
//! when the same end is kept twice, the other end's value is halved (which restores
//! superlinear convergence where plain regula falsi stalls). Used to locate special points on
//! a branch (`cont::engine::Continuation::locate`, the evaluation there is a corrector) and
//! the switching times of a model along an orbit ([`crate::events::switching_roots`]).
//!
//! Reference: M. Dowell & P. Jarratt, "A modified regula falsi method for computing the root
//! of an equation", BIT 11 (1971).

/// One end of a bracket: the abscissa, the function value and what the evaluation produced.
#[derive(Debug, Clone)]
pub struct End<T> {
    /// Abscissa.
    pub s: f64,
    /// Function value.
    pub g: f64,
    /// The evaluation's by-product (for example the corrected point).
    pub at: T,
}

/// The final bracket, or the exact root when `g` vanished there.
#[derive(Debug, Clone)]
pub enum Located<T> {
    /// `g` vanished at this end.
    Exact(End<T>),
    /// The last bracket (`lo` keeps the sign of the first lower end).
    Bracket {
        /// The end on the side of the initial `lo`.
        lo: End<T>,
        /// The end on the side of the initial `hi`.
        hi: End<T>,
    },
}

/// Illinois iteration from the bracket `(lo, hi)` for at most `max_iterations` evaluations.
/// Before each evaluation `done(lo, hi)` may end the iteration; `eval(s, lo, hi)` returns the
/// value at `s` (inside the current bracket `lo`, `hi`) with its by-product, or `None` to stop
/// (for example, a singular corrector).
///
/// # Errors
/// The first error of `eval`.
pub fn illinois<T, E>(
    lo: End<T>,
    hi: End<T>,
    max_iterations: usize,
    mut done: impl FnMut(&End<T>, &End<T>) -> bool,
    mut eval: impl FnMut(f64, &End<T>, &End<T>) -> Result<Option<(f64, T)>, E>,
) -> Result<Located<T>, E> {
    let (mut lo, mut hi) = (lo, hi);
    let mut side = 0;
    for _ in 0..max_iterations {
        if done(&lo, &hi) {
            break;
        }
        let s = (lo.s * hi.g - hi.s * lo.g) / (hi.g - lo.g);
        let s = if s.is_finite() && s > lo.s.min(hi.s) && s < lo.s.max(hi.s) {
            s
        } else {
            0.5 * (lo.s + hi.s)
        };
        let Some((g, at)) = eval(s, &lo, &hi)? else {
            break;
        };
        if g == 0.0 {
            return Ok(Located::Exact(End { s, g, at }));
        }
        if g * lo.g > 0.0 {
            lo = End { s, g, at };
            if side == -1 {
                hi.g *= 0.5;
            }
            side = -1;
        } else {
            hi = End { s, g, at };
            if side == 1 {
                lo.g *= 0.5;
            }
            side = 1;
        }
    }
    Ok(Located::Bracket { lo, hi })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn end(s: f64, f: &impl Fn(f64) -> f64) -> End<()> {
        End { s, g: f(s), at: () }
    }

    /// A cubic with a root at `sqrt(2)`: converged to round-off in a few evaluations, with the
    /// bracket always enclosing the root.
    #[test]
    fn finds_the_root_and_keeps_a_bracket() {
        let f = |x: f64| x * x * x - 2.0 * x;
        let root = 2f64.sqrt();
        let mut calls = 0;
        let r = illinois(
            end(1.0, &f),
            end(3.0, &f),
            60,
            |a, b| (a.s - b.s).abs() < 1e-14,
            |s, _, _| {
                calls += 1;
                Ok::<_, ()>(Some((f(s), ())))
            },
        )
        .unwrap();
        let (lo, hi) = match r {
            Located::Bracket { lo, hi } => (lo.s, hi.s),
            Located::Exact(e) => (e.s, e.s),
        };
        assert!(lo <= root + 1e-15 && hi >= root - 1e-15, "{lo} {hi}");
        assert!((lo - root).abs() < 1e-13 && (hi - root).abs() < 1e-13);
        assert!(calls < 20, "{calls} evaluations");
    }

    /// `eval` returning `None` ends the iteration with the bracket so far; errors pass through.
    #[test]
    fn stops_and_errors() {
        let f = |x: f64| x - 0.3;
        let r = illinois(
            end(0.0, &f),
            end(1.0, &f),
            60,
            |_, _| false,
            |_, _, _| Ok::<_, ()>(None),
        );
        assert!(matches!(r, Ok(Located::Bracket { ref lo, ref hi }) if lo.s == 0.0 && hi.s == 1.0));
        let e = illinois(
            end(0.0, &f),
            end(1.0, &f),
            60,
            |_, _| false,
            |_, _, _| Err::<Option<(f64, ())>, _>("no"),
        );
        assert_eq!(e.unwrap_err(), "no");
    }
}

/// The golden-section search for a maximum of `f` on `[lo, hi]`: before each of at most
/// `steps` steps, `stop(step, lo, hi, f1, f2)` may end it; returns the two inner points with
/// their values, `[(x1, f1), (x2, f2)]`, `x1 < x2`. Each step keeps the side of the larger
/// value (`f1 > f2` keeps `[lo, x2]`; equal or unordered values keep `[x1, hi]`) and evaluates
/// `f` once. Used for a signal's extremum between samples (the switching scan, an orbit's
/// peak, a Floquet test function's dip towards zero on a curve).
pub fn golden_max(
    mut f: impl FnMut(f64) -> f64,
    (mut lo, mut hi): (f64, f64),
    steps: usize,
    mut stop: impl FnMut(usize, f64, f64, f64, f64) -> bool,
) -> [(f64, f64); 2] {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for step in 0..steps {
        if stop(step, lo, hi, f1, f2) {
            break;
        }
        if f1 > f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    [(x1, f1), (x2, f2)]
}

#[cfg(test)]
mod golden_tests {
    use super::golden_max;

    /// Converges on the closed-form maximum of a parabola, at the golden ratio's rate.
    #[test]
    fn finds_a_parabola_top() {
        let [(x1, _), (x2, f2)] = golden_max(
            |x| -(x - 0.3) * (x - 0.3),
            (0.0, 1.0),
            60,
            |_, _, _, _, _| false,
        );
        assert!(
            (x1 - 0.3).abs() < 1e-8 && (x2 - 0.3).abs() < 1e-8,
            "{x1} {x2}"
        );
        assert!(f2 <= 0.0 && f2 > -1e-15);
        let mut evaluations = 0;
        golden_max(
            |x| {
                evaluations += 1;
                x
            },
            (0.0, 1.0),
            10,
            |step, _, _, _, _| step == 4,
        );
        assert_eq!(evaluations, 2 + 4);
    }
}
