//! The alternating frequency/time (AFT) transform on a real FFT.
//!
//! Coefficient ordering ([`Layout`]): for each degree of freedom `d`, a block of `2H + 1`
//! numbers `(q_0, qc_1, qs_1, ..., qc_H, qs_H)` in the plain convention
//!
//! ```text
//! q_d(tau) = q_0 + sum_{k=1..H} qc_k cos(k tau) + qs_k sin(k tau),   tau = omega_f t.
//! ```
//!
//! Samples sit at `tau_n = 2 pi n / N`, `n = 0..N-1`. The inverse transform evaluates the series
//! at the samples; the forward transform returns the Fourier coefficients of harmonics `0..H`
//! of the sampled signal in the same convention (mean, cos, sin; normalised by `1/N`, doubled for
//! `k >= 1`). Aliasing rule: `N > 2H`, so that the product of the tangent matrix with a
//! perturbation is projected exactly and the Nyquist bin is never an unknown.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

use crate::HbError;

pub use crate::layout::Layout;

/// A planned real FFT pair of length `N` for `ndof` signals with `H` harmonics, with scratch.
pub struct AftPlan {
    layout: Layout,
    samples: usize,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    spectrum: Vec<Complex<f64>>,
    time: Vec<f64>,
    scratch_f: Vec<Complex<f64>>,
    scratch_i: Vec<Complex<f64>>,
}

impl std::fmt::Debug for AftPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AftPlan")
            .field("layout", &self.layout)
            .field("samples", &self.samples)
            .finish()
    }
}

impl Clone for AftPlan {
    fn clone(&self) -> Self {
        Self {
            layout: self.layout,
            samples: self.samples,
            forward: Arc::clone(&self.forward),
            inverse: Arc::clone(&self.inverse),
            spectrum: self.spectrum.clone(),
            time: self.time.clone(),
            scratch_f: self.scratch_f.clone(),
            scratch_i: self.scratch_i.clone(),
        }
    }
}

impl AftPlan {
    /// Plans the transforms.
    ///
    /// # Errors
    /// [`HbError::InvalidParameter`] when `ndof == 0`, `harmonics == 0` or `samples <= 2 harmonics`.
    pub fn new(ndof: usize, harmonics: usize, samples: usize) -> Result<Self, HbError> {
        if ndof == 0 {
            return Err(HbError::InvalidParameter {
                field: "ndof".into(),
                value: "0".into(),
                allowed: "an integer >= 1".into(),
            });
        }
        if harmonics == 0 {
            return Err(HbError::InvalidParameter {
                field: "harmonics".into(),
                value: "0".into(),
                allowed: "an integer >= 1".into(),
            });
        }
        if samples <= 2 * harmonics {
            return Err(HbError::InvalidParameter {
                field: "samples".into(),
                value: samples.to_string(),
                allowed: format!("an integer > 2 * harmonics = {}", 2 * harmonics),
            });
        }
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(samples);
        let inverse = planner.plan_fft_inverse(samples);
        let scratch_f = forward.make_scratch_vec();
        let scratch_i = inverse.make_scratch_vec();
        Ok(Self {
            layout: Layout { ndof, harmonics },
            samples,
            forward,
            inverse,
            spectrum: vec![Complex::new(0.0, 0.0); samples / 2 + 1],
            time: vec![0.0; samples],
            scratch_f,
            scratch_i,
        })
    }

    /// The coefficient layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }
    /// Samples `N` per orbit period.
    pub fn samples(&self) -> usize {
        self.samples
    }
    /// Harmonics `H`.
    pub fn harmonics(&self) -> usize {
        self.layout.harmonics
    }

    /// Evaluates one series `(q_0, qc_1, qs_1, ...)` (length `2H + 1`) at the `N` samples.
    ///
    /// # Panics
    /// If `coeffs.len() != 2H + 1` or `out.len() != N`.
    pub fn to_time(&mut self, coeffs: &[f64], out: &mut [f64]) {
        let h = self.layout.harmonics;
        assert_eq!(coeffs.len(), 2 * h + 1, "coefficient block length");
        assert_eq!(out.len(), self.samples, "sample count");
        self.spectrum.fill(Complex::new(0.0, 0.0));
        self.spectrum[0] = Complex::new(coeffs[0], 0.0);
        for k in 1..=h {
            self.spectrum[k] = Complex::new(0.5 * coeffs[2 * k - 1], -0.5 * coeffs[2 * k]);
        }
        self.inverse
            .process_with_scratch(&mut self.spectrum, out, &mut self.scratch_i)
            .expect("inverse FFT lengths are fixed by the plan");
    }

    /// Fourier coefficients of harmonics `0..H` of the sampled signal `samples` (length `N`),
    /// written into `coeffs` (length `2H + 1`) in the layout's convention.
    ///
    /// # Panics
    /// If the lengths do not match the plan.
    pub fn to_freq(&mut self, samples: &[f64], coeffs: &mut [f64]) {
        let h = self.layout.harmonics;
        assert_eq!(coeffs.len(), 2 * h + 1, "coefficient block length");
        self.spectrum_of(samples);
        let inv_n = 1.0 / self.samples as f64;
        coeffs[0] = self.spectrum[0].re * inv_n;
        for k in 1..=h {
            coeffs[2 * k - 1] = 2.0 * self.spectrum[k].re * inv_n;
            coeffs[2 * k] = -2.0 * self.spectrum[k].im * inv_n;
        }
    }

    /// The doubled real cosine/sine coefficients `a_m = 2 Re K_m`, `b_m = -2 Im K_m` of the sampled
    /// signal for `m = 0..=2H`, with `K_m = (1/N) sum_n s_n exp(-i m tau_n)` aliased modulo `N`
    /// (so `a_0` is twice the mean). These fill the Galerkin blocks of the Jacobian exactly.
    ///
    /// # Panics
    /// If the lengths do not match the plan.
    pub fn galerkin_coefficients(&mut self, samples: &[f64], a: &mut [f64], b: &mut [f64]) {
        let h = self.layout.harmonics;
        assert_eq!(a.len(), 2 * h + 1);
        assert_eq!(b.len(), 2 * h + 1);
        self.spectrum_of(samples);
        let n = self.samples;
        let scale = 2.0 / n as f64;
        for m in 0..=2 * h {
            let r = m % n;
            let (z, sign) = if r <= n / 2 {
                (self.spectrum[r], 1.0)
            } else {
                (self.spectrum[n - r], -1.0)
            };
            a[m] = scale * z.re;
            b[m] = -scale * sign * z.im;
        }
    }

    fn spectrum_of(&mut self, samples: &[f64]) {
        assert_eq!(samples.len(), self.samples, "sample count");
        self.time.copy_from_slice(samples);
        self.forward
            .process_with_scratch(&mut self.time, &mut self.spectrum, &mut self.scratch_f)
            .expect("forward FFT lengths are fixed by the plan");
    }
}

/// Adds the Galerkin block of a sampled scalar coefficient `K(tau)` (given by its
/// [`AftPlan::galerkin_coefficients`] `a`, `b`), scaled by `scale`, to column-major storage:
/// the derivative of the Fourier coefficients of `K(tau) q(tau)` with respect to those of `q`.
/// Row/column 0 is the mean, `2k - 1` the cosine, `2k` the sine of harmonic `k`; column `c` of
/// the block is `out[c * ld..c * ld + 2h + 1]`. With `ASSIGN` the block is written instead
/// (what adding it to zeros gives). `scratch` holds the coefficients rearranged (its storage
/// is kept by the caller between calls).
#[allow(clippy::too_many_arguments)] // the block's coefficients, place and scratch
pub(crate) fn galerkin_columns<const ASSIGN: bool>(
    a: &[f64],
    b: &[f64],
    h: usize,
    scale: f64,
    out: &mut [f64],
    ld: usize,
    scratch: &mut Vec<f64>,
) {
    let put = |o: &mut f64, v: f64| {
        if ASSIGN {
            *o = v;
        } else {
            *o += v;
        }
    };
    let bl = 2 * h + 1;
    let half = scale * 0.5;
    {
        let col = &mut out[..bl];
        put(&mut col[0], half * a[0]);
        for j in 1..=h {
            put(&mut col[2 * j - 1], scale * a[j]);
            put(&mut col[2 * j], scale * b[j]);
        }
    }
    // Column pairs `(2k - 1, 2k)` of rows `1..=2h` are sums of slices of the coefficients in
    // (cosine, sine) pairs: with `d = j - k`, `t_d = sgn(d) b_|d|` and `s = j + k`,
    //   rows (2j - 1, 2j) of column 2k - 1: (a_|d| + a_s,  t_d + b_s),
    //   rows (2j - 1, 2j) of column 2k:     (-t_d + b_s,  a_|d| - a_s),
    // so that each column is one contiguous loop (vectorised) over `j`; the same additions in
    // the same order of operands as term by term.
    // `near_*` indexed by `d + h` (`d` in `1 - h..=h - 1`), `far_*` by `s`.
    scratch.resize(8 * h + 4 * bl, 0.0);
    let (near, far) = scratch.split_at_mut(8 * h);
    let (near_c, near_s) = near.split_at_mut(4 * h);
    let (far_c, far_s) = far.split_at_mut(2 * bl);
    for i in 0..2 * h {
        let m = i.abs_diff(h);
        let sgn = match i.cmp(&h) {
            std::cmp::Ordering::Greater => 1.0,
            std::cmp::Ordering::Less => -1.0,
            std::cmp::Ordering::Equal => 0.0,
        };
        let t = sgn * b[m];
        near_c[2 * i..2 * i + 2].copy_from_slice(&[a[m], t]);
        near_s[2 * i..2 * i + 2].copy_from_slice(&[-t, a[m]]);
    }
    for s in 0..bl {
        far_c[2 * s..2 * s + 2].copy_from_slice(&[a[s], b[s]]);
        far_s[2 * s..2 * s + 2].copy_from_slice(&[b[s], -a[s]]);
    }
    for k in 1..=h {
        let (cc, cs) = out[(2 * k - 1) * ld..].split_at_mut(ld);
        let (cc, cs) = (&mut cc[..bl], &mut cs[..bl]);
        put(&mut cc[0], half * a[k]);
        put(&mut cs[0], half * b[k]);
        // j = 1..=h: d + h = j - k + h from h + 1 - k, s = j + k from k + 1.
        let (lo, hi) = (2 * (h + 1 - k), 2 * (k + 1));
        for (o, (x, y)) in cc[1..]
            .iter_mut()
            .zip(near_c[lo..lo + 2 * h].iter().zip(&far_c[hi..hi + 2 * h]))
        {
            put(o, half * (x + y));
        }
        for (o, (x, y)) in cs[1..]
            .iter_mut()
            .zip(near_s[lo..lo + 2 * h].iter().zip(&far_s[hi..hi + 2 * h]))
        {
            put(o, half * (y + x));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;

    /// Each column of the block is the Fourier series of `K(tau)` times that column's basis
    /// function, projected by the plan (`K` a random series of harmonics up to `H`, so that
    /// the product is exact on the samples); added to what the storage held, scaled.
    #[test]
    fn galerkin_columns_are_the_projected_products() {
        let mut seed = 3;
        let (h, n) = (5, 64);
        let (bl, ld) = (2 * h + 1, 2 * (2 * h + 1) + 3);
        let mut plan = AftPlan::new(1, h, n).unwrap();
        let kc: Vec<f64> = (0..bl).map(|_| lcg(&mut seed)).collect();
        let mut k = vec![0.0; n];
        plan.to_time(&kc, &mut k);
        let (mut a, mut b) = (vec![0.0; 2 * h + 1], vec![0.0; 2 * h + 1]);
        plan.galerkin_coefficients(&k, &mut a, &mut b);
        let start: Vec<f64> = (0..ld * ld).map(|_| lcg(&mut seed)).collect();
        let (r0, c0, scale) = (2, bl, 0.7);
        let mut out = start.clone();
        let mut scratch = Vec::new();
        galerkin_columns::<false>(&a, &b, h, scale, &mut out[c0 * ld + r0..], ld, &mut scratch);
        for c in 0..bl {
            let mut basis = vec![0.0; bl];
            basis[c] = 1.0;
            let mut q = vec![0.0; n];
            plan.to_time(&basis, &mut q);
            let kq: Vec<f64> = k.iter().zip(&q).map(|(x, y)| x * y).collect();
            let mut col = vec![0.0; bl];
            plan.to_freq(&kq, &mut col);
            for (r, want) in col.iter().enumerate() {
                let at = (c0 + c) * ld + r0 + r;
                let got = (out[at] - start[at]) / scale;
                assert!((got - want).abs() < 1e-13, "({r}, {c}): {got} vs {want}");
            }
        }
        // Outside the block, nothing changed.
        for (i, (x, y)) in out.iter().zip(&start).enumerate() {
            let (r, c) = (i % ld, i / ld);
            if !(r0..r0 + bl).contains(&r) || !(c0..c0 + bl).contains(&c) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
    }

    /// Naive DFT oracle in the same convention.
    fn naive(samples: &[f64], h: usize) -> Vec<f64> {
        let n = samples.len();
        let mut c = vec![0.0; 2 * h + 1];
        for (i, s) in samples.iter().enumerate() {
            let tau = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            c[0] += s / n as f64;
            for k in 1..=h {
                c[2 * k - 1] += 2.0 * s * (k as f64 * tau).cos() / n as f64;
                c[2 * k] += 2.0 * s * (k as f64 * tau).sin() / n as f64;
            }
        }
        c
    }

    #[test]
    fn fft_matches_naive_dft_and_round_trips() {
        let mut seed = 7;
        for &(h, n) in &[(1, 3), (1, 4), (2, 5), (3, 7), (4, 16), (16, 256), (5, 11)] {
            let mut plan = AftPlan::new(1, h, n).unwrap();
            let signal: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
            let mut c = vec![0.0; 2 * h + 1];
            plan.to_freq(&signal, &mut c);
            let oracle = naive(&signal, h);
            for (x, y) in c.iter().zip(&oracle) {
                assert!((x - y).abs() < 1e-13, "h={h} n={n}: {x} vs {y}");
            }
            // A band-limited series survives the round trip exactly.
            let coeffs: Vec<f64> = (0..2 * h + 1).map(|_| lcg(&mut seed)).collect();
            let mut t = vec![0.0; n];
            plan.to_time(&coeffs, &mut t);
            for (i, ti) in t.iter().enumerate() {
                let tau = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                let mut v = coeffs[0];
                for k in 1..=h {
                    v += coeffs[2 * k - 1] * (k as f64 * tau).cos()
                        + coeffs[2 * k] * (k as f64 * tau).sin();
                }
                assert!((ti - v).abs() < 1e-13);
            }
            let mut back = vec![0.0; 2 * h + 1];
            plan.to_freq(&t, &mut back);
            for (x, y) in back.iter().zip(&coeffs) {
                assert!((x - y).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn rejects_aliasing_and_empty_plans() {
        assert!(matches!(
            AftPlan::new(2, 4, 8),
            Err(HbError::InvalidParameter { field, .. }) if field == "samples"
        ));
        assert!(AftPlan::new(2, 0, 8).is_err());
        assert!(AftPlan::new(0, 1, 8).is_err());
        assert!(AftPlan::new(2, 4, 9).is_ok());
    }
}
