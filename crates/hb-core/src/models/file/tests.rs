//! The model-file reader's contract: every form, every error at its pointer.

use super::*;

const TWO_MASS: &str = r#"{
  "schema": "hbcont.model", "schema_version": 1,
  "name": "two-mass chain with a unilateral spring",
  "dofs": ["q1", "q2"],
  "mass":      { "dense": [[1, 0], [0, 1]] },
  "damping":   { "dense": [[0.03, -0.03], [-0.03, 0.06]] },
  "stiffness": { "dense": [[1, -1], [-1, 2]] },
  "excitation": {
    "constant": { "q2": 0.0 },
    "harmonics": [ { "k": 1, "cos": { "q2": 0.1 }, "sin": {} } ]
  },
  "elements": [
    { "type": "unilateral_spring", "direction": { "q1": 1.0 }, "gap": 1.0, "stiffness": 100.0 }
  ],
  "omega": { "min": 0.5, "max": 0.8, "unit": "rad/s" }
}"#;

fn no_files(p: &str) -> Result<String, String> {
    Err(format!("no file `{p}` in this test"))
}

/// Too many dofs is refused at `/dofs` before a matrix is allocated (a diagonal mass
/// matrix of 10 001 dofs would be 800 MB dense).
#[test]
fn too_many_dofs_is_refused_at_the_pointer() {
    let n = MAX_DOFS + 1;
    let names: Vec<String> = (0..n).map(|i| format!("\"q{i}\"")).collect();
    let ones = vec!["1"; n].join(", ");
    let text = format!(
        r#"{{ "schema": "hbcont.model", "schema_version": 1, "dofs": [{}],
          "mass": {{ "diagonal": [{ones}] }}, "damping": {{ "diagonal": [{ones}] }},
          "excitation": {{ "harmonics": [ {{ "k": 1, "cos": {{ "q0": 1.0 }} }} ] }} }}"#,
        names.join(", ")
    );
    let e = model_from_str(&text, &no_files).unwrap_err().to_string();
    assert!(e.contains("`/dofs`") && e.contains("at most 10000"), "{e}");
}

/// An absurd discretisation is refused before anything is allocated.
#[test]
fn an_absurd_discretisation_is_refused_before_allocation() {
    let m = model_from_str(TWO_MASS, &no_files).unwrap();
    let disc = crate::Discretisation::sampled(1_000_000_000, 3_000_000_000);
    let e = crate::HarmonicBalance::new(m, 1, disc)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("harmonics and samples") && e.contains("bytes"),
        "{e}"
    );
}

fn error_of(text: &str) -> (String, String) {
    match model_from_str(text, &no_files) {
        Err(HbError::ModelFile { pointer, message }) => (pointer, message),
        other => panic!("expected a model-file error, got {other:?}"),
    }
}

/// Replaces the first `from` of the example by `to`.
fn edit(from: &str, to: &str) -> String {
    assert!(TWO_MASS.contains(from), "{from}");
    TWO_MASS.replacen(from, to, 1)
}

#[test]
fn reads_the_example_of_the_contract() {
    use crate::System;
    let m = model_from_str(TWO_MASS, &no_files).unwrap();
    assert_eq!(m.ndof(), 2);
    assert_eq!(m.stiffness().unwrap(), &[1.0, -1.0, -1.0, 2.0]);
    assert_eq!(m.omega_range, Some((0.5, 0.8)));
    assert_eq!(m.phase_period(), std::f64::consts::TAU);
    let mut f = [0.0; 2];
    m.excitation(0.0, &mut f);
    assert_eq!(f, [0.0, 0.1]);
}

#[test]
fn every_matrix_form_gives_the_same_matrix() {
    use crate::System;
    let forms = [
        r#"{ "dense": [[2, 0], [0, 3]] }"#,
        r#"{ "diagonal": [2, 3] }"#,
        r#"{ "triplets": [[0, 0, 1.5], [1, 1, 3], [0, 0, 0.5]] }"#,
        r#"{ "matrix_market": "m.mtx" }"#,
    ];
    let read = |p: &str| -> Result<String, String> {
        assert_eq!(p, "m.mtx");
        Ok("%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n1 1 2.0\n2 2 3.0\n".into())
    };
    for form in forms {
        let text = edit(r#"{ "dense": [[1, 0], [0, 1]] }"#, form);
        let m = model_from_str(&text, &read).unwrap();
        assert_eq!(m.mass(), &[2.0, 0.0, 0.0, 3.0], "{form}");
    }
}

#[test]
fn six_field_bearing_file_is_the_general_bearing() {
    let text = r#"{"balls": 9, "clearance": 2e-5, "contact_stiffness": 7.055e9,
                   "mass": 0.6, "load": 6.0, "damping": 200.0}"#;
    let m = model_from_str(text, &no_files).unwrap();
    assert_eq!(m, Model::from_bearing(&BearingParams::default()));
    let (p, msg) = error_of(&text.replace("\"balls\": 9", "\"balls\": 0"));
    assert_eq!(p, "/balls", "{msg}");
    let (p, _) = error_of(&text.replace("\"load\": 6.0,", ""));
    assert_eq!(p, "", "missing field");
}

/// Every error of the contract names the JSON pointer of the field.
#[test]
fn errors_name_the_pointer() {
    let cases: Vec<(String, &str, &str)> = vec![
        (edit(r#""name""#, r#""nmae""#), "", "unknown field"),
        (
            edit(r#""mass":      { "dense": [[1, 0], [0, 1]] },"#, ""),
            "",
            "missing field `mass`",
        ),
        (
            edit(r#""cos": { "q2": 0.1 }"#, r#""cos": { "q3": 0.1 }"#),
            "/excitation/harmonics/0/cos/q3",
            "unknown dof",
        ),
        (
            edit(r#"{ "q1": 1.0 }"#, r#"{ "qq": 1.0 }"#),
            "/elements/0/direction/qq",
            "unknown dof",
        ),
        (
            edit("[[1, 0], [0, 1]]", "[[1, 0, 0], [0, 1, 0]]"),
            "/mass/dense/0",
            "must have n = 2",
        ),
        (
            edit("[[1, -1], [-1, 2]]", "[[1, -1]]"),
            "/stiffness/dense",
            "rows",
        ),
        (
            edit(r#""gap": 1.0"#, r#""gap": 1e999"#),
            "/elements/0/gap",
            "",
        ),
        (
            edit("[[1, 0], [0, 1]]", "[[1, 0], [0, 0]]"),
            "/mass/dense/1/1",
            "positive definite",
        ),
        (
            edit("[[1, 0], [0, 1]]", "[[1, 1], [1, 1]]"),
            "/mass",
            "not positive definite",
        ),
        (
            edit("[[1, 0], [0, 1]]", "[[1, 2], [2, 1]]"),
            "/mass",
            "not positive definite",
        ),
        (
            edit("[[1, 0], [0, 1]]", "[[1, 0.5], [0.2, 1]]"),
            "/mass",
            "not symmetric",
        ),
        (
            edit("[[1, 0], [0, 1]]", "[[1, 1e-14], [1e-14, 1e-14]]"),
            "/mass",
            "singular",
        ),
        (
            edit(
                r#""mass":      { "dense": [[1, 0], [0, 1]] }"#,
                r#""mass":      { "dense": [[1, 0], [0, 1]], "diagonal": [1, 1] }"#,
            ),
            "/mass",
            "2 forms at once",
        ),
        (
            edit(
                r#""mass":      { "dense": [[1, 0], [0, 1]] }"#,
                r#""mass": {}"#,
            ),
            "/mass",
            "is empty",
        ),
        (
            edit(r#""max": 0.8"#, r#""max": 1e308"#),
            "/omega/max",
            "at most",
        ),
        (format!("\u{feff}{TWO_MASS}"), "", "byte-order mark"),
        (
            edit(r#""unilateral_spring""#, r#""magic_spring""#),
            "/elements/0/type",
            "unilateral_spring",
        ),
        (
            edit(r#""stiffness": 100.0"#, r#""stiffness": -100.0"#),
            "/elements/0/stiffness",
            "> 0",
        ),
        (
            edit(r#""k": 1"#, r#""k": 0"#),
            "/excitation/harmonics/0/k",
            "integer",
        ),
        (
            edit(r#""max": 0.8"#, r#""max": 0.4"#),
            "/omega/max",
            "greater",
        ),
        (
            edit(r#""schema_version": 1"#, r#""schema_version": 2"#),
            "/schema_version",
            "must be 1",
        ),
        (
            edit(r#"["q1", "q2"]"#, r#"["q1", "q1"]"#),
            "/dofs/1",
            "unique",
        ),
        (
            edit(r#""mass":      { "dense""#, r#""mass":      { "sparse""#),
            "/mass",
            "unknown variant",
        ),
        (
            edit("{ \"k\": 1, \"cos\": { \"q2\": 0.1 }, \"sin\": {} }", ""),
            "",
            "periodic",
        ),
        (edit("\"dofs\"", "\"dofs\": 3, \"x\""), "", ""),
        (
            edit(
                "{ \"dense\": [[0.03",
                "{ \"matrix_market\": \"c.mtx\"} , \"zz\": { \"dense\": [[0.03",
            ),
            "",
            "",
        ),
    ];
    for (text, pointer, words) in cases {
        let (p, msg) = error_of(&text);
        eprintln!("{p:?}: {msg}");
        if !pointer.is_empty() {
            assert_eq!(p, pointer, "{msg}");
        }
        assert!(msg.contains(words), "`{msg}` should say `{words}`");
    }
    let (p, msg) = error_of(&edit(
        r#"{ "dense": [[0.03, -0.03], [-0.03, 0.06]] }"#,
        r#"{ "matrix_market": "c.mtx" }"#,
    ));
    assert_eq!(p, "/damping/matrix_market", "{msg}");
    assert!(msg.contains("cannot read `c.mtx`"));
    let (p, msg) = error_of("{ \"schema\": ");
    assert!(p == "/schema" && msg.contains("line 1"), "{p}: {msg}");
}

/// A model with every element type, modulation and each matrix form, for the lens.
const EVERY_ELEMENT: &str = r#"{
  "schema": "hbcont.model", "schema_version": 1, "dofs": ["x", "y", "z"],
  "mass": { "diagonal": [1.0, 2.0, 1.5] },
  "damping": { "triplets": [[0, 0, 0.1], [1, 1, 0.2], [2, 2, 0.1]] },
  "stiffness": { "dense": [[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]] },
  "gyroscopic": { "dense": [[0.0, 0.1, 0.0], [-0.1, 0.0, 0.0], [0.0, 0.0, 0.0]] },
  "excitation": { "constant": { "x": 0.5 },
    "harmonics": [ { "k": 1, "cos": { "x": 1.0 }, "sin": { "y": 0.2 } } ] },
  "elements": [
    { "type": "ball_bearing", "dofs": ["x", "y"], "balls": 8, "clearance": 1e-3,
      "contact_stiffness": 100.0 },
    { "type": "linear_spring", "direction": { "z": 1.0 }, "stiffness": 0.3,
      "modulation": [ { "k": 2, "cos": 0.1, "sin": 0.05 } ] },
    { "type": "unilateral_spring", "direction": { "x": 1.0, "z": -1.0 }, "gap": 0.5,
      "stiffness": 10.0 },
    { "type": "hertz_contact", "direction": { "y": 1.0 }, "gap": 0.4, "stiffness": 20.0,
      "exponent": 1.5 },
    { "type": "dead_zone_spring", "direction": { "z": 1.0 }, "gap": 0.2, "stiffness": 1.0 },
    { "type": "cubic_spring", "direction": { "x": 1.0 }, "stiffness": 0.5 },
    { "type": "tanh_friction", "direction": { "y": 1.0 }, "limit": 0.1, "velocity_scale": 0.01 }
  ],
  "omega": { "min": 0.5, "max": 2.0 }
}"#;

/// Every number of `v` with its pointer.
fn numbers(v: &Value, at: String, out: &mut Vec<(String, f64)>) {
    match v {
        Value::Number(n) => out.push((at, n.as_f64().unwrap())),
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                numbers(x, format!("{at}/{i}"), out);
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                numbers(x, format!("{at}/{}", token(k)), out);
            }
        }
        _ => {}
    }
}

/// The lens builds exactly the model the reader builds from the file with the number changed
/// (or refuses it with the same error), at every number of several files; the only numbers it
/// does not reach are the schema's version and the triplets' indices.
#[test]
fn the_lens_builds_the_readers_model_at_every_number() {
    let files = [
        EVERY_ELEMENT,
        TWO_MASS,
        include_str!("../../../../../data/models/gear-pair.json"),
        include_str!("../../../../../data/models/duffing.json"),
        include_str!("../../../../../data/models/bearing.json"),
        include_str!("../../../../../data/bearing.json"),
    ];
    let mut checked = 0;
    for text in files {
        let value: Value = serde_json::from_str(text).unwrap();
        let mut all = Vec::new();
        numbers(&value, String::new(), &mut all);
        for (pointer, v) in all {
            let Some(lens) = Lens::new(&value, &pointer).unwrap() else {
                let index = pointer.contains("/triplets/") && !pointer.ends_with("/2");
                assert!(
                    pointer == "/schema_version" || index,
                    "no lens at {pointer}"
                );
                continue;
            };
            assert_eq!(lens.value(), v);
            // A small change, a large one, and values the reader refuses for some fields.
            for x in [v, v * 1.25 + 0.125, -v - 1.0, 0.0, 2.5] {
                let mut patched = value.clone();
                *patched.pointer_mut(&pointer).unwrap() = serde_json::json!(x);
                match (lens.model_at(x), model_from_value(&patched, &no_files)) {
                    (Ok(a), Ok(b)) => assert_eq!(a, b, "{pointer} = {x}"),
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{pointer} = {x}"),
                    (a, b) => panic!("{pointer} = {x}: lens {a:?}, reader {b:?}"),
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 300, "{checked}");
}
