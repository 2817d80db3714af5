//! Exact condensation of a large model's linear dofs onto its nonlinear ones.
//!
//! A finite-element structure has thousands of dofs and a few nonlinear elements on a handful
//! of them. Its harmonic balance is block-diagonal in the harmonics for the linear part: at
//! harmonic `k`, with `w = k omega_f`, the complex amplitudes `Z = qc - i qs` obey
//!
//! ```text
//! D_k Z + F(Z_N) = F_ex,     D_k = K - w^2 M + i w (C + Omega G),
//! ```
//!
//! (`R_cos - i R_sin` row by row), where the force `F` of the elements acts on the nonlinear
//! dofs `N` only. The rows of the linear dofs `L` give `Z_L = D_LL^-1 (F_ex,L - D_LN Z_N)`
//! exactly, so the unknowns are the nonlinear dofs' coefficients alone:
//!
//! ```text
//! R_N = D_NN Z_N + F(Z_N) - F_ex,N + D_NL Z_L(Z_N)
//! ```
//!
//! The first three terms are the harmonic balance of the model restricted to `N`
//! ([`Model::restricted`]: the AFT, its Galerkin Jacobian and `dR/dOmega` as for any model);
//! the last is the linear structure seen from its interface. Per harmonic, `D_LL` is stored as
//! a band matrix in reverse Cuthill-McKee order and factorised once per Omega
//! ([`crate::banded`]); its solves give `X_k = D_LL^-1 D_LN` (one column per nonlinear dof)
//! and `y_k = D_LL^-1 F_ex,L`. The Jacobian adds `-D_NL X_k` per harmonic and `dR/dOmega` adds
//! `D'_NL Z_L + D_NL Z_L'` with `D_LL Z_L' = dF_ex,L/dOmega - D'_LN Z_N - D'_LL Z_L`. Nothing of
//! the size `n (2H + 1)` squared is formed: the work grows linearly with the dofs at a fixed
//! bandwidth, and the condensed Jacobian has the size of the nonlinear dofs' coefficients.

use nalgebra::{Complex, DMatrix};
use nalgebra_sparse::CsrMatrix;

use crate::aft::AftPlan;
use crate::balance::Balance;
use crate::banded::{reverse_cuthill_mckee, BandLu, BandMatrix};
use crate::models::Model;
use crate::{Discretisation, HarmonicBalance, HbError, Layout, System};

type C64 = Complex<f64>;
const ZERO: C64 = C64 { re: 0.0, im: 0.0 };

/// One entry of the linear matrices at `(row, column)`: `M`, `C`, `K`, `G`.
#[derive(Debug, Clone, Copy)]
struct Entry {
    row: usize,
    col: usize,
    m: f64,
    c: f64,
    k: f64,
    g: f64,
}

impl Entry {
    /// `D = K - w^2 M + i w (C + Omega G)` at `w`.
    fn d(&self, w: f64, omega: f64) -> C64 {
        C64::new(self.k - w * w * self.m, w * (self.c + omega * self.g))
    }
    /// `dD/dOmega` with `w = k rho Omega`, `dw = k rho`.
    fn dd(&self, w: f64, dw: f64, omega: f64) -> C64 {
        C64::new(
            -2.0 * w * dw * self.m,
            dw * (self.c + omega * self.g) + w * self.g,
        )
    }
}

/// The factors at one Omega: per harmonic `k = 0..=H`, `D_LL`'s LU, `X_k` (column `e` of
/// nonlinear dof `e`, `n_L` each) and `y_k = D_LL^-1 F_ex,L` (and the `Omega^2` part's).
#[derive(Debug, Clone)]
struct Factors {
    omega: f64,
    lu: Vec<BandLu<C64>>,
    x: Vec<Vec<C64>>,
    y: Vec<Vec<C64>>,
    y2: Vec<Vec<C64>>,
}

/// The harmonic balance of a [`Model`] condensed onto its nonlinear dofs (see the module
/// documentation). The unknowns are the coefficients of the dofs in [`Condensed::dofs`], in the
/// usual layout; [`Condensed::expand`] gives the whole model's.
#[derive(Debug, Clone)]
pub struct Condensed {
    model: Model,
    /// The nonlinear dofs (sorted).
    nl: Vec<usize>,
    /// The linear dofs in band order: `lin[new] = old`.
    lin: Vec<usize>,
    local: HarmonicBalance<Model>,
    /// Entries with rows in `N` and columns in `L` (row: index in `nl`, column: in `lin`).
    nl_l: Vec<Entry>,
    /// Entries with rows in `L` and columns in `N`.
    l_nl: Vec<Entry>,
    /// Entries within `L` (band order).
    l_l: Vec<Entry>,
    kl: usize,
    ku: usize,
    /// The excitation of the linear dofs per harmonic `k = 0..=H`, complex (`F_c - i F_s`).
    fex: Vec<Vec<C64>>,
    /// Its `Omega^2`-scaled part (empty when there is none).
    fex2: Vec<Vec<C64>>,
    factors: Option<Factors>,
    /// The whole model's `M`, `C`, `K`, `G` as CSR.
    matrices: [CsrMatrix<f64>; 4],
}

/// The linear matrices of `model` as CSR, in the order `M`, `C`, `K`, `G` (zero ones empty):
/// the model's own storage, never a dense `n x n`.
pub fn sparse_matrices(model: &Model) -> [CsrMatrix<f64>; 4] {
    let n = model.ndof();
    model
        .matrices()
        .map(|a| a.map_or_else(|| CsrMatrix::zeros(n, n), |a| a.csr().clone()))
}

/// The bandwidth `max |pos(i) - pos(j)|` of the pattern of `model`'s matrices restricted to
/// `keep` (all dofs when `None`), after a reverse Cuthill-McKee renumbering.
fn rcm_bandwidth(model: &Model, keep: Option<&[bool]>) -> usize {
    let n = model.ndof();
    let inside = |d: usize| keep.is_none_or(|k| k[d]);
    let mut index = vec![usize::MAX; n];
    let kept: Vec<usize> = (0..n).filter(|&d| inside(d)).collect();
    for (i, &d) in kept.iter().enumerate() {
        index[d] = i;
    }
    let mut graph = vec![Vec::new(); kept.len()];
    for a in sparse_matrices(model) {
        for (i, j, _) in a.triplet_iter() {
            if i != j && inside(i) && inside(j) {
                graph[index[i]].push(index[j]);
            }
        }
    }
    let order = reverse_cuthill_mckee(&graph);
    let mut pos = vec![0; kept.len()];
    for (b, &v) in order.iter().enumerate() {
        pos[v] = b;
    }
    graph
        .iter()
        .enumerate()
        .flat_map(|(i, nb)| nb.iter().map(move |&j| (i, j)))
        .map(|(i, j)| pos[i].abs_diff(pos[j]))
        .max()
        .unwrap_or(0)
}

/// Bytes the large-model path needs at most for `model` with `disc` (period 1) and its
/// stability with `steps` coarse steps (three meshes, `7 steps` in all, doubled for the
/// grading's extra pieces and each refinement's): the restricted balance, per harmonic the
/// linear dofs' band factors and `X_k`, per step the real band factors and `A0^-1 E`, and
/// Arnoldi's 60 basis vectors and images. Computed in `f64`.
pub fn memory_estimate(model: &Model, disc: Discretisation, steps: usize) -> f64 {
    let n = model.ndof() as f64;
    let nl = model.element_dofs();
    let nn = nl.len() as f64;
    let mut keep = vec![true; model.ndof()];
    for &d in &nl {
        keep[d] = false;
    }
    let (bl, bf) = (
        rcm_bandwidth(model, Some(&keep)) as f64,
        (rcm_bandwidth(model, None).max(nl.len())) as f64,
    );
    let h = disc.harmonics as f64;
    let local = crate::balance::memory_estimate(nl.len(), disc);
    let factors = 16.0 * (h + 1.0) * (n - nn) * (3.0 * bl + 1.0 + nn + 3.0);
    let integration = 8.0 * 2.0 * 7.0 * steps as f64 * n * (3.0 * bf + 1.0 + nn);
    let arnoldi = 8.0 * 2.0 * 60.0 * 2.0 * n;
    local + factors + integration + arnoldi
}

impl Condensed {
    /// Condenses `model` onto the dofs its elements act on, for orbits of `period` with
    /// `disc`.
    ///
    /// # Errors
    /// [`HbError::InvalidParameter`] when the model has no element (nothing to condense onto)
    /// or the discretisation is invalid.
    pub fn new(model: &Model, period: usize, disc: Discretisation) -> Result<Self, HbError> {
        let nl = model.element_dofs();
        if nl.is_empty() {
            return Err(HbError::InvalidParameter {
                field: "elements".into(),
                value: "none".into(),
                allowed: "at least one nonlinear element to condense onto".into(),
            });
        }
        let n = model.ndof();
        let local = HarmonicBalance::new(model.restricted(&nl), period, disc)?;
        let mats = sparse_matrices(model);
        // Union of the four patterns, each entry with its four values.
        let mut entries: std::collections::BTreeMap<(usize, usize), [f64; 4]> =
            std::collections::BTreeMap::new();
        for (which, a) in mats.iter().enumerate() {
            for (i, j, v) in a.triplet_iter() {
                entries.entry((i, j)).or_insert([0.0; 4])[which] += *v;
            }
        }
        let mut place = vec![None; n];
        for (i, &d) in nl.iter().enumerate() {
            place[d] = Some(i);
        }
        let old_lin: Vec<usize> = (0..n).filter(|d| place[*d].is_none()).collect();
        let mut index_of = vec![usize::MAX; n];
        for (i, &d) in old_lin.iter().enumerate() {
            index_of[d] = i;
        }
        let mut graph = vec![Vec::new(); old_lin.len()];
        for &(i, j) in entries.keys() {
            if i != j && place[i].is_none() && place[j].is_none() {
                graph[index_of[i]].push(index_of[j]);
                graph[index_of[j]].push(index_of[i]);
            }
        }
        let lin: Vec<usize> = reverse_cuthill_mckee(&graph)
            .into_iter()
            .map(|i| old_lin[i])
            .collect();
        for (new, &d) in lin.iter().enumerate() {
            index_of[d] = new;
        }
        let (mut nl_l, mut l_nl, mut l_l) = (Vec::new(), Vec::new(), Vec::new());
        let (mut kl, mut ku) = (0, 0);
        for (&(i, j), v) in &entries {
            let e = |row, col| Entry {
                row,
                col,
                m: v[0],
                c: v[1],
                k: v[2],
                g: v[3],
            };
            match (place[i], place[j]) {
                (Some(_), Some(_)) => {} // in the restricted model
                (Some(a), None) => nl_l.push(e(a, index_of[j])),
                (None, Some(b)) => l_nl.push(e(index_of[i], b)),
                (None, None) => {
                    let (r, c) = (index_of[i], index_of[j]);
                    kl = kl.max(r.saturating_sub(c));
                    ku = ku.max(c.saturating_sub(r));
                    l_l.push(e(r, c));
                }
            }
        }
        let mut me = Self {
            model: model.clone(),
            nl,
            lin,
            local,
            nl_l,
            l_nl,
            l_l,
            kl,
            ku,
            fex: Vec::new(),
            fex2: Vec::new(),
            factors: None,
            matrices: mats,
        };
        me.tabulate_excitation(disc)?;
        Ok(me)
    }

    /// The linear dofs' excitation coefficients, by the same AFT as the balance's.
    fn tabulate_excitation(&mut self, disc: Discretisation) -> Result<(), HbError> {
        let (n, nlin, h) = (self.model.ndof(), self.lin.len(), disc.harmonics);
        let mut plan = AftPlan::new(1, h, disc.samples)?;
        let ns = disc.samples;
        let step = self.model.phase_period() * self.local.period() as f64 / ns as f64;
        let two = self.model.has_omega_squared_excitation();
        let (mut t1, mut t2) = (vec![0.0; nlin * ns], vec![0.0; nlin * ns]);
        let mut f = vec![0.0; n];
        for i in 0..ns {
            let phi = i as f64 * step;
            self.model.excitation(phi, &mut f);
            for (j, &d) in self.lin.iter().enumerate() {
                t1[j * ns + i] = f[d];
            }
            if two {
                self.model.excitation_omega_squared(phi, &mut f);
                for (j, &d) in self.lin.iter().enumerate() {
                    t2[j * ns + i] = f[d];
                }
            }
        }
        let mut coeffs = vec![0.0; 2 * h + 1];
        let mut complex = |t: &[f64]| -> Vec<Vec<C64>> {
            let mut out = vec![vec![ZERO; nlin]; h + 1];
            for j in 0..nlin {
                plan.to_freq(&t[j * ns..(j + 1) * ns], &mut coeffs);
                out[0][j] = C64::new(coeffs[0], 0.0);
                for k in 1..=h {
                    out[k][j] = C64::new(coeffs[2 * k - 1], -coeffs[2 * k]);
                }
            }
            out
        };
        self.fex = complex(&t1);
        self.fex2 = if two { complex(&t2) } else { Vec::new() };
        Ok(())
    }

    /// The whole model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The whole model's `M`, `C`, `K`, `G` as CSR (zero ones empty).
    pub fn matrices(&self) -> &[CsrMatrix<f64>; 4] {
        &self.matrices
    }
    /// The harmonic balance of the model restricted to the nonlinear dofs.
    pub fn local(&self) -> &HarmonicBalance<Model> {
        &self.local
    }
    /// The nonlinear dofs (the unknowns' dofs), sorted.
    pub fn dofs(&self) -> &[usize] {
        &self.nl
    }
    /// The bandwidths `(kl, ku)` of the linear dofs' matrices in band order.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }
    /// Layout of the unknowns (the nonlinear dofs).
    pub fn layout(&self) -> Layout {
        self.local.layout()
    }
    /// Layout of the whole model's coefficients.
    pub fn full_layout(&self) -> Layout {
        Layout {
            ndof: self.model.ndof(),
            harmonics: self.layout().harmonics,
        }
    }

    /// The frequency of harmonic `k` and its Omega derivative.
    fn w(&self, k: usize, omega: f64) -> (f64, f64) {
        let rho = self.local.rho();
        (k as f64 * rho * omega, k as f64 * rho)
    }

    /// Factorises `D_LL` at every harmonic for `omega` (kept until Omega changes).
    fn factorise(&mut self, omega: f64) -> Result<(), HbError> {
        if self.factors.as_ref().is_some_and(|f| f.omega == omega) {
            return Ok(());
        }
        let (h, nlin, nn) = (self.layout().harmonics, self.lin.len(), self.nl.len());
        let mut f = Factors {
            omega,
            lu: Vec::with_capacity(h + 1),
            x: Vec::with_capacity(h + 1),
            y: Vec::with_capacity(h + 1),
            y2: Vec::with_capacity(h + 1),
        };
        let mut band = BandMatrix::zeros(nlin, self.kl, self.ku);
        for k in 0..=h {
            let (w, _) = self.w(k, omega);
            band.clear();
            for e in &self.l_l {
                band.add(e.row, e.col, e.d(w, omega));
            }
            let lu = band
                .clone()
                .factor()
                .map_err(|col| HbError::InvalidParameter {
                    field: "stiffness".into(),
                    value: format!(
                        "a singular linear part at harmonic {k} (w = {w} rad/s, linear dof `{}`)",
                        self.model.dofs[self.lin[col]]
                    ),
                    allowed:
                        "linear dofs held by the structure (K - w^2 M + i w C regular on them \
                          when the nonlinear dofs are held)"
                            .into(),
                })?;
            let mut x = vec![ZERO; nlin * nn];
            for e in &self.l_nl {
                x[e.col * nlin + e.row] += e.d(w, omega);
            }
            for col in x.chunks_mut(nlin.max(1)).take(nn) {
                lu.solve(col);
            }
            let mut y = self.fex[k].clone();
            lu.solve(&mut y);
            if !self.fex2.is_empty() {
                let mut y2 = self.fex2[k].clone();
                lu.solve(&mut y2);
                f.y2.push(y2);
            }
            f.lu.push(lu);
            f.x.push(x);
            f.y.push(y);
        }
        self.factors = Some(f);
        Ok(())
    }

    /// The complex amplitudes of harmonic `k` of the unknowns (`Z = qc - i qs`).
    fn amplitudes(&self, p: &[f64], k: usize) -> Vec<C64> {
        let lay = self.layout();
        (0..self.nl.len())
            .map(|d| {
                if k == 0 {
                    C64::new(p[lay.mean(d)], 0.0)
                } else {
                    C64::new(p[lay.cos(d, k)], -p[lay.sin(d, k)])
                }
            })
            .collect()
    }

    /// `Z_L = y_k + Omega^2 y2_k - X_k Z_N` at harmonic `k` (factors current).
    fn linear_amplitudes(&self, zn: &[C64], k: usize, omega: f64) -> Vec<C64> {
        let f = self.factors.as_ref().expect("factorised");
        let nlin = self.lin.len();
        let mut z = f.y[k].clone();
        if !f.y2.is_empty() {
            for (zi, y2) in z.iter_mut().zip(&f.y2[k]) {
                *zi += omega * omega * y2;
            }
        }
        for (e, ze) in zn.iter().enumerate() {
            for (zi, xi) in z.iter_mut().zip(&f.x[k][e * nlin..(e + 1) * nlin]) {
                *zi -= xi * ze;
            }
        }
        z
    }

    /// Adds the complex residual `rho` of harmonic `k` (per nonlinear dof) to `r`.
    fn add_complex(&self, rho: &[C64], k: usize, r: &mut [f64]) {
        let lay = self.layout();
        for (d, v) in rho.iter().enumerate() {
            if k == 0 {
                r[lay.mean(d)] += v.re;
            } else {
                r[lay.cos(d, k)] += v.re;
                r[lay.sin(d, k)] -= v.im;
            }
        }
    }

    /// The interface term `D_NL Z_L` of every harmonic, added to `r`.
    fn add_interface(&mut self, p: &[f64], omega: f64, r: &mut [f64]) {
        for k in 0..=self.layout().harmonics {
            let (w, _) = self.w(k, omega);
            let zl = self.linear_amplitudes(&self.amplitudes(p, k), k, omega);
            let mut rho = vec![ZERO; self.nl.len()];
            for e in &self.nl_l {
                rho[e.row] += e.d(w, omega) * zl[e.col];
            }
            self.add_complex(&rho, k, r);
        }
    }

    /// The condensed residual (N).
    ///
    /// # Errors
    /// As [`Condensed::new`] when the linear part is singular at this Omega.
    ///
    /// # Panics
    /// If the lengths do not match [`Condensed::layout`].
    pub fn try_residual(&mut self, p: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError> {
        self.factorise(omega)?;
        self.local.residual(p, omega, r);
        self.add_interface(p, omega, r);
        Ok(())
    }

    /// Max-norm of the condensed residual (N); infinite where it cannot be evaluated.
    pub fn residual_norm(&mut self, p: &[f64], omega: f64) -> f64 {
        let mut r = vec![0.0; p.len()];
        match self.try_residual(p, omega, &mut r) {
            Ok(()) => r.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            Err(_) => f64::INFINITY,
        }
    }

    /// The condensed residual, its Jacobian and `dR/dOmega`.
    ///
    /// # Errors
    /// As [`Condensed::try_residual`].
    pub fn try_residual_and_jacobian(
        &mut self,
        p: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
        dr_domega: &mut [f64],
    ) -> Result<(), HbError> {
        self.factorise(omega)?;
        self.local
            .residual_and_jacobian(p, omega, r, jac, dr_domega);
        self.add_interface(p, omega, r);
        let (lay, nn, nlin) = (self.layout(), self.nl.len(), self.lin.len());
        for k in 0..=lay.harmonics {
            let (w, dw) = self.w(k, omega);
            let f = self.factors.as_ref().expect("factorised");
            // -D_NL X_k, nonlinear dof d by e.
            let mut s = vec![ZERO; nn * nn];
            for en in &self.nl_l {
                let d = en.d(w, omega);
                for e in 0..nn {
                    s[en.row * nn + e] -= d * f.x[k][e * nlin + en.col];
                }
            }
            for d in 0..nn {
                for e in 0..nn {
                    let v = s[d * nn + e];
                    if k == 0 {
                        jac[(lay.mean(d), lay.mean(e))] += v.re;
                    } else {
                        let (rc, rs) = (lay.cos(d, k), lay.sin(d, k));
                        let (cc, cs) = (lay.cos(e, k), lay.sin(e, k));
                        jac[(rc, cc)] += v.re;
                        jac[(rc, cs)] += v.im;
                        jac[(rs, cc)] -= v.im;
                        jac[(rs, cs)] += v.re;
                    }
                }
            }
            if k == 0 && self.fex2.is_empty() {
                continue; // D' = 0 at the mean, and the static load does not scale
            }
            // Z_L' from D_LL Z_L' = dF_ex,L/dOmega - D'_LN Z_N - D'_LL Z_L.
            let zn = self.amplitudes(p, k);
            let zl = self.linear_amplitudes(&zn, k, omega);
            let mut rhs = vec![ZERO; nlin];
            if !self.fex2.is_empty() {
                for (v, f2) in rhs.iter_mut().zip(&self.fex2[k]) {
                    *v += 2.0 * omega * f2;
                }
            }
            for e in &self.l_nl {
                rhs[e.row] -= e.dd(w, dw, omega) * zn[e.col];
            }
            for e in &self.l_l {
                rhs[e.row] -= e.dd(w, dw, omega) * zl[e.col];
            }
            f.lu[k].solve(&mut rhs);
            let mut rho = vec![ZERO; nn];
            for e in &self.nl_l {
                rho[e.row] += e.dd(w, dw, omega) * zl[e.col] + e.d(w, omega) * rhs[e.col];
            }
            self.add_complex(&rho, k, dr_domega);
        }
        Ok(())
    }

    /// The whole model's coefficients (layout [`Condensed::full_layout`]) from the unknowns.
    ///
    /// # Errors
    /// As [`Condensed::try_residual`].
    pub fn expand(&mut self, p: &[f64], omega: f64) -> Result<Vec<f64>, HbError> {
        self.factorise(omega)?;
        let (lay, full) = (self.layout(), self.full_layout());
        let mut out = vec![0.0; full.len()];
        for (i, &d) in self.nl.iter().enumerate() {
            out[full.mean(d)..full.mean(d) + full.block()]
                .copy_from_slice(&p[lay.mean(i)..lay.mean(i) + lay.block()]);
        }
        for k in 0..=lay.harmonics {
            let zl = self.linear_amplitudes(&self.amplitudes(p, k), k, omega);
            for (j, &d) in self.lin.iter().enumerate() {
                if k == 0 {
                    out[full.mean(d)] = zl[j].re;
                } else {
                    out[full.cos(d, k)] = zl[j].re;
                    out[full.sin(d, k)] = -zl[j].im;
                }
            }
        }
        Ok(out)
    }

    /// The cold start of the unknowns: the means at the static equilibrium of the statically
    /// condensed model (`K_NN - K_NL K_LL^-1 K_LN` with the load `f_N - K_NL K_LL^-1 f_L`),
    /// every harmonic zero.
    ///
    /// # Errors
    /// As [`Condensed::try_residual`].
    pub fn cold_start(&mut self) -> Result<Vec<f64>, HbError> {
        let omega = self.factors.as_ref().map_or(1.0, |f| f.omega);
        self.factorise(omega)?;
        let f = self.factors.as_ref().expect("factorised");
        let (nn, nlin) = (self.nl.len(), self.lin.len());
        let restricted = self.local.system();
        let mut k0: Vec<f64> = restricted
            .stiffness()
            .map_or_else(|| vec![0.0; nn * nn], <[f64]>::to_vec);
        let mut f0 = restricted.constant_force().to_vec();
        for en in &self.nl_l {
            for e in 0..nn {
                k0[en.row * nn + e] -= en.k * f.x[0][e * nlin + en.col].re;
            }
            f0[en.row] -= en.k * f.y[0][en.col].re;
        }
        let statics = restricted.clone().with_statics(k0, f0);
        Ok(statics.cold_start(self.layout()))
    }
}

impl Balance for Condensed {
    fn unknowns(&self) -> usize {
        self.layout().len()
    }
    fn layout(&self) -> Layout {
        Condensed::layout(self)
    }
    fn try_residual(&mut self, p: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError> {
        Condensed::try_residual(self, p, omega, r)
    }
    fn try_residual_and_jacobian(
        &mut self,
        p: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
        dr_domega: &mut [f64],
    ) -> Result<(), HbError> {
        Condensed::try_residual_and_jacobian(self, p, omega, r, jac, dr_domega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::general::{Element, Harmonic, Law, ModelParts};
    use crate::testing::lcg;
    use nalgebra::DVector;

    /// A chain of `masses` masses (x, y) whose every linear term is present: neighbours
    /// coupled in `M`, `C` and `K`, a gyroscopic coupling of each mass's x and y, a static
    /// load on the first mass and an `Omega^2` unbalance on the second; a ball bearing on the
    /// last mass, and a cubic spring and a tanh friction (velocity-dependent) between the
    /// last two masses' x.
    fn rich_chain(masses: usize) -> Model {
        let n = 2 * masses;
        let mut m = vec![0.0; n * n];
        let mut c = vec![0.0; n * n];
        let mut k = vec![0.0; n * n];
        let mut g = vec![0.0; n * n];
        let (mi, ki, ci) = (0.6 / masses as f64, 1e7 * masses as f64, 30.0);
        for i in 0..masses {
            for a in 0..2 {
                let d = 2 * i + a;
                m[d * n + d] += mi;
                c[d * n + d] += 200.0 / masses as f64;
                if i + 1 < masses {
                    let e = d + 2;
                    // K a free chain: the bearing carries the load.
                    for (mat, v, f) in [
                        (&mut m, 0.05 * mi, 0.9),
                        (&mut c, ci, 0.9),
                        (&mut k, ki, 1.0),
                    ] {
                        mat[d * n + d] += v;
                        mat[e * n + e] += v;
                        mat[d * n + e] -= f * v;
                        mat[e * n + d] -= f * v;
                    }
                }
            }
            g[(2 * i) * n + 2 * i + 1] = 1e-3;
            g[(2 * i + 1) * n + 2 * i] = -1e-3;
        }
        let mut load = vec![0.0; n];
        load[0] = 6.0;
        let mut ub_c = vec![0.0; n];
        let mut ub_s = vec![0.0; n];
        ub_c[2] = 2e-6;
        ub_s[3] = 2e-6;
        let last = 2 * (masses - 1);
        Model::new(ModelParts {
            dofs: (0..n).map(|d| format!("q{d}")).collect(),
            mass: crate::models::Matrix::from(m),
            damping: crate::models::Matrix::from(c),
            stiffness: Some(crate::models::Matrix::from(k)),
            gyroscopic: Some(crate::models::Matrix::from(g)),
            constant: load,
            harmonics: vec![Harmonic {
                k: 9,
                cos: ub_c,
                sin: ub_s,
                omega_squared: true,
            }],
            elements: vec![
                Element::ball_bearing(last, last + 1, 9, 2e-5, 7.055e9, 1.5),
                Element::Directional {
                    direction: vec![(last - 2, 1.0), (last, -1.0)],
                    law: Law::Cubic { stiffness: 1e15 },
                    modulation: vec![],
                },
                Element::Directional {
                    direction: vec![(last - 2, 1.0), (last, -1.0)],
                    law: Law::TanhFriction {
                        limit: 0.5,
                        velocity_scale: 1e-3,
                    },
                    modulation: vec![],
                },
            ],
            ..Default::default()
        })
        .unwrap()
    }

    /// The condensed residual, Jacobian and `dR/dOmega` equal the full dense balance's,
    /// condensed densely (the Schur complement `J_NN - J_NL J_LL^-1 J_LN`), at the expanded
    /// state; the full residual's linear rows vanish there. States with balls in and out of
    /// contact, periods 1 and 2.
    #[test]
    fn condensation_equals_the_dense_schur_complement() {
        let model = rich_chain(4);
        let mut seed = 17;
        for &(period, h, ns) in &[(1, 3, 16), (2, 5, 32)] {
            let disc = Discretisation::sampled(h, ns);
            let mut cond = Condensed::new(&model, period, disc).unwrap();
            assert_eq!(cond.dofs(), &[4, 6, 7]);
            let mut full = HarmonicBalance::new(model.clone(), period, disc).unwrap();
            let lay = cond.layout();
            for trial in 0..3 {
                let mut p: Vec<f64> = (0..lay.len()).map(|_| 3e-6 * lcg(&mut seed)).collect();
                p[lay.mean(1)] = 1.5e-5 + 0.4e-5 * trial as f64;
                let omega = 600.0 + 100.0 * trial as f64;
                let nc = lay.len();
                let (mut r, mut jac, mut dw) =
                    (vec![0.0; nc], DMatrix::zeros(nc, nc), vec![0.0; nc]);
                cond.try_residual_and_jacobian(&p, omega, &mut r, &mut jac, &mut dw)
                    .unwrap();
                let mut r2 = vec![0.0; nc];
                cond.try_residual(&p, omega, &mut r2).unwrap();
                assert_eq!(r, r2);
                let u = cond.expand(&p, omega).unwrap();
                let fl = full.layout();
                let nf = fl.len();
                let (mut rf, mut jf, mut dwf) =
                    (vec![0.0; nf], DMatrix::zeros(nf, nf), vec![0.0; nf]);
                full.residual_and_jacobian(&u, omega, &mut rf, &mut jf, &mut dwf);
                // Unknown rows of the full system: the nonlinear dofs' coefficients.
                let rows_n: Vec<usize> = cond
                    .dofs()
                    .iter()
                    .flat_map(|&d| fl.mean(d)..fl.mean(d) + fl.block())
                    .collect();
                let rows_l: Vec<usize> = (0..nf).filter(|i| !rows_n.contains(i)).collect();
                let sub = |a: &DMatrix<f64>, rs: &[usize], cs: &[usize]| {
                    DMatrix::from_fn(rs.len(), cs.len(), |i, j| a[(rs[i], cs[j])])
                };
                // The size of the terms that cancel in a residual row: |J| |u|.
                let term = jf.amax() * u.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                for &i in &rows_l {
                    assert!(rf[i].abs() <= 1e-13 * term, "linear row {i}: {}", rf[i]);
                }
                for (a, &i) in r.iter().zip(&rows_n) {
                    assert!(
                        (a - rf[i]).abs() <= 1e-13 * term,
                        "row {i}: {a} vs {}",
                        rf[i]
                    );
                }
                let jll = sub(&jf, &rows_l, &rows_l).lu();
                let x = jll.solve(&sub(&jf, &rows_l, &rows_n)).unwrap();
                let schur = sub(&jf, &rows_n, &rows_n) - sub(&jf, &rows_n, &rows_l) * &x;
                let scale = schur.amax();
                assert!(
                    (&jac - &schur).amax() <= 1e-9 * scale,
                    "Jacobian differs by {:e} of {scale:e}",
                    (&jac - &schur).amax()
                );
                let dwl = DVector::from_iterator(rows_l.len(), rows_l.iter().map(|&i| dwf[i]));
                let y = jll.solve(&dwl).unwrap();
                let want = DVector::from_iterator(rows_n.len(), rows_n.iter().map(|&i| dwf[i]))
                    - sub(&jf, &rows_n, &rows_l) * y;
                let dscale = want.amax();
                for (i, (a, b)) in dw.iter().zip(want.iter()).enumerate() {
                    assert!((a - b).abs() <= 1e-9 * dscale, "dR/dOmega[{i}] {a} vs {b}");
                }
            }
        }
    }

    /// Newton on the condensed balance and on the full dense one reach the same orbit.
    #[test]
    fn condensed_newton_reaches_the_dense_solution() {
        let model = rich_chain(5);
        let disc = Discretisation::sampled(8, 64);
        let omega = 650.0;
        let mut cond = Condensed::new(&model, 1, disc).unwrap();
        let mut p = cond.cold_start().unwrap();
        let settings = crate::NewtonSettings::default();
        crate::newton::solve(&mut cond, &mut p, omega, &settings).unwrap();
        let u = cond.expand(&p, omega).unwrap();
        let mut full = HarmonicBalance::new(model.clone(), 1, disc).unwrap();
        let mut v = model.cold_start(full.layout());
        crate::newton::solve(&mut full, &mut v, omega, &settings).unwrap();
        let scale = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let diff = u
            .iter()
            .zip(&v)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff <= 1e-10 * scale,
            "orbits differ by {diff:e} of {scale:e}"
        );
        // A real orbit: the bearing carries the load with harmonics present.
        let lay = cond.layout();
        eprintln!(
            "scale {scale:e} bearing x {:?}",
            &p[lay.mean(1)..lay.mean(1) + 3]
        );
        assert!(p[lay.mean(1)] > 2e-5 && p[lay.cos(1, 1)].abs() > 1e-9);
    }
}
