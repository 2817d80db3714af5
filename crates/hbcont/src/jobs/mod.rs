//! The jobs behind the commands: typed inputs and results, no files, no terminal. Commands
//! (`cmd`) read the model and the options, run a job, and hand its result to `wire` (JSON) and
//! `plot`.

pub mod branches;
pub mod chart;
pub mod checks;
pub mod model;
pub mod simulate;
pub mod solve;
pub mod start;
pub mod zones;
