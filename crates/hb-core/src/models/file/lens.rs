//! A lens onto one number of a model file: the file parsed once into its typed specification,
//! the number set there and the model built from the specification, for every value of a
//! continuation parameter (no JSON re-read per value).

use serde_json::Value;

use super::spec::*;
use super::{bearing_model, build, check_elements, check_matrix_forms, deserialize};
use crate::models::{BearingParams, Model};
use crate::HbError;

/// The parsed file a lens patches.
#[derive(Debug, Clone)]
enum Source {
    /// A six-field bearing file.
    Bearing(BearingParams),
    /// An `hbcont.model` file, its Matrix Market files inlined.
    Model(Box<ModelSpec>),
}

/// One number of a model file, at an RFC 6901 JSON pointer, as a lens: [`Lens::model_at`]
/// builds the model with another value there, checked as the reader checks the file.
#[derive(Debug, Clone)]
pub struct Lens {
    source: Source,
    tokens: Vec<String>,
    value: f64,
}

/// The unescaped tokens of a pointer (`~1` is `/`, `~0` is `~`).
fn tokens(pointer: &str) -> Option<Vec<String>> {
    let rest = pointer.strip_prefix('/')?;
    Some(
        rest.split('/')
            .map(|t| t.replace("~1", "/").replace("~0", "~"))
            .collect(),
    )
}

fn index<T>(v: &[T], t: &str) -> Option<usize> {
    let i: usize = t.parse().ok()?;
    (i < v.len() && t == i.to_string()).then_some(i)
}

fn matrix_number<'a>(m: &'a mut MatrixSpec, t: &[&str]) -> Option<&'a mut f64> {
    match (m, t) {
        (MatrixSpec::Diagonal(d), ["diagonal", i]) => {
            let i = index(d, i)?;
            Some(&mut d[i])
        }
        (MatrixSpec::Dense(rows), ["dense", i, j]) => {
            let i = index(rows, i)?;
            let j = index(&mut rows[i], j)?;
            Some(&mut rows[i][j])
        }
        (MatrixSpec::Triplets(ts), ["triplets", k, "2"]) => {
            let k = index(ts, k)?;
            Some(&mut ts[k].2)
        }
        _ => None,
    }
}

fn map_number<'a>(
    m: &'a mut std::collections::BTreeMap<String, f64>,
    key: &str,
) -> Option<&'a mut f64> {
    m.get_mut(key)
}

fn modulation_number<'a>(m: &'a mut [ModulationSpec], t: &[&str]) -> Option<&'a mut f64> {
    let [j, field] = t else { return None };
    let j = index(m, j)?;
    let m = &mut m[j];
    match *field {
        "k" => Some(&mut m.k),
        "cos" => Some(&mut m.cos),
        "sin" => Some(&mut m.sin),
        _ => None,
    }
}

fn element_number<'a>(e: &'a mut ElementSpec, t: &[&str]) -> Option<&'a mut f64> {
    use ElementSpec as E;
    match (e, t) {
        (E::BallBearing(b), [f]) => match *f {
            "balls" => Some(&mut b.balls),
            "clearance" => Some(&mut b.clearance),
            "contact_stiffness" => Some(&mut b.contact_stiffness),
            "exponent" => Some(&mut b.exponent),
            _ => None,
        },
        (E::LinearSpring(s), ["stiffness"]) => Some(&mut s.stiffness),
        (E::LinearSpring(s), ["direction", d]) => map_number(&mut s.direction, d),
        (E::LinearSpring(s), ["modulation", rest @ ..]) => {
            modulation_number(&mut s.modulation, rest)
        }
        (E::UnilateralSpring(s), ["gap"]) => Some(&mut s.gap),
        (E::UnilateralSpring(s), ["stiffness"]) => Some(&mut s.stiffness),
        (E::UnilateralSpring(s), ["direction", d]) => map_number(&mut s.direction, d),
        (E::UnilateralSpring(s), ["modulation", rest @ ..]) => {
            modulation_number(&mut s.modulation, rest)
        }
        (E::HertzContact(s), ["gap"]) => Some(&mut s.gap),
        (E::HertzContact(s), ["stiffness"]) => Some(&mut s.stiffness),
        (E::HertzContact(s), ["exponent"]) => Some(&mut s.exponent),
        (E::HertzContact(s), ["direction", d]) => map_number(&mut s.direction, d),
        (E::DeadZoneSpring(s), ["gap"]) => Some(&mut s.gap),
        (E::DeadZoneSpring(s), ["stiffness"]) => Some(&mut s.stiffness),
        (E::DeadZoneSpring(s), ["direction", d]) => map_number(&mut s.direction, d),
        (E::DeadZoneSpring(s), ["modulation", rest @ ..]) => {
            modulation_number(&mut s.modulation, rest)
        }
        (E::CubicSpring(s), ["stiffness"]) => Some(&mut s.stiffness),
        (E::CubicSpring(s), ["direction", d]) => map_number(&mut s.direction, d),
        (E::TanhFriction(s), ["limit"]) => Some(&mut s.limit),
        (E::TanhFriction(s), ["velocity_scale"]) => Some(&mut s.velocity_scale),
        (E::TanhFriction(s), ["direction", d]) => map_number(&mut s.direction, d),
        _ => None,
    }
}

impl ModelSpec {
    /// The number at the pointer `tokens`, when the specification has one there.
    fn number_mut(&mut self, tokens: &[&str]) -> Option<&mut f64> {
        match tokens {
            ["mass", rest @ ..] => matrix_number(&mut self.mass, rest),
            ["damping", rest @ ..] => matrix_number(self.damping.as_mut()?, rest),
            ["stiffness", rest @ ..] => matrix_number(self.stiffness.as_mut()?, rest),
            ["gyroscopic", rest @ ..] => matrix_number(self.gyroscopic.as_mut()?, rest),
            ["excitation", "constant", d] => map_number(&mut self.excitation.constant, d),
            ["excitation", "harmonics", i, rest @ ..] => {
                let i = index(&mut self.excitation.harmonics, i)?;
                let h = &mut self.excitation.harmonics[i];
                match rest {
                    ["k"] => Some(&mut h.k),
                    ["cos", d] => map_number(&mut h.cos, d),
                    ["sin", d] => map_number(&mut h.sin, d),
                    _ => None,
                }
            }
            ["elements", i, rest @ ..] => {
                let i = index(&mut self.elements, i)?;
                element_number(&mut self.elements[i], rest)
            }
            ["omega", "min"] => self.omega.as_mut().map(|o| &mut o.min),
            ["omega", "max"] => self.omega.as_mut().map(|o| &mut o.max),
            _ => None,
        }
    }
}

fn bearing_number<'a>(b: &'a mut BearingParams, tokens: &[&str]) -> Option<&'a mut f64> {
    match tokens {
        ["balls"] => Some(&mut b.balls),
        ["clearance"] => Some(&mut b.clearance),
        ["contact_stiffness"] => Some(&mut b.contact_stiffness),
        ["mass"] => Some(&mut b.mass),
        ["load"] => Some(&mut b.load),
        ["damping"] => Some(&mut b.damping),
        _ => None,
    }
}

impl Lens {
    /// The lens onto the number at `pointer` of the model file `value` (its Matrix Market
    /// files inlined), or `None` when the pointer does not resolve to a number of the model
    /// (a name, an index of a matrix entry, a field that is not a number).
    ///
    /// # Errors
    /// A file the reader refuses.
    pub fn new(value: &Value, pointer: &str) -> Result<Option<Self>, HbError> {
        let (Some(tokens), Some(v)) = (
            tokens(pointer),
            value.pointer(pointer).and_then(Value::as_f64),
        ) else {
            return Ok(None);
        };
        let source = if super::is_bearing_file(value) {
            Source::Bearing(deserialize(value)?)
        } else {
            check_matrix_forms(value)?;
            check_elements(value)?;
            Source::Model(Box::new(deserialize(value)?))
        };
        let mut lens = Self {
            source,
            tokens,
            value: v,
        };
        Ok(lens.slot().is_some().then_some(lens))
    }

    /// The number's value in the file.
    pub fn value(&self) -> f64 {
        self.value
    }

    fn slot(&mut self) -> Option<&mut f64> {
        let t: Vec<&str> = self.tokens.iter().map(String::as_str).collect();
        match &mut self.source {
            Source::Bearing(b) => bearing_number(b, &t),
            Source::Model(m) => m.number_mut(&t),
        }
    }

    /// The model with `x` at the lens's pointer, checked as the reader checks a file with
    /// that number.
    ///
    /// # Errors
    /// The reader's error for the model with that value (at the field's pointer).
    pub fn model_at(&self, x: f64) -> Result<Model, HbError> {
        let mut at = self.clone();
        *at.slot().expect("resolved when the lens was made") = x;
        match &at.source {
            Source::Bearing(b) => bearing_model(b),
            Source::Model(m) => build(m, &|name: &str| {
                Err(format!("`{name}`: the lens's model has its files inlined"))
            }),
        }
    }
}
