//! The model file (`hbcont.model`, schema version 1) and the six-field bearing file, read into
//! a [`Model`]. Every error names the JSON pointer (RFC 6901) of the offending field and what
//! is allowed ([`HbError::ModelFile`]).
//!
//! The reader never touches the file system: Matrix Market files are read through a callback
//! given by the caller (their paths are relative to the model file).

use std::collections::BTreeMap;

use serde_json::Value;

use super::general::{Element, Harmonic, Law, Model, ModelParts};
use super::matrix::Matrix;
use super::BearingParams;
use crate::HbError;

mod lens;
mod spec;
pub use lens::Lens;
pub use spec::*;

fn err(pointer: impl Into<String>, message: impl Into<String>) -> HbError {
    HbError::ModelFile {
        pointer: pointer.into(),
        message: message.into(),
    }
}

/// Escapes one pointer token (RFC 6901).
fn token(s: &str) -> String {
    s.replace('~', "~0").replace('/', "~1")
}

fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } => out.push_str(&format!("/{}", token(key))),
            Segment::Enum { variant } => out.push_str(&format!("/{}", token(variant))),
            Segment::Unknown => {}
        }
    }
    out
}

/// The most dofs a model file may declare: its matrices are stored dense (`n x n` each), so
/// 10 000 dofs already take 800 MB per matrix. Checked before any matrix is allocated.
pub const MAX_DOFS: usize = 10_000;

/// Reads a model from its JSON text: a model file (`"schema": "hbcont.model"`) or the
/// six-field bearing file. `read` returns the text of a file named in the model (Matrix
/// Market), relative to the model file.
///
/// # Errors
/// [`HbError::ModelFile`] naming the JSON pointer of the first offending field.
///
/// # Examples
/// ```
/// use hb_core::models::file::model_from_str;
/// use hb_core::System;
/// let no_files = |_: &str| Err("no files".to_string());
/// let text = r#"{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
///   "mass": { "diagonal": [2.0] }, "stiffness": { "diagonal": [8.0] },
///   "excitation": { "harmonics": [ { "k": 1, "cos": { "x": 1.0 } } ] },
///   "elements": [ { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 0.5 } ] }"#;
/// let model = model_from_str(text, &no_files).unwrap();
/// assert_eq!((model.ndof(), model.mass()), (1, &[2.0][..]));
/// let bad = text.replace("0.5 }", "\"stiff\" }");
/// let err = model_from_str(&bad, &no_files).unwrap_err().to_string();
/// assert!(err.contains("`/elements/0/stiffness`"), "{err}");
/// ```
pub fn model_from_str(
    text: &str,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<Model, HbError> {
    if text.starts_with('\u{feff}') {
        return Err(err(
            "",
            "the file starts with a byte-order mark (U+FEFF), which JSON does not allow (RFC 8259): save it as UTF-8 without a BOM",
        ));
    }
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let pointer = pointer_at(text, e.line(), e.column()).unwrap_or_default();
        let what = if e.to_string().starts_with("number out of range") {
            "a non-finite number (must be finite)".to_string()
        } else {
            "malformed JSON".to_string()
        };
        err(
            pointer,
            format!("{what} at line {} column {}: {e}", e.line(), e.column()),
        )
    })?;
    model_from_value(&value, read)
}

/// The JSON pointer of the value being read at `line`, `column` (1-based) of a text whose
/// parse failed there: a small scanner that tracks the open objects and arrays.
fn pointer_at(text: &str, line: usize, column: usize) -> Option<String> {
    enum Frame {
        Object(Option<String>),
        Array(usize),
    }
    let (mut stack, mut l, mut c) = (Vec::<Frame>::new(), 1, 0);
    let mut chars = text.chars().peekable();
    let mut last_string: Option<String> = None;
    while let Some(ch) = chars.next() {
        if ch == '\n' {
            l += 1;
            c = 0;
        } else {
            c += 1;
        }
        if l > line || (l == line && c >= column) {
            break;
        }
        match ch {
            '"' => {
                let mut s = String::new();
                while let Some(x) = chars.next() {
                    c += 1;
                    match x {
                        '\\' => {
                            if let Some(y) = chars.next() {
                                c += 1;
                                s.push(y);
                            }
                        }
                        '"' => break,
                        _ => s.push(x),
                    }
                }
                last_string = Some(s);
            }
            ':' => {
                if let Some(Frame::Object(k)) = stack.last_mut() {
                    *k = last_string.take();
                }
            }
            ',' => match stack.last_mut() {
                Some(Frame::Array(i)) => *i += 1,
                Some(Frame::Object(k)) => *k = None,
                None => {}
            },
            '{' => stack.push(Frame::Object(None)),
            '[' => stack.push(Frame::Array(0)),
            '}' | ']' => {
                stack.pop();
            }
            _ => {}
        }
    }
    let mut out = String::new();
    for f in &stack {
        match f {
            Frame::Object(Some(k)) => out.push_str(&format!("/{}", token(k))),
            Frame::Object(None) => {}
            Frame::Array(i) => out.push_str(&format!("/{i}")),
        }
    }
    Some(out)
}

/// Whether a JSON value is a six-field bearing file (no `schema` field).
pub fn is_bearing_file(value: &Value) -> bool {
    value.get("schema").is_none()
}

/// As [`model_from_str`], from a parsed value.
///
/// # Errors
/// As [`model_from_str`].
pub fn model_from_value(
    value: &Value,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<Model, HbError> {
    if !value.is_object() {
        return Err(err(
            "",
            "must be a JSON object (a model file or a bearing file)",
        ));
    }
    if is_bearing_file(value) {
        return bearing_model(&deserialize(value)?);
    }
    check_matrix_forms(value)?;
    check_elements(value)?;
    let spec: ModelSpec = deserialize(value)?;
    build(&spec, read)
}

/// The model of a six-field bearing file, its fields checked (errors at their pointers).
fn bearing_model(params: &BearingParams) -> Result<Model, HbError> {
    params.validate().map_err(|e| match e {
        HbError::InvalidParameter {
            field,
            value,
            allowed,
        } => err(format!("/{field}"), format!("{value}: must be {allowed}")),
        other => other,
    })?;
    Ok(Model::from_bearing(params))
}

fn deserialize<T: serde::de::DeserializeOwned>(value: &Value) -> Result<T, HbError> {
    deserialize_at(value, "")
}

/// Deserialises `value`, the value at the pointer `prefix`; errors name the full pointer.
fn deserialize_at<T: serde::de::DeserializeOwned>(
    value: &Value,
    prefix: &str,
) -> Result<T, HbError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let pointer = format!("{prefix}{}", pointer_of(e.path()));
        err(pointer, e.into_inner().to_string())
    })
}

/// The largest Omega a model file's range may reach (the command line's limit too).
pub const OMEGA_LIMIT: f64 = 1e100;

/// Up to this size a consistent mass's conditioning is checked by its SVD.
const SVD_DOFS: usize = 1000;

/// The mass matrix is symmetric positive definite: symmetric to round-off of its largest
/// entry, every Cholesky pivot positive; errors name its field (a diagonal entry's own pointer
/// where one is not positive). Returns the smallest Cholesky pivot.
fn check_mass(mass: &Matrix, spec: &MatrixSpec, dofs: &[String]) -> Result<f64, HbError> {
    let allowed = "a mass matrix must be symmetric positive definite (every mass and inertia > 0)";
    let diag_pointer = |i: usize| match spec {
        MatrixSpec::Diagonal(_) => format!("/mass/diagonal/{i}"),
        MatrixSpec::Dense(_) => format!("/mass/dense/{i}/{i}"),
        _ => "/mass".to_string(),
    };
    for (i, d) in dofs.iter().enumerate() {
        let v = mass.get(i, i);
        if v <= 0.0 {
            return Err(err(
                diag_pointer(i),
                format!("M[{i}][{i}] = {v} (dof `{d}`): {allowed}"),
            ));
        }
    }
    if let Some(((i, j), d)) = mass.asymmetry(1e-12 * mass.max_abs()) {
        return Err(err(
            "/mass",
            format!(
                "not symmetric: M[{i}][{j}] = {} but M[{j}][{i}] = {} (difference {d:e}): {allowed}",
                mass.get(i, j),
                mass.get(j, i)
            ),
        ));
    }
    match mass.cholesky_pivots() {
        Ok((_, smallest)) => Ok(smallest),
        Err((i, pivot)) => Err(err(
            "/mass",
            format!(
                "not positive definite (Cholesky's pivot {pivot:e} at dof `{}`): {allowed}",
                dofs[i]
            ),
        )),
    }
}

/// Notes on what a model file allows but its reader should know: a damping or stiffness
/// matrix that is not symmetric (gyroscopic, circulatory or follower forces), read as given.
pub fn model_notes(model: &Model) -> Vec<String> {
    let mut notes = Vec::new();
    for (name, symbol, m) in [
        ("damping", "C", Some(model.damping_matrix())),
        ("stiffness", "K", model.stiffness_matrix()),
    ] {
        let Some(m) = m else { continue };
        if let Some(((i, j), d)) = m.asymmetry(1e-12 * m.max_abs()) {
            notes.push(format!(
                "/{name} is not symmetric ({symbol}[{i}][{j}] = {} but {symbol}[{j}][{i}] = {}, \
                 difference {d:e}): allowed (gyroscopic, circulatory or follower forces), used as given",
                m.get(i, j),
                m.get(j, i)
            ));
        }
    }
    notes
}

/// The forms a matrix may take, one at a time.
const MATRIX_FORMS: [&str; 4] = ["dense", "diagonal", "triplets", "matrix_market"];

/// Each matrix gives exactly one of its forms (serde's message for two is about map lengths).
fn check_matrix_forms(value: &Value) -> Result<(), HbError> {
    for name in ["mass", "damping", "stiffness", "gyroscopic"] {
        let Some(Value::Object(m)) = value.get(name) else {
            continue;
        };
        let given: Vec<&str> = MATRIX_FORMS
            .iter()
            .copied()
            .filter(|f| m.contains_key(*f))
            .collect();
        if given.len() > 1 {
            return Err(err(
                format!("/{name}"),
                format!(
                    "gives {} forms at once (`{}`): must give exactly one of `{}`",
                    given.len(),
                    given.join("` and `"),
                    MATRIX_FORMS.join("`, `")
                ),
            ));
        }
        if m.is_empty() {
            return Err(err(
                format!("/{name}"),
                format!("is empty: must give one of `{}`", MATRIX_FORMS.join("`, `")),
            ));
        }
    }
    Ok(())
}

/// The element types of version 1.
const ELEMENT_TYPES: [&str; 7] = [
    "ball_bearing",
    "linear_spring",
    "unilateral_spring",
    "hertz_contact",
    "dead_zone_spring",
    "cubic_spring",
    "tanh_friction",
];

/// Each element checked against the fields of its own `type` first, so that an error inside
/// an element names the pointer of its field (serde's tagged enums lose the path there).
fn check_elements(value: &Value) -> Result<(), HbError> {
    let Some(Value::Array(elements)) = value.get("elements") else {
        return Ok(());
    };
    for (i, e) in elements.iter().enumerate() {
        let p = format!("/elements/{i}");
        let Some(obj) = e.as_object() else {
            return Err(err(p, "must be an object with a `type`"));
        };
        let known = ELEMENT_TYPES.join("`, `");
        let Some(ty) = obj.get("type").and_then(Value::as_str) else {
            return Err(err(
                p,
                format!("missing field `type`: must be one of `{known}`"),
            ));
        };
        let mut fields = obj.clone();
        fields.remove("type");
        let fields = Value::Object(fields);
        match ty {
            "ball_bearing" => deserialize_at::<BallBearingSpec>(&fields, &p).map(drop),
            "linear_spring" => deserialize_at::<LinearSpringSpec>(&fields, &p).map(drop),
            "unilateral_spring" => deserialize_at::<UnilateralSpringSpec>(&fields, &p).map(drop),
            "hertz_contact" => deserialize_at::<HertzContactSpec>(&fields, &p).map(drop),
            "dead_zone_spring" => deserialize_at::<DeadZoneSpringSpec>(&fields, &p).map(drop),
            "cubic_spring" => deserialize_at::<CubicSpringSpec>(&fields, &p).map(drop),
            "tanh_friction" => deserialize_at::<TanhFrictionSpec>(&fields, &p).map(drop),
            other => Err(err(
                format!("{p}/type"),
                format!("unknown element type `{other}`: must be one of `{known}`"),
            )),
        }?;
    }
    Ok(())
}

fn finite(pointer: &str, v: f64) -> Result<f64, HbError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(pointer, format!("{v}: must be a finite number")))
    }
}

fn non_negative(pointer: &str, v: f64) -> Result<f64, HbError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(err(pointer, format!("{v}: must be a finite number >= 0")))
    }
}

fn positive(pointer: &str, v: f64) -> Result<f64, HbError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(pointer, format!("{v}: must be a finite number > 0")))
    }
}

fn order(pointer: &str, k: f64) -> Result<usize, HbError> {
    if k.is_finite() && k.fract() == 0.0 && (1.0..=100_000.0).contains(&k) {
        Ok(k as usize)
    } else {
        Err(err(
            pointer,
            format!("{k}: must be an integer from 1 to 100000"),
        ))
    }
}

/// Replaces every `{"matrix_market": path}` of a model value by the equivalent
/// `{"triplets": ...}` read through `read`, so that the value can be rebuilt without files
/// (continuation in a parameter).
///
/// # Errors
/// [`HbError::ModelFile`] for an unreadable or malformed Matrix Market file.
pub fn inline_files(
    value: &mut Value,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<(), HbError> {
    if is_bearing_file(value) {
        return Ok(());
    }
    let n = value
        .get("dofs")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    for name in ["mass", "damping", "stiffness", "gyroscopic"] {
        let Some(Value::Object(m)) = value.get_mut(name) else {
            continue;
        };
        let Some(Value::String(path)) = m.get("matrix_market").cloned() else {
            continue;
        };
        let pointer = format!("/{name}/matrix_market");
        let mm = matrix_market(&pointer, &path, n, read)?;
        let triplets: Vec<Value> = mm
            .entries
            .iter()
            .map(|&(i, j, v)| serde_json::json!([i, j, v]))
            .collect();
        m.clear();
        m.insert("triplets".into(), Value::Array(triplets));
    }
    Ok(())
}

/// The Matrix Market file `path` (named at `pointer`) of an `n x n` matrix; errors name the
/// file and its line.
fn matrix_market(
    pointer: &str,
    path: &str,
    n: usize,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<super::matrix_market::MatrixMarket, HbError> {
    let text = read(path).map_err(|e| err(pointer, format!("cannot read `{path}`: {e}")))?;
    super::matrix_market::parse(&text, n).map_err(|e| {
        let place = if e.line == 0 {
            format!("`{path}`")
        } else {
            format!("`{path}` line {}", e.line)
        };
        err(pointer, format!("{place}: {}", e.message))
    })
}

fn matrix(
    pointer: &str,
    spec: &MatrixSpec,
    n: usize,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<Matrix, HbError> {
    // Dense and diagonal specs are held dense (small by nature); triplets and Matrix Market
    // files sparse, their duplicates summed in the file's order (as a dense accumulation
    // would sum them).
    let mut out = Vec::new();
    let mut entries: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    match spec {
        MatrixSpec::Dense(rows) => {
            out = vec![0.0; n * n];
            if rows.len() != n {
                return Err(err(
                    format!("{pointer}/dense"),
                    format!("{} rows: must have n = {n} rows of {n} values", rows.len()),
                ));
            }
            for (i, row) in rows.iter().enumerate() {
                if row.len() != n {
                    return Err(err(
                        format!("{pointer}/dense/{i}"),
                        format!("{} values: must have n = {n}", row.len()),
                    ));
                }
                for (j, &v) in row.iter().enumerate() {
                    out[i * n + j] = finite(&format!("{pointer}/dense/{i}/{j}"), v)?;
                }
            }
        }
        MatrixSpec::Diagonal(d) => {
            out = vec![0.0; n * n];
            if d.len() != n {
                return Err(err(
                    format!("{pointer}/diagonal"),
                    format!("{} values: must have n = {n}", d.len()),
                ));
            }
            for (i, &v) in d.iter().enumerate() {
                out[i * n + i] = finite(&format!("{pointer}/diagonal/{i}"), v)?;
            }
        }
        MatrixSpec::Triplets(t) => {
            for (r, &(i, j, v)) in t.iter().enumerate() {
                let p = format!("{pointer}/triplets/{r}");
                let idx = |x: f64, c: usize| -> Result<usize, HbError> {
                    if x.fract() == 0.0 && x >= 0.0 && x < n as f64 {
                        Ok(x as usize)
                    } else {
                        Err(err(
                            format!("{p}/{c}"),
                            format!("{x}: must be an integer index from 0 to {}", n - 1),
                        ))
                    }
                };
                let (i, j) = (idx(i, 0)?, idx(j, 1)?);
                *entries.entry((i, j)).or_insert(0.0) += finite(&format!("{p}/2"), v)?;
            }
        }
        MatrixSpec::MatrixMarket(path) => {
            let p = format!("{pointer}/matrix_market");
            for (i, j, v) in matrix_market(&p, path, n, read)?.entries {
                *entries.entry((i, j)).or_insert(0.0) += v;
            }
        }
    }
    Ok(match spec {
        MatrixSpec::Dense(_) | MatrixSpec::Diagonal(_) => Matrix::from_dense(out),
        MatrixSpec::Triplets(_) | MatrixSpec::MatrixMarket(_) => Matrix::from_entries(n, entries),
    })
}

fn dof_map(
    pointer: &str,
    map: &BTreeMap<String, f64>,
    index: &BTreeMap<&str, usize>,
    n: usize,
) -> Result<Vec<f64>, HbError> {
    let mut out = vec![0.0; n];
    for (name, &v) in map {
        let p = format!("{pointer}/{}", token(name));
        let &i = index.get(name.as_str()).ok_or_else(|| {
            err(
                &p,
                format!(
                    "unknown dof `{name}`: must be one of {}",
                    index.keys().copied().collect::<Vec<_>>().join(", ")
                ),
            )
        })?;
        out[i] = finite(&p, v)?;
    }
    Ok(out)
}

fn direction(
    pointer: &str,
    map: &BTreeMap<String, f64>,
    index: &BTreeMap<&str, usize>,
    n: usize,
) -> Result<Vec<(usize, f64)>, HbError> {
    let w = dof_map(pointer, map, index, n)?;
    let sparse: Vec<(usize, f64)> = w
        .iter()
        .enumerate()
        .filter(|(_, v)| **v != 0.0)
        .map(|(i, v)| (i, *v))
        .collect();
    if sparse.is_empty() {
        return Err(err(pointer, "must have at least one non-zero weight"));
    }
    Ok(sparse)
}

fn modulation(pointer: &str, m: &[ModulationSpec]) -> Result<Vec<(f64, f64, f64)>, HbError> {
    m.iter()
        .enumerate()
        .map(|(i, t)| {
            let p = format!("{pointer}/{i}");
            Ok((
                order(&format!("{p}/k"), t.k)? as f64,
                finite(&format!("{p}/cos"), t.cos)?,
                finite(&format!("{p}/sin"), t.sin)?,
            ))
        })
        .collect()
}

fn build(
    spec: &ModelSpec,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<Model, HbError> {
    if spec.schema != "hbcont.model" {
        return Err(err(
            "/schema",
            format!("`{}`: must be \"hbcont.model\"", spec.schema),
        ));
    }
    if spec.schema_version != 1 {
        return Err(err(
            "/schema_version",
            format!("{}: must be 1", spec.schema_version),
        ));
    }
    let n = spec.dofs.len();
    if n == 0 {
        return Err(err("/dofs", "empty: must name at least one dof"));
    }
    if n > MAX_DOFS {
        return Err(err(
            "/dofs",
            format!("{n} dofs: at most {MAX_DOFS} (the matrices are stored dense)"),
        ));
    }
    let mut index = BTreeMap::new();
    for (i, d) in spec.dofs.iter().enumerate() {
        if d.is_empty() || index.insert(d.as_str(), i).is_some() {
            return Err(err(
                format!("/dofs/{i}"),
                format!("`{d}`: dof names must be non-empty and unique"),
            ));
        }
    }
    let mass = matrix("/mass", &spec.mass, n, read)?;
    let smallest_pivot = check_mass(&mass, &spec.mass, &spec.dofs)?;
    let (smax, smin) = if mass.is_diagonal() {
        // The singular values of a diagonal matrix are its entries' moduli (no O(n^3) SVD
        // for a lumped mass of thousands of dofs).
        (0..n)
            .map(|i| mass.get(i, i).abs())
            .fold((0.0_f64, f64::INFINITY), |(a, b), v| {
                let nan = v.is_nan() || b.is_nan();
                (a.max(v), if nan { f64::NAN } else { b.min(v) })
            })
    } else if n > SVD_DOFS {
        // A large consistent mass: Cholesky's pivots bound its eigenvalues (they lie between
        // the smallest and the largest), the SVD would take minutes.
        let smax = (0..n).map(|i| mass.get(i, i)).fold(0.0, f64::max);
        (smax, smallest_pivot)
    } else {
        // A consistent mass: the SVD of a transient dense copy (the model keeps the CSR).
        let mut dense = nalgebra::DMatrix::zeros(n, n);
        for (i, j, v) in mass.csr().triplet_iter() {
            dense[(i, j)] = *v;
        }
        let svd = dense.svd(false, false);
        (svd.singular_values.max(), svd.singular_values.min())
    };
    if smin.is_nan() || smin <= 1e-13 * smax {
        return Err(err(
            "/mass",
            format!("singular (smallest singular value {smin:e} of largest {smax:e}): must be invertible"),
        ));
    }
    let opt = |name: &str, s: &Option<MatrixSpec>| -> Result<Option<Matrix>, HbError> {
        s.as_ref()
            .map(|s| matrix(&format!("/{name}"), s, n, read))
            .transpose()
    };
    let damping = opt("damping", &spec.damping)?.unwrap_or_else(|| Matrix::zeros(n));
    let stiffness = opt("stiffness", &spec.stiffness)?;
    let gyroscopic = opt("gyroscopic", &spec.gyroscopic)?;
    let constant = dof_map("/excitation/constant", &spec.excitation.constant, &index, n)?;
    let mut harmonics = Vec::new();
    for (i, h) in spec.excitation.harmonics.iter().enumerate() {
        let p = format!("/excitation/harmonics/{i}");
        harmonics.push(Harmonic {
            k: order(&format!("{p}/k"), h.k)?,
            cos: dof_map(&format!("{p}/cos"), &h.cos, &index, n)?,
            sin: dof_map(&format!("{p}/sin"), &h.sin, &index, n)?,
            omega_squared: h.scale == Scale::OmegaSquared,
        });
    }
    let mut elements = Vec::new();
    for (i, e) in spec.elements.iter().enumerate() {
        let p = format!("/elements/{i}");
        let f = |name: &str| format!("{p}/{name}");
        let el = match e {
            ElementSpec::BallBearing(BallBearingSpec {
                dofs,
                balls,
                clearance,
                contact_stiffness,
                exponent,
            }) => {
                if dofs.len() != 2 || dofs[0] == dofs[1] {
                    return Err(err(f("dofs"), "must name two different dofs [x, y]"));
                }
                let mut xy = [0; 2];
                for (j, d) in dofs.iter().enumerate() {
                    xy[j] = *index.get(d.as_str()).ok_or_else(|| {
                        err(format!("{p}/dofs/{j}"), format!("unknown dof `{d}`"))
                    })?;
                }
                let b = *balls;
                if !(b.is_finite() && b.fract() == 0.0 && (1.0..=1000.0).contains(&b)) {
                    return Err(err(
                        f("balls"),
                        format!("{b}: must be an integer from 1 to 1000"),
                    ));
                }
                if !(exponent.is_finite() && *exponent >= 1.0) {
                    return Err(err(
                        f("exponent"),
                        format!("{exponent}: must be a finite number >= 1"),
                    ));
                }
                Element::ball_bearing(
                    xy[0],
                    xy[1],
                    b as usize,
                    non_negative(&f("clearance"), *clearance)?,
                    positive(&f("contact_stiffness"), *contact_stiffness)?,
                    *exponent,
                )
            }
            ElementSpec::LinearSpring(LinearSpringSpec {
                direction: d,
                stiffness,
                modulation: m,
            }) => Element::Directional {
                direction: direction(&f("direction"), d, &index, n)?,
                law: Law::Linear {
                    stiffness: finite(&f("stiffness"), *stiffness)?,
                },
                modulation: modulation(&f("modulation"), m)?,
            },
            ElementSpec::UnilateralSpring(UnilateralSpringSpec {
                direction: d,
                gap,
                stiffness,
                modulation: m,
            }) => Element::Directional {
                direction: direction(&f("direction"), d, &index, n)?,
                law: Law::Unilateral {
                    gap: finite(&f("gap"), *gap)?,
                    stiffness: positive(&f("stiffness"), *stiffness)?,
                },
                modulation: modulation(&f("modulation"), m)?,
            },
            ElementSpec::HertzContact(HertzContactSpec {
                direction: d,
                gap,
                stiffness,
                exponent,
            }) => {
                if !(exponent.is_finite() && *exponent >= 1.0) {
                    return Err(err(
                        f("exponent"),
                        format!("{exponent}: must be a finite number >= 1"),
                    ));
                }
                Element::Directional {
                    direction: direction(&f("direction"), d, &index, n)?,
                    law: Law::Hertz {
                        gap: finite(&f("gap"), *gap)?,
                        stiffness: positive(&f("stiffness"), *stiffness)?,
                        exponent: *exponent,
                    },
                    modulation: vec![],
                }
            }
            ElementSpec::DeadZoneSpring(DeadZoneSpringSpec {
                direction: d,
                gap,
                stiffness,
                modulation: m,
            }) => {
                if !(gap.is_finite() && *gap >= 0.0) {
                    return Err(err(
                        f("gap"),
                        format!("{gap}: must be a finite number >= 0"),
                    ));
                }
                Element::Directional {
                    direction: direction(&f("direction"), d, &index, n)?,
                    law: Law::DeadZone {
                        gap: *gap,
                        stiffness: positive(&f("stiffness"), *stiffness)?,
                    },
                    modulation: modulation(&f("modulation"), m)?,
                }
            }
            ElementSpec::CubicSpring(CubicSpringSpec {
                direction: d,
                stiffness,
            }) => Element::Directional {
                direction: direction(&f("direction"), d, &index, n)?,
                law: Law::Cubic {
                    stiffness: finite(&f("stiffness"), *stiffness)?,
                },
                modulation: vec![],
            },
            ElementSpec::TanhFriction(TanhFrictionSpec {
                direction: d,
                limit,
                velocity_scale,
            }) => {
                if !(limit.is_finite() && *limit >= 0.0) {
                    return Err(err(
                        f("limit"),
                        format!("{limit}: must be a finite number >= 0"),
                    ));
                }
                Element::Directional {
                    direction: direction(&f("direction"), d, &index, n)?,
                    law: Law::TanhFriction {
                        limit: *limit,
                        velocity_scale: positive(&f("velocity_scale"), *velocity_scale)?,
                    },
                    modulation: vec![],
                }
            }
        };
        elements.push(el);
    }
    let omega_range = match &spec.omega {
        Some(o) => {
            let min = positive("/omega/min", o.min)?;
            let max = positive("/omega/max", o.max)?;
            if max > OMEGA_LIMIT {
                return Err(err(
                    "/omega/max",
                    format!("{max}: must be at most {OMEGA_LIMIT:e} (rad/s)"),
                ));
            }
            if max <= min {
                return Err(err(
                    "/omega/max",
                    format!("{max}: must be greater than /omega/min = {min}"),
                ));
            }
            Some((min, max))
        }
        None => None,
    };
    Model::new(ModelParts {
        name: spec.name.clone().unwrap_or_default(),
        dofs: spec.dofs.clone(),
        mass,
        damping,
        stiffness,
        gyroscopic,
        constant,
        harmonics,
        elements,
        omega_range,
    })
    .ok_or_else(|| {
        err(
            "",
            "nothing in the model is periodic in phi: it needs a harmonic excitation, a \
             stiffness modulation or a ball bearing",
        )
    })
}

#[cfg(test)]
mod tests;
