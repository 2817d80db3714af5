//! A fuzz target for the model-file and six-field config readers, as a proptest so it runs for
//! a bounded number of cases in CI: arbitrary JSON, every example file with one value replaced
//! or one key removed, and truncated texts. Whatever comes in, the reader returns a model or an
//! error, never panics; a model it accepts also survives a residual and Jacobian evaluation.

use std::path::Path;

use hb_core::models::file::{model_from_str, model_from_value};
use hb_core::{Discretisation, HarmonicBalance};
use proptest::prelude::*;
use serde_json::{Map, Number, Value};

fn data() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../data"))
}

fn read(rel: &str) -> Result<String, String> {
    std::fs::read_to_string(data().join("models").join(rel)).map_err(|e| e.to_string())
}

fn examples() -> Vec<Value> {
    let mut files = vec![data().join("bearing.json")];
    for e in std::fs::read_dir(data().join("models")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "json") {
            files.push(p);
        }
    }
    files.sort();
    files
        .iter()
        .map(|f| serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap())
        .collect()
}

/// Words the readers know, so that arbitrary objects reach deep into them.
const WORDS: &[&str] = &[
    "schema",
    "hbcont.model",
    "schema_version",
    "name",
    "dofs",
    "mass",
    "damping",
    "stiffness",
    "gyroscopic",
    "dense",
    "diagonal",
    "triplets",
    "matrix_market",
    "excitation",
    "constant",
    "harmonics",
    "k",
    "cos",
    "sin",
    "omega_squared",
    "elements",
    "type",
    "ball_bearing",
    "linear_spring",
    "unilateral_spring",
    "hertz_contact",
    "dead_zone",
    "cubic_spring",
    "tanh_friction",
    "direction",
    "gap",
    "modulation",
    "omega",
    "min",
    "max",
    "balls",
    "clearance",
    "contact_stiffness",
    "load",
    "exponent",
    "x",
    "y",
    "q1",
    "q2",
];

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<i64>().prop_map(|i| Value::Number(i.into())),
        prop::sample::select(vec![
            0.0, -1.0, 1.0, 0.5, 2.0, 1e-300, 1e300, -1e300, 1e9, 3.0, 1e6
        ])
        .prop_map(|x| Value::Number(Number::from_f64(x).unwrap())),
        (-1e3f64..1e3).prop_map(|x| Value::Number(Number::from_f64(x).unwrap())),
    ]
}

fn json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        number(),
        prop::sample::select(WORDS).prop_map(|s| Value::String(s.to_string())),
        ".{0,8}".prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((prop::sample::select(WORDS), inner), 0..6).prop_map(|kv| {
                Value::Object(
                    kv.into_iter()
                        .map(|(k, v)| (k.to_string(), v))
                        .collect::<Map<_, _>>(),
                )
            }),
        ]
    })
}

/// Every JSON pointer inside `v`.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"));
                out.push(p.clone());
                pointers(x, p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let p = format!("{at}/{i}");
                out.push(p.clone());
                pointers(x, p, out);
            }
        }
        _ => {}
    }
}

/// Reads `v`; a model it accepts is evaluated once.
fn exercise(v: &Value) {
    if let Ok(m) = model_from_value(v, &read) {
        let disc = Discretisation::sampled(2, 8);
        if let Ok(mut hb) = HarmonicBalance::new(m, 1, disc) {
            let n = hb.layout().len();
            let u = vec![1e-6; n];
            let (mut r, mut dw) = (vec![0.0; n], vec![0.0; n]);
            let mut jac = nalgebra::DMatrix::zeros(n, n);
            hb.residual_and_jacobian(&u, 1.0, &mut r, &mut jac, &mut dw);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn arbitrary_json_never_panics(v in json()) {
        exercise(&v);
        let _ = model_from_str(&v.to_string(), &read);
    }

    #[test]
    fn an_example_with_one_value_replaced_never_panics(
        which in 0usize..6, pick in any::<prop::sample::Index>(), new in json(), remove in any::<bool>()
    ) {
        let all = examples();
        let mut v = all[which % all.len()].clone();
        let mut ptrs = Vec::new();
        pointers(&v, String::new(), &mut ptrs);
        let p = ptrs[pick.index(ptrs.len())].clone();
        let (parent, key) = p.rsplit_once('/').unwrap();
        match v.pointer_mut(if parent.is_empty() { "" } else { parent }) {
            Some(Value::Object(m)) if remove => { m.remove(key); }
            _ => { *v.pointer_mut(&p).unwrap() = new; }
        }
        exercise(&v);
    }

    #[test]
    fn truncated_texts_never_panic(which in 0usize..6, cut in any::<prop::sample::Index>()) {
        let all = examples();
        let text = serde_json::to_string_pretty(&all[which % all.len()]).unwrap();
        let end = cut.index(text.len());
        let _ = model_from_str(&text[..end], &read);
    }
}

/// One unphysical mass of `n` dofs, well-formed, in the form `form` (0 dense, 1 triplets,
/// 2 Matrix Market, read as `gen.mtx`): `kind` 0 a mass that is not positive on the diagonal,
/// 1 symmetric with one negative eigenvalue (`Q diag(l1, .., l2 < 0, ..) Q^T` for a plane
/// rotation `Q`, so the eigenvalues are known without any factorisation), 2 positive definite
/// but not symmetric, 3 of the wrong size. Returns the mass field and the Matrix Market text.
fn unphysical_mass(
    n: usize,
    kind: usize,
    form: usize,
    (k, angle, l1, l2, asym): (usize, f64, f64, f64, f64),
) -> (Value, String) {
    let size = if kind == 3 { n + 1 } else { n };
    let mut a = vec![vec![0.0; size]; size];
    for (i, row) in a.iter_mut().enumerate() {
        row[i] = l1;
    }
    let (i, j) = (k % n, (k + 1) % n);
    match kind {
        0 => a[i][i] = l2,
        1 => {
            // Q^T diag Q in the plane (i, j), or the 1 x 1 case.
            let (c, s) = (angle.cos(), angle.sin());
            if i == j {
                a[i][i] = l2;
            } else {
                a[i][i] = c * c * l1 + s * s * l2;
                a[j][j] = s * s * l1 + c * c * l2;
                a[i][j] = c * s * (l1 - l2);
                a[j][i] = a[i][j];
            }
        }
        2 => a[i][j] += asym * l1,
        _ => {}
    }
    let num = |x: f64| Value::Number(Number::from_f64(x).unwrap());
    let mut mm = format!(
        "%%MatrixMarket matrix coordinate real general\n{size} {size} {}\n",
        size * size
    );
    for (r, row) in a.iter().enumerate() {
        for (c, &x) in row.iter().enumerate() {
            mm.push_str(&format!("{} {} {x:e}\n", r + 1, c + 1));
        }
    }
    let field = match form {
        0 => {
            serde_json::json!({ "dense": a.iter().map(|r| r.iter().map(|&x| num(x)).collect::<Vec<_>>()).collect::<Vec<_>>() })
        }
        1 => {
            // The wrong size as an index outside the dofs.
            let t: Vec<Value> = (0..size)
                .flat_map(|r| (0..size).map(move |c| (r, c)))
                .filter(|&(r, c)| a[r][c] != 0.0 || kind == 3)
                .map(|(r, c)| serde_json::json!([r, c, num(a[r][c])]))
                .collect();
            serde_json::json!({ "triplets": t })
        }
        _ => serde_json::json!({ "matrix_market": "gen.mtx" }),
    };
    (field, mm)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// Unphysical but well-formed masses (negative, indefinite, asymmetric, of the wrong
    /// size) in every form, in every example model file: refused, at the mass's pointer, with
    /// what is wrong.
    #[test]
    fn unphysical_masses_are_refused_at_their_pointer(
        which in 0usize..8, kind in 0usize..4, form in 0usize..3,
        k in 0usize..100, angle in 0.1f64..1.4, l1 in 0.1f64..10.0, l2 in -10.0f64..-1e-3,
        asym in 1e-6f64..1.0,
    ) {
        let all: Vec<Value> = examples().into_iter().filter(|v| !hb_core::models::file::is_bearing_file(v)).collect();
        let mut v = all[which % all.len()].clone();
        let n = v["dofs"].as_array().unwrap().len();
        prop_assume!(kind != 2 || n >= 2);
        let (field, mm) = unphysical_mass(n, kind, form, (k, angle, l1, l2, asym));
        v["mass"] = field;
        let read_gen = |rel: &str| if rel == "gen.mtx" { Ok(mm.clone()) } else { read(rel) };
        match model_from_value(&v, &read_gen) {
            Err(hb_core::HbError::ModelFile { pointer, message }) => {
                prop_assert!(pointer.starts_with("/mass"), "{pointer}: {message}");
                let words = ["positive definite", "positive definite", "not symmetric", "n = "][kind];
                let words = if kind == 3 && form == 1 { "index" } else { words };
                prop_assert!(message.contains(words), "kind {kind} form {form}: {pointer}: {message}");
            }
            other => prop_assert!(false, "kind {kind} form {form} accepted: {other:?}"),
        }
    }
}
