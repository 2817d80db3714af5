//! Time-domain integration of any [`hb_core::System`]
//! `M q'' + (C + Omega G) q' + K q + f(q, q', phi) = f_ex(phi) + Omega^2 f_2(phi)`,
//! `phi = Omega t`, in the shared first-order form of [`hb_core::first_order`]
//! (`y = (q, q')`, the same `A(t)` as the stability layer):
//!
//! * fixed-step classical RK4 ([`Simulator::rk4`]) and the adaptive Dormand-Prince 5(4) pair
//!   with the standard error control ([`Simulator::dopri`]);
//! * stroboscopic Poincare samples once per period of the equations
//!   (`T_vc = phase_period / Omega`, one ball passage for the bearing) and the largest Lyapunov
//!   exponent from the variational equation `d' = A(t) d` integrated alongside, renormalised
//!   once per period (Benettin et al. 1980; Wolf et al. 1985) ([`Simulator::poincare`]);
//! * the amplitude spectrum of a sampled steady response ([`amplitude_spectrum`]) and the kind of
//!   motion from the Poincare points ([`classify`]).
//!
//! References: E. Hairer, S. P. Norsett, G. Wanner, *Solving Ordinary Differential Equations I*,
//! Springer 1993, II.4-II.5 (Dormand-Prince); G. Benettin et al., Meccanica 15 (1980).

use hb_core::first_order::FirstOrder;
use hb_core::System;

/// Errors of the time integration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is out of range.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    InvalidParameter {
        /// Setting name.
        field: &'static str,
        /// Value given.
        value: String,
        /// Allowed range.
        allowed: &'static str,
    },
    /// The state became non-finite.
    #[error("integration diverged at Omega = {omega} rad/s, t = {t} s (non-finite state)")]
    Diverged {
        /// Cage speed (rad/s).
        omega: f64,
        /// Time reached (s).
        t: f64,
    },
    /// The adaptive step fell below its minimum.
    #[error("adaptive step too small at Omega = {omega} rad/s, t = {t} s (h = {h:.3e} s)")]
    StepTooSmall {
        /// Cage speed (rad/s).
        omega: f64,
        /// Time reached (s).
        t: f64,
        /// Step size (s).
        h: f64,
    },
}

fn positive_count(field: &'static str, v: usize) -> Result<(), SimError> {
    if v == 0 {
        Err(SimError::InvalidParameter {
            field,
            value: "0".into(),
            allowed: "an integer >= 1",
        })
    } else {
        Ok(())
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            field,
            value: v.to_string(),
            allowed: "a finite number > 0",
        })
    }
}

/// Statistics of an adaptive integration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DopriStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

/// The result of a stroboscopic run.
#[derive(Debug, Clone, PartialEq)]
pub struct Poincare {
    /// State `(q, q')` at `t = t0 + k T` for each sampled period `k = 1..`.
    pub points: Vec<Vec<f64>>,
    /// Largest Lyapunov exponent (1/s) over the sampled periods.
    pub lyapunov: f64,
    /// dof-0 displacement at every step of the sampled periods (for spectra).
    pub samples: Vec<f64>,
    /// All displacements at every step of the sampled periods, `ndof` per step.
    pub trace: Vec<f64>,
    /// The final state.
    pub state: Vec<f64>,
    /// Time at the end (s).
    pub t: f64,
}

/// Kinds of steady motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Periodic with the given number of periods of the equations.
    Periodic(usize),
    /// Bounded, not periodic, largest Lyapunov exponent not positive.
    QuasiPeriodic,
    /// Positive largest Lyapunov exponent.
    Chaotic,
}

impl Motion {
    /// Label: `period-1`, `period-2`, ..., `quasi-periodic`, `chaotic`.
    pub fn label(&self) -> String {
        match self {
            Motion::Periodic(p) => format!("period-{p}"),
            Motion::QuasiPeriodic => "quasi-periodic".into(),
            Motion::Chaotic => "chaotic".into(),
        }
    }
}

/// The kind of motion from Poincare points: the smallest `p` in 1, 2, 3, 4, 6, 8, 16 with
/// `|P_k - P_{k+p}| <= rtol * max|P|` for all `k`; otherwise chaotic when the Lyapunov exponent
/// per period `lyapunov * period` exceeds `1e-3`, else quasi-periodic.
pub fn classify(points: &[Vec<f64>], lyapunov_per_period: f64, rtol: f64) -> Motion {
    let scale = points
        .iter()
        .flatten()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    for p in [1, 2, 3, 4, 6, 8, 16] {
        if points.len() > 2 * p
            && (0..points.len() - p).all(|k| {
                points[k]
                    .iter()
                    .zip(&points[k + p])
                    .all(|(a, b)| (a - b).abs() <= rtol * scale)
            })
        {
            return Motion::Periodic(p);
        }
    }
    if lyapunov_per_period > 1e-3 {
        Motion::Chaotic
    } else {
        Motion::QuasiPeriodic
    }
}

/// Amplitude spectrum of `x` sampled with step `dt`: `(angular frequency (rad/s), amplitude)`
/// for the non-negative frequencies, mean removed, one-sided amplitudes (a pure
/// `a cos(w t)` on an exact number of periods gives `a` at `w`).
pub fn amplitude_spectrum(x: &[f64], dt: f64) -> Vec<(f64, f64)> {
    let n = x.len();
    if n < 2 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut input: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut out = fft.make_output_vec();
    fft.process(&mut input, &mut out)
        .expect("lengths fixed by the plan");
    let dw = std::f64::consts::TAU / (n as f64 * dt);
    out.iter()
        .enumerate()
        .map(|(k, z)| {
            let scale = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                1.0
            } else {
                2.0
            };
            (k as f64 * dw, scale * z.norm() / n as f64)
        })
        .collect()
}

/// A time integrator for one system at one cage speed, with its scratch.
#[derive(Debug, Clone)]
pub struct Simulator<'a, S: System> {
    system: &'a S,
    omega: f64,
    n: usize,
    form: FirstOrder<'a, S>,
    a21: Vec<f64>,
    a22: Vec<f64>,
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
}

impl<'a, S: System> Simulator<'a, S> {
    /// An integrator for `system` at cage speed `omega`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] when `omega` is not finite and positive or the mass
    /// matrix is singular.
    pub fn new(system: &'a S, omega: f64) -> Result<Self, SimError> {
        positive("omega", omega)?;
        let n = system.ndof();
        let form = FirstOrder::new(system, omega).map_err(|_| SimError::InvalidParameter {
            field: "mass",
            value: "singular".into(),
            allowed: "an invertible mass matrix",
        })?;
        let w = || vec![0.0; 4 * n];
        Ok(Self {
            system,
            omega,
            n,
            form,
            a21: vec![0.0; n * n],
            a22: vec![0.0; n * n],
            k: [w(), w(), w(), w(), w(), w(), w()],
            tmp: w(),
        })
    }

    /// Period of the equations in time, `phase_period / Omega` (s).
    pub fn period(&self) -> f64 {
        self.system.phase_period() / self.omega
    }

    /// State length `2n` (positions, then velocities).
    pub fn state_len(&self) -> usize {
        2 * self.n
    }

    /// `y' = F(t, y)` of the shared first-order form ([`hb_core::first_order`]); with
    /// `variational`, `y` carries `2n` more entries `d` and `d' = A d`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64], variational: bool) {
        let n = self.n;
        let (q, qd) = (&y[..n], &y[n..2 * n]);
        let phi = self.omega * t;
        dy[..n].copy_from_slice(qd);
        self.form
            .acceleration(phi, q, qd, &mut dy[n..2 * n], variational);
        if variational {
            self.form.a_blocks(&mut self.a21, &mut self.a22);
            let (dq, dv) = (&y[2 * n..3 * n], &y[3 * n..4 * n]);
            for i in 0..n {
                dy[2 * n + i] = dv[i];
                let mut acc = 0.0;
                for l in 0..n {
                    acc += self.a21[i * n + l] * dq[l] + self.a22[i * n + l] * dv[l];
                }
                dy[3 * n + i] = acc;
            }
        }
    }

    /// One classical RK4 step of size `h` from `(t, y)` (in place).
    fn rk4_step(&mut self, t: f64, y: &mut [f64], h: f64, variational: bool) {
        let len = y.len();
        let mut k = std::mem::take(&mut self.k);
        let mut tmp = std::mem::take(&mut self.tmp);
        self.rhs(t, y, &mut k[0][..len], variational);
        for i in 0..len {
            tmp[i] = y[i] + 0.5 * h * k[0][i];
        }
        self.rhs(t + 0.5 * h, &tmp[..len], &mut k[1][..len], variational);
        for i in 0..len {
            tmp[i] = y[i] + 0.5 * h * k[1][i];
        }
        self.rhs(t + 0.5 * h, &tmp[..len], &mut k[2][..len], variational);
        for i in 0..len {
            tmp[i] = y[i] + h * k[2][i];
        }
        self.rhs(t + h, &tmp[..len], &mut k[3][..len], variational);
        for i in 0..len {
            y[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        self.k = k;
        self.tmp = tmp;
    }

    /// `steps` fixed RK4 steps of size `h` from `(t0, y)`; returns the final time.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for `h <= 0` or `steps == 0`; [`SimError::Diverged`].
    pub fn rk4(&mut self, t0: f64, y: &mut [f64], h: f64, steps: usize) -> Result<f64, SimError> {
        positive("step", h)?;
        positive_count("steps", steps)?;
        let mut t = t0;
        for _ in 0..steps {
            self.rk4_step(t, y, h, false);
            t += h;
            if !y.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
        }
        Ok(t)
    }

    /// Adaptive Dormand-Prince 5(4) from `t0` to `t1` with mixed error control
    /// `|err_i| <= atol + rtol |y_i|` (the 5th-order solution is propagated).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`], [`SimError::Diverged`], [`SimError::StepTooSmall`].
    pub fn dopri(
        &mut self,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        rtol: f64,
        atol: f64,
    ) -> Result<DopriStats, SimError> {
        positive("rtol", rtol)?;
        positive("atol", atol)?;
        positive("t1 - t0", t1 - t0)?;
        const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
        const A: [[f64; 6]; 7] = [
            [0.0; 6],
            [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
            [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
            [
                19372.0 / 6561.0,
                -25360.0 / 2187.0,
                64448.0 / 6561.0,
                -212.0 / 729.0,
                0.0,
                0.0,
            ],
            [
                9017.0 / 3168.0,
                -355.0 / 33.0,
                46732.0 / 5247.0,
                49.0 / 176.0,
                -5103.0 / 18656.0,
                0.0,
            ],
            [
                35.0 / 384.0,
                0.0,
                500.0 / 1113.0,
                125.0 / 192.0,
                -2187.0 / 6784.0,
                11.0 / 84.0,
            ],
        ];
        const E: [f64; 7] = [
            71.0 / 57600.0,
            0.0,
            -71.0 / 16695.0,
            71.0 / 1920.0,
            -17253.0 / 339200.0,
            22.0 / 525.0,
            -1.0 / 40.0,
        ];
        let len = y.len();
        let mut k = std::mem::take(&mut self.k);
        let mut tmp = std::mem::take(&mut self.tmp);
        let mut stats = DopriStats::default();
        let mut t = t0;
        let mut h = (t1 - t0).min(self.period() / 64.0);
        let h_min = 1e-14 * (t1 - t0).abs().max(t0.abs());
        self.rhs(t, y, &mut k[0][..len], false);
        let result = loop {
            if t >= t1 {
                break Ok(stats);
            }
            h = h.min(t1 - t);
            for s in 1..7 {
                for i in 0..len {
                    let mut acc = y[i];
                    for (j, a) in A[s].iter().enumerate().take(s) {
                        acc += h * a * k[j][i];
                    }
                    tmp[i] = acc;
                }
                self.rhs(t + C[s] * h, &tmp[..len], &mut k[s][..len], false);
            }
            // tmp holds the 5th-order solution (stage 7 is evaluated there: FSAL).
            let mut err = 0.0_f64;
            for i in 0..len {
                let mut e = 0.0;
                for (j, ej) in E.iter().enumerate() {
                    e += h * ej * k[j][i];
                }
                let sc = atol + rtol * y[i].abs().max(tmp[i].abs());
                err = err.max((e / sc).abs());
            }
            if !err.is_finite() {
                break Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
            if err <= 1.0 {
                t += h;
                y[..len].copy_from_slice(&tmp[..len]);
                k.swap(0, 6);
                stats.accepted += 1;
            } else {
                stats.rejected += 1;
            }
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            h *= factor;
            if h < h_min {
                break Err(SimError::StepTooSmall {
                    omega: self.omega,
                    t,
                    h,
                });
            }
        };
        self.k = k;
        self.tmp = tmp;
        result
    }

    /// Integrates from `(t0, y0)` with `steps_per_period` RK4 steps per period of the
    /// equations: `transient` periods to settle, then `sampled` periods whose end states are
    /// the Poincare points. The variational equation runs alongside (started along `(1, 1, ...)`
    /// and renormalised every period); its growth over the sampled periods gives the largest
    /// Lyapunov exponent.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for zero counts; [`SimError::Diverged`].
    pub fn poincare(
        &mut self,
        t0: f64,
        y0: &[f64],
        steps_per_period: usize,
        transient: usize,
        sampled: usize,
    ) -> Result<Poincare, SimError> {
        positive_count("steps_per_period", steps_per_period)?;
        positive_count("sampled periods", sampled)?;
        let n2 = 2 * self.n;
        let mut y = vec![0.0; 2 * n2];
        y[..n2].copy_from_slice(y0);
        let d0 = 1.0 / (n2 as f64).sqrt();
        y[n2..].iter_mut().for_each(|v| *v = d0);
        // Scale of the perturbation: positions and velocities in the state's own units.
        let period = self.period();
        let h = period / steps_per_period as f64;
        let mut t = t0;
        let (mut log_sum, mut points, mut samples, mut trace) =
            (0.0, Vec::with_capacity(sampled), Vec::new(), Vec::new());
        for p in 0..transient + sampled {
            for _ in 0..steps_per_period {
                self.rk4_step(t, &mut y, h, true);
                t += h;
                if p >= transient {
                    samples.push(y[0]);
                    trace.extend_from_slice(&y[..self.n]);
                }
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
            // Norm with the displacements weighted by w_ref = 2 pi / T so that metres and
            // metres per second count alike (any norm gives the same exponent in the limit;
            // a balanced one fluctuates less over a finite run).
            let n = self.n;
            let w_ref = std::f64::consts::TAU / period;
            let norm = (y[n2..n2 + n]
                .iter()
                .map(|v| (w_ref * v).powi(2))
                .sum::<f64>()
                + y[n2 + n..].iter().map(|v| v * v).sum::<f64>())
            .sqrt();
            if norm == 0.0 || !norm.is_finite() {
                return Err(SimError::Diverged {
                    omega: self.omega,
                    t,
                });
            }
            y[n2..].iter_mut().for_each(|v| *v /= norm);
            if p >= transient {
                log_sum += norm.ln();
                points.push(y[..n2].to_vec());
            }
        }
        Ok(Poincare {
            points,
            lyapunov: log_sum / (sampled as f64 * period),
            samples,
            trace,
            state: y[..n2].to_vec(),
            t,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hb_core::models::{Duffing, DuffingParams};

    fn linear(c: f64) -> Duffing {
        Duffing::new(DuffingParams {
            mass: 1.0,
            damping: c,
            stiffness: 4.0,
            cubic: 0.0,
            force: 0.0,
        })
        .unwrap()
    }

    /// Free damped oscillator `x'' + c x' + 4 x = 0`, `x(0) = 1`, `x'(0) = 0`, in closed form.
    fn exact(c: f64, t: f64) -> f64 {
        let a = c / 2.0;
        let wd = (4.0 - a * a).sqrt();
        (-a * t).exp() * ((wd * t).cos() + a / wd * (wd * t).sin())
    }

    /// RK4's global error falls as h^4 on the linear oscillator (fitted slope).
    #[test]
    fn rk4_is_fourth_order() {
        let sys = linear(0.3);
        let mut sim = Simulator::new(&sys, 1.0).unwrap();
        let t1 = 5.0;
        let pts: Vec<(f64, f64)> = [50usize, 100, 200, 400]
            .iter()
            .map(|&n| {
                let mut y = vec![1.0, 0.0];
                sim.rk4(0.0, &mut y, t1 / n as f64, n).unwrap();
                (t1 / n as f64, (y[0] - exact(0.3, t1)).abs())
            })
            .collect();
        let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
        for &(h, e) in &pts {
            let (lx, ly) = (h.ln(), e.ln());
            sx += lx;
            sy += ly;
            sxx += lx * lx;
            sxy += lx * ly;
        }
        let slope = (4.0 * sxy - sx * sy) / (4.0 * sxx - sx * sx);
        assert!((slope - 4.0).abs() < 0.15, "order {slope}: {pts:?}");
    }

    #[test]
    fn dopri_meets_its_tolerance() {
        let sys = linear(0.3);
        let mut sim = Simulator::new(&sys, 1.0).unwrap();
        let mut y = vec![1.0, 0.0];
        let st = sim.dopri(0.0, 5.0, &mut y, 1e-10, 1e-12).unwrap();
        assert!(
            (y[0] - exact(0.3, 5.0)).abs() < 1e-8,
            "{} vs {}",
            y[0],
            exact(0.3, 5.0)
        );
        assert!(st.accepted > 10 && st.accepted < 2000, "{st:?}");
    }

    /// The largest Lyapunov exponent of a damped linear oscillator is the real part of its
    /// eigenvalues, -c/(2m).
    #[test]
    fn lyapunov_of_a_damped_linear_oscillator() {
        let c = 0.1;
        let sys = linear(c);
        let mut sim = Simulator::new(&sys, 1.0).unwrap();
        let p = sim.poincare(0.0, &[1.0, 0.0], 64, 10, 2000).unwrap();
        assert!(
            (p.lyapunov + c / 2.0).abs() < 1e-3,
            "{} vs {}",
            p.lyapunov,
            -c / 2.0
        );
    }

    #[test]
    fn spectrum_and_classification() {
        let dt = 0.01;
        let x: Vec<f64> = (0..1000)
            .map(|i| 0.7 * (2.0 * std::f64::consts::PI * 3.0 * i as f64 * dt).cos())
            .collect();
        let s = amplitude_spectrum(&x, dt);
        let peak = s
            .iter()
            .cloned()
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            (peak.0 - 2.0 * std::f64::consts::PI * 3.0).abs() < 1e-9
                && (peak.1 - 0.7).abs() < 1e-12
        );
        let p2: Vec<Vec<f64>> = (0..10)
            .map(|k| vec![if k % 2 == 0 { 1.0 } else { 2.0 }])
            .collect();
        assert_eq!(classify(&p2, 0.0, 1e-9), Motion::Periodic(2));
        let q: Vec<Vec<f64>> = (0..50).map(|k| vec![(k as f64 * 0.7).sin()]).collect();
        assert_eq!(classify(&q, 0.0, 1e-9), Motion::QuasiPeriodic);
        assert_eq!(classify(&q, 0.1, 1e-9), Motion::Chaotic);
    }

    #[test]
    fn bad_settings_and_divergence_are_errors() {
        let sys = linear(0.3);
        assert!(matches!(
            Simulator::new(&sys, 0.0),
            Err(SimError::InvalidParameter { field: "omega", .. })
        ));
        let mut sim = Simulator::new(&sys, 1.0).unwrap();
        let mut y = vec![1.0, 0.0];
        assert!(matches!(
            sim.rk4(0.0, &mut y, -0.1, 10),
            Err(SimError::InvalidParameter { field: "step", .. })
        ));
        assert!(matches!(
            sim.rk4(0.0, &mut y, 0.1, 0),
            Err(SimError::InvalidParameter { field: "steps", .. })
        ));
        assert!(matches!(
            sim.poincare(0.0, &[1.0, 0.0], 0, 1, 1),
            Err(SimError::InvalidParameter { .. })
        ));
        assert!(matches!(
            sim.poincare(0.0, &[1.0, 0.0], 8, 1, 0),
            Err(SimError::InvalidParameter { .. })
        ));
        // A step far beyond RK4's stability limit blows up: an error naming the speed.
        let mut y = vec![1.0, 0.0];
        match sim.rk4(0.0, &mut y, 50.0, 400) {
            Err(SimError::Diverged { omega, .. }) => assert_eq!(omega, 1.0),
            other => panic!("{other:?}"),
        }
    }
}
