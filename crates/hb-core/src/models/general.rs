//! A general model assembled from linear matrices and a library of nonlinear elements: the
//! system of a model file (`hbcont.model`, see [`super::file`]).
//!
//! ```text
//! M q'' + (C + Omega G) q' + K q + sum_e w_e g_e(w_e . q, w_e . q', phi)
//!     = f_0 + sum_k s_k(Omega) (c_k cos(k phi) + d_k sin(k phi)),    s_k = 1 or Omega^2
//! ```
//!
//! Elements ([`Element`]) act along a direction `w` (the scalar `u = w . q`) with a force law
//! `g(u, u', phi)` and its analytic tangents `dg/du`, `dg/du'`, or are ball bearings on two
//! dofs (the rotor-bearing force of the flagship model, with any contact exponent). Stiffness
//! modulation `k(phi) = k (1 + sum_j (a_j cos(j phi) + b_j sin(j phi)))` makes springs
//! parametric (gear mesh stiffness). Units are the file's: the code assumes none.
//!
//! The smallest period in `phi` is `2 pi / p`, `p` the greatest common divisor of every
//! harmonic order of the excitation, every modulation order and every bearing's ball count.

use super::matrix::Matrix;
use crate::{PieceNodes, System};

/// A force law along one direction, `g(u, u', phi)`.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// `k(phi) u`.
    Linear {
        /// Stiffness `k`.
        stiffness: f64,
    },
    /// `k(phi) max(u - gap, 0)`.
    Unilateral {
        /// Gap.
        gap: f64,
        /// Stiffness.
        stiffness: f64,
    },
    /// `k max(u - gap, 0)^exponent`.
    Hertz {
        /// Gap.
        gap: f64,
        /// Stiffness.
        stiffness: f64,
        /// Exponent (`>= 1`).
        exponent: f64,
    },
    /// `k(phi) (u - gap)` for `u > gap`, `k(phi) (u + gap)` for `u < -gap`, zero between.
    DeadZone {
        /// Half-width of the dead zone (`>= 0`).
        gap: f64,
        /// Stiffness.
        stiffness: f64,
    },
    /// `k u^3`.
    Cubic {
        /// Stiffness.
        stiffness: f64,
    },
    /// `limit tanh(u' / velocity_scale)` (regularised Coulomb friction).
    TanhFriction {
        /// Friction force limit.
        limit: f64,
        /// Velocity scale of the regularisation (`> 0`).
        velocity_scale: f64,
    },
}

impl Law {
    /// `(g, dg/du, dg/du')` at `(u, v)` with the modulation factor `m` (1 when unmodulated).
    fn eval(&self, u: f64, v: f64, m: f64) -> (f64, f64, f64) {
        match *self {
            Law::Linear { stiffness } => (stiffness * m * u, stiffness * m, 0.0),
            Law::Unilateral { gap, stiffness } => {
                let d = u - gap;
                if d > 0.0 {
                    (stiffness * m * d, stiffness * m, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            Law::Hertz {
                gap,
                stiffness,
                exponent,
            } => {
                let d = u - gap;
                if d > 0.0 {
                    let p = d.powf(exponent - 1.0);
                    (stiffness * p * d, stiffness * exponent * p, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            Law::DeadZone { gap, stiffness } => {
                let k = stiffness * m;
                if u > gap {
                    (k * (u - gap), k, 0.0)
                } else if u < -gap {
                    (k * (u + gap), k, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            Law::Cubic { stiffness } => (stiffness * u * u * u, 3.0 * stiffness * u * u, 0.0),
            Law::TanhFriction {
                limit,
                velocity_scale,
            } => {
                let t = (v / velocity_scale).tanh();
                (limit * t, 0.0, limit * (1.0 - t * t) / velocity_scale)
            }
        }
    }

    /// Switching functions of the law at `u` (where the force is not smooth).
    fn switching(&self, u: f64, out: &mut [f64]) {
        match *self {
            Law::Unilateral { gap, .. } | Law::Hertz { gap, .. } => out[0] = u - gap,
            Law::DeadZone { gap, .. } => {
                out[0] = u - gap;
                out[1] = u + gap;
            }
            _ => {}
        }
    }

    fn switching_count(&self) -> usize {
        match self {
            Law::Unilateral { .. } | Law::Hertz { .. } => 1,
            Law::DeadZone { .. } => 2,
            _ => 0,
        }
    }
}

/// One nonlinear element of a [`Model`].
#[derive(Debug, Clone, PartialEq)]
pub enum Element {
    /// A ball bearing on the dofs `(x, y)`: ball `i` at `theta_i = 2 pi (i-1)/balls + phi`,
    /// `d_i = x cos theta_i + y sin theta_i - clearance`, force
    /// `contact_stiffness max(d_i, 0)^exponent` along `(cos theta_i, sin theta_i)`.
    BallBearing {
        /// Index of the `x` dof.
        x: usize,
        /// Index of the `y` dof.
        y: usize,
        /// Number of balls.
        balls: usize,
        /// cos and sin of the ball offsets `2 pi (i-1) / balls`.
        offsets: Vec<(f64, f64)>,
        /// Radial clearance.
        clearance: f64,
        /// Contact stiffness.
        contact_stiffness: f64,
        /// Contact exponent (1.5 for Hertz point contact).
        exponent: f64,
    },
    /// A force law along the direction `w` (sparse: `(dof, weight)`), optionally modulated.
    Directional {
        /// The direction `w`.
        direction: Vec<(usize, f64)>,
        /// The force law.
        law: Law,
        /// Stiffness modulation terms `(order, cos, sin)` (empty: none).
        modulation: Vec<(f64, f64, f64)>,
    },
}

impl Element {
    /// A ball bearing element.
    pub fn ball_bearing(
        x: usize,
        y: usize,
        balls: usize,
        clearance: f64,
        contact_stiffness: f64,
        exponent: f64,
    ) -> Self {
        let offsets = (0..balls)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / balls as f64;
                (a.cos(), a.sin())
            })
            .collect();
        Element::BallBearing {
            x,
            y,
            balls,
            offsets,
            clearance,
            contact_stiffness,
            exponent,
        }
    }

    /// The dofs the element acts on (`coupled`: only those of a nonzero weight).
    fn dofs(&self, coupled: bool) -> Vec<usize> {
        match self {
            Element::BallBearing { x, y, .. } => vec![*x, *y],
            Element::Directional { direction, .. } => direction
                .iter()
                .filter(|(_, w)| !coupled || *w != 0.0)
                .map(|(i, _)| *i)
                .collect(),
        }
    }

    fn switching_count(&self) -> usize {
        match self {
            Element::BallBearing { balls, .. } => *balls,
            Element::Directional { law, .. } => law.switching_count(),
        }
    }
}

/// A harmonic excitation term `(c cos(k phi) + d sin(k phi))`, per dof.
#[derive(Debug, Clone, PartialEq)]
pub struct Harmonic {
    /// Order `k >= 1`.
    pub k: usize,
    /// Cosine amplitudes per dof.
    pub cos: Vec<f64>,
    /// Sine amplitudes per dof.
    pub sin: Vec<f64>,
    /// Multiplied by `Omega^2` (unbalance) when true.
    pub omega_squared: bool,
}

/// A general model: named dofs, linear matrices, excitation, nonlinear elements.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Name (free text).
    pub name: String,
    /// Names of the dofs.
    pub dofs: Vec<String>,
    mass: Matrix,
    damping: Matrix,
    stiffness: Option<Matrix>,
    gyroscopic: Option<Matrix>,
    constant: Vec<f64>,
    harmonics: Vec<Harmonic>,
    elements: Vec<Element>,
    /// The default range of Omega, when the file gives one.
    pub omega_range: Option<(f64, f64)>,
    period_order: usize,
    velocity_dependent: bool,
    switching: usize,
    omega_squared: bool,
    /// The first element writes every entry of the force and its tangent.
    first_covers: bool,
    /// The tangent entries the elements can fill (`None`: all of them).
    pattern: Option<Vec<(usize, usize)>>,
    /// Every element is a ball bearing, on dofs no other element acts on
    /// ([`System::piece_forces`]).
    bearings_only: bool,
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Parts of a [`Model`], assembled and checked by [`Model::new`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelParts {
    /// Name.
    pub name: String,
    /// Dof names.
    pub dofs: Vec<String>,
    /// `M` (a dense row-major `Vec<f64>` converts with `.into()`).
    pub mass: Matrix,
    /// `C`.
    pub damping: Matrix,
    /// `K` (`None`: zero).
    pub stiffness: Option<Matrix>,
    /// `G` (`None`: zero).
    pub gyroscopic: Option<Matrix>,
    /// Static force per dof.
    pub constant: Vec<f64>,
    /// Harmonic excitation.
    pub harmonics: Vec<Harmonic>,
    /// Nonlinear elements.
    pub elements: Vec<Element>,
    /// Default Omega range.
    pub omega_range: Option<(f64, f64)>,
}

impl Model {
    /// The damping matrix `C`.
    pub fn damping_matrix(&self) -> &Matrix {
        &self.damping
    }

    /// The stiffness matrix `K` (`None`: zero).
    pub fn stiffness_matrix(&self) -> Option<&Matrix> {
        self.stiffness.as_ref()
    }

    /// Assembles a model. Sizes are assumed consistent (the file reader checks them with
    /// pointers); returns `None` when nothing in the model is periodic in `phi`.
    pub fn new(parts: ModelParts) -> Option<Self> {
        let mut p = 0;
        for h in &parts.harmonics {
            p = gcd(p, h.k);
        }
        for e in &parts.elements {
            match e {
                Element::BallBearing { balls, .. } => p = gcd(p, *balls),
                Element::Directional { modulation, .. } => {
                    for &(k, _, _) in modulation {
                        p = gcd(p, k as usize);
                    }
                }
            }
        }
        if p == 0 {
            return None;
        }
        let velocity_dependent = parts.elements.iter().any(|e| {
            matches!(
                e,
                Element::Directional {
                    law: Law::TanhFriction { .. },
                    ..
                }
            )
        });
        let switching = parts.elements.iter().map(Element::switching_count).sum();
        let omega_squared = parts.harmonics.iter().any(|h| h.omega_squared);
        let n = parts.dofs.len();
        let first_covers = match parts.elements.first() {
            Some(Element::BallBearing { x, y, .. }) => n == 2 && x != y,
            Some(Element::Directional { direction, .. }) => {
                let mut seen = vec![false; n];
                direction.iter().for_each(|&(i, _)| seen[i] = true);
                seen.iter().all(|s| *s) && direction.len() == n
            }
            None => false,
        };
        let n = parts.dofs.len();
        let mut pattern: Vec<(usize, usize)> = Vec::new();
        for e in &parts.elements {
            let dofs = e.dofs(true);
            for &i in &dofs {
                for &j in &dofs {
                    pattern.push((i, j));
                }
            }
        }
        pattern.sort_unstable();
        pattern.dedup();
        let pattern = (pattern.len() < n * n).then_some(pattern);
        let mut taken = vec![false; n];
        let bearings_only = parts.elements.iter().all(|e| match e {
            Element::BallBearing { x, y, .. } => {
                x != y
                    && !std::mem::replace(&mut taken[*x], true)
                    && !std::mem::replace(&mut taken[*y], true)
            }
            Element::Directional { .. } => false,
        });
        Some(Self {
            pattern,
            bearings_only,
            name: parts.name,
            dofs: parts.dofs,
            mass: parts.mass,
            damping: parts.damping,
            stiffness: parts.stiffness,
            gyroscopic: parts.gyroscopic,
            constant: parts.constant,
            harmonics: parts.harmonics,
            elements: parts.elements,
            omega_range: parts.omega_range,
            period_order: p,
            velocity_dependent,
            switching,
            omega_squared,
            first_covers,
        })
    }

    /// The bearing benchmark of [`crate::models::Bearing`] as a general model: dofs `x`, `y`,
    /// diagonal mass and damping, one ball bearing (exponent 1.5), the load as the constant
    /// force on `x`.
    pub fn from_bearing(p: &crate::models::BearingParams) -> Self {
        let (m, c) = (p.mass, p.damping);
        Self::new(ModelParts {
            name: "Rigid rotor in a ball bearing".into(),
            dofs: vec!["x".into(), "y".into()],
            mass: vec![m, 0.0, 0.0, m].into(),
            damping: vec![c, 0.0, 0.0, c].into(),
            stiffness: None,
            gyroscopic: None,
            constant: vec![p.load, 0.0],
            harmonics: vec![],
            elements: vec![Element::ball_bearing(
                0,
                1,
                p.balls as usize,
                p.clearance,
                p.contact_stiffness,
                1.5,
            )],
            omega_range: None,
        })
        .expect("a bearing is periodic")
    }

    /// The dofs the elements act on, sorted: the nonlinear dofs.
    pub fn element_dofs(&self) -> Vec<usize> {
        let mut dofs: Vec<usize> = self.elements.iter().flat_map(|e| e.dofs(false)).collect();
        dofs.sort_unstable();
        dofs.dedup();
        dofs
    }

    /// The model restricted to `dofs` (sorted, holding every element's dofs): the blocks of
    /// the matrices on them, their excitation, the elements renumbered. The harmonic terms
    /// are all kept (zero where they load no kept dof), so the phase period is the same.
    ///
    /// # Panics
    /// If an element acts on a dof outside `dofs`.
    pub fn restricted(&self, dofs: &[usize]) -> Model {
        let at = |d: usize| {
            dofs.binary_search(&d)
                .expect("the kept dofs hold every element's dofs")
        };
        let pick = |v: &[f64]| -> Vec<f64> { dofs.iter().map(|&i| v[i]).collect() };
        let elements = self
            .elements
            .iter()
            .map(|e| match e {
                Element::BallBearing {
                    x,
                    y,
                    balls,
                    offsets,
                    clearance,
                    contact_stiffness,
                    exponent,
                } => Element::BallBearing {
                    x: at(*x),
                    y: at(*y),
                    balls: *balls,
                    offsets: offsets.clone(),
                    clearance: *clearance,
                    contact_stiffness: *contact_stiffness,
                    exponent: *exponent,
                },
                Element::Directional {
                    direction,
                    law,
                    modulation,
                } => Element::Directional {
                    direction: direction.iter().map(|&(i, w)| (at(i), w)).collect(),
                    law: law.clone(),
                    modulation: modulation.clone(),
                },
            })
            .collect();
        Model::new(ModelParts {
            name: self.name.clone(),
            dofs: dofs.iter().map(|&i| self.dofs[i].clone()).collect(),
            mass: self.mass.restricted(dofs),
            damping: self.damping.restricted(dofs),
            stiffness: self.stiffness.as_ref().map(|a| a.restricted(dofs)),
            gyroscopic: self.gyroscopic.as_ref().map(|a| a.restricted(dofs)),
            constant: pick(&self.constant),
            harmonics: self
                .harmonics
                .iter()
                .map(|h| Harmonic {
                    k: h.k,
                    cos: pick(&h.cos),
                    sin: pick(&h.sin),
                    omega_squared: h.omega_squared,
                })
                .collect(),
            elements,
            omega_range: self.omega_range,
        })
        .expect("the same periodic terms as the whole model")
    }

    /// The linear matrices `M`, `C`, `K`, `G` (`None`: zero), stored sparse.
    pub fn matrices(&self) -> [Option<&Matrix>; 4] {
        [
            Some(&self.mass),
            Some(&self.damping),
            self.stiffness.as_ref(),
            self.gyroscopic.as_ref(),
        ]
    }

    /// The same model with another linear stiffness and static force (the static condensed
    /// form of a restricted model).
    pub(crate) fn with_statics(mut self, stiffness: Vec<f64>, constant: Vec<f64>) -> Model {
        self.stiffness = Some(stiffness.into());
        self.constant = constant;
        self
    }

    /// The elements.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }
    /// `p`: the phase period is `2 pi / p`.
    pub fn period_order(&self) -> usize {
        self.period_order
    }
    /// The static force `f_0`.
    pub fn constant_force(&self) -> &[f64] {
        &self.constant
    }

    /// The cold start of a harmonic balance with layout `layout`: the means at
    /// [`Model::static_guess`], every harmonic zero.
    pub fn cold_start(&self, layout: crate::Layout) -> Vec<f64> {
        let mut u = vec![0.0; layout.len()];
        for (d, q) in self.static_guess().iter().enumerate() {
            u[layout.mean(d)] = *q;
        }
        u
    }

    /// The static solution with a linear spring `k` on the dofs `x`, `y` in place of their
    /// bearing and the other bearings ignored: the spring's force `(k q_x, k q_y)` and the
    /// displacements; `None` when that linear system is singular.
    fn linear_support(&self, x: usize, y: usize, k: f64) -> Option<(f64, f64, Vec<f64>)> {
        let n = self.dofs.len();
        let mut a = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            self.stiffness.as_ref().map_or(0.0, |s| s.get(i, j))
        });
        a[(x, x)] += k;
        a[(y, y)] += k;
        let q = a
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&self.constant))?;
        q.iter()
            .all(|v| v.is_finite())
            .then(|| (k * q[x], k * q[y], q.iter().copied().collect()))
    }

    /// A static equilibrium estimate `q` (the cold-start mean of the harmonic balance): damped
    /// Newton (pseudo-inverse steps, backtracking on the residual) on
    /// `K q + f(q, 0, 0) = f_0`, started with every ball bearing pressed into contact along the
    /// static force on its dofs. An estimate only: the harmonic balance's own Newton follows.
    #[allow(clippy::needless_range_loop)] // parallel arrays indexed by dof
    pub fn static_guess(&self) -> Vec<f64> {
        let n = self.dofs.len();
        let mut q = vec![0.0; n];
        for e in &self.elements {
            if let Element::BallBearing {
                x,
                y,
                offsets,
                clearance,
                contact_stiffness,
                exponent,
                ..
            } = e
            {
                // The bearing alone carrying the static force on its dofs: a 1-D solve along
                // the force (the dedicated bearing model's static deflection when the force
                // is along x).
                let (mut fx, mut fy) = (self.constant[*x], self.constant[*y]);
                if fx == 0.0 && fy == 0.0 {
                    // No static force on the bearing's own dofs (a load elsewhere on the
                    // structure): the force the bearing carries when it is a linear spring.
                    if let Some((sx, sy, q_lin)) = self.linear_support(
                        *x,
                        *y,
                        *contact_stiffness * clearance.powf(exponent - 1.0),
                    ) {
                        fx = sx;
                        fy = sy;
                        for (qi, v) in q.iter_mut().zip(&q_lin) {
                            if *qi == 0.0 {
                                *qi = *v;
                            }
                        }
                    }
                }
                let f = fx.hypot(fy);
                if f > 0.0 {
                    let (c, s) = (fx / f, fy / f);
                    let cosines: Vec<f64> =
                        offsets.iter().map(|&(ca, sa)| ca * c + sa * s).collect();
                    let r = super::bearing::static_deflection_along(
                        &cosines,
                        *clearance,
                        *contact_stiffness,
                        *exponent,
                        f,
                    );
                    q[*x] = r * c;
                    q[*y] = r * s;
                }
            }
        }
        if self.stiffness.is_none() {
            // Without a linear stiffness a gap element carries the static force alone: start
            // just beyond its gap on the side the static force pushes to (else the tangent is
            // zero at the start and Newton cannot move).
            for e in &self.elements {
                if let Element::Directional { direction, law, .. } = e {
                    let push: f64 = direction.iter().map(|&(i, w)| w * self.constant[i]).sum();
                    let gap = match *law {
                        Law::Unilateral { gap, .. } | Law::Hertz { gap, .. } if push > 0.0 => gap,
                        Law::DeadZone { gap, .. } if push != 0.0 => gap * push.signum(),
                        _ => continue,
                    };
                    let w2: f64 = direction.iter().map(|&(_, w)| w * w).sum();
                    let u = gap * (1.0 + 1e-3) + 1e-3 * push.signum() * gap.abs().max(1e-12);
                    for &(i, w) in direction {
                        q[i] += w / w2 * u;
                    }
                }
            }
        }
        let zero = vec![0.0; n];
        let (mut f, mut kq, mut kqd) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
        let residual = |q: &[f64], f: &mut [f64], kq: &mut [f64], kqd: &mut [f64]| {
            self.force_and_tangents(0.0, q, &zero, f, kq, kqd);
            if let Some(k) = &self.stiffness {
                let k = k.dense();
                for i in 0..n {
                    for j in 0..n {
                        f[i] += k[i * n + j] * q[j];
                        kq[i * n + j] += k[i * n + j];
                    }
                }
            }
            for i in 0..n {
                f[i] -= self.constant[i];
            }
            f.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
        };
        let mut norm = residual(&q, &mut f, &mut kq, &mut kqd);
        let f0 = self.constant.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for _ in 0..100 {
            if norm <= 1e-10 * f0 {
                break;
            }
            let jac = nalgebra::DMatrix::from_row_slice(n, n, &kq);
            let rhs = nalgebra::DVector::from_column_slice(&f);
            let svd = jac.svd(true, true);
            let smax = svd.singular_values.max();
            let Ok(step) = svd.solve(&rhs, 1e-12 * smax.max(f64::MIN_POSITIVE)) else {
                break;
            };
            let mut lambda = 1.0;
            let mut accepted = false;
            while lambda > 1e-8 {
                let trial: Vec<f64> = q
                    .iter()
                    .zip(step.iter())
                    .map(|(a, d)| a - lambda * d)
                    .collect();
                let (mut ft, mut kt, mut kdt) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
                let nt = residual(&trial, &mut ft, &mut kt, &mut kdt);
                if nt < norm {
                    q = trial;
                    norm = nt;
                    f = ft;
                    kq = kt;
                    accepted = true;
                    break;
                }
                lambda *= 0.5;
            }
            if !accepted
                || norm <= 1e-13 * self.constant.iter().fold(1e-300_f64, |m, v| m.max(v.abs()))
            {
                break;
            }
        }
        q
    }
}

impl Model {
    /// The switching functions, with `(sin phi, cos phi)` when the caller has them.
    #[inline(always)]
    fn switching_with(&self, phi: f64, sin_cos: Option<(f64, f64)>, q: &[f64], out: &mut [f64]) {
        let mut at = 0;
        for e in &self.elements {
            match e {
                Element::BallBearing {
                    x,
                    y,
                    offsets,
                    clearance,
                    ..
                } => {
                    let sin_cos = sin_cos.unwrap_or_else(|| phi.sin_cos());
                    let m = offsets.len();
                    ball_compressions(
                        sin_cos,
                        q[*x],
                        q[*y],
                        offsets,
                        *clearance,
                        &mut out[at..at + m],
                    );
                    at += m;
                }
                Element::Directional { direction, law, .. } => {
                    let m = law.switching_count();
                    if m > 0 {
                        let u: f64 = direction.iter().map(|&(i, w)| w * q[i]).sum();
                        law.switching(u, &mut out[at..at + m]);
                        at += m;
                    }
                }
            }
        }
    }

    /// The force (and with `TANGENTS` its tangents) of every element. The first element writes
    /// its entries when it covers the whole force and tangent (a bearing on a 2-dof model, a
    /// direction over every dof), so the buffers are not cleared first; the others add.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the force's arguments and the phase's sine, cosine
    fn evaluate<const TANGENTS: bool>(
        &self,
        phi: f64,
        sin_cos: Option<(f64, f64)>,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        let mut rest = &self.elements[..];
        if let (true, Some((first, tail))) = (self.first_covers, self.elements.split_first()) {
            if TANGENTS && self.velocity_dependent {
                kqd.iter_mut().for_each(|v| *v = 0.0);
            }
            self.apply::<TANGENTS, true>(first, phi, sin_cos, q, qd, f, kq, kqd);
            rest = tail;
        } else {
            f.iter_mut().for_each(|v| *v = 0.0);
            if TANGENTS {
                kq.iter_mut().for_each(|v| *v = 0.0);
                if self.velocity_dependent {
                    kqd.iter_mut().for_each(|v| *v = 0.0);
                }
            }
        }
        for e in rest {
            self.apply::<TANGENTS, false>(e, phi, sin_cos, q, qd, f, kq, kqd);
        }
    }

    /// One element's contribution, written (`ASSIGN`) or added.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn apply<const TANGENTS: bool, const ASSIGN: bool>(
        &self,
        e: &Element,
        phi: f64,
        sin_cos: Option<(f64, f64)>,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        let put = |a: &mut [f64], i: usize, v: f64| {
            if ASSIGN {
                a[i] = v;
            } else {
                a[i] += v;
            }
        };
        let n = self.dofs.len();
        match e {
            Element::BallBearing {
                x,
                y,
                offsets,
                clearance,
                contact_stiffness,
                exponent,
                ..
            } => {
                let (x, y) = (*x, *y);
                let sin_cos = sin_cos.unwrap_or_else(|| phi.sin_cos());
                let (fx, fy, kxx, kxy, kyy) = if *exponent == 1.5 {
                    bearing_sums::<true, TANGENTS>(
                        sin_cos,
                        q[x],
                        q[y],
                        offsets,
                        *clearance,
                        *contact_stiffness,
                        1.5,
                    )
                } else {
                    bearing_sums::<false, TANGENTS>(
                        sin_cos,
                        q[x],
                        q[y],
                        offsets,
                        *clearance,
                        *contact_stiffness,
                        *exponent,
                    )
                };
                put(f, x, fx);
                put(f, y, fy);
                if TANGENTS {
                    put(kq, x * n + x, kxx);
                    put(kq, x * n + y, kxy);
                    put(kq, y * n + x, kxy);
                    put(kq, y * n + y, kyy);
                }
            }
            Element::Directional {
                direction,
                law,
                modulation,
            } => {
                let (u, v) = directional(direction, q, qd);
                let (g, gu, gv) = law.eval(u, v, modulation_factor(modulation, phi));
                for &(i, wi) in direction {
                    put(f, i, wi * g);
                    if TANGENTS {
                        for &(j, wj) in direction {
                            put(kq, i * n + j, wi * wj * gu);
                            if self.velocity_dependent {
                                kqd[i * n + j] += wi * wj * gv;
                            }
                        }
                    }
                }
            }
        }
    }
}

impl System for Model {
    #[inline]
    fn ndof(&self) -> usize {
        self.dofs.len()
    }
    #[inline]
    fn mass(&self) -> &[f64] {
        self.mass.dense()
    }
    #[inline]
    fn damping(&self) -> &[f64] {
        self.damping.dense()
    }
    #[inline]
    fn stiffness(&self) -> Option<&[f64]> {
        self.stiffness.as_ref().map(Matrix::dense)
    }
    #[inline]
    fn gyroscopic(&self) -> Option<&[f64]> {
        self.gyroscopic.as_ref().map(Matrix::dense)
    }
    #[inline]
    fn phase_period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.period_order as f64
    }
    #[inline]
    fn velocity_dependent(&self) -> bool {
        self.velocity_dependent
    }
    #[inline]
    fn tangent_pattern(&self) -> Option<&[(usize, usize)]> {
        self.pattern.as_deref()
    }
    #[inline]
    fn switching_count(&self) -> usize {
        self.switching
    }
    /// Every element off: each ball of a bearing out of contact, each contact open, a dead
    /// zone inside its gap (elements without switching functions are never off).
    fn vanishes_on(&self, positive: &[bool]) -> bool {
        let mut at = 0;
        self.elements.iter().all(|e| {
            let count = e.switching_count();
            let signs = &positive[at..at + count];
            at += count;
            match e {
                Element::BallBearing { .. } => signs.iter().all(|p| !p),
                Element::Directional { law, .. } => match law {
                    Law::Unilateral { .. } | Law::Hertz { .. } => !signs[0],
                    Law::DeadZone { .. } => !signs[0] && signs[1],
                    Law::Linear { .. } | Law::Cubic { .. } | Law::TanhFriction { .. } => false,
                },
            }
        })
    }
    /// Models whose elements are all ball bearings on dofs of their own: each bearing's balls
    /// in contact on the piece, many nodes at once (the kernel `bearing_piece`).
    fn piece_forces(
        &self,
        nodes: &PieceNodes,
        tangents: bool,
        f: &mut [f64],
        kq: &mut [f64],
        _kqd: &mut [f64],
    ) -> bool {
        if !self.bearings_only {
            return false;
        }
        let (n, m, st) = (self.dofs.len(), nodes.len(), nodes.stride);
        assert_eq!(
            nodes.positive.len(),
            self.switching,
            "one sign per switching function"
        );
        for d in 0..n {
            let covered =
                |e: &Element| matches!(e, Element::BallBearing { x, y, .. } if *x == d || *y == d);
            if !self.elements.iter().any(covered) {
                f[d * st..][..m].fill(0.0);
            }
        }
        let mut at = 0;
        for e in &self.elements {
            let Element::BallBearing {
                x,
                y,
                offsets,
                clearance,
                contact_stiffness,
                exponent,
                ..
            } = e
            else {
                unreachable!("bearings only");
            };
            let active = &nodes.positive[at..at + offsets.len()];
            at += offsets.len();
            let law = (*clearance, *contact_stiffness, *exponent);
            let dofs = (*x, *y, n);
            match (*exponent == 1.5, tangents) {
                (true, true) => {
                    bearing_piece::<true, true>(nodes, dofs, offsets, active, law, f, kq)
                }
                (true, false) => {
                    bearing_piece::<true, false>(nodes, dofs, offsets, active, law, f, kq)
                }
                (false, true) => {
                    bearing_piece::<false, true>(nodes, dofs, offsets, active, law, f, kq)
                }
                (false, false) => {
                    bearing_piece::<false, false>(nodes, dofs, offsets, active, law, f, kq)
                }
            }
        }
        true
    }
    #[inline]
    fn switching(&self, phi: f64, q: &[f64], out: &mut [f64]) {
        self.switching_with(phi, None, q, out);
    }
    #[inline]
    fn switching_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], out: &mut [f64]) {
        self.switching_with(phi, Some(sin_cos), q, out);
    }
    #[inline(always)]
    fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.evaluate::<false>(phi, None, q, qd, f, &mut [], &mut []);
    }
    #[inline(always)]
    fn force_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.evaluate::<false>(phi, Some(sin_cos), q, qd, f, &mut [], &mut []);
    }
    #[inline(always)]
    fn force_and_tangents_at(
        &self,
        phi: f64,
        sin_cos: (f64, f64),
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        self.evaluate::<true>(phi, Some(sin_cos), q, qd, f, kq, kqd);
    }
    #[inline]
    fn excitation(&self, phi: f64, f: &mut [f64]) {
        for (fi, c) in f.iter_mut().zip(&self.constant) {
            *fi = *c;
        }
        if !self.harmonics.is_empty() {
            for h in self.harmonics.iter().filter(|h| !h.omega_squared) {
                add_harmonic(h, phi, f);
            }
        }
    }
    #[inline]
    fn has_omega_squared_excitation(&self) -> bool {
        self.omega_squared
    }
    #[inline]
    fn excitation_omega_squared(&self, phi: f64, f: &mut [f64]) {
        f.fill(0.0);
        for h in self.harmonics.iter().filter(|h| h.omega_squared) {
            add_harmonic(h, phi, f);
        }
    }
    #[inline(always)]
    fn force_and_tangents(
        &self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) {
        self.evaluate::<true>(phi, None, q, qd, f, kq, kqd);
    }
}

/// The ball-bearing force and tangent sums `(fx, fy, kxx, kxy, kyy)` at the cage angle whose
/// `(sin, cos)` is given (the kernel of [`Element::BallBearing`] and of
/// [`crate::models::Bearing`]; `HERTZ` selects the exponent-1.5 path `d sqrt(d)`, and without
/// `TANGENTS` the tangent sums are zero).
///
/// Summed in the cage's frame: the journal's displacement turned by the cage angle, `X = x c +
/// y s`, `Y = y c - x s`, gives each ball's compression `delta_i = X cos a_i + Y sin a_i - d0`
/// (two products per ball, whether in contact or not); the force and tangent of the balls in
/// contact, summed along the balls' fixed directions `a_i`, are turned back once.
#[inline(always)]
pub(crate) fn bearing_sums<const HERTZ: bool, const TANGENTS: bool>(
    (s0, c0): (f64, f64),
    x: f64,
    y: f64,
    offsets: &[(f64, f64)],
    d0: f64,
    kb: f64,
    exponent: f64,
) -> (f64, f64, f64, f64, f64) {
    let (cx, cy) = (x * c0 + y * s0, y * c0 - x * s0);
    let (mut fx, mut fy, mut kxx, mut kxy, mut kyy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(ca, sa) in offsets {
        let d = cx * ca + cy * sa - d0;
        if d > 0.0 {
            let (fi, si) = if HERTZ {
                let g = d.sqrt();
                (kb * d * g, 1.5 * kb * g)
            } else {
                let p = d.powf(exponent - 1.0);
                (kb * p * d, exponent * kb * p)
            };
            fx += fi * ca;
            fy += fi * sa;
            if TANGENTS {
                let sc = si * ca;
                kxx += sc * ca;
                kxy += sc * sa;
                kyy += si * sa * sa;
            }
        }
    }
    let f = (c0 * fx - s0 * fy, s0 * fx + c0 * fy);
    if !TANGENTS {
        return (f.0, f.1, 0.0, 0.0, 0.0);
    }
    // R K R^T with R the rotation by the cage angle.
    let (cc, ss, cs) = (c0 * c0, s0 * s0, c0 * s0);
    let m = 2.0 * cs * kxy;
    (
        f.0,
        f.1,
        (cc * kxx + ss * kyy) - m,
        cs * (kxx - kyy) + (cc - ss) * kxy,
        (ss * kxx + cc * kyy) + m,
    )
}

/// Nodes of a piece [`bearing_piece`] takes at once: each ball's terms for a block of them in
/// one loop, which the compiler vectorises.
const LANES: usize = 8;

/// [`bearing_sums`] at every node of a piece of the event quadrature ([`System::piece_forces`])
/// for the balls `active` on it (the balls in contact there; the others are skipped), written
/// to the rows of `x` and `y`: `f[x stride + i]`, and the tangent entries `(x, x)`, `(x, y)`,
/// `(y, x)`, `(y, y)` of an `n`-dof model in `kq`. Node by node the same operations in the
/// same order as [`bearing_sums`], without its branch: a compression at or below zero (round-off
/// at the piece's ends) adds signed zeros, which leave every sum as it is.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn bearing_piece<const HERTZ: bool, const TANGENTS: bool>(
    nodes: &PieceNodes,
    (x, y, n): (usize, usize, usize),
    offsets: &[(f64, f64)],
    active: &[bool],
    (d0, kb, exponent): (f64, f64, f64),
    f: &mut [f64],
    kq: &mut [f64],
) {
    let (m, st) = (nodes.len(), nodes.stride);
    let (qx, qy) = (&nodes.q[x * st..][..m], &nodes.q[y * st..][..m]);
    let (sin, cos) = (&nodes.sin[..m], &nodes.cos[..m]);
    let [fx_row, fy_row] = rows_mut(f, st, m, [x, y]);
    let [kxx_row, kxy_row, kyx_row, kyy_row] = if TANGENTS {
        rows_mut(kq, st, m, [x * n + x, x * n + y, y * n + x, y * n + y])
    } else {
        [&mut [][..], &mut [], &mut [], &mut []]
    };
    for i0 in (0..m).step_by(LANES) {
        let len = (m - i0).min(LANES);
        let (mut s0, mut c0, mut cx, mut cy) =
            ([0.0; LANES], [1.0; LANES], [0.0; LANES], [0.0; LANES]);
        for j in 0..len {
            let (s, c, qx, qy) = (sin[i0 + j], cos[i0 + j], qx[i0 + j], qy[i0 + j]);
            (s0[j], c0[j]) = (s, c);
            (cx[j], cy[j]) = (qx * c + qy * s, qy * c - qx * s);
        }
        let [mut fx, mut fy, mut kxx, mut kxy, mut kyy] = [[0.0; LANES]; 5];
        for (&(ca, sa), _) in offsets.iter().zip(active).filter(|(_, a)| **a) {
            for j in 0..LANES {
                let d = cx[j] * ca + cy[j] * sa - d0;
                let (fi, si) = if HERTZ {
                    let g = d.max(0.0).sqrt();
                    (kb * d * g, 1.5 * kb * g)
                } else {
                    let p = if d > 0.0 { d.powf(exponent - 1.0) } else { 0.0 };
                    (kb * p * d, exponent * kb * p)
                };
                fx[j] += fi * ca;
                fy[j] += fi * sa;
                if TANGENTS {
                    let sc = si * ca;
                    kxx[j] += sc * ca;
                    kxy[j] += sc * sa;
                    kyy[j] += si * sa * sa;
                }
            }
        }
        for j in 0..len {
            let (s0, c0, i) = (s0[j], c0[j], i0 + j);
            fx_row[i] = c0 * fx[j] - s0 * fy[j];
            fy_row[i] = s0 * fx[j] + c0 * fy[j];
            if TANGENTS {
                let (cc, ss, cs) = (c0 * c0, s0 * s0, c0 * s0);
                let mm = 2.0 * cs * kxy[j];
                let xy = cs * (kxx[j] - kyy[j]) + (cc - ss) * kxy[j];
                kxx_row[i] = (cc * kxx[j] + ss * kyy[j]) - mm;
                kxy_row[i] = xy;
                kyx_row[i] = xy;
                kyy_row[i] = (ss * kxx[j] + cc * kyy[j]) + mm;
            }
        }
    }
}

/// Rows `rows` (distinct) of `len` numbers from `buf` holding rows `stride` apart, each
/// mutable on its own.
fn rows_mut<const N: usize>(
    buf: &mut [f64],
    stride: usize,
    len: usize,
    rows: [usize; N],
) -> [&mut [f64]; N] {
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by_key(|&i| rows[i]);
    let mut out: [Option<&mut [f64]>; N] = std::array::from_fn(|_| None);
    let (mut rest, mut base) = (buf, 0);
    for &i in &order {
        let (_, tail) = std::mem::take(&mut rest).split_at_mut(rows[i] * stride - base);
        let (row, tail) = tail.split_at_mut(len);
        (out[i], rest, base) = (Some(row), tail, rows[i] * stride + len);
    }
    out.map(|row| row.expect("distinct rows"))
}

/// The ball compressions `delta_i = x cos(phi + a_i) + y sin(phi + a_i) - d0` (the switching
/// functions of a ball bearing) at the cage angle whose `(sin, cos)` is given, in the cage's
/// frame as in [`bearing_sums`].
#[inline(always)]
pub(crate) fn ball_compressions(
    (s0, c0): (f64, f64),
    x: f64,
    y: f64,
    offsets: &[(f64, f64)],
    d0: f64,
    out: &mut [f64],
) {
    let (cx, cy) = (x * c0 + y * s0, y * c0 - x * s0);
    for (o, &(ca, sa)) in out.iter_mut().zip(offsets) {
        *o = cx * ca + cy * sa - d0;
    }
}

fn directional(direction: &[(usize, f64)], q: &[f64], qd: &[f64]) -> (f64, f64) {
    let (mut u, mut v) = (0.0, 0.0);
    for &(i, w) in direction {
        u += w * q[i];
        v += w * qd[i];
    }
    (u, v)
}

fn modulation_factor(modulation: &[(f64, f64, f64)], phi: f64) -> f64 {
    let mut m = 1.0;
    for &(k, c, s) in modulation {
        let (sn, cs) = (k * phi).sin_cos();
        m += c * cs + s * sn;
    }
    m
}

fn add_harmonic(h: &Harmonic, phi: f64, f: &mut [f64]) {
    let (s, c) = (h.k as f64 * phi).sin_cos();
    for (i, fi) in f.iter_mut().enumerate() {
        *fi += h.cos[i] * c + h.sin[i] * s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{Bearing, BearingParams};

    /// A model with every element law, modulation and friction: tangents against central
    /// differences (positions and velocities), at states on both sides of every gap.
    #[test]
    fn element_tangents_match_central_differences() {
        let n = 3;
        let dir = |a: f64, b: f64, c: f64| vec![(0, a), (1, b), (2, c)];
        let laws = [
            Law::Linear { stiffness: 2.0 },
            Law::Unilateral {
                gap: 0.1,
                stiffness: 30.0,
            },
            Law::Hertz {
                gap: -0.05,
                stiffness: 40.0,
                exponent: 1.5,
            },
            Law::DeadZone {
                gap: 0.2,
                stiffness: 15.0,
            },
            Law::Cubic { stiffness: 5.0 },
            Law::TanhFriction {
                limit: 0.7,
                velocity_scale: 0.3,
            },
        ];
        let elements: Vec<Element> = laws
            .iter()
            .enumerate()
            .map(|(i, l)| Element::Directional {
                direction: dir(1.0, -0.5 * i as f64, 0.3),
                law: l.clone(),
                modulation: if i % 2 == 0 {
                    vec![(1.0, 0.2, -0.1), (3.0, 0.05, 0.0)]
                } else {
                    vec![]
                },
            })
            .chain([Element::ball_bearing(0, 2, 7, 0.01, 100.0, 1.7)])
            .collect();
        let model = Model::new(ModelParts {
            dofs: vec!["a".into(), "b".into(), "c".into()],
            mass: crate::models::Matrix::from(vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
            damping: crate::models::Matrix::from(vec![0.0; 9]),
            constant: vec![0.0; 3],
            elements,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(model.period_order(), 1);
        assert!(model.velocity_dependent());
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for _ in 0..200 {
            let phi = 6.0 * rnd();
            let q: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let qd: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let (mut f, mut kq, mut kqd) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
            model.force_and_tangents(phi, &q, &qd, &mut f, &mut kq, &mut kqd);
            let mut f2 = vec![0.0; n];
            model.force(phi, &q, &qd, &mut f2);
            assert_eq!(f, f2);
            let h = 1e-7;
            for j in 0..n {
                for (vel, k) in [(false, &kq), (true, &kqd)] {
                    let (mut ap, mut am) = (q.clone(), q.clone());
                    let (mut vp, mut vm) = (qd.clone(), qd.clone());
                    if vel {
                        vp[j] += h;
                        vm[j] -= h;
                    } else {
                        ap[j] += h;
                        am[j] -= h;
                    }
                    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
                    model.force(phi, &ap, &vp, &mut fp);
                    model.force(phi, &am, &vm, &mut fm);
                    for i in 0..n {
                        let fd = (fp[i] - fm[i]) / (2.0 * h);
                        // A kink within h of the state (unilateral, dead zone) makes the
                        // central difference a mean of the two sides: allow the jump there.
                        let tol = 1e-5 * (1.0 + k[i * n + j].abs());
                        let near_kink = (fd - k[i * n + j]).abs() > tol;
                        if near_kink {
                            let mut sw = vec![0.0; model.switching_count()];
                            model.switching(phi, &q, &mut sw);
                            let close = sw.iter().any(|s| s.abs() < 4.0 * h);
                            assert!(
                                close,
                                "dF{i}/d{}{j}: {} vs fd {fd}",
                                if vel { "v" } else { "q" },
                                k[i * n + j]
                            );
                        }
                    }
                }
            }
        }
    }

    /// The general form of the bearing gives the same force, tangents, switching functions and
    /// excitation as the dedicated model, bit for bit.
    #[test]
    fn bearing_in_general_form_is_identical() {
        let p = BearingParams::default();
        let (b, g) = (Bearing::new(p).unwrap(), Model::from_bearing(&p));
        assert_eq!(b.phase_period(), g.phase_period());
        let mut seed = 3u64;
        for _ in 0..500 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = |s: u64, k: u32| ((s >> k) & 0xffff) as f64 / 65536.0;
            let (phi, x, y) = (
                7.0 * r(seed, 0),
                2.6e-5 * r(seed, 16),
                2e-5 * (r(seed, 32) - 0.5),
            );
            let (mut f1, mut k1, mut d1) = ([0.0; 2], [0.0; 4], [0.0; 4]);
            let (mut f2, mut k2, mut d2) = ([0.0; 2], [0.0; 4], [0.0; 4]);
            b.force_and_tangents(phi, &[x, y], &[0.0; 2], &mut f1, &mut k1, &mut d1);
            g.force_and_tangents(phi, &[x, y], &[0.0; 2], &mut f2, &mut k2, &mut d2);
            assert_eq!((f1, k1), (f2, k2));
            let (mut s1, mut s2) = (vec![0.0; 9], vec![0.0; 9]);
            b.switching(phi, &[x, y], &mut s1);
            g.switching(phi, &[x, y], &mut s2);
            assert_eq!(s1, s2);
            let (mut e1, mut e2) = ([0.0; 2], [0.0; 2]);
            b.excitation(phi, &mut e1);
            g.excitation(phi, &mut e2);
            assert_eq!(e1, e2);
        }
        let q = g.static_guess();
        assert_eq!(q, vec![b.static_deflection(), 0.0]);
    }
}
