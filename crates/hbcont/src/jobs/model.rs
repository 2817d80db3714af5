//! A model as the jobs see it: the `Model` with the file's JSON, for rebuilding it at other
//! values of a parameter.

use crate::error::{Context, Result};
use cont::branches::Rebuild;
use hb_core::models::file::Lens;
use hb_core::models::Model;
use serde_json::Value;

/// A model read from its file, with the parsed file (Matrix Market inlined) for rebuilding it
/// at other parameter values.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The model.
    pub model: Model,
    /// What it was read from, as the files and messages name it (the model file's path).
    pub label: String,
    /// The file's JSON, Matrix Market files inlined as triplets.
    pub value: Value,
    /// The files it was read from (the model file first, then its Matrix Market files), which
    /// no output folder may hold.
    pub inputs: Vec<std::path::PathBuf>,
    /// What the model file allows but a reader should know (a damping or stiffness matrix
    /// that is not symmetric), carried into the diagram's notes.
    pub notes: Vec<String>,
}

impl Loaded {
    /// The number at the JSON pointer `pointer` and a rebuild of the model with another value
    /// there (a [`Lens`] on the parsed file: no JSON is read again per value).
    ///
    /// # Errors
    /// When the pointer does not resolve to a number of the model.
    pub fn parameter(&self, pointer: &str) -> Result<(f64, Rebuild<Model>)> {
        let lens = Lens::new(&self.value, pointer)?.with_context(|| {
            format!("--param `{pointer}` does not point to a number of the model file (an RFC 6901 JSON pointer such as /elements/0/gap or /load)")
        })?;
        let value = lens.value();
        let build: Rebuild<Model> = std::sync::Arc::new(move |x: f64| lens.model_at(x));
        Ok((value, build))
    }
}
