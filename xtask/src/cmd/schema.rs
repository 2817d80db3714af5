//! `cargo xtask schema`: the JSON Schema documents of the files, derived from the serde types
//! themselves (schemars): the model file (`hbcont.model` or the six-field bearing file), the
//! diagram, a branch file and a `solve --json` point, written to `docs/schema/`; `--check`
//! fails when they are stale; `--validate DIR` checks a `branches` output folder with a
//! maintained validator (the `jsonschema` crate).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use schemars::{generate::SchemaSettings, JsonSchema};
use serde_json::Value;

use hbcont::io::write_file;
use hbcont::wire::to_json;
use hbcont::wire::{BranchJson, ChartJson, DiagramJson, PointJson};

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

/// A model file: the general form or the six-field bearing file (the schema only).
#[derive(JsonSchema)]
#[serde(untagged)]
#[allow(dead_code, clippy::large_enum_variant)]
enum ModelFile {
    /// `hbcont.model`, schema version 1.
    Model(hb_core::models::file::ModelSpec),
    /// The six-field bearing file.
    Bearing(hb_core::models::BearingParams),
}

/// The schema of `T` (draft 2020-12) with its title.
fn schema_of<T: JsonSchema>(title: &str) -> Value {
    let generator = SchemaSettings::draft2020_12().into_generator();
    let mut schema =
        serde_json::to_value(generator.into_root_schema_for::<T>()).expect("a schema is JSON");
    schema["title"] = Value::String(title.into());
    schema
}

/// The schema files: name and document.
pub fn schemas() -> Vec<(&'static str, Value)> {
    vec![
        (
            "model.schema.json",
            schema_of::<ModelFile>(
                "hbcont.model, schema_version 1 (or the six-field bearing file)",
            ),
        ),
        (
            "diagram.schema.json",
            schema_of::<DiagramJson>("hbcont.diagram, schema_version 2"),
        ),
        (
            "branch.schema.json",
            schema_of::<BranchJson>("hbcont.branch, schema_version 2"),
        ),
        (
            "chart.schema.json",
            schema_of::<ChartJson>("hbcont.chart, schema_version 1"),
        ),
        (
            "point.schema.json",
            schema_of::<PointJson>("a point of a branch file, and solve --json"),
        ),
    ]
}

/// The violations of `value` against `schema`, each with its instance path.
///
/// # Errors
/// When the schema itself is invalid.
pub fn violations(schema: &Value, value: &Value, file: &str) -> Result<Vec<String>> {
    let validator =
        jsonschema::validator_for(schema).map_err(|e| anyhow::anyhow!("invalid schema: {e}"))?;
    Ok(validator
        .iter_errors(value)
        .map(|e| format!("{file}{}: {e}", e.instance_path()))
        .collect())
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
    let all = schemas();
    let get = |name: &str| &all.iter().find(|s| s.0 == name).expect("schema").1;
    let diagram = read(dir.join("diagram.json"))?;
    let mut errors = violations(get("diagram.schema.json"), &diagram, "diagram.json")?;
    let mut n = 1;
    let mut listed = vec!["diagram.json".to_string()];
    for b in diagram["branches"].as_array().into_iter().flatten() {
        let file = b["file"].as_str().unwrap_or_default();
        let v = read(dir.join(file))?;
        errors.extend(violations(get("branch.schema.json"), &v, file)?);
        for key in ["id", "period"] {
            if v[key] != b[key] {
                errors.push(format!(
                    "{file}: `{key}` is {} but diagram.json lists {} (files of different runs)",
                    v[key], b[key]
                ));
            }
        }
        listed.push(file.to_string());
        n += 1;
    }
    // One run's folder: nothing but its listed JSON files, its plots and the marker.
    for e in std::fs::read_dir(dir).with_context(|| format!("cannot read `{}`", dir.display()))? {
        let name = e?.file_name().to_string_lossy().into_owned();
        let plot = name.ends_with(".svg") || name.ends_with(".png");
        if !(listed.contains(&name) || plot || name == hbcont::io::MARKER) {
            errors.push(format!(
                "{name}: not part of the diagram (a stale file of another run or a leftover temporary)"
            ));
        }
    }
    if !errors.is_empty() {
        bail!("{} schema violations:\n{}", errors.len(), errors.join("\n"));
    }
    Ok(n)
}

/// Runs `schema`.
pub fn run(args: &SchemaArgs) -> Result<()> {
    if let Some(dir) = &args.validate {
        let n = validate_outputs(dir)?;
        println!("{n} files in `{}` valid", dir.display());
        return Ok(());
    }
    let files = schemas();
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
    // Serialised first, so a failure leaves every file as it was; each then replaced whole.
    let texts = files
        .iter()
        .map(|(name, schema)| Ok((args.dir.join(name), to_json(schema)?)))
        .collect::<Result<Vec<_>>>()?;
    for (path, bytes) in &texts {
        write_file(path, bytes)?;
    }
    for (name, _) in &files {
        println!("wrote {}", args.dir.join(name).display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The committed schema files are what this version generates.
    #[test]
    fn committed_schemas_are_current() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/schema");
        for (name, schema) in schemas() {
            let on_disk = std::fs::read(dir.join(name)).expect("schema file committed");
            assert_eq!(
                on_disk,
                to_json(&schema).unwrap(),
                "{name} out of date: run `cargo xtask schema`"
            );
        }
    }

    /// The derived schemas reject what they should and accept the committed models.
    #[test]
    fn schemas_reject_violations_and_accept_the_examples() {
        let all = schemas();
        let get = |name: &str| all.iter().find(|s| s.0 == name).unwrap().1.clone();
        let branch = get("branch.schema.json");
        let e = violations(&branch, &json!({"schema": "hbcont.branch"}), "$").unwrap();
        assert!(
            e.iter()
                .any(|m| m.contains("\"points\" is a required property")),
            "{e:?}"
        );
        let p = json!({"schema": "hbcont.branch", "schema_version": 3, "id": "p1", "period": 1, "harmonics": 1,
            "samples": 3, "fundamental": "", "termination": "", "points": [{"omega": "fast"}]});
        let e = violations(&branch, &p, "$").unwrap();
        assert!(e.iter().any(|m| m.contains("/schema_version")), "{e:?}");
        assert!(e.iter().any(|m| m.contains("/points/0")), "{e:?}");
        let model = get("model.schema.json");
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut files = vec![root.join("data/bearing.json")];
        for e in std::fs::read_dir(root.join("data/models")).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "json") {
                files.push(p);
            }
        }
        assert!(files.len() >= 6);
        for f in files {
            let v: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
            let e = violations(&model, &v, &f.display().to_string()).unwrap();
            assert!(e.is_empty(), "{e:?}");
        }
        let bad = json!({"schema": "hbcont.model", "schema_version": 1, "dofs": ["a"], "mass": {"sparse": []}});
        assert!(!violations(&model, &bad, "$").unwrap().is_empty());
    }
}
