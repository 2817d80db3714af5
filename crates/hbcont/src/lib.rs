//! The application layer of `hbcont`, shared by the `hbcont` command (`main.rs`), `cargo xtask`
//! and the Python package (`crates/hbcont-py`): the commands' options and validation (`cmd`),
//! the jobs with typed results (`jobs`), the JSON documents (`wire`), the plots and the files
//! (`plot`, `io`; the default bearing is built in), and their one error (`error`). ARCHITECTURE.md has the layers.

#[cfg(feature = "cli")]
pub mod cmd;
pub mod error;
pub mod io;
pub mod jobs;
pub mod memory;
pub mod plot;
pub mod wire;
