//! The HB-AFT residual `R(P, Omega)`, its analytic Jacobian `dR/dP` and `dR/dOmega`.
//!
//! For a period-`nu` orbit the fundamental is `omega_f = rho Omega`, `rho = 2 pi / (nu phi_T)`,
//! with `phi_T` the model's [`phase_period`](crate::System::phase_period). In the scaled time
//! `tau = omega_f t` the excitation angle is `phi = tau nu phi_T / (2 pi)`, independent of
//! `Omega`, so the force samples do not depend on `Omega` (except through `q'` for
//! velocity-dependent forces). At harmonic `k`, with `w = k omega_f`, the linear part acting on
//! the cosine/sine pair `(qc_k, qs_k)` is
//!
//! ```text
//! R_cos = -w^2 M qc + w C qs + F_cos - Fex_cos
//! R_sin = -w C qc - w^2 M qs + F_sin - Fex_sin
//! ```
//!
//! `dF/dP` is the Galerkin projection of the sampled tangent matrices: one FFT of each entry of
//! `K(tau_n)` gives its coefficients at `|j - k|` and `j + k`, which fill every block
//! (`O(N log N + H^2)`). For a velocity-dependent force the tangent `df/dq'` enters through the
//! derivative operator `d/dt`.

use nalgebra::DMatrix;

use crate::aft::{galerkin_columns, AftPlan, Layout};
use crate::events::{EventPlan, GROUP};
use crate::{Aft, Discretisation, HbError, System};

/// What Newton's method needs of a harmonic balance: the residual, its Jacobian and
/// `dR/dOmega` over its unknowns. [`HarmonicBalance`] (every coefficient of every dof) and
/// [`crate::condensed::Condensed`] (a large model's nonlinear dofs only) implement it.
pub trait Balance {
    /// Number of unknowns.
    fn unknowns(&self) -> usize;
    /// Layout of the unknowns.
    fn layout(&self) -> crate::Layout;
    /// The residual `R(P, Omega)` into `r`.
    ///
    /// # Errors
    /// When the balance cannot be evaluated at this Omega (a singular linear part).
    fn try_residual(&mut self, p: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError>;
    /// The residual, its Jacobian `dR/dP` (overwritten) and `dR/dOmega`.
    ///
    /// # Errors
    /// As [`Balance::try_residual`].
    fn try_residual_and_jacobian(
        &mut self,
        p: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
        dr_domega: &mut [f64],
    ) -> Result<(), HbError>;
}

impl<S: System> Balance for HarmonicBalance<S> {
    #[inline]
    fn unknowns(&self) -> usize {
        self.layout().len()
    }
    #[inline]
    fn layout(&self) -> crate::Layout {
        HarmonicBalance::layout(self)
    }
    #[inline]
    fn try_residual(&mut self, p: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError> {
        self.residual(p, omega, r);
        Ok(())
    }
    #[inline]
    fn try_residual_and_jacobian(
        &mut self,
        p: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
        dr_domega: &mut [f64],
    ) -> Result<(), HbError> {
        self.residual_and_jacobian(p, omega, r, jac, dr_domega);
        Ok(())
    }
}

/// HB-AFT residual assembly for a [`System`] and one orbit period `nu`, with its scratch.
#[derive(Debug, Clone)]
pub struct HarmonicBalance<S> {
    system: S,
    period: usize,
    plan: AftPlan,
    phases: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    f: Vec<f64>,
    kq: Vec<f64>,
    kqd: Vec<f64>,
    block: Vec<f64>,
    block2: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    galerkin: Vec<f64>,
    /// Scratch of [`galerkin_columns`].
    galerkin_scratch: Vec<f64>,
    local: Local,
    /// The excitation at the samples, `f_ex(phi_i)` per sample then dof (it does not depend on
    /// the unknowns or on Omega: computed once per model).
    excitation: Vec<f64>,
    /// The `Omega^2`-scaled excitation `f_2(phi_i)` at the samples (empty when there is none).
    excitation2: Vec<f64>,
    /// The tangent entries `(row, column)` that are projected: the model's
    /// [`tangent_pattern`](System::tangent_pattern), or all `n^2` by row then column.
    pairs: Vec<(usize, usize)>,
    /// For each pair `(d, e)`, the index of `(e, d)` when it comes earlier in `pairs`: a
    /// symmetric tangent's Galerkin coefficients are computed once.
    mirror: Vec<Option<usize>>,
    /// The blocks `(d, e)` of the Jacobian without a tangent entry (cleared, never written).
    blank: Vec<(usize, usize)>,
    /// Scratch: for each pair, its mirror's index when the two are equal bit for bit.
    same: Vec<Option<usize>>,
    /// The Galerkin coefficients `a`, `b` of every pair's position tangent (this evaluation).
    pair_ab: Vec<f64>,
    /// The AFT asked for.
    aft: Aft,
    /// The event-driven quadrature, when asked for and the model has switching functions
    /// (then the buffers above hold values at its nodes, not at the samples).
    events: Option<EventPlan>,
    /// With `events`: the Fourier coefficients of `f_ex` and `f_2` (layout order).
    excitation_coeffs: Vec<f64>,
    excitation2_coeffs: Vec<f64>,
}

/// The tangent entries of `system` the balance projects.
fn pairs_of<S: System>(system: &S) -> Vec<(usize, usize)> {
    let n = system.ndof();
    system.tangent_pattern().map_or_else(
        || (0..n).flat_map(|d| (0..n).map(move |e| (d, e))).collect(),
        <[(usize, usize)]>::to_vec,
    )
}

/// The blocks `(d, e)` of `n` dofs without a pair.
fn blank_of(n: usize, pairs: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let mut written = vec![false; n * n];
    for &(d, e) in pairs {
        written[d * n + e] = true;
    }
    (0..n * n)
        .filter(|&i| !written[i])
        .map(|i| (i / n, i % n))
        .collect()
}

/// For each pair `(d, e)` of `pairs`, the index of `(e, d)` when it comes earlier.
fn mirror_of(pairs: &[(usize, usize)]) -> Vec<Option<usize>> {
    pairs
        .iter()
        .enumerate()
        .map(|(k, &(d, e))| pairs[..k].iter().position(|&(a, b)| (a, b) == (e, d)))
        .collect()
}

#[derive(Debug, Clone)]
struct Local {
    q: Vec<f64>,
    qd: Vec<f64>,
    f: Vec<f64>,
    kq: Vec<f64>,
    kqd: Vec<f64>,
}

/// The most memory a harmonic balance may ask for (1 TiB): a backstop against sizes no machine
/// holds, checked before anything is allocated. Callers that know the machine check
/// [`memory_estimate`] against what it has first (the command line does).
pub const MAX_MEMORY_BYTES: f64 = 1_099_511_627_776.0;

/// Bytes a harmonic balance of `ndof` dofs with `disc` needs, at most: per sample the states,
/// forces and the two tangent matrices of the AFT (`3 n + 2 n^2` numbers), and three dense
/// matrices of the unknowns' size `L = n (2H + 1)` (the Jacobian, its LU factors, the bordered
/// system of the continuation). Computed in `f64`, so absurd sizes cannot overflow.
pub fn memory_estimate(ndof: usize, disc: Discretisation) -> f64 {
    let n = ndof as f64;
    let len = n * (2.0 * disc.harmonics as f64 + 1.0);
    8.0 * (3.0 * len * len + disc.samples as f64 * (3.0 * n + 2.0 * n * n))
}

impl<S: System> HarmonicBalance<S> {
    /// Sets up the harmonic balance of `system` for orbits of period `period * phase_period`
    /// (in `phi`), with the given harmonics and samples per orbit period.
    ///
    /// # Errors
    /// [`HbError::InvalidParameter`] when `period == 0`, `harmonics == 0`,
    /// `samples <= 2 harmonics`, or the memory it needs ([`memory_estimate`]) exceeds
    /// [`MAX_MEMORY_BYTES`] (checked before anything is allocated).
    ///
    /// # Examples
    /// The linear oscillator `x'' + 0.1 x' + x = cos(2 t)` (a Duffing model without the cubic
    /// term): one Newton step gives the closed form `X = 1 / (1 - 4 + 0.2 i)`.
    /// ```
    /// use hb_core::models::{Duffing, DuffingParams};
    /// use hb_core::{newton, Discretisation, HarmonicBalance};
    /// let p = DuffingParams { mass: 1.0, damping: 0.1, stiffness: 1.0, cubic: 0.0, force: 1.0 };
    /// let disc = Discretisation::sampled(3, 16);
    /// let mut hb = HarmonicBalance::new(Duffing::new(p).unwrap(), 1, disc).unwrap();
    /// let mut u = vec![0.0; hb.layout().len()];
    /// newton::solve(&mut hb, &mut u, 2.0, &Default::default()).unwrap();
    /// let (re, im) = (-3.0, 0.2);
    /// let lay = hb.layout();
    /// assert!((u[lay.cos(0, 1)] - re / (re * re + im * im)).abs() < 1e-14);
    /// ```
    pub fn new(system: S, period: usize, disc: Discretisation) -> Result<Self, HbError> {
        if period == 0 {
            return Err(HbError::InvalidParameter {
                field: "period".into(),
                value: "0".into(),
                allowed: "an integer >= 1".into(),
            });
        }
        let n = system.ndof();
        let need = memory_estimate(n, disc);
        if need > MAX_MEMORY_BYTES {
            return Err(HbError::InvalidParameter {
                field: "harmonics and samples".into(),
                value: format!(
                    "H = {}, N = {} for {n} dofs (needs {need:.3e} bytes)",
                    disc.harmonics, disc.samples
                ),
                allowed: format!(
                    "a discretisation whose harmonic balance needs at most {MAX_MEMORY_BYTES:.3e} bytes"
                ),
            });
        }
        let plan = AftPlan::new(n, disc.harmonics, disc.samples)?;
        let ns = disc.samples;
        let phi_step = system.phase_period() * period as f64 / ns as f64;
        let h = disc.harmonics;
        let pairs = pairs_of(&system);
        let mut hb = Self {
            period,
            phases: (0..ns).map(|i| i as f64 * phi_step).collect(),
            q: vec![0.0; n * ns],
            qd: vec![0.0; n * ns],
            f: vec![0.0; n * ns],
            kq: vec![0.0; n * n * ns],
            kqd: vec![0.0; n * n * ns],
            block: vec![0.0; 2 * h + 1],
            block2: vec![0.0; ns],
            a: vec![0.0; 2 * h + 1],
            b: vec![0.0; 2 * h + 1],
            galerkin: vec![0.0; (2 * h + 1) * (2 * h + 1)],
            galerkin_scratch: Vec::new(),
            local: Local {
                q: vec![0.0; n],
                qd: vec![0.0; n],
                f: vec![0.0; n],
                kq: vec![0.0; n * n],
                kqd: vec![0.0; n * n],
            },
            plan,
            excitation: Vec::new(),
            excitation2: Vec::new(),
            mirror: mirror_of(&pairs),
            blank: blank_of(n, &pairs),
            same: Vec::new(),
            pair_ab: Vec::new(),
            pairs,
            aft: disc.aft,
            events: (disc.aft == Aft::Events && system.switching_count() > 0).then(|| {
                EventPlan::new(Layout {
                    ndof: n,
                    harmonics: h,
                })
            }),
            excitation_coeffs: Vec::new(),
            excitation2_coeffs: Vec::new(),
            system,
        };
        hb.tabulate_excitation();
        Ok(hb)
    }

    /// Tabulates the excitation at the sample phases.
    fn tabulate_excitation(&mut self) {
        let n = self.system.ndof();
        self.excitation = vec![0.0; n * self.phases.len()];
        for (i, &phi) in self.phases.iter().enumerate() {
            self.system
                .excitation(phi, &mut self.excitation[i * n..(i + 1) * n]);
        }
        self.excitation2 = if self.system.has_omega_squared_excitation() {
            let mut t = vec![0.0; n * self.phases.len()];
            for (i, &phi) in self.phases.iter().enumerate() {
                self.system
                    .excitation_omega_squared(phi, &mut t[i * n..(i + 1) * n]);
            }
            t
        } else {
            Vec::new()
        };
        if self.events.is_some() {
            let (bl, ns) = (self.plan.layout().block(), self.phases.len());
            let mut coeffs = |table: &[f64]| {
                if table.is_empty() {
                    return Vec::new();
                }
                let mut out = vec![0.0; n * bl];
                for d in 0..n {
                    for i in 0..ns {
                        self.block2[i] = table[i * n + d];
                    }
                    // The event quadrature may have left the scratch longer than the samples.
                    self.plan
                        .to_freq(&self.block2[..ns], &mut out[d * bl..(d + 1) * bl]);
                }
                out
            };
            self.excitation_coeffs = coeffs(&self.excitation);
            self.excitation2_coeffs = coeffs(&self.excitation2);
        }
    }

    /// The model.
    pub fn system(&self) -> &S {
        &self.system
    }
    /// Replaces the model by another with the same number of dofs and the same phase period
    /// (continuation in a model parameter).
    ///
    /// # Panics
    /// If the number of dofs differs.
    pub fn set_system(&mut self, system: S) {
        assert_eq!(system.ndof(), self.system.ndof(), "same number of dofs");
        let pairs = pairs_of(&system);
        if pairs != self.pairs {
            // Entries outside the new pattern are never written again: clear them.
            self.kq.fill(0.0);
            self.kqd.fill(0.0);
            self.mirror = mirror_of(&pairs);
            self.blank = blank_of(system.ndof(), &pairs);
            self.pairs = pairs;
        }
        self.system = system;
        self.tabulate_excitation();
    }
    /// The orbit period `nu` in units of the equations' period.
    pub fn period(&self) -> usize {
        self.period
    }
    /// Coefficient layout of `P`.
    pub fn layout(&self) -> Layout {
        self.plan.layout()
    }
    /// Harmonics and samples.
    pub fn discretisation(&self) -> Discretisation {
        Discretisation {
            harmonics: self.plan.harmonics(),
            samples: self.plan.samples(),
            aft: self.aft,
        }
    }
    /// `rho` in `omega_f = rho Omega`.
    pub fn rho(&self) -> f64 {
        2.0 * std::f64::consts::PI / (self.period as f64 * self.system.phase_period())
    }
    /// The fundamental frequency `omega_f = rho Omega` (rad/s).
    pub fn omega_f(&self, omega: f64) -> f64 {
        self.rho() * omega
    }

    /// Evaluates the series `p` and its velocity at the samples, and the force (and tangents).
    #[allow(clippy::needless_range_loop)] // parallel arrays indexed by dof
    fn sample(&mut self, p: &[f64], omega: f64, tangents: bool) {
        if self.events.is_some() {
            return self.sample_events(p, omega, tangents);
        }
        let lay = self.plan.layout();
        let (n, ns, bl) = (lay.ndof, self.plan.samples(), lay.block());
        let vel = self.system.velocity_dependent();
        let wf = self.omega_f(omega);
        for d in 0..n {
            let coeffs = &p[d * bl..(d + 1) * bl];
            self.plan.to_time(coeffs, &mut self.q[d * ns..(d + 1) * ns]);
            if vel {
                self.block[0] = 0.0;
                for k in 1..=lay.harmonics {
                    let w = k as f64 * wf;
                    self.block[2 * k - 1] = w * coeffs[2 * k];
                    self.block[2 * k] = -w * coeffs[2 * k - 1];
                }
                self.plan
                    .to_time(&self.block, &mut self.qd[d * ns..(d + 1) * ns]);
            }
        }
        for i in 0..ns {
            self.force_at(i, ns, self.phases[i], None, tangents);
            let l = &self.local;
            let fex = &self.excitation[i * n..(i + 1) * n];
            for d in 0..n {
                self.f[d * ns + i] = l.f[d] - fex[d];
            }
            if !self.excitation2.is_empty() {
                let f2 = &self.excitation2[i * n..(i + 1) * n];
                for d in 0..n {
                    self.f[d * ns + i] -= omega * omega * f2[d];
                }
            }
        }
    }

    /// [`Self::sample`] at the nodes of the event-driven quadrature, placed along `p` first
    /// (the excitation is subtracted from the coefficients instead).
    #[allow(clippy::needless_range_loop)] // parallel arrays indexed by dof
    fn sample_events(&mut self, p: &[f64], omega: f64, tangents: bool) {
        let lay = self.plan.layout();
        let (n, bl) = (lay.ndof, lay.block());
        let vel = self.system.velocity_dependent();
        let wf = self.omega_f(omega);
        let phase_per_tau = self.system.phase_period() * self.period as f64 / std::f64::consts::TAU;
        let ev = self.events.as_mut().expect("event mode");
        ev.place(&self.system, p, phase_per_tau);
        let ns = ev.len();
        self.q.resize(n * ns, 0.0);
        self.qd.resize(n * ns, 0.0);
        self.f.resize(n * ns, 0.0);
        self.block2.resize(ns.max(self.phases.len()), 0.0);
        if tangents {
            self.kq.resize(n * n * ns, 0.0);
            if vel {
                self.kqd.resize(n * n * ns, 0.0);
            }
        }
        ev.series_to_nodes(
            &p[..n * bl],
            Some(&mut self.q[..n * ns]),
            vel.then_some((wf, &mut self.qd[..n * ns])),
        );
        // The model's own path over each piece's nodes at once, where it has one.
        let ev = self.events.as_ref().expect("event mode");
        let (phi, sin, cos) = ev.phases();
        let fast = self.system.fast_paths();
        let mut batched = fast.is_some();
        for k in 0..ev.piece_count() {
            if !batched {
                break;
            }
            let (ranges, positive) = ev.piece(k);
            let Some(positive) = positive else {
                batched = false;
                break;
            };
            for range in ranges {
                let at = range.start;
                let nodes = crate::PieceNodes {
                    positive,
                    phi: &phi[range.clone()],
                    sin: &sin[range.clone()],
                    cos: &cos[range],
                    q: &self.q[at..],
                    qd: if vel { &self.qd[at..] } else { &[] },
                    stride: ns,
                };
                let kq: &mut [f64] = if tangents {
                    &mut self.kq[at..]
                } else {
                    &mut []
                };
                let kqd: &mut [f64] = if tangents && vel {
                    &mut self.kqd[at..]
                } else {
                    &mut []
                };
                batched &= fast
                    .is_some_and(|m| m.piece_forces(&nodes, tangents, &mut self.f[at..], kq, kqd));
            }
            if !batched {
                break;
            }
        }
        if batched {
            return;
        }
        for i in 0..ns {
            let (phi, sin, cos) = self.events.as_ref().expect("event mode").phases();
            let (phi, sin_cos) = (phi[i], (sin[i], cos[i]));
            self.force_at(i, ns, phi, Some(sin_cos), tangents);
            for d in 0..n {
                self.f[d * ns + i] = self.local.f[d];
            }
        }
    }

    /// The force (into `self.local.f`) and, with `tangents`, the projected tangent entries at
    /// point `i` of `ns` and phase `phi`, from the states at the points.
    #[inline(always)]
    fn force_at(
        &mut self,
        i: usize,
        ns: usize,
        phi: f64,
        sin_cos: Option<(f64, f64)>,
        tangents: bool,
    ) {
        let n = self.system.ndof();
        let vel = self.system.velocity_dependent();
        let l = &mut self.local;
        for d in 0..n {
            l.q[d] = self.q[d * ns + i];
            l.qd[d] = if vel { self.qd[d * ns + i] } else { 0.0 };
        }
        let fast = sin_cos.zip(self.system.fast_paths());
        if tangents {
            match fast {
                Some((sc, m)) => {
                    m.force_and_tangents_at(phi, sc, &l.q, &l.qd, &mut l.f, &mut l.kq, &mut l.kqd)
                }
                None => self
                    .system
                    .force_and_tangents(phi, &l.q, &l.qd, &mut l.f, &mut l.kq, &mut l.kqd),
            }
            for &(d, c) in &self.pairs {
                let e = d * n + c;
                self.kq[e * ns + i] = l.kq[e];
                if vel {
                    self.kqd[e * ns + i] = l.kqd[e];
                }
            }
        } else {
            match fast {
                Some((sc, m)) => m.force_at(phi, sc, &l.q, &l.qd, &mut l.f),
                None => self.system.force(phi, &l.q, &l.qd, &mut l.f),
            }
        }
    }

    /// With the event-driven AFT on a model with switching functions: the switching instants
    /// (in `tau = omega_f t`, sorted in `[0, 2 pi)`) and the number of quadrature nodes of the
    /// last evaluation.
    pub fn event_quadrature(&self) -> Option<(&[f64], usize)> {
        self.events.as_ref().map(|e| (e.events(), e.len()))
    }

    /// The points the force is known at: the samples, or the event quadrature's nodes.
    fn points(&self) -> usize {
        self.events
            .as_ref()
            .map_or(self.plan.samples(), EventPlan::len)
    }

    /// Fourier coefficients (harmonics `0..H`) of one signal at the points.
    fn project(&mut self, values: &[f64], coeffs: &mut [f64]) {
        match &mut self.events {
            Some(ev) => ev.to_freq(values, coeffs),
            None => self.plan.to_freq(values, coeffs),
        }
    }

    /// Galerkin coefficients (`m = 0..=2H`) of the velocity tangent entry `index` at the
    /// points into `self.a`, `self.b`.
    fn velocity_galerkin(&mut self, index: usize) {
        let ns = self.points();
        let values = &self.kqd[index * ns..(index + 1) * ns];
        match &mut self.events {
            Some(ev) => ev.galerkin_coefficients(values, &mut self.a, &mut self.b),
            None => self
                .plan
                .galerkin_coefficients(values, &mut self.a, &mut self.b),
        }
    }

    /// Fourier coefficients of the sampled `f - f_ex` into `r`, plus the linear part.
    fn assemble_residual(&mut self, p: &[f64], omega: f64, r: &mut [f64]) {
        let lay = self.plan.layout();
        let (n, ns, bl) = (lay.ndof, self.points(), lay.block());
        match &mut self.events {
            Some(ev) => {
                for d0 in (0..n).step_by(GROUP) {
                    let k = (n - d0).min(GROUP);
                    let f = &self.f;
                    let values: [&[f64]; GROUP] =
                        std::array::from_fn(|v| &f[(d0 + v.min(k - 1)) * ns..][..ns]);
                    ev.to_freq_group(&values[..k], |v, i, x| r[(d0 + v) * bl + i] = x);
                }
            }
            None => {
                for d in 0..n {
                    self.plan
                        .to_freq(&self.f[d * ns..(d + 1) * ns], &mut r[d * bl..(d + 1) * bl]);
                }
            }
        }
        if self.events.is_some() {
            for (ri, e) in r.iter_mut().zip(&self.excitation_coeffs) {
                *ri -= e;
            }
            for (ri, e) in r.iter_mut().zip(&self.excitation2_coeffs) {
                *ri -= omega * omega * e;
            }
        }
        let wf = self.omega_f(omega);
        let (m, c) = (self.system.mass(), self.system.damping());
        let (kl, g) = (self.system.stiffness(), self.system.gyroscopic());
        if let Some(kl) = kl {
            for d in 0..n {
                let s: f64 = (0..n).map(|e| kl[d * n + e] * p[lay.mean(e)]).sum();
                r[lay.mean(d)] += s;
            }
        }
        for k in 1..=lay.harmonics {
            let w = k as f64 * wf;
            for d in 0..n {
                let (mut rc, mut rs) = (0.0, 0.0);
                for e in 0..n {
                    let (qc, qs) = (p[lay.cos(e, k)], p[lay.sin(e, k)]);
                    let (mde, cde) = (m[d * n + e], c[d * n + e]);
                    rc += -w * w * mde * qc + w * cde * qs;
                    rs += -w * cde * qc - w * w * mde * qs;
                }
                if let Some(kl) = kl {
                    for e in 0..n {
                        let kde = kl[d * n + e];
                        rc += kde * p[lay.cos(e, k)];
                        rs += kde * p[lay.sin(e, k)];
                    }
                }
                if let Some(g) = g {
                    for e in 0..n {
                        let gde = omega * g[d * n + e];
                        rc += w * gde * p[lay.sin(e, k)];
                        rs += -w * gde * p[lay.cos(e, k)];
                    }
                }
                r[lay.cos(d, k)] += rc;
                r[lay.sin(d, k)] += rs;
            }
        }
    }

    /// The residual `R(P, Omega)` (N).
    ///
    /// # Panics
    /// If `p` or `r` does not have the layout's length.
    pub fn residual(&mut self, p: &[f64], omega: f64, r: &mut [f64]) {
        let len = self.layout().len();
        assert_eq!(p.len(), len, "unknown vector length");
        assert_eq!(r.len(), len, "residual length");
        self.sample(p, omega, false);
        self.assemble_residual(p, omega, r);
    }

    /// The residual, its Jacobian `dR/dP` (overwritten) and `dR/dOmega`.
    ///
    /// # Panics
    /// If the lengths or the Jacobian's shape do not match the layout.
    pub fn residual_and_jacobian(
        &mut self,
        p: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
        dr_domega: &mut [f64],
    ) {
        let lay = self.plan.layout();
        let len = lay.len();
        assert_eq!(p.len(), len, "unknown vector length");
        assert_eq!(r.len(), len, "residual length");
        assert_eq!(dr_domega.len(), len, "dR/dOmega length");
        assert_eq!(jac.shape(), (len, len), "Jacobian shape");
        self.sample(p, omega, true);
        self.assemble_residual(p, omega, r);

        let (n, ns, bl, h) = (lay.ndof, self.points(), lay.block(), lay.harmonics);
        let vel = self.system.velocity_dependent();
        let wf = self.omega_f(omega);
        let rho = self.rho();
        // The blocks of the tangent's entries are written below; the others start at zero.
        {
            let jac = jac.as_mut_slice();
            for &(d, e) in &self.blank {
                for col in 0..bl {
                    let at = (e * bl + col) * len + d * bl;
                    jac[at..at + bl].fill(0.0);
                }
            }
        }
        dr_domega.fill(0.0);
        let mm = 2 * h + 1;
        let np = self.pairs.len();
        self.pair_ab.resize(2 * mm * np, 0.0);
        // A symmetric entry with the same values bit for bit as its mirror, computed earlier:
        // the same coefficients (and, without velocity tangents, the same block).
        let kq = &self.kq;
        let entry = |k: usize| {
            let (d, e) = self.pairs[k];
            &kq[(d * n + e) * ns..][..ns]
        };
        self.same.clear();
        self.same.extend((0..np).map(|k| {
            self.mirror[k].filter(|&j| {
                entry(k)
                    .iter()
                    .zip(entry(j))
                    .all(|(u, v)| u.to_bits() == v.to_bits())
            })
        }));
        // Each own (not mirrored) entry's coefficients, projected a group at a time.
        let mut own = (0..np).filter(|&k| self.same[k].is_none()).peekable();
        let pair_ab = &mut self.pair_ab;
        match &mut self.events {
            Some(ev) => {
                while own.peek().is_some() {
                    let (mut group, mut filled) = ([0; GROUP], 0);
                    for k in own.by_ref().take(GROUP) {
                        group[filled] = k;
                        filled += 1;
                    }
                    let values: [&[f64]; GROUP] =
                        std::array::from_fn(|v| entry(group[v.min(filled - 1)]));
                    ev.galerkin_group(&values[..filled], |v, m, a, b| {
                        let ab = &mut pair_ab[2 * mm * group[v]..];
                        (ab[m], ab[mm + m]) = (a, b);
                    });
                }
            }
            None => {
                for k in own {
                    let (a, b) = pair_ab[2 * mm * k..2 * mm * (k + 1)].split_at_mut(mm);
                    self.plan.galerkin_coefficients(entry(k), a, b);
                }
            }
        }
        for k in 0..np {
            let mirrored = self.same[k];
            let (d, e) = self.pairs[k];
            let block = e * bl * len + d * bl;
            match mirrored {
                Some(_) if !vel => {
                    // Block (d, e) is block (e, d): copied column by column.
                    let from = d * bl * len + e * bl;
                    let jac = jac.as_mut_slice();
                    for col in 0..bl {
                        let at = col * len;
                        jac.copy_within(from + at..from + at + bl, block + at);
                    }
                }
                _ => {
                    let src = mirrored.unwrap_or(k);
                    let ab = &self.pair_ab[2 * mm * src..2 * mm * (src + 1)];
                    galerkin_columns::<true>(
                        &ab[..mm],
                        &ab[mm..],
                        h,
                        1.0,
                        &mut jac.as_mut_slice()[block..],
                        len,
                        &mut self.galerkin_scratch,
                    );
                }
            }
            if vel {
                let idx = d * n + e;
                self.velocity_galerkin(idx);
                let g = &mut self.galerkin;
                // G_v column-major: entry (i, j) at g[j * bl + i].
                let scratch = &mut self.galerkin_scratch;
                galerkin_columns::<true>(&self.a, &self.b, h, 1.0, g, bl, scratch);
                // Columns of G_v D: D maps qc_k -> -k w_f e_{s_k}, qs_k -> k w_f e_{c_k}.
                for i in 0..bl {
                    for k in 1..=h {
                        let w = k as f64 * wf;
                        jac[(d * bl + i, e * bl + 2 * k - 1)] += -w * g[2 * k * bl + i];
                        jac[(d * bl + i, e * bl + 2 * k)] += w * g[(2 * k - 1) * bl + i];
                    }
                }
            }
        }
        let (m, c) = (self.system.mass(), self.system.damping());
        for k in 1..=h {
            let w = k as f64 * wf;
            let dw = k as f64 * rho;
            for d in 0..n {
                let (rc, rs) = (lay.cos(d, k), lay.sin(d, k));
                for e in 0..n {
                    let (cc, cs) = (lay.cos(e, k), lay.sin(e, k));
                    let (mde, cde) = (m[d * n + e], c[d * n + e]);
                    jac[(rc, cc)] += -w * w * mde;
                    jac[(rc, cs)] += w * cde;
                    jac[(rs, cc)] += -w * cde;
                    jac[(rs, cs)] += -w * w * mde;
                    let (qc, qs) = (p[cc], p[cs]);
                    dr_domega[rc] += -2.0 * w * dw * mde * qc + dw * cde * qs;
                    dr_domega[rs] += -dw * cde * qc - 2.0 * w * dw * mde * qs;
                }
                if let Some(kl) = self.system.stiffness() {
                    for e in 0..n {
                        let kde = kl[d * n + e];
                        jac[(rc, lay.cos(e, k))] += kde;
                        jac[(rs, lay.sin(e, k))] += kde;
                    }
                }
                if let Some(g) = self.system.gyroscopic() {
                    // w Omega G with w = k rho Omega: d/dOmega = 2 w G.
                    for e in 0..n {
                        let (cc, cs) = (lay.cos(e, k), lay.sin(e, k));
                        let gde = g[d * n + e];
                        jac[(rc, cs)] += w * omega * gde;
                        jac[(rs, cc)] += -w * omega * gde;
                        dr_domega[rc] += 2.0 * w * gde * p[cs];
                        dr_domega[rs] += -2.0 * w * gde * p[cc];
                    }
                }
            }
        }
        if let Some(kl) = self.system.stiffness() {
            for d in 0..n {
                for e in 0..n {
                    jac[(lay.mean(d), lay.mean(e))] += kl[d * n + e];
                }
            }
        }
        if !self.excitation2_coeffs.is_empty() {
            for (v, e) in dr_domega.iter_mut().zip(&self.excitation2_coeffs) {
                *v += -2.0 * omega * e;
            }
        } else if !self.excitation2.is_empty() {
            // d(-Omega^2 F_2)/dOmega = -2 Omega F_2.
            for d in 0..n {
                for i in 0..ns {
                    self.block2[i] = -2.0 * omega * self.excitation2[i * n + d];
                }
                self.plan.to_freq(&self.block2, &mut self.block);
                for (i, v) in self.block.iter().enumerate() {
                    dr_domega[d * bl + i] += v;
                }
            }
        }
        if vel && omega != 0.0 {
            // dF/dOmega at fixed P: (df/dq') q' / Omega, projected.
            for d in 0..n {
                for i in 0..ns {
                    let mut s = 0.0;
                    for e in 0..n {
                        s += self.kqd[(d * n + e) * ns + i] * self.qd[e * ns + i];
                    }
                    self.block2[i] = s / omega;
                }
                let (values, mut out) = (
                    std::mem::take(&mut self.block2),
                    std::mem::take(&mut self.block),
                );
                self.project(&values[..ns], &mut out);
                (self.block2, self.block) = (values, out);
                for (i, v) in self.block.iter().enumerate() {
                    dr_domega[d * bl + i] += v;
                }
            }
        }
    }

    /// Max-norm of the residual at `p` (N); allocates.
    pub fn residual_norm(&mut self, p: &[f64], omega: f64) -> f64 {
        let mut r = vec![0.0; p.len()];
        self.residual(p, omega, &mut r);
        r.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
    }

    /// A harmonic balance of the same system with another period and discretisation.
    ///
    /// # Errors
    /// As [`HarmonicBalance::new`].
    pub fn with(&self, period: usize, disc: Discretisation) -> Result<Self, HbError>
    where
        S: Clone,
    {
        Self::new(self.system.clone(), period, disc)
    }
}

#[cfg(test)]
mod tests;
