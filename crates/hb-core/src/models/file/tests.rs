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
