//! Continuation of periodic orbits in the excitation frequency or a model parameter, their Floquet stability, bifurcation
//! detection and location, and branch switching.
//!
//! * [`engine`]: a generic pseudo-arclength engine for `R(u, lambda) = 0` that sees only the
//!   residual, its Jacobian and `dR/dlambda` (tested on algebraic folds, pitchforks, circles).
//! * [`stability`]: the layer joining `hb-core` and `floquet`: `A(t)` of an HB orbit from the
//!   model's tangent matrices along the Fourier series, multipliers over the orbit's minimal
//!   period, Hsu's products and the accurate method with their difference as the error bar.
//! * [`branches`]: periodic-orbit continuation in `Omega` with stability at every point,
//!   detection and location of folds, branch points, period doubling and Neimark-Sacker points,
//!   and switching onto the period-doubled branches.
//! * [`discretisation`]: a preset's discretisation, or one chosen for a new model from the
//!   error estimate and refined where the diagram's branches need it.

pub mod branches;
pub mod codim2;
pub mod discretisation;
pub mod engine;
pub mod large;
pub mod stability;

/// The one bracketing root finder of the workspace (it lives in `hb_core`, where the
/// switching times are found; re-exported here for the special-point location).
pub use hb_core::roots;

/// Errors of continuation and stability.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ContError {
    /// A harmonic-balance error.
    #[error(transparent)]
    Hb(#[from] hb_core::HbError),
    /// A Floquet error.
    #[error("Floquet analysis at Omega = {omega} rad/s: {error}")]
    Floquet {
        /// The excitation frequency Omega (rad/s).
        omega: f64,
        /// The underlying error, written in this one's message (so not also its `source`,
        /// which would state the cause twice in a printed chain).
        error: floquet::FloquetError,
    },
    /// The step length fell below its minimum.
    #[error(
        "step too small at lambda = {lambda}: ds = {ds:.3e} < ds_min = {ds_min:.3e} \
         (last good point at lambda = {last_lambda})"
    )]
    StepTooSmall {
        /// Step length tried.
        ds: f64,
        /// Minimum step length.
        ds_min: f64,
        /// Parameter where the corrector failed.
        lambda: f64,
        /// Parameter of the last converged point.
        last_lambda: f64,
    },
    /// The corrector did not converge at the start.
    #[error("corrector did not converge at lambda = {lambda} after {iterations} iterations (residual {residual_norm:.3e})")]
    CorrectorFailed {
        /// Parameter.
        lambda: f64,
        /// Iterations.
        iterations: usize,
        /// Residual norm.
        residual_norm: f64,
    },
    /// The bordered system was singular.
    #[error("singular bordered system at lambda = {lambda}")]
    Singular {
        /// Parameter.
        lambda: f64,
    },
    /// A setting is out of range.
    #[error("invalid setting `{field}` = {value}: must be {allowed}")]
    InvalidSetting {
        /// Field name.
        field: &'static str,
        /// Value.
        value: String,
        /// Allowed range.
        allowed: String,
    },
    /// The model has a dimension this layer does not support.
    #[error(
        "unsupported number of degrees of freedom {ndof} for the full monodromy (supported: 1 \
         to 10; larger models: the leading multipliers of `cont::large`, which `solve` uses)"
    )]
    UnsupportedDimension {
        /// Degrees of freedom.
        ndof: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::ContError;

    /// The message chain as `anyhow` prints it with `{:#}`: each error's message, then its
    /// sources', joined by ": ".
    fn chain(e: &dyn std::error::Error) -> String {
        let mut s = e.to_string();
        let mut next = e.source();
        while let Some(c) = next {
            s += ": ";
            s += &c.to_string();
            next = c.source();
        }
        s
    }

    /// A wrapped error's cause appears once in the printed chain (it was written twice: once in
    /// the message and once as the source).
    #[test]
    fn a_wrapped_cause_is_stated_once() {
        let inner = floquet::FloquetError::NotConverged {
            steps: 12,
            error: 2.3e-8,
            tolerance: 1e-9,
        };
        let cause = inner.to_string();
        let e = ContError::Floquet {
            omega: 500.0,
            error: inner,
        };
        assert_eq!(chain(&e).matches(&cause).count(), 1, "{}", chain(&e));
        let hb = ContError::from(hb_core::HbError::SingularJacobian {
            omega: 500.0,
            iteration: 1,
        });
        assert_eq!(chain(&hb), hb.to_string());
    }
}
