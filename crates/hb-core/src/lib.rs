//! Harmonic balance with alternating frequency/time (HB-AFT) for parametrically excited
//! vibration systems.
//!
//! A model is an `n`-degree-of-freedom system (see [`System`])
//!
//! ```text
//! M q'' + C q' + f(q, q', phi) = f_ex(phi),      phi = Omega t,
//! ```
//!
//! whose right-hand side is periodic in the excitation angle `phi` with period
//! [`System::phase_period`] (`2 pi / N_b` for the ball bearing). A period-`nu` orbit is expanded
//! in `H` harmonics of `omega_f = Omega * (2 pi / phase_period) / nu`, and the Fourier
//! coefficients of the force are computed by AFT on `N` samples per orbit period
//! ([`aft::AftPlan`]). [`HarmonicBalance`] assembles the residual, its analytic Jacobian and
//! `dR/dOmega`; [`newton`] solves `R = 0`.
//!
//! This crate knows nothing of continuation or stability.

pub mod aft;
pub mod balance;
pub mod banded;
pub mod condensed;
pub mod dense;
pub mod events;
pub mod first_order;
pub mod layout;
pub mod models;
pub mod newton;
pub mod orbit;
pub mod preset;
pub mod roots;
pub mod trig;

#[cfg(test)]
mod testing {
    /// A deterministic uniform number in `[-0.5, 0.5)` (a linear congruential generator).
    pub fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

pub use aft::AftPlan;
pub use balance::{Balance, HarmonicBalance};
pub use condensed::Condensed;
pub use layout::Layout;
pub use newton::{NewtonReport, NewtonSettings};
pub use orbit::Orbit;
pub use preset::{Aft, Discretisation, Preset};

/// An `n`-dof mechanical model, `phi = Omega t`:
///
/// ```text
/// M q'' + (C + Omega G) q' + K q + f(q, q', phi) = f_ex(phi) + Omega^2 f_2(phi)
/// ```
///
/// Matrices are row-major `ndof x ndof` slices; `K` and `G` are optional (zero when absent,
/// and then they cost nothing). The force and its tangent matrices are filled in place at one
/// time sample; the harmonic balance never knows which model it runs. `f_2` is the part of the
/// excitation that scales with `Omega^2` (unbalance); `G` is the gyroscopic matrix, multiplied
/// by `Omega` (rotordynamics). Both enter `dR/dOmega` exactly. A model is `Send + Sync`: the
/// continuation evaluates copies of it on several threads.
pub trait System: Send + Sync {
    /// Number of degrees of freedom `n`.
    fn ndof(&self) -> usize;
    /// Mass matrix `M`, row-major `n x n` (kg).
    fn mass(&self) -> &[f64];
    /// Viscous damping matrix `C`, row-major `n x n` (N s/m).
    fn damping(&self) -> &[f64];
    /// Linear stiffness matrix `K`, row-major `n x n`; `None` when zero.
    fn stiffness(&self) -> Option<&[f64]> {
        None
    }
    /// Gyroscopic matrix `G` (multiplied by `Omega`), row-major `n x n`; `None` when zero.
    fn gyroscopic(&self) -> Option<&[f64]> {
        None
    }
    /// Whether the excitation has a part scaled by `Omega^2` ([`System::excitation_omega_squared`]).
    fn has_omega_squared_excitation(&self) -> bool {
        false
    }
    /// The excitation's part `f_2(phi)` that is multiplied by `Omega^2`, written into `f`
    /// (length `n`). Only called when [`System::has_omega_squared_excitation`].
    fn excitation_omega_squared(&self, _phi: f64, f: &mut [f64]) {
        f.fill(0.0);
    }
    /// Smallest period of the equations in the excitation angle `phi = Omega t` (rad).
    fn phase_period(&self) -> f64;
    /// Whether `f` depends on the velocities `q'`. When `false`, the velocity tangent is
    /// never requested and `q'` passed to the force may be left at zero.
    fn velocity_dependent(&self) -> bool {
        false
    }
    /// Number of switching functions: scalar functions of `(phi, q)` whose sign changes mark
    /// where the force is not smooth (contact gained or lost). Zero for a smooth model.
    fn switching_count(&self) -> usize {
        0
    }
    /// The switching functions at one sample, written into `out` (length
    /// [`switching_count`](System::switching_count)).
    fn switching(&self, _phi: f64, _q: &[f64], _out: &mut [f64]) {}
    /// The entries `(row, column)` of the tangent matrices that can be nonzero, by row then
    /// column: the dofs the nonlinear elements couple. `None` (the default): all `n^2`. The
    /// harmonic balance projects only these entries (one FFT each), so a large structure
    /// with a few nonlinear elements costs what its elements touch.
    fn tangent_pattern(&self) -> Option<&[(usize, usize)]> {
        None
    }
    /// The nonlinear force `f(q, q', phi)` (N), written into `f` (length `n`).
    fn force(&self, phi: f64, q: &[f64], qd: &[f64], f: &mut [f64]);
    /// The excitation `f_ex(phi)` (N), written into `f` (length `n`).
    fn excitation(&self, phi: f64, f: &mut [f64]);
    /// The force and its tangent matrices `df/dq` (N/m) and, when
    /// [`velocity_dependent`](System::velocity_dependent), `df/dq'` (N s/m), row-major.
    fn force_and_tangents(
        &self,
        phi: f64,
        q: &[f64],
        qd: &[f64],
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    );
    /// The model's faster paths for the event-driven quadrature ([`FastPaths`]), when it
    /// has them: a model that implements [`FastPaths`] returns itself. `None` (the default)
    /// evaluates the force one sample at a time through the methods above, which is always
    /// right.
    fn fast_paths(&self) -> Option<&dyn FastPaths> {
        None
    }
}

/// Faster paths a model may add to the [`System`] contract, used by the event-driven
/// quadrature where [`System::fast_paths`] gives them: the phase's sine and cosine computed
/// once for all nodes, the pieces where the force vanishes skipped, a whole piece's nodes at
/// once. Every method defaults to the plain contract, so a model implements only those it
/// has; the answers must be the contract's (the tests compare them bit for bit on the
/// built-in models).
pub trait FastPaths: System {
    /// [`System::force`] when the caller has `sin_cos = (sin phi, cos phi)` at hand: the
    /// event-driven quadrature computes them at all its nodes at once (vectorised, within an
    /// ulp of the library's `phi.sin_cos()` but not always equal to it). The default ignores
    /// them; a model whose force needs them (the ball bearing's cage angle) uses them instead
    /// of its own.
    fn force_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], qd: &[f64], f: &mut [f64]) {
        let _ = sin_cos;
        self.force(phi, q, qd, f);
    }
    /// [`System::force_and_tangents`] with `(sin phi, cos phi)` at hand, as
    /// [`FastPaths::force_at`].
    #[allow(clippy::too_many_arguments)] // the force's arguments and the phase's sine, cosine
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
        let _ = sin_cos;
        self.force_and_tangents(phi, q, qd, f, kq, kqd);
    }
    /// [`System::switching`] with `(sin phi, cos phi)` at hand, as [`FastPaths::force_at`].
    fn switching_at(&self, phi: f64, sin_cos: (f64, f64), q: &[f64], out: &mut [f64]) {
        let _ = sin_cos;
        self.switching(phi, q, out);
    }
    /// Whether the force and its tangents vanish identically wherever the switching functions
    /// have the signs `positive` (`true`: positive), as on a piece between two switching
    /// instants where every contact is open: the event-driven quadrature then puts no nodes on
    /// such a piece. The default, `false`, is always safe.
    fn vanishes_on(&self, positive: &[bool]) -> bool {
        let _ = positive;
        false
    }
    /// The force at every node of a piece of the event-driven quadrature, dof `d` of node `i`
    /// at `f[d * stride + i]`, and with `tangents` the entries `(d, c)` of
    /// [`System::tangent_pattern`] of `df/dq` at `kq[(d n + c) stride + i]` (of `df/dq'` in
    /// `kqd` the same way when [`velocity_dependent`](System::velocity_dependent)); other
    /// tangent entries are left as they are. On a piece every switching function keeps the
    /// sign [`PieceNodes::positive`] gives, so a model can skip the branches its switching
    /// functions select (a ball out of contact) and evaluate many nodes at once. Returns
    /// `false` (the default, nothing written) when the model has no such path: the nodes are
    /// then evaluated one at a time ([`FastPaths::force_and_tangents_at`]).
    fn piece_forces(
        &self,
        nodes: &PieceNodes,
        tangents: bool,
        f: &mut [f64],
        kq: &mut [f64],
        kqd: &mut [f64],
    ) -> bool {
        let _ = (nodes, tangents, f, kq, kqd);
        false
    }
}

/// Nodes of one piece of the event-driven quadrature ([`System::piece_forces`]): between two
/// switching instants, so that every switching function keeps one sign on the piece.
#[derive(Debug, Clone, Copy)]
pub struct PieceNodes<'a> {
    /// Whether each switching function is positive on the piece.
    pub positive: &'a [bool],
    /// The phases `phi` at the nodes.
    pub phi: &'a [f64],
    /// `sin phi` at the nodes.
    pub sin: &'a [f64],
    /// `cos phi` at the nodes.
    pub cos: &'a [f64],
    /// Displacements, dof `d` of node `i` at `q[d * stride + i]`.
    pub q: &'a [f64],
    /// Velocities as `q` (zero when the model is not velocity dependent).
    pub qd: &'a [f64],
    /// The distance between two dofs' rows in `q`, `qd` and the outputs.
    pub stride: usize,
}

impl PieceNodes<'_> {
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.sin.len()
    }
    /// Whether there is no node.
    pub fn is_empty(&self) -> bool {
        self.sin.is_empty()
    }
}

/// Errors of the harmonic-balance core.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HbError {
    /// A model or discretisation parameter is outside its allowed range.
    #[error("invalid parameter `{field}` = {value}: must be {allowed}")]
    InvalidParameter {
        /// Name of the field, as in the configuration file.
        field: String,
        /// The value given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A model file field is invalid.
    #[error("model file `{pointer}`: {message}")]
    ModelFile {
        /// JSON pointer (RFC 6901) of the field (`""`: the whole file).
        pointer: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// Newton's method did not converge.
    #[error(
        "Newton did not converge at Omega = {omega} rad/s after {iterations} iterations \
         (residual norm {residual_norm:.3e} N, last relative step {step_norm:.3e})"
    )]
    NewtonDiverged {
        /// The excitation frequency Omega (rad/s).
        omega: f64,
        /// Iterations taken.
        iterations: usize,
        /// Max-norm of the residual at the last iterate (N).
        residual_norm: f64,
        /// Relative max-norm of the last Newton step.
        step_norm: f64,
    },
    /// The Jacobian was singular (for example: no ball in contact).
    #[error("singular Jacobian at Omega = {omega} rad/s (Newton iteration {iteration})")]
    SingularJacobian {
        /// The excitation frequency Omega (rad/s).
        omega: f64,
        /// Iteration at which the factorisation failed.
        iteration: usize,
    },
    /// The residual became non-finite.
    #[error("non-finite residual at Omega = {omega} rad/s")]
    NonFinite {
        /// The excitation frequency Omega (rad/s).
        omega: f64,
    },
}

/// Checks that `value` is finite and strictly positive; names `field` otherwise.
///
/// # Errors
/// [`HbError::InvalidParameter`] when `value` is not finite or `<= 0`.
pub fn check_positive(field: &str, value: f64) -> Result<(), HbError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(HbError::InvalidParameter {
            field: field.to_string(),
            value: value.to_string(),
            allowed: "a finite number > 0".to_string(),
        })
    }
}
