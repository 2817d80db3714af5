//! `cargo xtask schema`: JSON Schema (draft 2020-12) documents of the two output files, written to
//! `docs/schema/`, and a small validator for the subset they use (`type`, `required`,
//! `properties`, `additionalProperties`, `items`, `enum`, `const`, `minimum`, `$ref` to `$defs`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};

use crate::io::{to_json, Staging};

/// Options of `schema`.
#[derive(Debug, clap::Args)]
pub struct SchemaArgs {
    /// Folder of the schema files.
    #[arg(long, default_value = "docs/schema")]
    pub dir: PathBuf,
    /// Do not write: fail when the files differ from what this version generates.
    #[arg(long)]
    pub check: bool,
    /// Validate the output files of `branches` in this folder against the schemas.
    #[arg(long)]
    pub validate: Option<PathBuf>,
}

fn num() -> Value {
    json!({ "type": "number" })
}

fn complex() -> Value {
    json!({ "$ref": "#/$defs/complex" })
}

fn defs() -> Value {
    json!({
        "complex": {
            "type": "object", "additionalProperties": false, "required": ["re", "im"],
            "properties": { "re": num(), "im": num() }
        },
        "series": {
            "type": "object", "additionalProperties": false, "required": ["mean", "cos", "sin"],
            "description": "q = mean + sum_k cos[k-1] cos(k omega_f t) + sin[k-1] sin(k omega_f t), metres",
            "properties": {
                "mean": num(),
                "cos": { "type": "array", "items": num() },
                "sin": { "type": "array", "items": num() }
            }
        },
        "point": {
            "type": "object", "additionalProperties": false,
            "required": ["omega", "parameter", "dofs", "peak", "amplitude", "multipliers", "leading_modulus", "stable", "floquet", "newton_iterations", "residual_norm"],
            "properties": {
                "period": { "type": "integer", "minimum": 1, "description": "solve --json only" },
                "harmonics": { "type": "integer", "minimum": 1, "description": "solve --json only" },
                "samples": { "type": "integer", "minimum": 3, "description": "solve --json only" },
                "omega": { "type": "number", "description": "excitation frequency Omega" },
                "parameter": { "type": "number", "description": "continuation parameter (= omega when continuing in Omega)" },
                "dofs": { "type": "object", "additionalProperties": { "$ref": "#/$defs/series" }, "description": "series per dof name" },
                "peak": { "type": "object", "additionalProperties": num(), "description": "max over one period per dof" },
                "amplitude": { "type": "object", "additionalProperties": num(), "description": "(max - min)/2 over one period per dof" },
                "multipliers": { "type": "array", "items": complex(), "description": "over period * T_vc, modulus descending" },
                "multipliers_cage": { "type": "array", "items": complex(), "description": "over the cage period 2 pi/Omega (option)" },
                "leading_modulus": num(),
                "stable": { "type": "boolean" },
                "floquet": {
                    "type": "object", "additionalProperties": false, "required": ["method"],
                    "properties": {
                        "method": { "enum": ["hsu", "magnus4", "magnus6"] },
                        "method_difference": num(),
                        "accurate_error": num(),
                        "accurate_steps": { "type": "integer", "minimum": 1 },
                        "hsu_steps": { "type": "integer", "minimum": 1 }
                    }
                },
                "newton_iterations": { "type": "integer", "minimum": 0 },
                "residual_norm": num(),
                "error_estimate": {
                    "type": "object", "additionalProperties": false,
                    "required": ["mean_relative", "first_harmonic_relative", "absolute"],
                    "properties": { "mean_relative": num(), "first_harmonic_relative": num(), "absolute": num() }
                },
                "arclength": num()
            }
        }
    })
}

/// The schema of `<branch>.json` (and, through `$defs/point`, of `solve --json`).
pub fn branch_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "hbcont.branch.schema.json",
        "title": "hbcont.branch, schema_version 2",
        "type": "object", "additionalProperties": false,
        "required": ["schema", "schema_version", "id", "period", "harmonics", "samples", "fundamental", "termination", "points"],
        "properties": {
            "schema": { "const": "hbcont.branch" },
            "schema_version": { "const": 2 },
            "id": { "type": "string" },
            "period": { "type": "integer", "minimum": 1 },
            "harmonics": { "type": "integer", "minimum": 1 },
            "samples": { "type": "integer", "minimum": 3 },
            "fundamental": { "type": "string" },
            "termination": { "type": "string" },
            "points": { "type": "array", "items": { "$ref": "#/$defs/point" } }
        },
        "$defs": defs()
    })
}

/// The schema of `diagram.json`.
pub fn diagram_schema() -> Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "hbcont.diagram.schema.json",
        "title": "hbcont.diagram, schema_version 2",
        "type": "object", "additionalProperties": false,
        "required": ["schema", "schema_version", "model", "dofs", "settings", "branches", "special_points"],
        "properties": {
            "schema": { "const": "hbcont.diagram" },
            "schema_version": { "const": 2 },
            "model": {
                "type": "object", "additionalProperties": false,
                "required": ["name", "file", "definition"],
                "properties": {
                    "name": { "type": "string" },
                    "file": { "type": "string" },
                    "definition": { "type": "object", "description": "the model file's content (hbcont.model or the six-field bearing file)" }
                }
            },
            "dofs": { "type": "array", "items": { "type": "string" } },
            "settings": {
                "type": "object", "additionalProperties": false,
                "required": ["preset", "omega_min", "omega_max", "max_period", "harmonics_p1", "samples_p1", "floquet_method", "omega_tolerance", "parameter", "parameter_min", "parameter_max"],
                "properties": {
                    "preset": { "enum": ["paper", "converged"] },
                    "omega_min": num(), "omega_max": num(),
                    "max_period": { "type": "integer", "minimum": 1 },
                    "harmonics_p1": { "type": "integer", "minimum": 1 },
                    "samples_p1": { "type": "integer", "minimum": 3 },
                    "floquet_method": { "enum": ["hsu", "magnus4", "magnus6"] },
                    "omega_tolerance": num(),
                    "parameter": { "type": "string", "description": "\"omega\" or the JSON pointer of the continuation parameter" },
                    "omega": { "type": "number", "description": "the fixed Omega when continuing in another parameter" },
                    "parameter_min": num(), "parameter_max": num()
                }
            },
            "branches": {
                "type": "array",
                "items": {
                    "type": "object", "additionalProperties": false, "required": ["id", "period", "file", "parent"],
                    "properties": {
                        "id": { "type": "string" },
                        "period": { "type": "integer", "minimum": 1 },
                        "file": { "type": "string" },
                        "parent": { "type": ["string", "null"] }
                    }
                }
            },
            "special_points": {
                "type": "array",
                "items": {
                    "type": "object", "additionalProperties": false,
                    "required": ["id", "kind", "branch", "omega", "parameter", "multiplier", "located", "omega_tolerance", "peak"],
                    "properties": {
                        "id": { "type": "string" },
                        "kind": { "enum": ["fold", "bp", "pd", "ns"] },
                        "branch": { "type": "string" },
                        "omega": num(),
                        "parameter": num(),
                        "multiplier": complex(),
                        "angle": num(),
                        "located": { "type": "boolean" },
                        "omega_tolerance": num(),
                        "peak": { "type": "object", "additionalProperties": num() },
                        "child": { "type": "string" }
                    }
                }
            }
        },
        "$defs": defs()
    })
}

/// Errors of `value` against `schema` (empty when valid); `root` resolves `$ref`s.
pub fn validate(schema: &Value, value: &Value, root: &Value, path: &str, errors: &mut Vec<String>) {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        let name = r.trim_start_matches("#/$defs/");
        match root.get("$defs").and_then(|d| d.get(name)) {
            Some(s) => validate(s, value, root, path, errors),
            None => errors.push(format!("{path}: unresolved $ref {r}")),
        }
        return;
    }
    if let Some(c) = schema.get("const") {
        if c != value {
            errors.push(format!("{path}: expected {c}, found {value}"));
        }
    }
    if let Some(e) = schema.get("enum").and_then(Value::as_array) {
        if !e.contains(value) {
            errors.push(format!("{path}: {value} not one of {e:?}"));
        }
    }
    if let Some(t) = schema.get("type") {
        let types: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            _ => vec![],
        };
        let ok = types.iter().any(|t| match *t {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "string" => value.is_string(),
            "number" => value.is_number(),
            "integer" => value.is_u64() || value.is_i64(),
            "boolean" => value.is_boolean(),
            "null" => value.is_null(),
            _ => false,
        });
        if !ok {
            errors.push(format!("{path}: expected {types:?}, found {value}"));
            return;
        }
    }
    if let (Some(m), Some(v)) = (
        schema.get("minimum").and_then(Value::as_f64),
        value.as_f64(),
    ) {
        if v < m {
            errors.push(format!("{path}: {v} < minimum {m}"));
        }
    }
    if let Some(obj) = value.as_object() {
        let props = schema.get("properties").and_then(Value::as_object);
        if let Some(req) = schema.get("required").and_then(Value::as_array) {
            for r in req.iter().filter_map(Value::as_str) {
                if !obj.contains_key(r) {
                    errors.push(format!("{path}: missing required `{r}`"));
                }
            }
        }
        for (k, v) in obj {
            match props.and_then(|p| p.get(k)) {
                Some(s) => validate(s, v, root, &format!("{path}.{k}"), errors),
                None => match schema.get("additionalProperties") {
                    Some(Value::Bool(false)) => {
                        errors.push(format!("{path}: unexpected field `{k}`"))
                    }
                    Some(s @ Value::Object(_)) => {
                        validate(s, v, root, &format!("{path}.{k}"), errors)
                    }
                    _ => {}
                },
            }
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), value.as_array()) {
        for (i, v) in arr.iter().enumerate() {
            validate(items, v, root, &format!("{path}[{i}]"), errors);
        }
    }
}

/// Validates the `branches` output folder `dir`.
///
/// # Errors
/// Unreadable files, or the list of schema violations.
pub fn validate_outputs(dir: &Path) -> Result<usize> {
    let read = |p: PathBuf| -> Result<Value> {
        let text = std::fs::read_to_string(&p)
            .with_context(|| format!("cannot read `{}`", p.display()))?;
        serde_json::from_str(&text).with_context(|| format!("`{}` is not JSON", p.display()))
    };
    let diagram = read(dir.join("diagram.json"))?;
    let (ds, bs) = (diagram_schema(), branch_schema());
    let mut errors = Vec::new();
    validate(&ds, &diagram, &ds, "diagram.json", &mut errors);
    let mut n = 1;
    for b in diagram["branches"].as_array().into_iter().flatten() {
        let file = b["file"].as_str().unwrap_or_default();
        let v = read(dir.join(file))?;
        validate(&bs, &v, &bs, file, &mut errors);
        n += 1;
    }
    if !errors.is_empty() {
        bail!("{} schema violations:\n{}", errors.len(), errors.join("\n"));
    }
    Ok(n)
}

/// Runs `schema`.
pub fn run(args: &SchemaArgs) -> Result<()> {
    let files = [
        ("diagram.schema.json", diagram_schema()),
        ("branch.schema.json", branch_schema()),
    ];
    if let Some(dir) = &args.validate {
        let n = validate_outputs(dir)?;
        println!("{n} files in `{}` valid", dir.display());
        return Ok(());
    }
    if args.check {
        for (name, schema) in &files {
            let path = args.dir.join(name);
            let on_disk = std::fs::read(&path)
                .with_context(|| format!("cannot read `{}`", path.display()))?;
            if on_disk != to_json(schema)? {
                bail!(
                    "`{}` is out of date: run `cargo xtask schema`",
                    path.display()
                );
            }
        }
        println!("schema files up to date");
        return Ok(());
    }
    std::fs::create_dir_all(&args.dir)
        .with_context(|| format!("cannot create `{}`", args.dir.display()))?;
    let mut staging = Staging::default();
    for (name, schema) in &files {
        staging.write(&args.dir.join(name), &to_json(schema)?)?;
    }
    staging.commit()?;
    println!(
        "wrote {} and {}",
        args.dir.join(files[0].0).display(),
        args.dir.join(files[1].0).display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed schema files are what this version generates.
    #[test]
    fn committed_schemas_are_current() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/schema");
        for (name, schema) in [
            ("diagram.schema.json", diagram_schema()),
            ("branch.schema.json", branch_schema()),
        ] {
            let on_disk = std::fs::read(dir.join(name)).expect("schema file committed");
            assert_eq!(
                on_disk,
                to_json(&schema).unwrap(),
                "{name} out of date: run `cargo xtask schema`"
            );
        }
    }

    /// The validator rejects what it should.
    #[test]
    fn validator_catches_violations() {
        let s = branch_schema();
        let mut e = Vec::new();
        validate(&s, &json!({"schema": "hbcont.branch"}), &s, "$", &mut e);
        assert!(
            e.iter().any(|m| m.contains("missing required `points`")),
            "{e:?}"
        );
        let mut e = Vec::new();
        let p = json!({"schema": "hbcont.branch", "schema_version": 3, "id": "p1", "period": 0, "harmonics": 1,
            "samples": 3, "fundamental": "", "termination": "", "points": [], "extra": 1});
        validate(&s, &p, &s, "$", &mut e);
        assert_eq!(e.len(), 3, "{e:?}");
    }
}
