//! PD and NS curves as the zero set of a Floquet test function: the test functions and
//! the curve problem.

use super::*;

/// Which Floquet condition a [`FloquetCurve`] follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloquetCondition {
    /// A real multiplier at `-1`: `psi = det(M + I)` (`pd_test`).
    PeriodDoubling,
    /// A pair of multipliers whose product is 1: a complex pair on the unit circle, or a real
    /// pair `mu, 1/mu` (a neutral saddle, beyond a 1:1 or 1:2 resonance): `psi = mu1 mu2 - 1`
    /// (`ns_test`).
    NeimarkSacker,
}

/// Multipliers with `|Im| <= REAL` are real to the tests of [`FloquetCurve`] (a double
/// multiplier, at a 1:1 or 1:2 resonance, comes out of the eigenvalue solver as a pair with
/// an imaginary part of the order of the square root of its error).
pub(super) const REAL: f64 = 1e-6;

/// The multipliers' scatter between nearby orbits (each solved by Newton to its tolerance),
/// about 1e-10 on the bearing's orbits whatever the Floquet method's own error estimate: the
/// floor of a Floquet curve's noise ([`FloquetCurve`]'s stall tolerance).
pub(super) const MULTIPLIER_NOISE: f64 = 1e-10;

/// The PD curve's test function, `det(M + I) = prod (mu_i + 1)`, with the critical pair: the
/// multiplier nearest `-1` and the next nearest (its conjugate when it is complex).
///
/// `det(M + I)` is smooth in `(Omega, p)` wherever `M` is, also where two multipliers meet at
/// `-1` (a 1:2 resonance, where each multiplier alone behaves like a square root and the
/// curve of `mu + 1 = 0` for the multiplier nearest `-1` has a kink); its zero set is the
/// same. `None` without multipliers.
pub(super) fn pd_test(
    values: &[nalgebra::Complex<f64>],
) -> Option<(f64, [nalgebra::Complex<f64>; 2])> {
    let pair = nearest_two(values, -1.0)?;
    Some((crate::branches::det_m_plus_i(values), pair))
}

/// The product of a pair of multipliers less one, `Re(mu1 mu2) - 1`: zero where the pair is a
/// double `+1` or `-1` (the two nearest +1 on a fold curve: a 1:1 resonance; the two nearest
/// -1 on a PD curve: a 1:2 resonance), and where the next nearest merely changes.
pub fn pair_product_less_one(pair: &[nalgebra::Complex<f64>; 2]) -> f64 {
    (pair[0] * pair[1]).re - 1.0
}

/// The two multipliers nearest `target` (the nearer first; a complex one's conjugate second),
/// or `None` when there are fewer than two.
pub fn nearest_two(
    values: &[nalgebra::Complex<f64>],
    target: f64,
) -> Option<[nalgebra::Complex<f64>; 2]> {
    let distance = |m: &nalgebra::Complex<f64>| (m - target).norm();
    let (i, first) = values
        .iter()
        .enumerate()
        .min_by(|a, b| distance(a.1).total_cmp(&distance(b.1)))?;
    if first.im.abs() > REAL {
        return Some([*first, first.conj()]);
    }
    let second = values
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != i)
        .map(|(_, m)| m)
        .min_by(|a, b| distance(a).total_cmp(&distance(b)))?;
    Some([*first, *second])
}

/// The NS curve's test function `psi = mu1 mu2 - 1` with its pair: the complex multiplier
/// (upper half plane) nearest the unit circle with its conjugate, or, where it is nearer
/// (in `|sqrt(mu1 mu2) - 1|`), a real pair of one sign within a factor `e^(1/2)` of the
/// circle.
///
/// `mu1 mu2` is the determinant of `M` on the pair's invariant plane, smooth through the
/// points where the pair meets on the real axis: the curve continues as a neutral saddle
/// beyond a 1:2 (at `-1`) or 1:1 (at `+1`) resonance, where `(mu1 + mu2) / 2` crosses `-1`
/// or `+1` ([`trace_floquet`] locates them there). `None` without such a pair.
pub(super) fn ns_test(
    values: &[nalgebra::Complex<f64>],
) -> Option<(f64, [nalgebra::Complex<f64>; 2])> {
    let complex = values
        .iter()
        .filter(|m| m.im > REAL)
        .min_by(|a, b| (a.norm() - 1.0).abs().total_cmp(&(b.norm() - 1.0).abs()))
        .map(|m| ((m.norm() - 1.0).abs(), m.norm_sqr(), [*m, m.conj()]));
    let real: Vec<f64> = values
        .iter()
        .filter(|m| m.im.abs() <= REAL && m.re.abs().ln().abs() < 0.5)
        .map(|m| m.re)
        .collect();
    let mut best = complex;
    for (i, a) in real.iter().enumerate() {
        for b in &real[i + 1..] {
            let q = a * b;
            if q > 0.0 && best.as_ref().is_none_or(|x| (q.sqrt() - 1.0).abs() < x.0) {
                let (big, small) = if a.abs() >= b.abs() { (a, b) } else { (b, a) };
                best = Some((
                    (q.sqrt() - 1.0).abs(),
                    q,
                    [
                        nalgebra::Complex::new(*big, 0.0),
                        nalgebra::Complex::new(*small, 0.0),
                    ],
                ));
            }
        }
    }
    best.map(|(_, q, pair)| (q - 1.0, pair))
}

/// A curve of PD or NS points as the zero set of one scalar function of `(Omega, p)`: at each
/// `(Omega, p)` the balance is solved by Newton (warm-started from the last orbit) and the
/// multipliers computed by the accurate method, and `psi` (`pd_test`, `ns_test`) has the
/// zero set of the test function `branches` locates its points on. An [`engine::Problem`] of
/// dimension 1 (unknown Omega, parameter p), its derivatives forward differences (steps a
/// tenth of `omega_step` in Omega and of `eps^(1/3) max(|p|, p_scale)` in p, shrunk where
/// `psi` curves strongly). The curve is exactly where one-parameter runs find their points, and the
/// engine passes its turning points.
pub struct FloquetCurve<S> {
    pub(super) condition: FloquetCondition,
    pub(super) hb: HarmonicBalance<S>,
    pub(super) build: Rebuild<S>,
    pub(super) at: f64,
    pub(super) p_scale: f64,
    pub(super) omega_step: f64,
    /// The last converged orbit's coefficients (the warm start).
    pub u: Vec<f64>,
    pub(super) stability: crate::stability::StabilitySettings,
    /// The last few kept evaluations, `(omega, p, psi, multiplier, orbit)`: the continuation
    /// asks for the same point several times (the corrector's last residual, the point, the
    /// warm start back on it after a location).
    pub(super) kept: Vec<Kept>,
    /// The last accepted point's orbit with its derivatives in Omega and p: every Newton
    /// solve starts from its linear prediction, which keeps it on the curve's own branch of
    /// orbits where another branch is near (close to a fold of the balance).
    pub(super) anchor: Option<Anchor>,
    /// The difference steps' scale (1, shrunk where psi curves within a step).
    pub(super) fd_scale: f64,
    /// The last Jacobian's `[Omega, p, psi, dpsi/dOmega, dpsi/dp]`: the next Jacobian's
    /// `psi`, after a Newton step, says how well the differences predicted it.
    pub(super) last_newton: Option<[f64; 5]>,
    /// The estimated error of the last Jacobian's `psi`.
    pub(super) last_noise: f64,
}

/// An orbit of a [`FloquetCurve`] with its tangents.
#[derive(Debug, Clone)]
pub(super) struct Anchor {
    pub(super) omega: f64,
    pub(super) p: f64,
    pub(super) u: Vec<f64>,
    pub(super) du_domega: Vec<f64>,
    pub(super) du_dp: Vec<f64>,
}

/// A kept evaluation of a [`FloquetCurve`].
#[derive(Debug, Clone)]
pub(super) struct Kept {
    pub(super) omega: f64,
    pub(super) p: f64,
    pub(super) found: Analysed,
}

/// One analysed orbit of a [`FloquetCurve`].
#[derive(Debug, Clone)]
pub(super) struct Analysed {
    pub(super) psi: f64,
    pub(super) multiplier: nalgebra::Complex<f64>,
    /// The critical pair (see [`pd_test`], [`ns_test`]).
    pub(super) pair: [nalgebra::Complex<f64>; 2],
    /// `psi`'s error from the multipliers' estimated error.
    pub(super) noise: f64,
    pub(super) u: Vec<f64>,
}

/// How many kept evaluations a [`FloquetCurve`] remembers.
pub(super) const KEPT: usize = 4;

impl<S: System + Clone> FloquetCurve<S> {
    /// The curve of `condition` for the orbits of `hb` (model `build(p0)`) from the orbit `u0`.
    ///
    /// # Errors
    /// The rebuild's error.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        condition: FloquetCondition,
        hb: HarmonicBalance<S>,
        build: Rebuild<S>,
        p0: f64,
        p_scale: f64,
        omega_step: f64,
        u0: &[f64],
        stability: crate::stability::StabilitySettings,
    ) -> Result<Self, ContError> {
        let mut c = Self {
            condition,
            hb,
            build,
            at: f64::NAN,
            p_scale,
            omega_step,
            u: u0.to_vec(),
            stability,
            kept: Vec::new(),
            anchor: None,
            fd_scale: 1.0,
            last_newton: None,
            last_noise: 0.0,
        };
        c.prepare(p0)?;
        Ok(c)
    }

    /// Makes the orbit `u` at `(omega, p)` (a solution) the start of every later Newton
    /// solve, with its derivatives `du/dOmega = -R_u^-1 R_Omega` and `du/dp = -R_u^-1 R_p`
    /// (`R_p` by central differences of the rebuilt model).
    ///
    /// # Errors
    /// The rebuild's error, or a singular `R_u` (a fold of the balance).
    pub fn anchor_at(&mut self, omega: f64, p: f64, u: &[f64]) -> Result<(), ContError> {
        let n = u.len();
        let hp = f64::EPSILON.cbrt() * p.abs().max(self.p_scale);
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        self.last_newton = None;
        self.prepare(p + hp)?;
        self.hb.residual(u, omega, &mut rp);
        self.prepare(p - hp)?;
        self.hb.residual(u, omega, &mut rm);
        self.prepare(p)?;
        let mut r = vec![0.0; n];
        let mut jac = DMatrix::zeros(n, n);
        let mut rw = vec![0.0; n];
        self.hb
            .residual_and_jacobian(u, omega, &mut r, &mut jac, &mut rw);
        let lu = hb_core::dense::Lu::new(jac);
        let mut rhs = DMatrix::zeros(n, 2);
        for i in 0..n {
            rhs[(i, 0)] = -rw[i];
            rhs[(i, 1)] = -(rp[i] - rm[i]) / (2.0 * hp);
        }
        let d = lu
            .solve_matrix(&rhs)
            .ok_or(ContError::Singular { lambda: p })?;
        self.anchor = Some(Anchor {
            omega,
            p,
            u: u.to_vec(),
            du_domega: d.column(0).iter().copied().collect(),
            du_dp: d.column(1).iter().copied().collect(),
        });
        Ok(())
    }

    pub(super) fn prepare(&mut self, p: f64) -> Result<(), HbError> {
        if self.at != p {
            let m = (self.build)(p)?;
            self.hb.set_system(m);
            self.at = p;
        }
        Ok(())
    }

    /// `psi` and the critical multiplier at `(omega, p)`, from the warm start `u` (updated to
    /// the converged orbit when `keep`).
    ///
    /// # Errors
    /// A Newton or Floquet failure; for an NS curve, no complex multiplier (the pair became
    /// real: a 1:1 or 1:2 resonance ends the curve).
    pub fn evaluate(
        &mut self,
        omega: f64,
        p: f64,
        keep: bool,
    ) -> Result<(f64, nalgebra::Complex<f64>), ContError> {
        self.analysed(omega, p, keep).map(|a| (a.psi, a.multiplier))
    }

    /// [`evaluate`](Self::evaluate) with the error estimate and the orbit, from the kept
    /// evaluations when `(omega, p)` is one of them.
    pub(super) fn analysed(
        &mut self,
        omega: f64,
        p: f64,
        keep: bool,
    ) -> Result<Analysed, ContError> {
        if let Some(k) = self.kept.iter().find(|k| k.omega == omega && k.p == p) {
            let found = k.found.clone();
            if keep {
                self.u.clone_from(&found.u);
            }
            return Ok(found);
        }
        let found = self.analyse(omega, p);
        if let Err(e) = &found {
            log::debug!("Floquet curve at Omega = {omega}, p = {p}: {e}");
        }
        let found = found?;
        if keep {
            if self.kept.len() == KEPT {
                self.kept.remove(0);
            }
            self.kept.push(Kept {
                omega,
                p,
                found: found.clone(),
            });
            self.u.clone_from(&found.u);
        }
        Ok(found)
    }

    /// The number of switching instants (contacts gained or lost) along the orbit `u` at
    /// `(omega, p)`, with the event-driven AFT; `None` with the sampled one or where the
    /// model does not rebuild.
    pub fn switching_instants(&mut self, omega: f64, p: f64, u: &[f64]) -> Option<usize> {
        self.prepare(p).ok()?;
        let mut r = vec![0.0; u.len()];
        self.hb.residual(u, omega, &mut r);
        self.hb.event_quadrature().map(|(e, _)| e.len())
    }

    /// The orbit at `(omega, p)` (solved from the warm start; empty where that fails).
    pub fn orbit_at(&mut self, omega: f64, p: f64) -> Vec<f64> {
        self.analysed(omega, p, false)
            .map(|a| a.u)
            .unwrap_or_default()
    }

    /// The corrector's residual at `(omega, p)`: `psi` (NaN where it fails).
    pub(super) fn residual_at(&mut self, omega: f64, p: f64) -> f64 {
        self.evaluate(omega, p, true).map_or(f64::NAN, |x| x.0)
    }

    /// The radius (scaled by `scales`, the continuation's `(u_scale, lambda_scale)`) of the
    /// circle on which [`trace_floquet`] finds the curve again beyond a kink at `p`: ten
    /// times the larger of [`kink`](Self::kink)'s difference steps, within which the kink
    /// lies.
    pub(super) fn kink_radius(&self, p: f64, scales: (f64, f64)) -> f64 {
        let (h, hp) = self.kink_steps(p);
        10.0 * (h / scales.0).max(hp / scales.1)
    }

    /// [`kink`](Self::kink)'s difference steps in Omega and p: a tenth of the central
    /// differences' (the corrector's forward differences before any shrinking).
    pub(super) fn kink_steps(&self, p: f64) -> (f64, f64) {
        (
            0.1 * self.omega_step,
            0.1 * f64::EPSILON.cbrt() * p.abs().max(self.p_scale),
        )
    }

    /// The corrector's forward-difference steps in Omega and p: [`kink_steps`](Self::kink_steps)
    /// scaled by `fd_scale`.
    pub(super) fn difference_steps(&self, p: f64) -> (f64, f64) {
        let (h, hp) = self.kink_steps(p);
        (h * self.fd_scale, hp * self.fd_scale)
    }

    /// The larger relative difference of `psi`'s one-sided slopes at `(omega, p)` in Omega and
    /// in p, over the corrector's difference steps, when it exceeds a tenth (a kink within a
    /// step, where the differences are no derivative); `None` otherwise or when an analysis
    /// fails.
    pub fn kink(&mut self, omega: f64, p: f64) -> Option<f64> {
        self.kink_within(omega, p, 1.0)
    }

    /// [`kink`](Self::kink) with its difference steps scaled by `scale`.
    pub(super) fn kink_within(&mut self, omega: f64, p: f64, scale: f64) -> Option<f64> {
        let (h, hp) = self.kink_steps(p);
        let (h, hp) = (scale * h, scale * hp);
        let mut at = |w: f64, q: f64| self.evaluate(w, q, false).ok().map(|x| x.0);
        let mid = at(omega, p)?;
        let (wm, wp) = (at(omega - h, p)?, at(omega + h, p)?);
        let (pm, pp) = (at(omega, p - hp)?, at(omega, p + hp)?);
        let jump = |m: f64, pl: f64, step: f64| {
            let (back, fwd) = ((mid - m) / step, (pl - mid) / step);
            (fwd - back).abs() / fwd.abs().max(back.abs())
        };
        let j = jump(wm, wp, h).max(jump(pm, pp, hp));
        (j > 0.1).then_some(j)
    }

    /// `psi`, the critical multiplier and the orbit at `(omega, p)` from the warm start.
    pub(super) fn analyse(&mut self, omega: f64, p: f64) -> Result<Analysed, ContError> {
        self.prepare(p)?;
        let mut u = match &self.anchor {
            Some(a) => {
                let (dw, dp) = (omega - a.omega, p - a.p);
                a.u.iter()
                    .zip(a.du_domega.iter().zip(&a.du_dp))
                    .map(|(x, (tw, tp))| x + tw * dw + tp * dp)
                    .collect()
            }
            None => self.u.clone(),
        };
        hb_core::newton::solve(
            &mut self.hb,
            &mut u,
            omega,
            &hb_core::NewtonSettings::default(),
        )?;
        let orbit = hb_core::newton::orbit(&self.hb, &u, omega);
        let st = crate::stability::orbit_stability(self.hb.system(), &orbit, &self.stability)?;
        let values = &st.multipliers.values;
        log::trace!("multipliers at Omega = {omega}, p = {p}: {values:?}");
        let found = match self.condition {
            FloquetCondition::PeriodDoubling => pd_test(values),
            FloquetCondition::NeimarkSacker => ns_test(values),
        };
        let Some((psi, pair)) = found else {
            return Err(ContError::Singular { lambda: p });
        };
        // d psi / d mu: the other factors of det(M + I) (PD), twice the pair's modulus (NS).
        let sensitivity = match self.condition {
            FloquetCondition::PeriodDoubling => {
                let nearest = values
                    .iter()
                    .position(|m| *m == pair[0])
                    .unwrap_or(usize::MAX);
                values
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != nearest)
                    .map(|(_, m)| (m + 1.0).norm())
                    .product::<f64>()
            }
            FloquetCondition::NeimarkSacker => 2.0 * pair[0].norm().max(pair[1].norm()),
        };
        Ok(Analysed {
            psi,
            multiplier: pair[0],
            pair,
            noise: st.accurate_error.unwrap_or(0.0).max(MULTIPLIER_NOISE) * sensitivity,
            u,
        })
    }
}

impl<S: System + Clone> engine::Problem for FloquetCurve<S> {
    fn dim(&self) -> usize {
        1
    }

    /// `psi` carries the multipliers' error (about 1e-10 to 1e-9): where it crosses zero
    /// slowly (the bearing's period-1 PD point at 8 N: `dpsi/dOmega = 0.0086` per rad/s) the
    /// corrector's steps wander by that noise over the slope, a few 1e-8 rad/s, above the
    /// engine's tolerance of 1e-8 rad/s, without contracting. Such a point is on the curve to
    /// within its noise; 1e-8 scaled (1e-7 rad/s on the bearing's charts) takes slopes down
    /// to a fifth of that one. Not more: next to a kink of `psi` the differences are no
    /// derivative, the steps stall at 1e-6 scaled with `psi` at 1e-6, off the curve.
    ///
    /// Where the last Jacobian's `psi` is within four times its estimated error (the
    /// multipliers' estimated error times `psi`'s sensitivity to them), the point is on the
    /// curve to within that noise over the scaled gradient of `psi`, which may be more: the
    /// tolerance is four times that, so a slower crossing still converges (the bearing's
    /// period-1 PD points at 11.55 um: slope 5.7e-4 per rad/s, noise 1e-10, 2e-7 rad/s; and
    /// next to a turning point of a curve, where `dpsi/dOmega` vanishes).
    fn stall_tolerance(&self, u_scale: f64, lambda_scale: f64) -> f64 {
        const FLOOR: f64 = 1e-8;
        match self.last_newton {
            Some([_, _, _, gw, gp]) if self.at_noise_floor() => {
                let gradient = (gw * u_scale).hypot(gp * lambda_scale);
                if gradient > 0.0 {
                    FLOOR.max(4.0 * self.last_noise / gradient)
                } else {
                    FLOOR
                }
            }
            _ => FLOOR,
        }
    }

    /// `psi` at the last Jacobian within four times its estimated error.
    fn at_noise_floor(&self) -> bool {
        self.last_newton
            .is_some_and(|[_, _, psi, _, _]| psi.abs() <= 4.0 * self.last_noise)
    }

    fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]) {
        r[0] = self.residual_at(z[0], p);
    }

    fn jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    ) {
        let w = z[0];
        r[0] = self.residual_at(w, p);
        // Forward differences from the point itself, with steps a tenth of the central
        // differences' (their bias, half a step times psi'', is then below the central
        // differences' own error; psi's noise, the multipliers' error of about 1e-9, is 1e-6 of
        // the differences): two analyses per Jacobian instead of four.
        let (base, noise) = self
            .analysed(w, p, true)
            .map_or((f64::NAN, 0.0), |a| (a.psi, a.noise));
        self.last_noise = noise;
        // Where psi curves strongly within a difference step, the differences' bias (half a
        // step times psi'') slows the corrector to linear convergence: a Newton step no longer
        // than ten difference steps (a longer one fails by psi's own nonlinearity) that
        // removed less than four fifths of psi shrinks the steps tenfold for the rest of the
        // curve (down to 1e-4, and not where psi's noise would be a hundredth of the
        // differences; back to 1 beyond a kink, whose corrections contract poorly for another
        // reason).
        let (h0, hp0) = self.difference_steps(p);
        if let Some([w0, p0, psi_last, gw, gp]) = self.last_newton {
            // A Newton step from the last Jacobian's point lands where its linear model of
            // psi vanishes (a new predictor does not).
            let model = psi_last + gw * (w - w0) + gp * (p - p0);
            if model.abs() < 0.1 * psi_last.abs()
                && (w - w0).abs() <= 10.0 * h0
                && (p - p0).abs() <= 10.0 * hp0
                && base.abs() > 0.2 * psi_last.abs()
                && psi_last.abs() > 1e-8
                && self.fd_scale > 1e-4
                // Not into psi's noise (1e-9) over the step: a tenth of the slope at least.
                && 0.1 * h0 * gw.abs() > 1e-7
                // Not at a kink (a grazing), which the continuation steps across instead: the
                // one-sided slopes still differ over a tenth of the kink test's steps there,
                // where a curvature's difference has fallen tenfold.
                && self.kink_within(w, p, 0.1).is_none()
            {
                self.fd_scale *= 0.1;
                log::debug!(
                    "Floquet curve: psi {base:e} after a Newton step from {psi_last:e}: difference steps scaled by {}",
                    self.fd_scale
                );
            }
        }
        let (h, hp) = self.difference_steps(p);
        let d = |s: &mut Self, a: f64, pa: f64, step: f64| -> f64 {
            s.evaluate(a, pa, false)
                .map_or(f64::NAN, |x| (x.0 - base) / step)
        };
        ju[(0, 0)] = d(self, w + h, p, h);
        jl[0] = d(self, w, p + hp, hp);
        self.last_newton = Some([w, p, base, ju[(0, 0)], jl[0]]);
        log::trace!(
            "psi at Omega = {w}, p = {p}: {} d/dOmega {} d/dp {}",
            r[0],
            ju[(0, 0)],
            jl[0]
        );
        let _ = self.prepare(p);
    }
}
