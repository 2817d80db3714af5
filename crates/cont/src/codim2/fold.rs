//! Fold curves (and PD curves of the balance's own kind) on minimally augmented systems:
//! the curve problem, its ends, turning points and period halving, and `trace`.

use super::*;

/// The codimension-1 condition a curve follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CurveKind {
    /// A fold (limit point in Omega; multiplier `+1`).
    Fold,
    /// A period doubling (multiplier `-1`).
    PeriodDoubling,
    /// A Neimark-Sacker point (a complex pair on the unit circle; followed as a
    /// [`FloquetCurve`] only).
    NeimarkSacker,
}

impl CurveKind {
    /// `fold`, `pd` or `ns`.
    pub fn label(self) -> &'static str {
        match self {
            CurveKind::Fold => "fold",
            CurveKind::PeriodDoubling => "pd",
            CurveKind::NeimarkSacker => "ns",
        }
    }
}

/// The defining system of a fold or PD curve as an [`engine::Problem`]: unknowns `(u,
/// kappa Omega)` (Omega scaled to the coefficients' size), parameter `p`.
#[derive(Clone)]
pub struct CurveProblem<S> {
    pub(super) kind: CurveKind,
    pub(super) hb: HarmonicBalance<S>,
    /// The doubled system (PD curves).
    pub(super) hb2: Option<HarmonicBalance<S>>,
    /// Odd coefficients of the doubled layout, and where each coefficient of `u` lands in it.
    pub(super) odd: Vec<usize>,
    pub(super) embed: Vec<usize>,
    pub(super) build: Rebuild<S>,
    /// The parameter value the systems are built at.
    pub(super) at: f64,
    pub(super) p_scale: f64,
    /// `z[n] = kappa * Omega`.
    pub(super) kappa: f64,
    pub(super) b: DVector<f64>,
    pub(super) c: DVector<f64>,
}

impl<S> std::fmt::Debug for CurveProblem<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CurveProblem({:?} at p = {})", self.kind, self.at)
    }
}

/// `g` and the null vectors of the bordered system of `a` with borders `b`, `c`; `None` when
/// it is singular.
pub(super) fn bordered(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    c: &DVector<f64>,
) -> Option<(f64, DVector<f64>, DVector<f64>)> {
    let m = a.nrows();
    let mut big = DMatrix::zeros(m + 1, m + 1);
    big.view_mut((0, 0), (m, m)).copy_from(a);
    big.view_mut((0, m), (m, 1)).copy_from(b);
    big.view_mut((m, 0), (1, m)).copy_from(&c.transpose());
    let mut rhs = DVector::zeros(m + 1);
    rhs[m] = 1.0;
    let lu = hb_core::dense::Lu::new(big.clone());
    let x = lu.solve(&rhs)?;
    let y = hb_core::dense::Lu::new(big.transpose()).solve(&rhs)?;
    Some((x[m], x.rows(0, m).into_owned(), y.rows(0, m).into_owned()))
}

impl<S: System + Clone> CurveProblem<S> {
    /// The defining system of `kind` for the period-`hb.period()` orbits of `hb` (its model is
    /// `build(p0)`), with borders from the singular vectors of the block at `(u0, omega0)`.
    /// `u_scale` and `omega_scale` set `kappa = u_scale / omega_scale`; `p_scale` the step of
    /// `dR/dp`.
    ///
    /// # Errors
    /// A PD curve needs a doubled discretisation that embeds the orbit's (`2H`, `2N`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        kind: CurveKind,
        hb: HarmonicBalance<S>,
        build: Rebuild<S>,
        p0: f64,
        p_scale: f64,
        u0: &[f64],
        omega0: f64,
        u_scale: f64,
        omega_scale: f64,
    ) -> Result<Self, ContError> {
        let (hb2, odd, embed) = match kind {
            CurveKind::NeimarkSacker => {
                return Err(ContError::InvalidSetting {
                    field: "kind",
                    value: "ns".into(),
                    allowed: "fold or pd (Neimark-Sacker curves are FloquetCurves)".into(),
                })
            }
            CurveKind::Fold => (None, vec![], vec![]),
            CurveKind::PeriodDoubling => {
                let d = hb.discretisation();
                let d2 = Discretisation {
                    harmonics: 2 * d.harmonics,
                    samples: 2 * d.samples,
                    ..d
                };
                let hb2 = hb.with(2 * hb.period(), d2)?;
                let (l1, l2) = (hb.layout(), hb2.layout());
                let mut embed = vec![0; l1.len()];
                for dof in 0..l1.ndof {
                    embed[l1.mean(dof)] = l2.mean(dof);
                    for k in 1..=l1.harmonics {
                        embed[l1.cos(dof, k)] = l2.cos(dof, 2 * k);
                        embed[l1.sin(dof, k)] = l2.sin(dof, 2 * k);
                    }
                }
                (Some(hb2), odd_indices(l2), embed)
            }
        };
        let mut p = Self {
            kind,
            hb,
            hb2,
            odd,
            embed,
            build,
            at: f64::NAN,
            p_scale,
            kappa: u_scale / omega_scale,
            b: DVector::zeros(0),
            c: DVector::zeros(0),
        };
        p.prepare(p0)?;
        let a = p.block(u0, omega0);
        let svd = a.svd(true, true);
        let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
        let k = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.total_cmp(y.1))
            .map(|x| x.0)
            .expect("a block");
        let mut sv: Vec<f64> = svd.singular_values.iter().copied().collect();
        sv.sort_by(f64::total_cmp);
        log::debug!(
            "{kind:?} block at Omega = {omega0}: smallest singular values {:?} of {:.3e}",
            &sv[..sv.len().min(3)],
            sv.last().copied().unwrap_or(0.0)
        );
        p.b = u.column(k).into_owned();
        p.c = vt.row(k).transpose();
        Ok(p)
    }

    /// `(u, kappa Omega)` of a solution `u` at `omega`.
    pub fn unknowns(&self, u: &[f64], omega: f64) -> Vec<f64> {
        let mut z = u.to_vec();
        z.push(self.kappa * omega);
        z
    }

    /// Omega of the unknowns `z`.
    pub fn omega(&self, z: &[f64]) -> f64 {
        z[z.len() - 1] / self.kappa
    }

    /// The kind of curve.
    pub fn kind(&self) -> CurveKind {
        self.kind
    }

    /// The balance of the orbits (its model at the last prepared parameter).
    pub fn hb(&self) -> &HarmonicBalance<S> {
        &self.hb
    }

    /// Puts the models at `p`.
    ///
    /// # Errors
    /// The rebuild's error, or a value that changes the model's size or period.
    pub fn prepare(&mut self, p: f64) -> Result<(), HbError> {
        if self.at == p {
            return Ok(());
        }
        let m = (self.build)(p)?;
        if m.ndof() != self.hb.system().ndof()
            || m.phase_period() != self.hb.system().phase_period()
        {
            return Err(HbError::InvalidParameter {
                field: "the chart's parameter".into(),
                value: p.to_string(),
                allowed: "a value that keeps the model's dofs and period".into(),
            });
        }
        if let Some(h2) = &mut self.hb2 {
            h2.set_system(m.clone());
        }
        self.hb.set_system(m);
        self.at = p;
        Ok(())
    }

    /// The block that is singular on the curve, at `(u, omega)` (models prepared).
    pub(super) fn block(&mut self, u: &[f64], omega: f64) -> DMatrix<f64> {
        let n = u.len();
        match &mut self.hb2 {
            None => {
                let (mut r, mut j, mut dw) = (vec![0.0; n], DMatrix::zeros(n, n), vec![0.0; n]);
                self.hb
                    .residual_and_jacobian(u, omega, &mut r, &mut j, &mut dw);
                j
            }
            Some(h2) => {
                let n2 = h2.layout().len();
                let mut e = vec![0.0; n2];
                for (i, &k) in self.embed.iter().enumerate() {
                    e[k] = u[i];
                }
                let (mut r, mut j, mut dw) = (vec![0.0; n2], DMatrix::zeros(n2, n2), vec![0.0; n2]);
                h2.residual_and_jacobian(&e, omega, &mut r, &mut j, &mut dw);
                let m = self.odd.len();
                DMatrix::from_fn(m, m, |a, b| j[(self.odd[a], self.odd[b])])
            }
        }
    }

    /// The full Jacobian used for `g_u` (the balance's, or the doubled one's) at `(u, omega)`
    /// displaced by `eps` times the null vector `v` of the block.
    pub(super) fn displaced_jacobian(
        &mut self,
        u: &[f64],
        omega: f64,
        v: &DVector<f64>,
        eps: f64,
    ) -> DMatrix<f64> {
        let n = u.len();
        match &mut self.hb2 {
            None => {
                let x: Vec<f64> = u.iter().zip(v.iter()).map(|(a, b)| a + eps * b).collect();
                let (mut r, mut j, mut dw) = (vec![0.0; n], DMatrix::zeros(n, n), vec![0.0; n]);
                self.hb
                    .residual_and_jacobian(&x, omega, &mut r, &mut j, &mut dw);
                j
            }
            Some(h2) => {
                let n2 = h2.layout().len();
                let mut e = vec![0.0; n2];
                for (i, &k) in self.embed.iter().enumerate() {
                    e[k] = u[i];
                }
                for (a, &k) in self.odd.iter().enumerate() {
                    e[k] += eps * v[a];
                }
                let (mut r, mut j, mut dw) = (vec![0.0; n2], DMatrix::zeros(n2, n2), vec![0.0; n2]);
                h2.residual_and_jacobian(&e, omega, &mut r, &mut j, &mut dw);
                j
            }
        }
    }

    /// `g` at `(u, omega)` (models prepared); NaN where the bordered system is singular.
    pub(super) fn g(&mut self, u: &[f64], omega: f64) -> f64 {
        let a = self.block(u, omega);
        bordered(&a, &self.b, &self.c).map_or(f64::NAN, |x| x.0)
    }

    /// The test value of the curve's condition at a point (`g`), for reports.
    pub fn test_value(&mut self, p: &Point) -> f64 {
        if self.prepare(p.lambda).is_err() {
            return f64::NAN;
        }
        let n = p.u.len() - 1;
        let omega = self.omega(&p.u);
        self.g(&p.u[..n], omega)
    }
}

impl<S: System + Clone> engine::Problem for CurveProblem<S> {
    fn dim(&self) -> usize {
        self.hb.layout().len() + 1
    }

    fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]) {
        if self.prepare(p).is_err() {
            r.fill(f64::NAN);
            return;
        }
        let n = z.len() - 1;
        let omega = self.omega(z);
        self.hb.residual(&z[..n], omega, &mut r[..n]);
        r[n] = self.g(&z[..n], omega);
    }

    fn jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        r: &mut [f64],
        ju: &mut DMatrix<f64>,
        jl: &mut [f64],
    ) {
        let n = z.len() - 1;
        let omega = self.omega(z);
        let u = &z[..n];
        // dR/dp and dg/dp: central differences in p.
        let h = f64::EPSILON.cbrt() * p.abs().max(self.p_scale);
        let mut rp = vec![0.0; n + 1];
        let mut rm = vec![0.0; n + 1];
        engine::Problem::residual(self, z, p + h, &mut rp);
        engine::Problem::residual(self, z, p - h, &mut rm);
        for i in 0..=n {
            jl[i] = (rp[i] - rm[i]) / (2.0 * h);
        }
        if self.prepare(p).is_err() {
            r.fill(f64::NAN);
            return;
        }
        let (mut j, mut dw) = (DMatrix::zeros(n, n), vec![0.0; n]);
        self.hb
            .residual_and_jacobian(u, omega, &mut r[..n], &mut j, &mut dw);
        ju.fill(0.0);
        ju.view_mut((0, 0), (n, n)).copy_from(&j);
        for i in 0..n {
            ju[(i, n)] = dw[i] / self.kappa;
        }
        let a = self.block(u, omega);
        let Some((g, v, w)) = bordered(&a, &self.b, &self.c) else {
            r[n] = f64::NAN;
            return;
        };
        r[n] = g;
        // g_u = -w^T A_u[.] v: one central difference of the Jacobian along v.
        let scale = u
            .iter()
            .fold(0.0_f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        let vn = v.amax().max(f64::MIN_POSITIVE);
        let eps = f64::EPSILON.cbrt() * scale / vn;
        let dj = (self.displaced_jacobian(u, omega, &v, eps)
            - self.displaced_jacobian(u, omega, &v, -eps))
            / (2.0 * eps);
        match &self.hb2 {
            None => {
                let row = dj.transpose() * &w;
                for jx in 0..n {
                    ju[(n, jx)] = -row[jx];
                }
            }
            Some(_) => {
                // The doubled Jacobian's odd rows (w lives on them) against the embedded
                // coefficients (u lands on the even ones).
                let n2 = dj.nrows();
                let mut pw = DVector::zeros(n2);
                for (a, &k) in self.odd.iter().enumerate() {
                    pw[k] = w[a];
                }
                let row = dj.transpose() * pw;
                for (jx, &k) in self.embed.iter().enumerate() {
                    ju[(n, jx)] = -row[k];
                }
            }
        }
        // g_Omega: central difference.
        let hw = f64::EPSILON.cbrt() * omega.abs().max(1.0);
        let gp = self.g(u, omega + hw);
        let gm = self.g(u, omega - hw);
        ju[(n, n)] = (gp - gm) / (2.0 * hw) / self.kappa;
    }
}

/// Why a curve ended.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum CurveEnd {
    /// Omega left the window at this value.
    LeftWindow {
        /// Omega where it left.
        omega: f64,
    },
    /// The parameter reached a bound.
    ParameterBound {
        /// The bound.
        parameter: f64,
    },
    /// The curve closed on itself.
    Closed,
    /// The step limit.
    MaxSteps,
    /// An NS curve's pair reached +1 (`order` 1) or -1 (`order` 2), where it becomes real:
    /// located there (the curve's last point, beyond which it is a neutral saddle), or, where
    /// the steps stopped short of it, the pair's angle `angle` (rad) at the last point.
    Resonance {
        /// 1 or 2.
        order: u32,
        /// The pair's angle at the last point.
        angle: f64,
        /// Whether the last point is the resonance, located to the parameter tolerance.
        located: bool,
    },
    /// The orbits' odd harmonics vanished: the period-`nu` orbits became orbits of period
    /// `nu / 2` at a degenerate period doubling of those (a GPD point, where the PD changes
    /// from super- to subcritical and the period-`nu` fold curve ends on their PD curve);
    /// beyond it the curve would retrace itself on the orbits shifted by half their period.
    PeriodHalved {
        /// Whether the point was located to the parameter tolerance.
        located: bool,
    },
    /// The continuation failed (with its message).
    Failed(String),
}

/// A turning point of a curve in the parameter: beyond it (in the direction it turns from),
/// the curve's instability does not exist at any Omega of the branch.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct TurningPoint {
    /// The parameter where the curve turns.
    pub parameter: f64,
    /// Omega there.
    pub omega: f64,
    /// Whether the location met the tolerance.
    pub located: bool,
    /// The HB coefficients of the orbit there (empty where the orbit was not computed).
    pub orbit: Vec<f64>,
}

/// Where the step to `q` (orbit `u_q` at `(p_q, Omega_q)`) of a curve of period-2 (4, ...)
/// orbits, whose last points are `points`, passes a point where their odd harmonics
/// (indices `odd`) vanish: the orbit became one of half the period. Their projection on the
/// last point's odd harmonics changes sign there: beyond it the curve goes on on the orbits
/// shifted by half the period, whose odd harmonics are the negatives.
///
/// There the curve crosses the curve of the half-period orbits' PD points, which also solve
/// the fold system (their odd-harmonic block is singular): a branch point, where the
/// corrector does not converge, so the point is not located by corrections. By the symmetry
/// `(Omega, p, u_even)` are even functions of the odd harmonics' amplitude `n`; they are
/// extrapolated to `n = 0` from the last point and `q` (on either side, `n^2` linear), and
/// the extrapolation from the last two points says how accurate that is (`located` where
/// the two agree in p to `p_tolerance`). `None` where the sign does not change or there are
/// fewer than two points.
pub(super) fn period_halving(
    points: &[CurvePoint],
    q: &CurvePoint,
    odd: &[usize],
    p_tolerance: f64,
) -> Option<CurvePoint> {
    let [.., b, a] = points else { return None };
    let dot = odd.iter().map(|&i| q.u[i] * a.u[i]).sum::<f64>();
    if dot.is_nan() || dot >= 0.0 {
        return None;
    }
    let h = odd_zero(a, q, odd);
    let check = odd_zero(a, b, odd).parameter;
    Some(CurvePoint {
        tangent_parameter: if (h.parameter - check).abs() <= p_tolerance {
            0.0
        } else {
            f64::NAN
        },
        ..h
    })
}

/// The curve's last point `h`, where its orbits' odd harmonics vanish, pushed onto `points`
/// (a turning of the projection: its tangent's parameter component zero), as the
/// [`HalfCurve::halved`] point.
pub(super) fn halved_end(
    points: &mut Vec<CurvePoint>,
    h: CurvePoint,
    located: bool,
) -> TurningPoint {
    let end = TurningPoint {
        parameter: h.parameter,
        omega: h.omega,
        located,
        orbit: h.u.clone(),
    };
    points.push(CurvePoint {
        tangent_parameter: 0.0,
        ..h
    });
    end
}

/// The squared norm of the odd harmonics (indices `odd`) of a curve point's orbit.
pub(super) fn odd_norm2(x: &CurvePoint, odd: &[usize]) -> f64 {
    odd.iter().map(|&i| x.u[i] * x.u[i]).sum()
}

/// `(p, Omega, u)` extrapolated to vanishing odd harmonics (indices `odd`) from the curve
/// points `a` and `b`, linearly in their squared norm, with the odd harmonics set to zero.
pub(super) fn odd_zero(a: &CurvePoint, b: &CurvePoint, odd: &[usize]) -> CurvePoint {
    let (na, nb) = (odd_norm2(a, odd), odd_norm2(b, odd));
    let at_zero = |ya: f64, yb: f64| (ya * nb - yb * na) / (nb - na);
    let mut u: Vec<f64> = a.u.iter().zip(&b.u).map(|(&x, &y)| at_zero(x, y)).collect();
    for &i in odd {
        u[i] = 0.0;
    }
    CurvePoint {
        parameter: at_zero(a.parameter, b.parameter),
        omega: at_zero(a.omega, b.omega),
        u,
        tangent_parameter: f64::NAN,
        critical: None,
    }
}

/// Where a curve of period-2 (4, ...) orbits whose last points are `points` stopped short of
/// the point where their odd harmonics (indices `odd`) vanish (the corrector fails next to
/// that branch point, see [`period_halving`]): their squared norm at the last point below a
/// hundredth of its largest along the curve, and falling; that point extrapolated from the
/// last point and the last where the squared norm was four times larger (not located).
pub(super) fn halving_short_of(points: &[CurvePoint], odd: &[usize]) -> Option<CurvePoint> {
    let [.., a] = points else { return None };
    let largest = points.iter().map(|x| odd_norm2(x, odd)).fold(0.0, f64::max);
    let na = odd_norm2(a, odd);
    if na.is_nan() || na >= 1e-2 * largest {
        return None;
    }
    // The extrapolation from the last point where the squared norm was four times larger
    // (the last few points may lie within the shrinking steps' noise of each other): the
    // norm fell on the way to the end.
    let b = points
        .iter()
        .rev()
        .find(|x| odd_norm2(x, odd) >= 4.0 * na)?;
    Some(odd_zero(a, b, odd))
}

/// The odd harmonics of a period-2 (4, ...) curve's orbits, which vanish where they become
/// orbits of half the period; `None` for period 1.
fn odd_of<S: System + Clone>(p: &CurveProblem<S>) -> Option<Vec<usize>> {
    (p.hb.period() > 1).then(|| odd_indices(p.hb.layout()))
}

impl<S: System + Clone> Traceable for CurveProblem<S> {
    const MARKS_FIRST: bool = true;

    fn unknowns_at(&self, u: &[f64], omega: f64) -> Vec<f64> {
        self.unknowns(u, omega)
    }

    fn omega_of(&self, z: &[f64]) -> f64 {
        self.omega(z)
    }

    fn curve_point(c: &mut Continuation<Self>, q: &Point) -> Option<CurvePoint> {
        let n = q.u.len() - 1;
        Some(CurvePoint {
            parameter: q.lambda,
            omega: c.problem().omega(&q.u),
            u: q.u[..n].to_vec(),
            tangent_parameter: q.tangent_lambda(),
            critical: None,
        })
    }

    fn turning_orbit(_: &mut Continuation<Self>, at: &Point) -> Vec<f64> {
        at.u[..at.u.len() - 1].to_vec()
    }

    fn started(c: &mut Continuation<Self>, first: &CurvePoint) -> Result<(), ContError> {
        if log::log_enabled!(log::Level::Debug) {
            let mut problem = c.problem().clone();
            let z0 = c.current().u.clone();
            let mut r = vec![0.0; z0.len()];
            engine::Problem::residual(&mut problem, &z0, first.parameter, &mut r);
            let n = z0.len() - 1;
            log::debug!(
                "{:?} curve start at Omega = {}: |R| = {:.3e}, g = {:.3e}",
                problem.kind,
                first.omega,
                r[..n].iter().fold(0.0_f64, |m, x| m.max(x.abs())),
                r[n]
            );
        }
        Ok(())
    }

    fn step_events(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        _last: &Point,
        _q: &mut Point,
        fp: &mut CurvePoint,
        p_tolerance: f64,
    ) -> StepEvents {
        let halving =
            odd_of(c.problem()).and_then(|odd| period_halving(&half.points, fp, &odd, p_tolerance));
        let Some(h) = halving else {
            return StepEvents::Continue;
        };
        let located = h.tangent_parameter == 0.0;
        log::info!(
            "curve: the orbits' odd harmonics vanish at p = {}, Omega = {} (located: {located})",
            h.parameter,
            h.omega
        );
        half.halved = Some(halved_end(&mut half.points, h, located));
        StepEvents::EndBefore(CurveEnd::PeriodHalved { located })
    }

    fn lost(_: &Continuation<Self>, _: &mut HalfCurve) -> CurveEnd {
        CurveEnd::Failed("the curve's point could not be formed".into())
    }

    fn recover(
        c: &mut Continuation<Self>,
        half: &mut HalfCurve,
        _last: &mut Point,
        e: ContError,
        _settings: &engine::Settings,
        _progress: &mut dyn FnMut(f64, f64),
    ) -> Result<(), CurveEnd> {
        let short = odd_of(c.problem()).and_then(|odd| halving_short_of(&half.points, &odd));
        if let Some(h) = short {
            log::info!(
                "curve: stopped short of where the orbits' odd harmonics vanish, extrapolated to p = {}, Omega = {} ({e})",
                h.parameter,
                h.omega
            );
            half.halved = Some(halved_end(&mut half.points, h, false));
            return Err(CurveEnd::PeriodHalved { located: false });
        }
        Err(CurveEnd::Failed(e.to_string()))
    }
}
