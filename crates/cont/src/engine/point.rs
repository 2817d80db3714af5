//! A corrected point and the bordered factorisation it ended with (its storage pooled).

use super::*;

/// A converged point of the curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Point {
    /// Unknowns `u` (unscaled).
    pub u: Vec<f64>,
    /// Parameter `lambda` (unscaled).
    pub lambda: f64,
    /// Unit tangent in scaled variables (`n + 1` entries, `lambda` last).
    pub tangent: Vec<f64>,
    /// Corrector iterations.
    pub iterations: usize,
    /// Max-norm of the residual at the point (NaN on a step's point while the continuation
    /// defers it to its caller: [`Continuation::defer_residual_norm`]).
    pub residual_norm: f64,
    /// Sign of `det [R_w; tau^T]` (changes at a simple branch point).
    pub det_sign: f64,
    /// Arclength from the first point (scaled, sum of chord lengths).
    pub arclength: f64,
    /// The corrector's last factorisation, for solves with the point's Jacobian
    /// ([`Point::solve_jacobian`]); `None` for a point that did not come from the corrector
    /// (and after a [`Point`] is deserialised).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub factors: Option<Factors>,
}

/// The factorisation of the bordered matrix `[R_u u_scale, R_lambda lambda_scale; normal^T]`
/// that a corrector ended with: at the iterate before its point, one corrector step (below the
/// tolerance, or a chord step's size) from it. Shared by the point's clones; a cache, not
/// part of the point's value (points compare equal whatever their factors).
#[derive(Clone)]
pub struct Factors {
    pub(super) lu: std::sync::Arc<Pooled>,
    pub(super) u_scale: f64,
}

/// Storage of the corrector's bordered matrices, handed back by the factorisations that
/// points carry once their last clone is dropped (on whichever thread), so that the
/// corrector does not take fresh pages for every correction.
pub(super) type Pool = std::sync::Arc<std::sync::Mutex<Vec<DMatrix<f64>>>>;

/// Matrices a pool keeps at most.
pub(super) const POOLED: usize = 8;

/// A factorisation whose storage returns to its pool.
pub(super) struct Pooled {
    pub(super) lu: Option<hb_core::dense::Lu>,
    pub(super) pool: Pool,
}

impl Pooled {
    pub(super) fn lu(&self) -> &hb_core::dense::Lu {
        self.lu.as_ref().expect("present until dropped")
    }
}

impl Drop for Pooled {
    fn drop(&mut self) {
        if let Some(lu) = self.lu.take() {
            let mut pool = self
                .pool
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if pool.len() < POOLED {
                pool.push(lu.into_matrix());
            }
        }
    }
}

impl std::fmt::Debug for Factors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.lu.lu().dim();
        write!(f, "Factors({n}x{n})")
    }
}

impl PartialEq for Factors {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Point {
    /// A point known by its unknowns and parameter alone (no tangent, no factorisation): a
    /// solution found outside a continuation.
    pub fn at(u: Vec<f64>, lambda: f64) -> Self {
        Self {
            u,
            lambda,
            tangent: Vec::new(),
            iterations: 0,
            residual_norm: f64::NAN,
            det_sign: 1.0,
            arclength: 0.0,
            factors: None,
        }
    }

    /// `x` with `R_u x = y` from the corrector's factorisation of the bordered matrix: the
    /// bordered solve `[a; b]` of `[y; 0]` less `b` times the tangent's direction scaled so that
    /// its `lambda` component cancels `b` (`R_u t_u u_scale + R_lambda t_lambda lambda_scale = 0`),
    /// `x = u_scale (a - b t_u / t_lambda)`. `R_u` here is the Jacobian where the factorisation
    /// was made (one corrector step from the point). `None` without factors, at a fold
    /// (`|t_lambda| < 1e-8`, where `R_u` is singular) or on a singular factorisation.
    pub fn solve_jacobian(&self, y: &[f64]) -> Option<Vec<f64>> {
        let f = self.factors.as_ref()?;
        let n = y.len();
        let t_lambda = self.tangent_lambda();
        let lu = f.lu.lu();
        if lu.dim() != n + 1 || t_lambda.abs() < 1e-8 {
            return None;
        }
        let mut ab: Vec<f64> = y.to_vec();
        ab.push(0.0);
        if !lu.solve_in_place(&mut ab) {
            return None;
        }
        let ratio = ab[n] / t_lambda;
        Some(
            (0..n)
                .map(|i| f.u_scale * (ab[i] - ratio * self.tangent[i]))
                .collect(),
        )
    }
}

impl Point {
    /// The tangent's `lambda` component (changes sign at a fold).
    pub fn tangent_lambda(&self) -> f64 {
        *self.tangent.last().expect("tangent has n + 1 entries")
    }
}
