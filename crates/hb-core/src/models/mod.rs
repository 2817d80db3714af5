//! Models implementing [`System`](crate::System): the ball-bearing rotor, a forced Duffing
//! oscillator, and the general model of a model file (linear matrices plus an element
//! library). They use only the public trait, as downstream code would.

pub mod bearing;
pub mod chain;
pub mod duffing;
pub mod elements;
pub mod file;
pub mod general;
pub mod matrix;
pub mod matrix_market;

pub use bearing::{Bearing, BearingParams};
pub use chain::Chain;
pub use duffing::{Duffing, DuffingParams};
pub use general::{Element, Law, Model, ModelParts};
pub use matrix::Matrix;
