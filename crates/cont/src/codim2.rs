//! Two-parameter continuation of fold and period-doubling points: the curves they trace in
//! the (Omega, p) plane, located on minimally augmented defining systems of the harmonic
//! balance itself (no Floquet analysis inside the defining system), and their turning points
//! in `p` (where the instability they bound appears or disappears).
//!
//! The unknowns are the HB coefficients `u` and `Omega`; the continuation parameter is a model
//! number `p` (rebuilt at every value). The defining systems:
//!
//! * **fold** of the period-`nu` orbits: `R(u, Omega; p) = 0` and `g = 0`, where `g` is the
//!   bordered singularity function of `R_u`: `[R_u b; c^T 0] [v; g] = [0; 1]`. `g` vanishes
//!   exactly where `R_u` is singular (a fold in Omega, multiplier `+1`).
//! * **period doubling** of the period-`nu` orbits: `R(u, Omega; p) = 0` and `g = 0` with `g`
//!   the bordered singularity function of the odd-harmonic block of the doubled system's
//!   Jacobian at the embedded orbit: that block is singular exactly where a Floquet multiplier
//!   is `-1` (the odd harmonics carry the Floquet eigenvector of `-1`, as in the
//!   period-doubling switch).
//!
//! `g`'s derivatives: along `u` by one central difference of the Jacobian in the direction of
//! the null vector `v` (the second derivative is symmetric: `w^T A_u[e_j] v = w^T A_u[v] e_j`,
//! so one pair of Jacobians gives the whole row), along `Omega` and `p` by central
//! differences; the borders `b`, `c` are the singular vectors at the start.

use hb_core::layout::odd_indices;
use hb_core::{Discretisation, HarmonicBalance, HbError, System};
use nalgebra::{DMatrix, DVector};

use crate::branches::Rebuild;
use crate::engine::{self, Continuation, Point, StepOutcome, TerminationReason};
use crate::ContError;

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
    kind: CurveKind,
    hb: HarmonicBalance<S>,
    /// The doubled system (PD curves).
    hb2: Option<HarmonicBalance<S>>,
    /// Odd coefficients of the doubled layout, and where each coefficient of `u` lands in it.
    odd: Vec<usize>,
    embed: Vec<usize>,
    build: Rebuild<S>,
    /// The parameter value the systems are built at.
    at: f64,
    p_scale: f64,
    /// `z[n] = kappa * Omega`.
    kappa: f64,
    b: DVector<f64>,
    c: DVector<f64>,
}

impl<S> std::fmt::Debug for CurveProblem<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CurveProblem({:?} at p = {})", self.kind, self.at)
    }
}

/// `g` and the null vectors of the bordered system of `a` with borders `b`, `c`; `None` when
/// it is singular.
fn bordered(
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
    fn block(&mut self, u: &[f64], omega: f64) -> DMatrix<f64> {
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
    fn displaced_jacobian(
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
    fn g(&mut self, u: &[f64], omega: f64) -> f64 {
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

/// A point of a curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CurvePoint {
    /// The model parameter.
    pub parameter: f64,
    /// Omega (rad/s).
    pub omega: f64,
    /// The HB coefficients of the critical orbit.
    pub u: Vec<f64>,
    /// The parameter's component of the curve's tangent (scaled; changes sign at a turning
    /// point).
    pub tangent_parameter: f64,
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

/// One half of a curve traced from its start in one direction of the parameter.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HalfCurve {
    /// Its points, from the start.
    pub points: Vec<CurvePoint>,
    /// Its turning points in the parameter.
    pub turning: Vec<TurningPoint>,
    /// Its points located exactly at the requested parameter values (`marks`), in order.
    pub marked: Vec<CurvePoint>,
    /// Where the caller's test functions change sign along it, located to the parameter
    /// tolerance (on a fold curve: its fold-flip and 1:1 points).
    pub sign_changes: Vec<SignChange>,
    /// Where it ended at a degenerate period doubling of the orbits of half its period
    /// ([`CurveEnd::PeriodHalved`]; its last point).
    pub halved: Option<TurningPoint>,
    /// Why it ended.
    pub end: CurveEnd,
}

/// Test functions of a curve's points, `(p, Omega, u) -> values` (`None` where they cannot
/// be evaluated), whose sign changes [`trace`] locates, each value on its own.
pub type PointTest<'a> = &'a mut dyn FnMut(f64, f64, &[f64]) -> Option<Vec<f64>>;

/// Where one of [`trace`]'s test functions changes sign.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SignChange {
    /// Which value of the test.
    pub test: usize,
    /// The point, located to the parameter tolerance (or not: `located`).
    pub at: TurningPoint,
}

/// How a curve ends when the continuation stops for `reason` (`None`: it did not stop by
/// itself).
fn curve_end(reason: TerminationReason) -> Option<CurveEnd> {
    match reason {
        TerminationReason::LambdaBound { lambda } => {
            Some(CurveEnd::ParameterBound { parameter: lambda })
        }
        TerminationReason::ClosedLoop => Some(CurveEnd::Closed),
        TerminationReason::MaxSteps => Some(CurveEnd::MaxSteps),
        _ => None,
    }
}

/// The turning point in the parameter between the adjacent points `a` and `b`, when the
/// tangent's parameter component changes sign between them: the located point and whether
/// it met `p_tolerance`.
fn turning_point<P: engine::Problem>(
    c: &mut Continuation<P>,
    a: &Point,
    b: &Point,
    p_tolerance: f64,
) -> Option<(Point, bool)> {
    let sign = a.tangent_lambda() * b.tangent_lambda();
    if sign.is_nan() || sign >= 0.0 {
        return None;
    }
    c.locate::<ContError>(
        a,
        b,
        a.tangent_lambda(),
        b.tangent_lambda(),
        p_tolerance,
        |_, x| Ok(x.tangent_lambda()),
    )
    .ok()
    .map(|(at, _, ok)| (at, ok))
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
fn period_halving(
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
fn halved_end(points: &mut Vec<CurvePoint>, h: CurvePoint, located: bool) -> TurningPoint {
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
fn odd_norm2(x: &CurvePoint, odd: &[usize]) -> f64 {
    odd.iter().map(|&i| x.u[i] * x.u[i]).sum()
}

/// `(p, Omega, u)` extrapolated to vanishing odd harmonics (indices `odd`) from the curve
/// points `a` and `b`, linearly in their squared norm, with the odd harmonics set to zero.
fn odd_zero(a: &CurvePoint, b: &CurvePoint, odd: &[usize]) -> CurvePoint {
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
    }
}

/// Where a curve of period-2 (4, ...) orbits whose last points are `points` stopped short of
/// the point where their odd harmonics (indices `odd`) vanish (the corrector fails next to
/// that branch point, see [`period_halving`]): their squared norm at the last point below a
/// hundredth of its largest along the curve, and falling; that point extrapolated from the
/// last point and the last where the squared norm was four times larger (not located).
fn halving_short_of(points: &[CurvePoint], odd: &[usize]) -> Option<CurvePoint> {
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

/// Whether the step from `a` to `b` passes the parameter value `v` (or ends on it).
fn passes(a: &Point, b: &Point, v: f64) -> bool {
    (a.lambda - v) * (b.lambda - v) < 0.0 || b.lambda == v
}

/// Traces the curve of `problem` from `(u0, omega0)` at `p0` in the direction `direction`
/// (`+1` or `-1` in p) within `settings`' parameter bounds and the Omega window
/// `[omega_min, omega_max]`, locating its turning points in p to `p_tolerance`, a point
/// exactly at each value of `marks` it passes (to `p_tolerance`), and, with `test`, the sign
/// changes of `test`'s values between its points (to `p_tolerance`;
/// [`HalfCurve::sign_changes`]).
///
/// # Errors
/// The start does not converge on the defining system.
#[allow(clippy::too_many_arguments)]
pub fn trace<S: System + Clone>(
    problem: CurveProblem<S>,
    u0: &[f64],
    omega0: f64,
    p0: f64,
    direction: f64,
    settings: engine::Settings,
    omega_window: (f64, f64),
    p_tolerance: f64,
    marks: &[f64],
    mut test: Option<PointTest<'_>>,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<HalfCurve, ContError> {
    let z0 = problem.unknowns(u0, omega0);
    if log::log_enabled!(log::Level::Debug) {
        let mut problem = problem.clone();
        let mut r = vec![0.0; z0.len()];
        engine::Problem::residual(&mut problem, &z0, p0, &mut r);
        let n = z0.len() - 1;
        log::debug!(
            "{:?} curve start at Omega = {omega0}: |R| = {:.3e}, g = {:.3e}",
            problem.kind,
            r[..n].iter().fold(0.0_f64, |m, x| m.max(x.abs())),
            r[n]
        );
    }
    let mut c = Continuation::new(problem, &z0, p0, direction, settings)?;
    let point = |c: &Continuation<CurveProblem<S>>, q: &Point| {
        let n = q.u.len() - 1;
        CurvePoint {
            parameter: q.lambda,
            omega: c.problem().omega(&q.u),
            u: q.u[..n].to_vec(),
            tangent_parameter: q.tangent_lambda(),
        }
    };
    let mut last = c.current().clone();
    let mut points = vec![point(&c, &last)];
    let mut turning = Vec::new();
    let mut marked = Vec::new();
    let mut sign_changes = Vec::new();
    let tested = |t: &mut Option<PointTest<'_>>, cp: &CurvePoint| -> Vec<f64> {
        t.as_mut()
            .and_then(|f| f(cp.parameter, cp.omega, &cp.u))
            .unwrap_or_default()
    };
    let mut g_last = tested(&mut test, &points[0]);
    // The odd harmonics of period-2 (4, ...) orbits, which vanish where they become orbits of
    // half the period.
    let odd = (c.problem().hb.period() > 1).then(|| odd_indices(c.problem().hb.layout()));
    let mut halved = None;
    let end = loop {
        match c.step() {
            Ok(StepOutcome::Point(q)) => {
                let halving = odd
                    .as_ref()
                    .and_then(|odd| period_halving(&points, &point(&c, &q), odd, p_tolerance));
                if let Some(h) = halving {
                    let located = h.tangent_parameter == 0.0;
                    log::info!(
                        "curve: the orbits' odd harmonics vanish at p = {}, Omega = {} (located: {located})",
                        h.parameter,
                        h.omega
                    );
                    halved = Some(halved_end(&mut points, h, located));
                    break CurveEnd::PeriodHalved { located };
                }

                log::debug!(
                    "curve point p = {}, Omega = {}: {} corrector iterations, next ds {:.3e}",
                    q.lambda,
                    c.problem().omega(&q.u),
                    q.iterations,
                    c.step_length()
                );
                for &v in marks {
                    if passes(&last, &q, v) {
                        if let Ok(at) = c.point_at_parameter(&last, &q, v) {
                            marked.push(point(&c, &at));
                        }
                    }
                }
                if let Some((at, ok)) = turning_point(&mut c, &last, &q, p_tolerance) {
                    let n = at.u.len() - 1;
                    turning.push(TurningPoint {
                        parameter: at.lambda,
                        omega: c.problem().omega(&at.u),
                        located: ok,
                        orbit: at.u[..n].to_vec(),
                    });
                }
                let cp = point(&c, &q);
                let g = tested(&mut test, &cp);
                for (i, (&ga, &gb)) in g_last.iter().zip(&g).enumerate() {
                    if ga * gb >= 0.0 {
                        continue;
                    }
                    let located = c.locate::<ContError>(&last, &q, ga, gb, p_tolerance, |c, x| {
                        let xp = point(c, x);
                        Ok(tested(&mut test, &xp).get(i).copied().unwrap_or(f64::NAN))
                    });
                    if let Ok((at, _, ok)) = located {
                        let xp = point(&c, &at);
                        sign_changes.push(SignChange {
                            test: i,
                            at: TurningPoint {
                                parameter: xp.parameter,
                                omega: xp.omega,
                                located: ok,
                                orbit: xp.u,
                            },
                        });
                    }
                }
                g_last = g;
                progress(cp.parameter, cp.omega);
                let outside = cp.omega < omega_window.0 || cp.omega > omega_window.1;
                points.push(cp);
                last = q;
                if outside {
                    break CurveEnd::LeftWindow {
                        omega: points.last().expect("a point").omega,
                    };
                }
                if let Some(end) = c.termination().and_then(curve_end) {
                    break end;
                }
            }
            Ok(StepOutcome::Done(reason)) => break curve_end(reason).unwrap_or(CurveEnd::MaxSteps),
            Err(e) => {
                if let Some(h) = odd.as_ref().and_then(|odd| halving_short_of(&points, odd)) {
                    log::info!(
                        "curve: stopped short of where the orbits' odd harmonics vanish, extrapolated to p = {}, Omega = {} ({e})",
                        h.parameter,
                        h.omega
                    );
                    halved = Some(halved_end(&mut points, h, false));
                    break CurveEnd::PeriodHalved { located: false };
                }
                break CurveEnd::Failed(e.to_string());
            }
        }
    };
    Ok(HalfCurve {
        points,
        turning,
        marked,
        sign_changes,
        halved,
        end,
    })
}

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
const REAL: f64 = 1e-6;

/// The multipliers' scatter between nearby orbits (each solved by Newton to its tolerance),
/// about 1e-10 on the bearing's orbits whatever the Floquet method's own error estimate: the
/// floor of a Floquet curve's noise ([`FloquetCurve`]'s stall tolerance).
const MULTIPLIER_NOISE: f64 = 1e-10;

/// The PD curve's test function, `det(M + I) = prod (mu_i + 1)`, with the critical pair: the
/// multiplier nearest `-1` and the next nearest (its conjugate when it is complex).
///
/// `det(M + I)` is smooth in `(Omega, p)` wherever `M` is, also where two multipliers meet at
/// `-1` (a 1:2 resonance, where each multiplier alone behaves like a square root and the
/// curve of `mu + 1 = 0` for the multiplier nearest `-1` has a kink); its zero set is the
/// same. `None` without multipliers.
fn pd_test(values: &[nalgebra::Complex<f64>]) -> Option<(f64, [nalgebra::Complex<f64>; 2])> {
    let pair = nearest_two(values, -1.0)?;
    Some((crate::branches::det_m_plus_i(values), pair))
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
fn ns_test(values: &[nalgebra::Complex<f64>]) -> Option<(f64, [nalgebra::Complex<f64>; 2])> {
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
    condition: FloquetCondition,
    hb: HarmonicBalance<S>,
    build: Rebuild<S>,
    at: f64,
    p_scale: f64,
    omega_step: f64,
    /// The last converged orbit's coefficients (the warm start).
    pub u: Vec<f64>,
    stability: crate::stability::StabilitySettings,
    /// The last few kept evaluations, `(omega, p, psi, multiplier, orbit)`: the continuation
    /// asks for the same point several times (the corrector's last residual, the point, the
    /// warm start back on it after a location).
    kept: Vec<Kept>,
    /// The last accepted point's orbit with its derivatives in Omega and p: every Newton
    /// solve starts from its linear prediction, which keeps it on the curve's own branch of
    /// orbits where another branch is near (close to a fold of the balance).
    anchor: Option<Anchor>,
    /// The difference steps' scale (1, shrunk where psi curves within a step).
    fd_scale: f64,
    /// The last Jacobian's `[Omega, p, psi, dpsi/dOmega, dpsi/dp]`: the next Jacobian's
    /// `psi`, after a Newton step, says how well the differences predicted it.
    last_newton: Option<[f64; 5]>,
    /// The estimated error of the last Jacobian's `psi`.
    last_noise: f64,
}

/// An orbit of a [`FloquetCurve`] with its tangents.
#[derive(Debug, Clone)]
struct Anchor {
    omega: f64,
    p: f64,
    u: Vec<f64>,
    du_domega: Vec<f64>,
    du_dp: Vec<f64>,
}

/// A kept evaluation of a [`FloquetCurve`].
#[derive(Debug, Clone)]
struct Kept {
    omega: f64,
    p: f64,
    found: Analysed,
}

/// One analysed orbit of a [`FloquetCurve`].
#[derive(Debug, Clone)]
struct Analysed {
    psi: f64,
    multiplier: nalgebra::Complex<f64>,
    /// The critical pair (see [`pd_test`], [`ns_test`]).
    pair: [nalgebra::Complex<f64>; 2],
    /// `psi`'s error from the multipliers' estimated error.
    noise: f64,
    u: Vec<f64>,
}

/// How many kept evaluations a [`FloquetCurve`] remembers.
const KEPT: usize = 4;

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

    fn prepare(&mut self, p: f64) -> Result<(), HbError> {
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
    fn analysed(&mut self, omega: f64, p: f64, keep: bool) -> Result<Analysed, ContError> {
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
    fn residual_at(&mut self, omega: f64, p: f64) -> f64 {
        self.evaluate(omega, p, true).map_or(f64::NAN, |x| x.0)
    }

    /// The radius (scaled by `scales`, the continuation's `(u_scale, lambda_scale)`) of the
    /// circle on which [`trace_floquet`] finds the curve again beyond a kink at `p`: ten
    /// times the larger of [`kink`](Self::kink)'s difference steps, within which the kink
    /// lies.
    fn kink_radius(&self, p: f64, scales: (f64, f64)) -> f64 {
        let (h, hp) = self.kink_steps(p);
        10.0 * (h / scales.0).max(hp / scales.1)
    }

    /// [`kink`](Self::kink)'s difference steps in Omega and p: a tenth of the central
    /// differences' (the corrector's forward differences before any shrinking).
    fn kink_steps(&self, p: f64) -> (f64, f64) {
        (
            0.1 * self.omega_step,
            0.1 * f64::EPSILON.cbrt() * p.abs().max(self.p_scale),
        )
    }

    /// The corrector's forward-difference steps in Omega and p: [`kink_steps`](Self::kink_steps)
    /// scaled by `fd_scale`.
    fn difference_steps(&self, p: f64) -> (f64, f64) {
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
    fn kink_within(&mut self, omega: f64, p: f64, scale: f64) -> Option<f64> {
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
    fn analyse(&mut self, omega: f64, p: f64) -> Result<Analysed, ContError> {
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

/// A point of a Floquet curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FloquetPoint {
    /// The parameter.
    pub parameter: f64,
    /// Omega (rad/s).
    pub omega: f64,
    /// The critical multiplier.
    pub multiplier: nalgebra::Complex<f64>,
    /// The critical pair: the multiplier nearest `-1` and the next nearest (PD), the pair
    /// whose product is 1 (NS).
    pub pair: [nalgebra::Complex<f64>; 2],
    /// The orbit's coefficients.
    pub u: Vec<f64>,
}

/// A strong resonance on an NS curve: the critical pair's angle passes `2 pi / order`
/// (`order` 3 or 4), or the pair becomes real at `+1` (1:1) or `-1` (1:2), which ends the
/// curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Resonance {
    /// 1, 2, 3 or 4.
    pub order: u32,
    /// The parameter.
    pub parameter: f64,
    /// Omega there.
    pub omega: f64,
    /// Whether it was located to the tolerance (the ends at 1:1 and 1:2 are the last point
    /// where the pair is complex).
    pub located: bool,
    /// The HB coefficients of the orbit there (empty where the orbit was not computed).
    pub orbit: Vec<f64>,
}

impl Resonance {
    /// A 1:1 or 1:2 resonance where an NS curve ends, at its last point `lp` (not located).
    fn at_end(order: u32, lp: &FloquetPoint) -> Self {
        Self {
            order,
            parameter: lp.parameter,
            omega: lp.omega,
            located: false,
            orbit: lp.u.clone(),
        }
    }
}

/// One half of a Floquet curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FloquetHalf {
    /// Its points from the start.
    pub points: Vec<FloquetPoint>,
    /// Turning points in the parameter.
    pub turning: Vec<TurningPoint>,
    /// Strong resonances on an NS curve.
    pub resonances: Vec<Resonance>,
    /// Points exactly at the requested parameter values.
    pub marked: Vec<FloquetPoint>,
    /// The kinks of the test function it stepped across.
    pub corners: Vec<Corner>,
    /// Why it ended.
    pub end: CurveEnd,
}

/// A corner of a Floquet curve: a kink of its test function (where a contact appears or
/// vanishes along the orbit, a grazing, the multipliers are not differentiable in Omega and
/// p) at which the continuation's difference derivatives failed and the curve was found again
/// beyond it on a circle round its last point ([`trace_floquet`]).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Corner {
    /// The parameter at the last point before the kink (within a tenth of the Omega
    /// difference step of the kink).
    pub parameter: f64,
    /// Omega there.
    pub omega: f64,
    /// The angle between the curve's directions before and after it (degrees, in the scaled
    /// (Omega, p) plane of the continuation).
    pub angle: f64,
    /// Whether the curve turns back in the parameter there (a turning point at a corner:
    /// beyond it the instability does not exist).
    pub turns: bool,
    /// The relative difference of the test function's one-sided slopes at the last point.
    pub jump: f64,
    /// With the event-driven AFT, the number of switching instants along the orbit before
    /// and after the corner (at the last point of the curve outside the circle round it, and
    /// at the first beyond it, on the circle): different where a contact appears or vanishes
    /// (a grazing).
    pub switching: Option<[usize; 2]>,
    /// The HB coefficients of the orbit at the last point.
    pub orbit: Vec<f64>,
}

/// An NS curve that stops with its pair's angle within this of 0 or pi (rad) ends at a 1:1 or
/// 1:2 resonance.
const STRONG_END: f64 = 0.05;

/// Within this of each other's point (`-1` or `+1`), two multipliers are a double one (a
/// 1:2 or 1:1 resonance): a double multiplier's error is about the square root of a simple
/// one's, some 1e-5.
pub const DOUBLE: f64 = 1e-3;

/// Samples of the test function on the circle round a kink.
const CIRCLE_SAMPLES: usize = 48;

/// Kinks one half of a Floquet curve steps across before it ends there.
const MAX_CORNERS: usize = 4;

/// Where the zero set of `problem`'s test function leaves the circle of scaled radius
/// `radius` round `centre = (Omega, p)`, a point of the curve next to a kink, other than where
/// it came in, at the scaled angle `way_in` (where the traced path crosses the circle):
/// `(Omega, p)` there. `scales` are the continuation's `(u_scale, lambda_scale)`.
///
/// The circle is sampled at [`CIRCLE_SAMPLES`] angles, offset so that the way in lies midway
/// between two; round every sample where `|psi|` dips (below both neighbours, all three of one
/// sign) the extremum is sought by golden section, since two crossings closer than the samples
/// (a thin wedge of the instability's region at a corner) show no sign change between them.
/// The sign change nearest the way in is the way in; exactly one other must remain, which is
/// located on the circle by the Illinois iteration.
///
/// # Errors
/// Why the curve was not found beyond the kink (no way in, or several ways out).
fn across_kink<S: System + Clone>(
    problem: &mut FloquetCurve<S>,
    centre: (f64, f64),
    way_in: f64,
    radius: f64,
    scales: (f64, f64),
) -> Result<(f64, f64), String> {
    use std::f64::consts::{PI, TAU};
    let at = |theta: f64| {
        (
            centre.0 + radius * theta.cos() * scales.0,
            centre.1 + radius * theta.sin() * scales.1,
        )
    };
    let mut psi = |theta: f64| {
        let (w, p) = at(theta);
        problem.evaluate(w, p, false).map_or(f64::NAN, |x| x.0)
    };
    let step = TAU / CIRCLE_SAMPLES as f64;
    let start = way_in + 0.5 * step;
    let mut samples: Vec<(f64, f64)> = (0..CIRCLE_SAMPLES)
        .map(|k| {
            let theta = start + k as f64 * step;
            (theta, psi(theta))
        })
        .collect();
    log::debug!(
        "circle of scaled radius {radius:e} round {centre:?}, the way in at {way_in}: psi {:?}",
        samples.iter().map(|x| x.1).collect::<Vec<_>>()
    );
    let m = CIRCLE_SAMPLES;
    let dips: Vec<usize> = (0..m)
        .filter(|&k| {
            let (a, b, c) = (
                samples[(k + m - 1) % m].1,
                samples[k].1,
                samples[(k + 1) % m].1,
            );
            a * b > 0.0 && b * c > 0.0 && b.abs() < a.abs() && b.abs() < c.abs()
        })
        .collect();
    for k in dips {
        // Golden section for the extremum of psi towards zero on the two intervals round it.
        let sign = samples[k].1.signum();
        // The minimum of sign psi is the maximum of its negative (negation is exact), until
        // it crosses zero, turns non-finite or reaches the resolution (checked before every
        // step).
        let bracket = (samples[k].0 - step, samples[k].0 + step);
        let [(x1, f1), (x2, f2)] = crate::roots::golden_max(
            |t| -(sign * psi(t)),
            bracket,
            40,
            |_, lo, hi, f1, f2| {
                !(f1.is_finite() && f2.is_finite())
                    || f1 > 0.0
                    || f2 > 0.0
                    || radius * (hi - lo) < 1e-9
            },
        );
        let found = [(x1, -sign * f1), (x2, -sign * f2)];
        samples.extend(
            found
                .into_iter()
                .filter(|x| x.1.is_finite())
                .map(|(t, v)| (start + (t - start).rem_euclid(TAU), v)),
        );
    }
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = samples.len();
    // Sign changes between consecutive samples round the circle: (lower end, upper end).
    let mut changes: Vec<((f64, f64), (f64, f64))> = (0..n)
        .filter(|&k| samples[k].1 * samples[(k + 1) % n].1 < 0.0)
        .map(|k| {
            let (a, b) = (samples[k], samples[(k + 1) % n]);
            (a, if k + 1 == n { (b.0 + TAU, b.1) } else { b })
        })
        .collect();
    let off = |c: &((f64, f64), (f64, f64))| {
        let mid = 0.5 * (c.0 .0 + c.1 .0) - way_in;
        (mid - TAU * (mid / TAU).round()).abs()
    };
    let nearest = changes
        .iter()
        .enumerate()
        .min_by(|a, b| off(a.1).total_cmp(&off(b.1)))
        .map(|(i, c)| (i, off(c)));
    match nearest {
        Some((i, d)) if d < PI / 4.0 => {
            changes.remove(i);
        }
        _ => {
            return Err(format!(
                "on a circle of scaled radius {radius:.1e} round the last point the test function does not change sign where the curve came in"
            ))
        }
    }
    let [(a, b)] = changes[..] else {
        return Err(format!(
            "on a circle of scaled radius {radius:.1e} round the last point the test function changes sign {} times besides where the curve came in (1 expected)",
            changes.len()
        ));
    };
    let end = |x: (f64, f64)| hb_core::roots::End {
        s: x.0,
        g: x.1,
        at: (),
    };
    let found = hb_core::roots::illinois(
        end(a),
        end(b),
        60,
        |lo, hi| radius * (lo.s - hi.s).abs() < 1e-10,
        |s, _, _| {
            let g = psi(s);
            Ok::<_, ()>(g.is_finite().then_some((g, ())))
        },
    )
    .map_err(|()| "the location on the circle failed".to_string())?;
    let theta = match found {
        hb_core::roots::Located::Exact(e) => e.s,
        hb_core::roots::Located::Bracket { lo, hi } => {
            if lo.g.abs() <= hi.g.abs() {
                lo.s
            } else {
                hi.s
            }
        }
    };
    Ok(at(theta))
}

/// The scaled angle at which the path `points` crosses the circle of scaled radius `radius`
/// round its last point, coming in, with the index of the last point outside the circle;
/// `None` when the whole path lies inside it.
fn way_in(points: &[FloquetPoint], radius: f64, scales: (f64, f64)) -> Option<(f64, usize)> {
    let c = points.last()?;
    let off = |q: &FloquetPoint| {
        (
            (q.omega - c.omega) / scales.0,
            (q.parameter - c.parameter) / scales.1,
        )
    };
    let mut inner = (0.0_f64, 0.0_f64);
    for (i, q) in points.iter().enumerate().rev().skip(1) {
        let o = off(q);
        let (d, di) = (o.0.hypot(o.1), inner.0.hypot(inner.1));
        if d >= radius {
            let t = (radius - di) / (d - di);
            let x = (inner.0 + t * (o.0 - inner.0), inner.1 + t * (o.1 - inner.1));
            return Some((x.1.atan2(x.0), i));
        }
        inner = o;
    }
    None
}

/// Traces a [`FloquetCurve`] from `(omega0, p0)` in `direction` of p, as [`trace`] does.
///
/// # Errors
/// The start does not converge.
#[allow(clippy::too_many_arguments)]
pub fn trace_floquet<S: System + Clone>(
    problem: FloquetCurve<S>,
    omega0: f64,
    p0: f64,
    direction: f64,
    settings: engine::Settings,
    omega_window: (f64, f64),
    p_tolerance: f64,
    marks: &[f64],
    progress: &mut dyn FnMut(f64, f64),
) -> Result<FloquetHalf, ContError> {
    let ns = problem.condition == FloquetCondition::NeimarkSacker;
    let mut c = Continuation::new(problem, &[omega0], p0, direction, settings)?;
    let point = |c: &mut Continuation<FloquetCurve<S>>, q: &Point| -> Option<FloquetPoint> {
        let (w, p) = (q.u[0], q.lambda);
        let a = c.problem_mut().analysed(w, p, true).ok()?;
        Some(FloquetPoint {
            parameter: p,
            omega: w,
            multiplier: a.multiplier,
            pair: a.pair,
            u: a.u,
        })
    };
    // Half the trace of M on the critical pair's plane: +1 at a 1:1 resonance, -1 at 1:2.
    let kappa = |pair: &[nalgebra::Complex<f64>; 2]| 0.5 * (pair[0] + pair[1]).re;
    let mut last = c.current().clone();
    let Some(first) = point(&mut c, &last) else {
        return Err(ContError::Singular { lambda: p0 });
    };
    let angle = |m: &nalgebra::Complex<f64>| m.im.atan2(m.re);
    c.problem_mut()
        .anchor_at(first.omega, first.parameter, &first.u)?;
    let mut points = vec![first];
    let (mut turning, mut resonances, mut marked) = (Vec::new(), Vec::new(), Vec::new());
    let mut corners: Vec<Corner> = Vec::new();
    let end = loop {
        match c.step() {
            Ok(StepOutcome::Point(q)) => {
                let Some(fp) = point(&mut c, &q) else {
                    if ns {
                        // The pair became real: a 1:1 or 1:2 resonance at the last point.
                        let lp = points.last().expect("a point");
                        let order = if lp.multiplier.re > 0.0 { 1 } else { 2 };
                        resonances.push(Resonance::at_end(order, lp));
                    }
                    break CurveEnd::Failed("the critical multiplier left its kind".into());
                };
                // A 1:1 or 1:2 resonance on an NS curve: half the pair's trace crosses +1 or
                // -1, and beyond it the pair is real (a neutral saddle, no NS point). The
                // curve ends there: the rest of this step is cut at the located point.
                let (mut q, mut fp) = (q, fp);
                let mut strong = None;
                if ns {
                    let before = kappa(&points.last().expect("a point").pair);
                    for (order, target) in [(1u32, 1.0), (2, -1.0)] {
                        let (ga, gb) = (before - target, kappa(&fp.pair) - target);
                        if ga * gb >= 0.0 {
                            continue;
                        }
                        let located =
                            c.locate::<ContError>(&last, &q, ga, gb, p_tolerance, |c, x| {
                                let a = c.problem_mut().analysed(x.u[0], x.lambda, false)?;
                                Ok(kappa(&a.pair) - target)
                            });
                        let Some((at, ok, afp)) = located
                            .ok()
                            .and_then(|(at, _, ok)| point(&mut c, &at).map(|f| (at, ok, f)))
                        else {
                            break;
                        };
                        resonances.push(Resonance {
                            order,
                            parameter: afp.parameter,
                            omega: afp.omega,
                            located: ok,
                            orbit: afp.u.clone(),
                        });
                        strong = Some((order, ok, angle(&afp.multiplier).abs()));
                        (q, fp) = (at, afp);
                        break;
                    }
                } else {
                    // A 1:2 resonance on a PD curve: the next multiplier crosses -1 there too
                    // (the pair's product passes 1); the curve goes on.
                    let g = |pair: &[nalgebra::Complex<f64>; 2]| (pair[0] * pair[1]).re - 1.0;
                    let (ga, gb) = (g(&points.last().expect("a point").pair), g(&fp.pair));
                    if ga * gb < 0.0 {
                        let located =
                            c.locate::<ContError>(&last, &q, ga, gb, p_tolerance, |c, x| {
                                let a = c.problem_mut().analysed(x.u[0], x.lambda, false)?;
                                Ok(g(&a.pair))
                            });
                        if let Ok((at, _, ok)) = located {
                            let found = c.problem_mut().analysed(at.u[0], at.lambda, false);
                            // Not where the next nearest multiplier merely changed (two
                            // others equally far from -1 on either side of it).
                            if let Some(a) = found
                                .ok()
                                .filter(|a| a.pair.iter().all(|m| (m + 1.0).norm() < DOUBLE))
                            {
                                resonances.push(Resonance {
                                    order: 2,
                                    parameter: at.lambda,
                                    omega: at.u[0],
                                    located: ok,
                                    orbit: a.u,
                                });
                            }
                        }
                    }
                }
                if let Some((at, ok)) = turning_point(&mut c, &last, &q, p_tolerance) {
                    let orbit = c.problem_mut().orbit_at(at.u[0], at.lambda);
                    turning.push(TurningPoint {
                        parameter: at.lambda,
                        omega: at.u[0],
                        located: ok,
                        orbit,
                    });
                }
                let prev = points.last().expect("a point").clone();
                if ns {
                    for order in [3u32, 4] {
                        let target = std::f64::consts::TAU / order as f64;
                        let (ga, gb) = (
                            angle(&prev.multiplier) - target,
                            angle(&fp.multiplier) - target,
                        );
                        if ga * gb < 0.0 {
                            let located =
                                c.locate::<ContError>(&last, &q, ga, gb, p_tolerance, |c, x| {
                                    let (_, m) =
                                        c.problem_mut().evaluate(x.u[0], x.lambda, false)?;
                                    Ok(angle(&m) - target)
                                });
                            if let Ok((at, _, ok)) = located {
                                let orbit = c.problem_mut().orbit_at(at.u[0], at.lambda);
                                resonances.push(Resonance {
                                    order,
                                    parameter: at.lambda,
                                    omega: at.u[0],
                                    located: ok,
                                    orbit,
                                });
                            }
                        }
                    }
                }
                for &v in marks {
                    if passes(&last, &q, v) {
                        if let Ok(at) = c.point_at_parameter(&last, &q, v) {
                            if let Some(mp) = point(&mut c, &at) {
                                marked.push(mp);
                            }
                        }
                    }
                }
                log::debug!(
                    "Floquet curve point p = {}, Omega = {}: {} corrector iterations, next ds {:.3e}",
                    fp.parameter,
                    fp.omega,
                    q.iterations,
                    c.step_length()
                );
                // The warm start back on the newest point's orbit (a Newton solve from the
                // last location's orbit could reach another orbit of the same balance), with
                // its tangents.
                c.problem_mut().u.clone_from(&fp.u);
                if let Err(e) = c.problem_mut().anchor_at(fp.omega, fp.parameter, &fp.u) {
                    break CurveEnd::Failed(e.to_string());
                }
                progress(fp.parameter, fp.omega);
                let outside = fp.omega < omega_window.0 || fp.omega > omega_window.1;
                points.push(fp);
                last = q;
                if outside {
                    break CurveEnd::LeftWindow {
                        omega: points.last().expect("a point").omega,
                    };
                }
                if let Some((order, located, angle)) = strong {
                    break CurveEnd::Resonance {
                        order,
                        angle,
                        located,
                    };
                }
                if let Some(end) = c.termination().and_then(curve_end) {
                    break end;
                }
            }
            Ok(StepOutcome::Done(reason)) => break curve_end(reason).unwrap_or(CurveEnd::MaxSteps),
            Err(e) => {
                // Where the steps shrank to nothing, say whether psi has a kink there; if so,
                // find the curve again beyond it on a circle round the last point.
                let lp = points.last().expect("a point").clone();
                let kink = matches!(e, ContError::StepTooSmall { .. })
                    .then(|| c.problem_mut().kink(lp.omega, lp.parameter))
                    .flatten();
                let Some(jump) = kink else {
                    break CurveEnd::Failed(e.to_string());
                };
                let failed = |why: &str| {
                    CurveEnd::Failed(format!(
                        "{e}: the test function has a kink within a difference step of the last point (its one-sided slopes differ by {:.0} %), so the corrector's differences are no derivative there (with the sampled AFT, a contact transition crossing a sample time; with either AFT, one where a contact appears or vanishes, a grazing); {why}",
                        100.0 * jump
                    ))
                };
                if corners.len() == MAX_CORNERS {
                    break failed("the curve was not followed across it");
                }
                let scales = (settings.u_scale, settings.lambda_scale);
                let radius = c.problem().kink_radius(lp.parameter, scales);
                let Some((way_in, outside)) = way_in(&points, radius, scales) else {
                    break failed("the curve is shorter than the circle round the kink");
                };
                let incoming = (-way_in.cos(), -way_in.sin());
                let (w, p) = match across_kink(
                    c.problem_mut(),
                    (lp.omega, lp.parameter),
                    way_in,
                    radius,
                    scales,
                ) {
                    Ok(x) => x,
                    Err(why) => break failed(&why),
                };
                let mut problem = c.into_problem();
                problem.fd_scale = 1.0;
                problem.last_newton = None;
                c = match Continuation::new(problem, &[w], p, 1.0, settings) {
                    Ok(c) => c,
                    Err(e2) => break failed(&format!("the curve beyond it did not start: {e2}")),
                };
                let q = c.current().clone();
                let out = (
                    (q.u[0] - lp.omega) / scales.0,
                    (q.lambda - lp.parameter) / scales.1,
                );
                c.orient(&[out.0, out.1]);
                let Some(fp) = point(&mut c, &q) else {
                    break failed("the test function failed beyond it");
                };
                if let Err(e2) = c.problem_mut().anchor_at(fp.omega, fp.parameter, &fp.u) {
                    break failed(&e2.to_string());
                }
                let cos = (incoming.0 * out.0 + incoming.1 * out.1)
                    / (incoming.0.hypot(incoming.1) * out.0.hypot(out.1));
                // The contacts on the two sides: at the last point outside the circle (the
                // kink lies within a tenth of its radius from the last point) and beyond.
                let q0 = &points[outside];
                let before = c
                    .problem_mut()
                    .switching_instants(q0.omega, q0.parameter, &q0.u);
                let after = c
                    .problem_mut()
                    .switching_instants(fp.omega, fp.parameter, &fp.u);
                let corner = Corner {
                    parameter: lp.parameter,
                    omega: lp.omega,
                    angle: cos.clamp(-1.0, 1.0).acos().to_degrees(),
                    turns: incoming.1 * out.1 < 0.0,
                    jump,
                    switching: before.zip(after).map(|(a, b)| [a, b]),
                    orbit: lp.u.clone(),
                };
                log::info!(
                    "Floquet curve: across a kink at p = {}, Omega = {} (the direction turns by {:.1} degrees), on at p = {}, Omega = {}",
                    corner.parameter,
                    corner.omega,
                    corner.angle,
                    fp.parameter,
                    fp.omega
                );
                // A turning point located within the circle comes from differences that
                // straddle the kink; the corner is the curve's turn there.
                let near = |t: &TurningPoint| {
                    ((t.omega - lp.omega) / scales.0).hypot((t.parameter - lp.parameter) / scales.1)
                        <= radius
                };
                turning.retain(|t| !near(t));
                if corner.turns {
                    turning.push(TurningPoint {
                        parameter: corner.parameter,
                        omega: corner.omega,
                        located: false,
                        orbit: corner.orbit.clone(),
                    });
                }
                corners.push(corner);
                progress(fp.parameter, fp.omega);
                points.push(fp);
                last = c.current().clone();
            }
        }
    };
    // An NS curve that stops with its pair next to +1 or -1 ends at a 1:1 or 1:2 resonance:
    // there the pair becomes real (at +1 on a fold curve of the orbits, where the multipliers
    // change like a square root and the steps shrink to nothing).
    let end = match end {
        CurveEnd::Failed(_) | CurveEnd::MaxSteps if ns => {
            let lp = points.last().expect("a point");
            let a = angle(&lp.multiplier).abs();
            let order = if a < STRONG_END {
                Some(1)
            } else if std::f64::consts::PI - a < STRONG_END {
                Some(2)
            } else {
                resonances
                    .last()
                    .filter(|r| r.order <= 2 && r.parameter == lp.parameter)
                    .map(|r| r.order)
            };
            match order {
                Some(order) => {
                    if !resonances
                        .iter()
                        .any(|r| r.order == order && r.parameter == lp.parameter)
                    {
                        resonances.push(Resonance::at_end(order, lp));
                    }
                    CurveEnd::Resonance {
                        order,
                        angle: a,
                        located: false,
                    }
                }
                None => end,
            }
        }
        e => e,
    };
    Ok(FloquetHalf {
        points,
        turning,
        resonances,
        marked,
        corners,
        end,
    })
}
