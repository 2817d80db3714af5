//! A periodic orbit as a truncated Fourier series, evaluated at any time.

use crate::aft::Layout;

/// A period-`nu` orbit: harmonic coefficients in the [`Layout`] convention at the excitation frequency `omega`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Orbit {
    /// The excitation frequency `Omega` (rad/s).
    pub omega: f64,
    /// Period `nu` in units of the equations' period.
    pub period: usize,
    /// Coefficient layout.
    pub layout: Layout,
    /// Coefficients `P` (m).
    pub coeffs: Vec<f64>,
    /// `omega_f = rho * Omega`.
    pub rho: f64,
}

impl Orbit {
    /// The fundamental `omega_f` (rad/s).
    pub fn omega_f(&self) -> f64 {
        self.rho * self.omega
    }
    /// The orbit's period in seconds, `2 pi / omega_f`.
    pub fn duration(&self) -> f64 {
        std::f64::consts::TAU / self.omega_f()
    }
    /// Mean of `dof`.
    pub fn mean(&self, dof: usize) -> f64 {
        self.coeffs[self.layout.mean(dof)]
    }
    /// Cosine coefficients of `dof`, harmonics `1..=H`.
    pub fn cos(&self, dof: usize) -> Vec<f64> {
        (1..=self.layout.harmonics)
            .map(|k| self.coeffs[self.layout.cos(dof, k)])
            .collect()
    }
    /// Sine coefficients of `dof`, harmonics `1..=H`.
    pub fn sin(&self, dof: usize) -> Vec<f64> {
        (1..=self.layout.harmonics)
            .map(|k| self.coeffs[self.layout.sin(dof, k)])
            .collect()
    }

    /// Position `q(t)` and velocity `q'(t)` at time `t` (s).
    ///
    /// # Panics
    /// If `q` or `qd` is shorter than `ndof`.
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64]) {
        self.eval_dofs::<true>(t, 0..self.layout.ndof, q, qd);
    }

    /// `q(t)` alone (the same values as [`Orbit::eval`], without the velocities' cost).
    pub fn eval_positions(&self, t: f64, q: &mut [f64]) {
        self.eval_dofs::<false>(t, 0..self.layout.ndof, q, &mut []);
    }

    /// `q_dof(t)` alone (the same arithmetic as [`Orbit::eval`]).
    pub fn position(&self, dof: usize, t: f64) -> f64 {
        let (mut q, mut qd) = ([0.0], [0.0]);
        self.eval_dofs::<false>(t, dof..dof + 1, &mut q, &mut qd);
        q[0]
    }

    /// [`Orbit::eval`] for the dofs `dofs` only, written from index 0 of `q` and (with `VEL`)
    /// `qd`.
    fn eval_dofs<const VEL: bool>(
        &self,
        t: f64,
        dofs: std::ops::Range<usize>,
        q: &mut [f64],
        qd: &mut [f64],
    ) {
        let wf = self.omega_f();
        let (s1, c1) = (wf * t).sin_cos();
        let h = self.layout.harmonics;
        let block = self.layout.block();
        // Four interleaved angle-addition chains (harmonics k, k+1, k+2, k+3, each advanced by
        // 4 wt per group) keep the recurrence's dependency chain short.
        let (c2, s2) = (c1 * c1 - s1 * s1, 2.0 * c1 * s1);
        let (c3, s3) = (c2 * c1 - s2 * s1, s2 * c1 + c2 * s1);
        let (c4, s4) = (c2 * c2 - s2 * s2, 2.0 * c2 * s2);
        let mut cs = [(c1, s1), (c2, s2), (c3, s3), (c4, s4)];
        let (first, count) = (dofs.start, dofs.len());
        for i in 0..count {
            q[i] = self.coeffs[(first + i) * block];
            if VEL {
                qd[i] = 0.0;
            }
        }
        let rows = self.coeffs[first * block..(first + count) * block].chunks_exact(block);
        let mut k = 1;
        // Whole groups of four harmonics, each dof's eight coefficients at once (the same
        // terms in the same order as harmonic by harmonic below).
        while k + 3 <= h {
            for (i, row) in rows.clone().enumerate() {
                let c: &[f64; 8] = row[2 * k - 1..2 * k + 7]
                    .try_into()
                    .expect("four harmonics");
                let mut v = q[i];
                for (j, &(ck, sk)) in cs.iter().enumerate() {
                    v += c[2 * j] * ck + c[2 * j + 1] * sk;
                }
                q[i] = v;
                if VEL {
                    let mut v = qd[i];
                    for (j, &(ck, sk)) in cs.iter().enumerate() {
                        let (a, b) = (c[2 * j], c[2 * j + 1]);
                        v += (k + j) as f64 * (b * ck - a * sk);
                    }
                    qd[i] = v;
                }
            }
            for x in cs.iter_mut() {
                *x = (x.0 * c4 - x.1 * s4, x.1 * c4 + x.0 * s4);
            }
            k += 4;
        }
        while k <= h {
            for (j, &(ck, sk)) in cs.iter().enumerate() {
                let kk = k + j;
                if kk > h {
                    break;
                }
                for i in 0..count {
                    let base = (first + i) * block + 2 * kk - 1;
                    let (a, b) = (self.coeffs[base], self.coeffs[base + 1]);
                    q[i] += a * ck + b * sk;
                    if VEL {
                        qd[i] += kk as f64 * (b * ck - a * sk);
                    }
                }
            }
            for x in cs.iter_mut() {
                *x = (x.0 * c4 - x.1 * s4, x.1 * c4 + x.0 * s4);
            }
            k += 4;
        }
        if VEL {
            for v in qd.iter_mut().take(count) {
                *v *= wf;
            }
        }
    }

    /// The maximum of `q_dof(t)` over one period: a fine grid, then parabolic refinement.
    pub fn peak(&self, dof: usize) -> f64 {
        self.extreme(dof, 1.0)
    }

    /// `(min, max)` of every dof over one period: one scan of the series at `64 max(H, 8)`
    /// times for all dofs together, then a golden-section refinement per dof and side (the
    /// same values as [`Orbit::peak`] and [`Orbit::trough`], at a fraction of the cost).
    ///
    /// The scan is one inverse FFT per dof; the values at the best samples are evaluated again
    /// by the series, as [`Orbit::peak`] does.
    pub fn extremes(&self) -> Vec<(f64, f64)> {
        let nd = self.layout.ndof;
        let n = 64 * self.layout.harmonics.max(8);
        let dt = self.duration() / n as f64;
        let bl = self.layout.block();
        let mut plan = crate::AftPlan::new(1, self.layout.harmonics, n)
            .expect("64 max(H, 8) samples exceed 2H");
        let mut values = vec![0.0; n];
        (0..nd)
            .map(|d| {
                plan.to_time(&self.coeffs[d * bl..(d + 1) * bl], &mut values);
                let (mut ilo, mut ihi) = (0, 0);
                for (i, v) in values.iter().enumerate() {
                    if *v < values[ilo] {
                        ilo = i;
                    }
                    if *v > values[ihi] {
                        ihi = i;
                    }
                }
                let (lo, hi) = (
                    self.position(d, ilo as f64 * dt),
                    self.position(d, ihi as f64 * dt),
                );
                (
                    -self.refine(d, -1.0, -lo, ilo, dt),
                    self.refine(d, 1.0, hi, ihi, dt),
                )
            })
            .collect()
    }

    /// Minimum of `q_dof(t)` over one period (as [`Orbit::peak`] of `-q`).
    pub fn trough(&self, dof: usize) -> f64 {
        -self.extreme(dof, -1.0)
    }

    fn extreme(&self, dof: usize, sign: f64) -> f64 {
        let n = 64 * self.layout.harmonics.max(8);
        let dt = self.duration() / n as f64;
        let at = |t: f64| sign * self.position(dof, t);
        let (mut best, mut ibest) = (f64::NEG_INFINITY, 0);
        for i in 0..n {
            let v = at(i as f64 * dt);
            if v > best {
                best = v;
                ibest = i;
            }
        }
        self.refine(dof, sign, best, ibest, dt)
    }

    /// Golden-section refinement of `max sign q_dof` around the sample `ibest` of value `best`.
    fn refine(&self, dof: usize, sign: f64, best: f64, ibest: usize, dt: f64) -> f64 {
        let at = |t: f64| sign * self.position(dof, t);
        let bracket = ((ibest as f64 - 1.0) * dt, (ibest as f64 + 1.0) * dt);
        let [(_, f1), (_, f2)] = crate::roots::golden_max(at, bracket, 60, |_, _, _, _, _| false);
        best.max(f1).max(f2)
    }

    /// The same orbit seen as one of period `r nu`: `r H` harmonics of `omega_f / r`, harmonic
    /// `k` moved to `r k`, the others zero.
    ///
    /// # Panics
    /// If `r == 0`.
    pub fn repeated(&self, r: usize) -> Orbit {
        assert!(r >= 1, "repetition factor");
        let lay = Layout {
            ndof: self.layout.ndof,
            harmonics: r * self.layout.harmonics,
        };
        let mut coeffs = vec![0.0; lay.len()];
        for d in 0..lay.ndof {
            coeffs[lay.mean(d)] = self.coeffs[self.layout.mean(d)];
            for k in 1..=self.layout.harmonics {
                coeffs[lay.cos(d, r * k)] = self.coeffs[self.layout.cos(d, k)];
                coeffs[lay.sin(d, r * k)] = self.coeffs[self.layout.sin(d, k)];
            }
        }
        Orbit {
            omega: self.omega,
            period: r * self.period,
            layout: lay,
            coeffs,
            rho: self.rho / r as f64,
        }
    }

    /// For an orbit of even period: chooses, of the two copies shifted by half the period, the
    /// one whose first-harmonic cosine of dof 0 is `<= 0` (odd harmonics change sign).
    pub fn canonical_phase(&mut self) {
        if self.period.is_multiple_of(2) {
            flip_odd_if_positive(self.layout, &mut self.coeffs);
        }
    }
}

pub use crate::layout::flip_odd_if_positive;

#[cfg(test)]
mod tests {
    use super::*;

    /// The fast evaluation agrees with direct trigonometric sums, short and long series.
    #[test]
    fn eval_matches_direct_sums() {
        for h in [1usize, 2, 3, 16, 33, 300] {
            let layout = Layout {
                ndof: 2,
                harmonics: h,
            };
            let coeffs: Vec<f64> = (0..layout.len())
                .map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5)
                .collect();
            let o = Orbit {
                omega: 3.0,
                period: 1,
                layout,
                coeffs,
                rho: 1.7,
            };
            for &t in &[0.0, 0.31, 2.9, 11.0] {
                let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
                o.eval(t, &mut q, &mut qd);
                let wf = o.omega_f();
                for d in 0..2 {
                    let (mut x, mut v) = (o.coeffs[layout.mean(d)], 0.0);
                    for k in 1..=h {
                        let (a, b) = (o.coeffs[layout.cos(d, k)], o.coeffs[layout.sin(d, k)]);
                        let ph = k as f64 * wf * t;
                        x += a * ph.cos() + b * ph.sin();
                        v += k as f64 * wf * (b * ph.cos() - a * ph.sin());
                    }
                    assert!(
                        (q[d] - x).abs() < 1e-11 * (h as f64),
                        "h={h} t={t}: {} vs {x}",
                        q[d]
                    );
                    assert!(
                        (qd[d] - v).abs() < 1e-11 * (h * h) as f64 * wf,
                        "h={h} t={t}: {} vs {v}",
                        qd[d]
                    );
                }
            }
        }
    }
}
