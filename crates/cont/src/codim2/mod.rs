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

mod floquet;
mod floquet_trace;
mod fold;
mod trace;
pub use floquet::*;
pub use floquet_trace::*;
pub use fold::*;
pub use trace::*;
