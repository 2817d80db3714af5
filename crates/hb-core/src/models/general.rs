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

use super::elements::{
    ball_compressions, bearing_piece, bearing_sums, directional, modulation_factor,
};
pub use super::elements::{Element, Law};
use super::matrix::Matrix;
use crate::FastPaths;
use crate::{PieceNodes, System};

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
    #[inline]
    fn switching(&self, phi: f64, q: &[f64], out: &mut [f64]) {
        self.switching_with(phi, None, q, out);
    }
    #[inline(always)]
    fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.evaluate::<false>(phi, None, q, qd, f, &mut [], &mut []);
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
    fn fast_paths(&self) -> Option<&dyn FastPaths> {
        Some(self)
    }
}

impl FastPaths for Model {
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
    fn switching_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], out: &mut [f64]) {
        self.switching_with(phi, Some(sin_cos), q, out);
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
}

fn add_harmonic(h: &Harmonic, phi: f64, f: &mut [f64]) {
    let (s, c) = (h.k as f64 * phi).sin_cos();
    for (i, fi) in f.iter_mut().enumerate() {
        *fi += h.cos[i] * c + h.sin[i] * s;
    }
}

#[cfg(test)]
mod tests;
