//! The repository's own commands.

pub mod bench;
pub mod convergence;
pub mod model;
pub mod schema;
pub mod test;

pub use hbcont::cmd::count;
