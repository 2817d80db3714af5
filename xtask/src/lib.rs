//! `cargo xtask`: what automates the repository (the test suite, the benchmark, the schema files,
//! the convergence study, the generated example models). The commands a user runs live in the
//! `hbcont` crate; `cargo xtask branches` and the others forward to them.

pub mod cmd;
