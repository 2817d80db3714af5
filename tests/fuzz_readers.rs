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
