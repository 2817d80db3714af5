//! Models implementing [`System`](crate::System): the ball-bearing rotor and a forced Duffing
//! oscillator. They use only the public trait, as downstream code would.

pub mod bearing;
pub mod duffing;

pub use bearing::{Bearing, BearingParams};
pub use duffing::{Duffing, DuffingParams};
