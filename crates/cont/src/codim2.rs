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
    /// Why it ended.
    pub end: CurveEnd,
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

/// Whether the step from `a` to `b` passes the parameter value `v` (or ends on it).
fn passes(a: &Point, b: &Point, v: f64) -> bool {
    (a.lambda - v) * (b.lambda - v) < 0.0 || b.lambda == v
}

/// Traces the curve of `problem` from `(u0, omega0)` at `p0` in the direction `direction`
/// (`+1` or `-1` in p) within `settings`' parameter bounds and the Omega window
/// `[omega_min, omega_max]`, locating its turning points in p to `p_tolerance`, and a point
/// exactly at each value of `marks` it passes (to `p_tolerance`).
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
    let end = loop {
        match c.step() {
            Ok(StepOutcome::Point(q)) => {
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
                    turning.push(TurningPoint {
                        parameter: at.lambda,
                        omega: c.problem().omega(&at.u),
                        located: ok,
                    });
                }
                let cp = point(&c, &q);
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
            Err(e) => break CurveEnd::Failed(e.to_string()),
        }
    };
    Ok(HalfCurve {
        points,
        turning,
        marked,
        end,
    })
}

/// Which Floquet condition a [`FloquetCurve`] follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloquetCondition {
    /// A real multiplier at `-1`: `psi = mu + 1` for the real multiplier nearest `-1`.
    PeriodDoubling,
    /// A complex pair on the unit circle: `psi = |mu|^2 - 1` for the complex multiplier (upper
    /// half plane) nearest the circle.
    NeimarkSacker,
}

/// A curve of PD or NS points as the zero set of one scalar function of `(Omega, p)`: at each
/// `(Omega, p)` the balance is solved by Newton (warm-started from the last orbit) and the
/// multipliers computed by the accurate method, and `psi` is the test function `branches`
/// locates its points on. An [`engine::Problem`] of dimension 1 (unknown Omega, parameter p),
/// its derivatives central differences (step `omega_step` in Omega, `eps^(1/3) max(|p|,
/// p_scale)` in p). The curve is exactly where one-parameter runs find their points, and the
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

    /// The corrector's residual at `(omega, p)`: `psi` (NaN where it fails).
    fn residual_at(&mut self, omega: f64, p: f64) -> f64 {
        self.evaluate(omega, p, true).map_or(f64::NAN, |x| x.0)
    }

    /// The larger relative difference of `psi`'s one-sided slopes at `(omega, p)` in Omega and
    /// in p, over the corrector's difference steps, when it exceeds a tenth (a kink within a
    /// step, where the differences are no derivative); `None` otherwise or when an analysis
    /// fails.
    pub fn kink(&mut self, omega: f64, p: f64) -> Option<f64> {
        let h = 0.1 * self.omega_step;
        let hp = 0.1 * f64::EPSILON.cbrt() * p.abs().max(self.p_scale);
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
            FloquetCondition::PeriodDoubling => values
                .iter()
                .filter(|m| m.im.abs() <= 1e-9 * m.norm().max(1.0))
                .min_by(|a, b| (**a + 1.0).norm().total_cmp(&(**b + 1.0).norm()))
                .map(|m| (m.re + 1.0, *m)),
            FloquetCondition::NeimarkSacker => values
                .iter()
                .filter(|m| m.im > 1e-6)
                .min_by(|a, b| (a.norm() - 1.0).abs().total_cmp(&(b.norm() - 1.0).abs()))
                .map(|m| (m.norm_sqr() - 1.0, *m)),
        };
        let Some((psi, multiplier)) = found else {
            return Err(ContError::Singular { lambda: p });
        };
        Ok(Analysed { psi, multiplier, u })
    }
}

impl<S: System + Clone> engine::Problem for FloquetCurve<S> {
    fn dim(&self) -> usize {
        1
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
        let base = self.evaluate(w, p, true).map_or(f64::NAN, |x| x.0);
        let h = 0.1 * self.omega_step;
        let hp = 0.1 * f64::EPSILON.cbrt() * p.abs().max(self.p_scale);
        let d = |s: &mut Self, a: f64, pa: f64, step: f64| -> f64 {
            s.evaluate(a, pa, false)
                .map_or(f64::NAN, |x| (x.0 - base) / step)
        };
        ju[(0, 0)] = d(self, w + h, p, h);
        jl[0] = d(self, w, p + hp, hp);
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
    /// Why it ended.
    pub end: CurveEnd,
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
        let (_, m) = c.problem_mut().evaluate(w, p, true).ok()?;
        Some(FloquetPoint {
            parameter: p,
            omega: w,
            multiplier: m,
            u: c.problem().u.clone(),
        })
    };
    let mut last = c.current().clone();
    let Some(first) = point(&mut c, &last) else {
        return Err(ContError::Singular { lambda: p0 });
    };
    let angle = |m: &nalgebra::Complex<f64>| m.im.atan2(m.re);
    c.problem_mut()
        .anchor_at(first.omega, first.parameter, &first.u)?;
    let mut points = vec![first];
    let (mut turning, mut resonances, mut marked) = (Vec::new(), Vec::new(), Vec::new());
    let end = loop {
        match c.step() {
            Ok(StepOutcome::Point(q)) => {
                let Some(fp) = point(&mut c, &q) else {
                    if ns {
                        // The pair became real: a 1:1 or 1:2 resonance at the last point.
                        let lp = points.last().expect("a point");
                        let order = if lp.multiplier.re > 0.0 { 1 } else { 2 };
                        resonances.push(Resonance {
                            order,
                            parameter: lp.parameter,
                            omega: lp.omega,
                            located: false,
                        });
                    }
                    break CurveEnd::Failed("the critical multiplier left its kind".into());
                };
                turning.extend(
                    turning_point(&mut c, &last, &q, p_tolerance).map(|(at, ok)| TurningPoint {
                        parameter: at.lambda,
                        omega: at.u[0],
                        located: ok,
                    }),
                );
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
                                resonances.push(Resonance {
                                    order,
                                    parameter: at.lambda,
                                    omega: at.u[0],
                                    located: ok,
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
                if let Some(end) = c.termination().and_then(curve_end) {
                    break end;
                }
            }
            Ok(StepOutcome::Done(reason)) => break curve_end(reason).unwrap_or(CurveEnd::MaxSteps),
            Err(e) => {
                // Where the steps shrank to nothing, say whether psi has a kink there.
                let lp = points.last().expect("a point");
                let kink = matches!(e, ContError::StepTooSmall { .. })
                    .then(|| c.problem_mut().kink(lp.omega, lp.parameter))
                    .flatten();
                break CurveEnd::Failed(match kink {
                    Some(jump) => format!(
                        "{e}: the test function has a kink within a difference step of the last point (its one-sided slopes differ by {:.0} %), so the corrector's differences are no derivative there (with the sampled AFT, a contact transition crossing a sample time; with either AFT, one where a contact appears or vanishes, a grazing)",
                        100.0 * jump
                    ),
                    None => e.to_string(),
                });
            }
        }
    };
    Ok(FloquetHalf {
        points,
        turning,
        resonances,
        marked,
        end,
    })
}
