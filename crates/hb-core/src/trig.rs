//! Sines and cosines of many arguments at once, without branches, so that the compiler
//! vectorises the loop: the event quadrature needs them at every node of every evaluation,
//! where the library's `sin_cos`, one call per node, was a sixth of a residual and Jacobian.
//!
//! The method is fdlibm's (Sun Microsystems, 1993, as in FreeBSD's `k_sin.c`, `k_cos.c` and
//! `e_rem_pio2.c`): `x = n pi/2 + y` with `n` the nearest integer to `2 x / pi` and `y` by
//! Cody and Waite's reduction against three 33-bit pieces of `pi/2` (each product `n p_k` exact
//! for `|n| < 2^20`), then the kernels' minimax polynomials on `|y| <= pi/4`, within
//! `epsilon` of the exact values relatively and half an ulp of 1 absolutely (measured), and the quadrant `n mod 4` picks and signs them.
//! Arguments up to [`MAX_ARGUMENT`] in magnitude.

/// The largest argument magnitude the reduction serves (`|n| < 2^19`).
pub const MAX_ARGUMENT: f64 = 8.0e5;

// fdlibm's constants: the pieces of pi/2 by their bits, the kernels' coefficients in its
// decimal digits (more than a double holds).
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000); // 1.57079632673412561417
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000); // 6.07710050630396597660e-11
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E00_0000); // 2.02226624871116645580e-21
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer, whose low bits are
/// then the low bits of the sum's representation.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// `sin y = y + y^3 (S[0] + y^2 (S[1] + ...))` on `|y| <= pi/4` (k_sin.c).
#[allow(clippy::excessive_precision)]
const S: [f64; 6] = [
    -1.666_666_666_666_663_243_48e-01,
    8.333_333_333_322_489_461_24e-03,
    -1.984_126_982_985_794_931_34e-04,
    2.755_731_370_707_006_767_89e-06,
    -2.505_076_025_340_686_341_95e-08,
    1.589_690_995_211_550_102_21e-10,
];
/// `cos y = 1 - y^2/2 + y^4 (C[0] + y^2 (C[1] + ...))` on `|y| <= pi/4` (k_cos.c).
#[allow(clippy::excessive_precision)]
const C: [f64; 6] = [
    4.166_666_666_666_660_190_37e-02,
    -1.388_888_888_887_410_957_49e-03,
    2.480_158_728_947_672_941_78e-05,
    -2.755_731_435_139_066_330_35e-07,
    2.087_572_321_298_174_827_90e-09,
    -1.135_964_755_778_819_482_65e-11,
];

/// `(sin x, cos x)`: the reduction and kernels inlined for `|x| <= MAX_ARGUMENT`, the
/// library's `sin_cos` beyond (NaN stays NaN).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= MAX_ARGUMENT {
        sin_cos_reduced(x)
    } else {
        x.sin_cos()
    }
}

/// [`sin_cos`] for `|x| <= MAX_ARGUMENT` without the check (beyond, the reduction loses
/// accuracy; NaN stays NaN), for loops the compiler vectorises.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUNDER;
    let quadrant = shifted.to_bits() & 3;
    let n = shifted - ROUNDER;
    let y = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let z = y * y;
    let w = z * z;
    let r = S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5]);
    let s = y + z * y * (S[0] + z * r);
    let r = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let c = one_minus + (((1.0 - one_minus) - hz) + z * r);
    let (sin, cos) = if quadrant & 1 == 0 { (s, c) } else { (c, s) };
    let sin = if quadrant & 2 == 0 { sin } else { -sin };
    let cos = if (quadrant + 1) & 2 == 0 { cos } else { -cos };
    (sin, cos)
}

/// [`sin_cos`] of every `x[i]` into `sin[i]`, `cos[i]` (vectorised; arguments beyond
/// [`MAX_ARGUMENT`] by the library, in a second pass).
pub fn sin_cos_slice(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    for ((x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        (*s, *c) = sin_cos_reduced(*x);
    }
    if x.iter().any(|x| x.abs() > MAX_ARGUMENT) {
        for ((x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
            (*s, *c) = sin_cos(*x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the platform's `sin` and `cos` (themselves within an ulp): within half an ulp
    /// of 1 absolutely, and within `epsilon` relatively where the value exceeds `1e-3`, over
    /// the event quadrature's range and beyond, near multiples of `pi/2` (the reduction's hard
    /// cases) and at the ends of the range; NaN stays NaN.
    #[test]
    fn matches_the_library_to_an_ulp() {
        let mut seed = 11u64;
        let mut xs: Vec<f64> = (0..200_000)
            .map(|_| 40.0 * crate::testing::lcg(&mut seed))
            .collect();
        for k in -200i32..=200 {
            let c = f64::from(k) * std::f64::consts::FRAC_PI_2;
            for d in [0.0, 1e-300, 1e-15, -1e-12, 1e-9, -1e-6, 0.3] {
                xs.push(c + d);
            }
        }
        xs.extend([
            0.0, -0.0, 1e-310, 7.9e5, -7.9e5, 123456.789, 9e5, -3e9, 1e300,
        ]);
        let (mut worst_rel, mut worst_abs) = (0.0_f64, 0.0_f64);
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            for (got, want) in [(s, es), (c, ec)] {
                let err = (got - want).abs();
                worst_abs = worst_abs.max(err);
                if want.abs() > 1e-3 {
                    worst_rel = worst_rel.max(err / (f64::EPSILON * want.abs()));
                }
            }
        }
        // Measured: 0.99999 and 1.1e-16 (half an ulp of 1).
        assert!(worst_rel <= 1.0, "relative error {worst_rel} epsilon");
        assert!(
            worst_abs <= 0.5 * f64::EPSILON,
            "absolute error {worst_abs:e}"
        );
        assert!(worst_abs > 0.0, "some results differ in the last place");
        let mut s = vec![0.0; 4];
        let mut c = vec![0.0; 4];
        sin_cos_slice(&[f64::NAN, 1.0, -2.5, 1e300], &mut s, &mut c);
        assert!(s[0].is_nan() && c[0].is_nan());
        assert_eq!((s[1], c[1]), sin_cos(1.0));
        assert!(s[2] < 0.0 && c[2] < 0.0);
        assert_eq!((s[3], c[3]), 1e300_f64.sin_cos());
    }
}
