//! The application layer's error says what failed by its kind (bad input with the model file's
//! pointer, a numerical failure, a file), which the Python exceptions are chosen from.

use std::path::Path;

use hbcont::error::Kind;
use hbcont::io::{model_from_text, read_model};
use hbcont::jobs::solve::{solve, SolveRequest};

const UNDAMPED: &str = r#"{ "schema": "hbcont.model", "schema_version": 1, "dofs": ["x"],
  "mass": { "diagonal": [1.0] }, "damping": { "diagonal": [0.0] },
  "stiffness": { "diagonal": [1.0] },
  "excitation": { "harmonics": [ { "k": 1, "cos": { "x": 1.0 } } ] } }"#;

#[test]
fn errors_have_their_kind() {
    let bad = UNDAMPED.replace("[1.0] }, \"damping\"", "[-1.0] }, \"damping\"");
    let e = model_from_text(&bad, Path::new(""), "m.json").unwrap_err();
    assert_eq!(
        (e.kind(), e.pointer()),
        (Kind::Input, Some("/mass/diagonal/0"))
    );
    assert!(
        e.message()
            .starts_with("model `m.json`: model file `/mass/diagonal/0`"),
        "{e}"
    );
    let e = read_model(Path::new("no/such/model.json")).unwrap_err();
    assert_eq!(e.kind(), Kind::Io, "{e}");
    assert!(
        e.message()
            .starts_with("cannot read config `no/such/model.json`: "),
        "{e}"
    );
    // The second harmonic of the undamped oscillator resonates at Omega = 0.5: Newton's
    // Jacobian is singular there.
    let loaded = model_from_text(UNDAMPED, Path::new(""), "undamped").unwrap();
    let plan = SolveRequest::new(0.5).plan(loaded.model).unwrap();
    let e = solve(&plan).err().unwrap();
    assert_eq!(e.kind(), Kind::Numerics, "{e}");
    assert!(
        e.message().contains("singular Jacobian at Omega = 0.5"),
        "{e}"
    );
    let loaded = model_from_text(UNDAMPED, Path::new(""), "undamped").unwrap();
    let e = SolveRequest::new(1e300).plan(loaded.model).unwrap_err();
    assert_eq!(e.kind(), Kind::Input);
    assert!(e.message().starts_with("invalid --omega 1e300"), "{e}");
}
