//! Periodic-orbit branches of an HB system in `Omega` or any model parameter: stability at every
//! point, special points, and switching onto the period-doubled branches. Everything is reached
//! as `cont::branches::X`; the files are:
//!
//! * `problem`: the continuation parameter as a lens, the HB problem the engine follows, and a
//!   robust first solution;
//! * `branch`: the result types (points, special points, ends, timings) and the settings with
//!   their derived scales;
//! * `test_functions`: the sign-changing functions of the special points;
//! * `resolve`: the step control on the multipliers, cutting the steps they move too far in;
//! * `follower`: one branch, followed, analysed, its special points located ([`follow`]);
//! * `switching`: onto the period-doubled branch at a PD point;
//! * `diagram`: every branch of the diagram with its ids, and the orbits it holds at one
//!   parameter value.

mod branch;
mod diagram;
mod follower;
mod problem;
mod resolve;
mod switching;
mod test_functions;

pub use branch::*;
pub use diagram::*;
pub use follower::follow;
pub use problem::*;
pub use resolve::MultiplierSteps;
pub use switching::*;
pub use test_functions::{critical, det_m_plus_i};

use hb_core::layout::{odd_fraction, odd_indices, rebase};
