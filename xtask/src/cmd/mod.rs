//! The commands: options, validation, a job, its files and its table.

pub mod bench;
pub mod branches;
pub mod convergence;
pub mod schema;
pub mod simulate;
pub mod solve;
