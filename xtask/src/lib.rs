//! The application layer of `hbcont`, shared by the command line (`cargo xtask`, `main.rs`) and
//! the Python package (`crates/hbcont-py`): the commands' options and validation (`cmd`), the
//! jobs with typed results (`jobs`), the JSON documents (`wire`), the plots and the files
//! (`plot`, `io`). ARCHITECTURE.md has the layers.

pub mod cmd;
pub mod io;
pub mod jobs;
pub mod plot;
pub mod wire;
