//! The switching instants along a series: one scan of the table, brackets at the sign changes
//! and at short excursions between samples, each root by Illinois.

use super::*;

/// Roots in `(0, period)` of `count` switching functions of one variable `s`, evaluated all at
/// once by `eval(s, out)`, from their values at `scan + 1` equal steps `s_i = i period / scan`
/// (`table`, `count` values per step, computed by the caller as it likes): a root bracketed
/// wherever a function
/// changes sign between two scan points, and also where it comes back without changing sign at
/// the scan points (a short contact or a short separation between two of them: the extremum
/// between is found by golden section and, if of the other sign, splits the interval into two
/// brackets; skipped where the parabola through the three values, raised by their spread, stays
/// on the same side). Each root by [`illinois`] to `1e-13 period`, or until the value is below
/// `1e-16 scale`. Unsorted, in the order found.
pub fn switching_roots(
    count: usize,
    period: f64,
    scan: usize,
    scale: f64,
    table: &[f64],
    eval: impl FnMut(f64, &mut [f64]),
) -> Vec<f64> {
    let mut roots = Vec::new();
    roots_into(
        count,
        (period, scan, scale),
        table,
        eval,
        &mut RootScratch::default(),
        &mut roots,
    );
    roots
}

/// The storage [`switching_roots`] works in, kept by a plan between calls.
#[derive(Debug, Clone, Default)]
pub(super) struct RootScratch {
    values: Vec<f64>,
    changes: Vec<u8>,
    extrema: Vec<u8>,
    flagged: Vec<(usize, usize)>,
}

/// [`switching_roots`] into `roots` (cleared first), in `scratch`.
pub(super) fn roots_into(
    count: usize,
    (period, scan, scale): (f64, usize, f64),
    table: &[f64],
    mut eval: impl FnMut(f64, &mut [f64]),
    scratch: &mut RootScratch,
    roots: &mut Vec<f64>,
) {
    let ns = count;
    roots.clear();
    if ns == 0 {
        return;
    }
    assert_eq!(table.len(), (scan + 1) * ns, "scan table size");
    let RootScratch {
        values: tmp,
        changes,
        extrema,
        flagged: found,
    } = scratch;
    tmp.resize(ns, 0.0);
    let dt = period / scan as f64;
    let g = |i: usize| &table[i * ns..(i + 1) * ns];
    let mut value = |t: f64, j: usize| -> f64 {
        eval(t, tmp);
        tmp[j]
    };
    // The last evaluation is the root: the bracket is below 1e-13 T or the value below
    // round-off of the orbit's largest coefficient.
    let root = |value: &mut dyn FnMut(f64, usize) -> f64,
                lo: f64,
                hi: f64,
                flo: f64,
                fhi: f64,
                j: usize|
     -> f64 {
        let last = std::cell::Cell::new((0.5 * (lo + hi), f64::NAN));
        let _ = illinois::<(), std::convert::Infallible>(
            End {
                s: lo,
                g: flo,
                at: (),
            },
            End {
                s: hi,
                g: fhi,
                at: (),
            },
            60,
            |a, b| (b.s - a.s).abs() <= 1e-13 * period || last.get().1.abs() <= 1e-16 * scale,
            |t, _, _| {
                let f = value(t, j);
                last.set((t, f));
                Ok(Some((f, ())))
            },
        );
        last.get().0
    };
    // The scan points where something is to be done, flagged in one pass over the table (no
    // branch per value: vectorised), then visited in the same order as value by value.
    // Flags are bytes, read eight at a time: most words are zero.
    let flagged = |flags: &[u8], first: usize, found: &mut Vec<(usize, usize)>| {
        found.clear();
        let at = |k: usize| ((first + k) / ns, (first + k) % ns);
        let words = flags.chunks_exact(8);
        let tail = words.remainder();
        for (w, word) in words.enumerate() {
            let mut bits = u64::from_le_bytes(word.try_into().expect("eight flags"));
            while bits != 0 {
                let k = bits.trailing_zeros() / 8;
                found.push(at(8 * w + k as usize));
                bits &= !(0xff_u64 << (8 * k));
            }
        }
        let start = flags.len() - tail.len();
        found.extend(
            (0..tail.len())
                .filter(|&k| tail[k] != 0)
                .map(|k| at(start + k)),
        );
    };
    // A sign change between scan points `i - 1` and `i` (index `i ns + j`).
    changes.resize(scan * ns, 0);
    for ((f, a), b) in changes
        .iter_mut()
        .zip(&table[..scan * ns])
        .zip(&table[ns..])
    {
        *f = u8::from((*a > 0.0) != (*b > 0.0));
    }
    flagged(changes, ns, found);
    for &(i, j) in found.iter() {
        let t1 = i as f64 * dt;
        let t0 = t1 - dt;
        let (a, b) = (g(i - 1)[j], g(i)[j]);
        roots.push(root(&mut value, t0, t1, a, b, j));
    }
    // Short excursions between scan times: at an interior scan time whose value is a
    // local extremum towards zero (signed towards zero, a local maximum), with its
    // neighbours on its side, look for the other sign between them.
    // Below zero a local maximum, above zero a local minimum (its neighbours then on its side
    // already), at zero only between zeros.
    extrema.resize((scan - 1) * ns, 0);
    let len = (scan - 1) * ns;
    let (before, here, after) = (
        &table[..len],
        &table[ns..ns + len],
        &table[2 * ns..2 * ns + len],
    );
    for (k, f) in extrema.iter_mut().enumerate() {
        let (a, b, c) = (before[k], here[k], after[k]);
        let below = (b < 0.0) & (b >= a) & (b >= c);
        let above = (b > 0.0) & (b <= a) & (b <= c);
        let zero = (b == 0.0) & (a == 0.0) & (c == 0.0);
        *f = u8::from(below | above | zero);
    }
    flagged(extrema, ns, found);
    for &(i, j) in found.iter() {
        let (a, b, c) = (g(i - 1)[j], g(i)[j], g(i + 1)[j]);
        let sign = if b < 0.0 { 1.0 } else { -1.0 };
        let (sa, sb, sc) = (sign * a, sign * b, sign * c);
        // The parabola through the three values peaks at `top` (signed towards zero); a
        // function the scan resolves cannot reach the other sign when even `top` plus the
        // whole local rise stays below zero, so the search is skipped.
        let curvature = sa - 2.0 * sb + sc;
        let top = if curvature < 0.0 {
            sb - (sc - sa) * (sc - sa) / (8.0 * curvature)
        } else {
            sb
        };
        if top + (sb - sa.min(sc)) < 0.0 {
            continue;
        }
        let bracket = ((i - 1) as f64 * dt, (i + 1) as f64 * dt);
        // Until the excursion crosses zero or the bracket reaches round-off (checked after
        // every step).
        let [(x1, f1), (x2, f2)] = crate::roots::golden_max(
            |t| sign * value(t, j),
            bracket,
            80,
            |step, lo, hi, f1, f2| step > 0 && (f1.max(f2) > 0.0 || hi - lo <= 1e-13 * period),
        );
        let (tm, fm) = if f1 > f2 { (x1, f1) } else { (x2, f2) };
        if fm > 0.0 {
            let gm = sign * fm;
            roots.push(root(&mut value, (i - 1) as f64 * dt, tm, a, gm, j));
            roots.push(root(&mut value, tm, (i + 1) as f64 * dt, gm, c, j));
        }
    }
}
