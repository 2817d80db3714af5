//! A model as the jobs see it: the `Model` with the file's JSON, for rebuilding it at other
//! values of a parameter.

use crate::error::{Context, Result};
use cont::branches::Rebuild;
use hb_core::models::file::model_from_value;
use hb_core::models::Model;
use serde_json::Value;

/// A model read from its file, with the parsed file (Matrix Market inlined) for rebuilding it
/// at other parameter values.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The model.
    pub model: Model,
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
    /// there.
    ///
    /// # Errors
    /// When the pointer does not resolve to a number.
    pub fn parameter(&self, pointer: &str) -> Result<(f64, Rebuild<Model>)> {
        let v = self
            .value
            .pointer(pointer)
            .and_then(Value::as_f64)
            .with_context(|| {
                format!("--param `{pointer}` does not point to a number of the model file (an RFC 6901 JSON pointer such as /elements/0/gap or /load)")
            })?;
        let base = self.value.clone();
        let ptr = pointer.to_string();
        let no_files =
            |_: &str| -> std::result::Result<String, String> { Err("files are inlined".into()) };
        let build: Rebuild<Model> = std::sync::Arc::new(move |x: f64| {
            let mut v = base.clone();
            if let Some(slot) = v.pointer_mut(&ptr) {
                *slot = serde_json::Number::from_f64(x)
                    .map(Value::Number)
                    .unwrap_or(Value::Null);
            }
            model_from_value(&v, &no_files)
        });
        Ok((v, build))
    }
}
