//! The one first-order form of a [`System`], shared by the time-domain crate and the stability
//! layer.
//!
//! State `y = (q, q')` (positions, then velocities), `phi = Omega t`:
//!
//! ```text
//! y' = ( q',  M^-1 [ f_ex(phi) + Omega^2 f_2(phi) - (C + Omega G) q' - K q - f(q, q', phi) ] )
//! A(t) = d y'/d y = [ 0                        I                           ]
//!                   [ -M^-1 (K + df/dq)   -M^-1 (C + Omega G + df/dq')    ]
//! ```
//!
//! `trace A = -trace(M^-1 (C + Omega G + df/dq'))`: the Liouville identity
//! `det(monodromy) = exp(int trace A dt)` checks any monodromy matrix against the model.

use nalgebra::DMatrix;

use crate::{HbError, System};

/// The first-order form of one model at one `Omega`, with its scratch.
#[derive(Debug, Clone)]
pub struct FirstOrder<'a, S: System> {
    system: &'a S,
    omega: f64,
    n: usize,
    minv: Vec<f64>,
    /// `C + Omega G`, row-major.
    damping: Vec<f64>,
    f: Vec<f64>,
    fex: Vec<f64>,
    kq: Vec<f64>,
    kqd: Vec<f64>,
    r: Vec<f64>,
}

/// `M^-1` of a model, row-major.
///
/// # Errors
/// [`HbError::InvalidParameter`] (field `mass`) when `M` is singular or not finite.
pub fn mass_inverse<S: System>(system: &S) -> Result<Vec<f64>, HbError> {
    let n = system.ndof();
    let m = DMatrix::from_row_slice(n, n, system.mass());
    let inv = m
        .try_inverse()
        .filter(|i| i.iter().all(|v| v.is_finite()))
        .ok_or_else(|| HbError::InvalidParameter {
            field: "mass".into(),
            value: "a singular matrix".into(),
            allowed: "an invertible mass matrix".into(),
        })?;
    Ok((0..n * n).map(|i| inv[(i / n, i % n)]).collect())
}

impl<'a, S: System> FirstOrder<'a, S> {
    /// The first-order form of `system` at `omega`.
    ///
    /// # Errors
    /// As [`mass_inverse`].
    pub fn new(system: &'a S, omega: f64) -> Result<Self, HbError> {
        let n = system.ndof();
        let minv = mass_inverse(system)?;
        let mut damping = system.damping().to_vec();
        if let Some(g) = system.gyroscopic() {
            damping.iter_mut().zip(g).for_each(|(c, g)| *c += omega * g);
        }
        Ok(Self {
            system,
            omega,
            n,
            minv,
            damping,
            f: vec![0.0; n],
            fex: vec![0.0; n],
            kq: vec![0.0; n * n],
            kqd: vec![0.0; n * n],
            r: vec![0.0; n],
        })
    }

    /// The model.
    pub fn system(&self) -> &'a S {
        self.system
    }
    /// Degrees of freedom `n` (the state has `2n` entries).
    pub fn ndof(&self) -> usize {
        self.n
    }
    /// `Omega`.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// `M^-1 (f_ex + Omega^2 f_2 - K q - (C + Omega G) q' - f)` at `phi` into `acc`; with
    /// `tangents`, the tangent matrices are evaluated too (for [`FirstOrder::a_blocks`]).
    ///
    /// # Panics
    /// If a slice is shorter than `n`.
    #[allow(clippy::needless_range_loop)] // parallel arrays indexed by dof
    pub fn acceleration(
        &mut self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        acc: &mut [f64],
        tangents: bool,
    ) {
        let n = self.n;
        if tangents {
            self.system
                .force_and_tangents(phi, q, qd, &mut self.f, &mut self.kq, &mut self.kqd);
        } else {
            self.system.force(phi, q, qd, &mut self.f);
        }
        self.system.excitation(phi, &mut self.fex);
        for j in 0..n {
            self.r[j] = self.fex[j] - self.f[j];
        }
        if self.system.has_omega_squared_excitation() {
            self.system.excitation_omega_squared(phi, &mut self.fex);
            let w2 = self.omega * self.omega;
            for j in 0..n {
                self.r[j] += w2 * self.fex[j];
            }
        }
        let kl = self.system.stiffness();
        for j in 0..n {
            let mut r = self.r[j];
            for l in 0..n {
                r -= self.damping[j * n + l] * qd[l];
            }
            if let Some(kl) = kl {
                for l in 0..n {
                    r -= kl[j * n + l] * q[l];
                }
            }
            self.r[j] = r;
        }
        for i in 0..n {
            acc[i] = (0..n).map(|j| self.minv[i * n + j] * self.r[j]).sum();
        }
    }

    /// Evaluates only the tangent matrices at `(phi, q, q')`, for [`FirstOrder::a_blocks`]
    /// (the linearisation needs no acceleration).
    pub fn tangents(&mut self, phi: f64, q: &[f64], qd: &[f64]) {
        self.system
            .force_and_tangents(phi, q, qd, &mut self.f, &mut self.kq, &mut self.kqd);
    }

    /// The lower blocks of `A(t)` at the state of the last [`FirstOrder::tangents`] call (or
    /// [`FirstOrder::acceleration`] with `tangents`): `a21 = -M^-1 (K + df/dq)` and `a22 = -M^-1 (C + Omega G + df/dq')`,
    /// row-major `n x n`.
    pub fn a_blocks(&self, a21: &mut [f64], a22: &mut [f64]) {
        let n = self.n;
        self.for_each_a(|i, e, k, c| {
            a21[i * n + e] = k;
            a22[i * n + e] = c;
        });
    }

    /// As [`FirstOrder::a_blocks`], handing each entry pair `(i, e, a21_ie, a22_ie)` to `set`
    /// (to fill another matrix layout without a copy).
    #[inline]
    pub fn for_each_a(&self, mut set: impl FnMut(usize, usize, f64, f64)) {
        let n = self.n;
        let vel = self.system.velocity_dependent();
        let kl = self.system.stiffness();
        for i in 0..n {
            for e in 0..n {
                let (mut sk, mut sc) = (0.0, 0.0);
                for l in 0..n {
                    let m = self.minv[i * n + l];
                    let mut k = self.kq[l * n + e];
                    if let Some(kl) = kl {
                        k += kl[l * n + e];
                    }
                    sk += m * k;
                    let mut c = self.damping[l * n + e];
                    if vel {
                        c += self.kqd[l * n + e];
                    }
                    sc += m * c;
                }
                set(i, e, -sk, -sc);
            }
        }
    }

    /// `trace A` at the state of the last evaluation of the tangents (Liouville's identity).
    pub fn trace(&self) -> f64 {
        let n = self.n;
        let vel = self.system.velocity_dependent();
        let mut t = 0.0;
        for i in 0..n {
            for l in 0..n {
                let mut c = self.damping[l * n + i];
                if vel {
                    c += self.kqd[l * n + i];
                }
                t -= self.minv[i * n + l] * c;
            }
        }
        t
    }
}
