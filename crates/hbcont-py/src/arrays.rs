//! The results' fields for the Python result objects, built from the documents' own structs
//! (the numbers the files hold, not their text): numbers as numpy arrays, made from one
//! buffer each (`numpy.frombuffer` on a `bytearray`, so writable and without a copy), names
//! and small records as Python objects.

use hbcont::wire::{
    BranchJson, ChartJson, ComplexJson, DiagramJson, Named, Num, PointJson, SimulationJson,
    SpecialJson, SweepJson, SweepPoint,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyByteArray, PyDict, PyList};

static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

fn numpy(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    NUMPY
        .get_or_try_init(py, || py.import("numpy").map(Bound::unbind))
        .map(|m| m.bind(py))
}

/// A numpy array of `dtype` over `bytes` (native order), of `shape` when given.
fn array<'py>(
    py: Python<'py>,
    bytes: &[u8],
    dtype: &str,
    shape: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let buffer = PyByteArray::new(py, bytes);
    let a = numpy(py)?.call_method1("frombuffer", (buffer, dtype))?;
    match shape {
        Some(s) => a.call_method1("reshape", (s,)),
        None => Ok(a),
    }
}

/// A float64 array.
pub fn floats<'py>(
    py: Python<'py>,
    v: impl IntoIterator<Item = f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let bytes: Vec<u8> = v.into_iter().flat_map(f64::to_ne_bytes).collect();
    array(py, &bytes, "f8", None)
}

/// A complex128 array of `rows x cols` (or 1-d when `cols` is `None`).
fn complexes<'py>(
    py: Python<'py>,
    v: impl IntoIterator<Item = (f64, f64)>,
    shape: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let bytes: Vec<u8> = v
        .into_iter()
        .flat_map(|(re, im)| re.to_ne_bytes().into_iter().chain(im.to_ne_bytes()))
        .collect();
    array(py, &bytes, "c16", shape)
}

fn bools<'py>(py: Python<'py>, v: impl IntoIterator<Item = bool>) -> PyResult<Bound<'py, PyAny>> {
    let bytes: Vec<u8> = v.into_iter().map(u8::from).collect();
    array(py, &bytes, "?", None)
}

fn ints<'py>(py: Python<'py>, v: impl IntoIterator<Item = usize>) -> PyResult<Bound<'py, PyAny>> {
    let bytes: Vec<u8> = v
        .into_iter()
        .flat_map(|i| (i as i64).to_ne_bytes())
        .collect();
    array(py, &bytes, "i8", None)
}

fn complex(c: &ComplexJson) -> (f64, f64) {
    (c.re.0, c.im.0)
}

/// Any serialisable record as plain Python objects (dicts, lists, numbers, strings), the
/// way `json.loads` would give it.
pub fn plain<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    value_to_py(py, &value)
}

fn value_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (_, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| value_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, value_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn named_floats<'py>(py: Python<'py>, n: &Named<Num>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in &n.0 {
        d.set_item(k, v.0)?;
    }
    Ok(d)
}

/// One orbit: `omega`, `parameter`, `period`, `dofs`, `mean`, `cos`, `sin` (per dof, arrays),
/// `peak`, `amplitude`, `multipliers` (complex array), `leading_modulus`, `stable`,
/// `error_estimate` (a dict or `None`).
pub fn orbit<'py>(py: Python<'py>, p: &PointJson) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("omega", p.omega.0)?;
    d.set_item("parameter", p.parameter.0)?;
    d.set_item("period", p.period)?;
    let names: Vec<&str> = p.dofs.0.iter().map(|(n, _)| n.as_str()).collect();
    d.set_item("dofs", names)?;
    let (mean, cos, sin) = (PyDict::new(py), PyDict::new(py), PyDict::new(py));
    for (name, s) in &p.dofs.0 {
        mean.set_item(name, s.mean.0)?;
        cos.set_item(name, floats(py, s.cos.iter().map(|x| x.0))?)?;
        sin.set_item(name, floats(py, s.sin.iter().map(|x| x.0))?)?;
    }
    d.set_item("mean", mean)?;
    d.set_item("cos", cos)?;
    d.set_item("sin", sin)?;
    d.set_item("peak", named_floats(py, &p.peak)?)?;
    d.set_item("amplitude", named_floats(py, &p.amplitude)?)?;
    d.set_item(
        "multipliers",
        complexes(py, p.multipliers.iter().map(complex), None)?,
    )?;
    d.set_item("leading_modulus", p.leading_modulus.0)?;
    d.set_item("stable", p.stable)?;
    match &p.error_estimate {
        Some(e) => d.set_item("error_estimate", plain(py, e)?)?,
        None => d.set_item("error_estimate", py.None())?,
    }
    Ok(d)
}

/// One branch: `id`, `period`, `termination`, arrays over its points (`omega`,
/// `parameter`, `peak[d]`, `amplitude[d]`, `multipliers` points x most multipliers, padded
/// with NaN where a point has fewer, `leading_modulus`, `stable`), and `points` (orbits).
pub fn branch<'py>(py: Python<'py>, b: &BranchJson) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &b.id)?;
    d.set_item("period", b.period)?;
    d.set_item("termination", &b.termination)?;
    let pts = &b.points;
    d.set_item("omega", floats(py, pts.iter().map(|p| p.omega.0))?)?;
    d.set_item("parameter", floats(py, pts.iter().map(|p| p.parameter.0))?)?;
    let names: Vec<&String> = pts
        .first()
        .map(|p| p.peak.0.iter().map(|(n, _)| n).collect())
        .unwrap_or_default();
    for (key, of) in [
        (
            "peak",
            (|p: &PointJson| &p.peak) as fn(&PointJson) -> &Named<Num>,
        ),
        ("amplitude", |p: &PointJson| &p.amplitude),
    ] {
        let per = PyDict::new(py);
        for (i, name) in names.iter().enumerate() {
            per.set_item(name, floats(py, pts.iter().map(|p| of(p).0[i].1 .0))?)?;
        }
        d.set_item(key, per)?;
    }
    let cols = pts.iter().map(|p| p.multipliers.len()).max().unwrap_or(0);
    let padded = pts.iter().flat_map(|p| {
        (0..cols).map(move |j| p.multipliers.get(j).map_or((f64::NAN, f64::NAN), complex))
    });
    d.set_item(
        "multipliers",
        complexes(py, padded, Some((pts.len(), cols)))?,
    )?;
    d.set_item(
        "leading_modulus",
        floats(py, pts.iter().map(|p| p.leading_modulus.0))?,
    )?;
    d.set_item("stable", bools(py, pts.iter().map(|p| p.stable))?)?;
    let orbits = pts
        .iter()
        .map(|p| orbit(py, p))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("points", PyList::new(py, orbits)?)?;
    Ok(d)
}

fn special<'py>(py: Python<'py>, s: &SpecialJson) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &s.id)?;
    d.set_item("kind", s.kind)?;
    d.set_item("branch", &s.branch)?;
    d.set_item("omega", s.omega.0)?;
    d.set_item("parameter", s.parameter.0)?;
    d.set_item("parameter_error", s.parameter_error.map(|e| e.0))?;
    let (re, im) = complex(&s.multiplier);
    d.set_item(
        "multiplier",
        pyo3::types::PyComplex::from_doubles(py, re, im),
    )?;
    d.set_item("peak", named_floats(py, &s.peak)?)?;
    d.set_item("child", &s.child)?;
    d.set_item("json", plain(py, s)?)?;
    Ok(d)
}

/// A diagram: `branches` (id -> branch, in the file's order), `special_points`, `complete`,
/// `problems`, `zones`, `settings`.
pub fn diagram<'py>(
    py: Python<'py>,
    diagram: &DiagramJson,
    branches: &[BranchJson],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let bs = PyDict::new(py);
    for b in branches {
        bs.set_item(&b.id, branch(py, b)?)?;
    }
    d.set_item("branches", bs)?;
    let specials = diagram
        .special_points
        .iter()
        .map(|s| special(py, s))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("special_points", PyList::new(py, specials)?)?;
    d.set_item("complete", diagram.complete)?;
    d.set_item("problems", plain(py, &diagram.problems)?)?;
    d.set_item("zones", plain(py, &diagram.zones)?)?;
    d.set_item("settings", plain(py, &diagram.settings)?)?;
    d.set_item("notes", &diagram.notes)?;
    Ok(d)
}

/// A time-domain run: `omega`, `motion`, `lyapunov`, `lyapunov_error`, `lyapunov_monodromy`,
/// `settled`, `transient_periods`, `dofs`, `poincare` (points x 2n), the spectrum's arrays.
pub fn simulation<'py>(py: Python<'py>, s: &SimulationJson) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("omega", s.omega.0)?;
    d.set_item("motion", &s.motion)?;
    d.set_item("lyapunov", s.lyapunov.0)?;
    d.set_item("lyapunov_error", s.lyapunov_error.map(|e| e.0))?;
    d.set_item("lyapunov_monodromy", s.lyapunov_monodromy.map(|e| e.0))?;
    d.set_item("settled", s.settled)?;
    d.set_item("transient_periods", s.transient_periods)?;
    let dofs: Vec<&String> = s
        .poincare
        .first()
        .map(|p| p.q.0.iter().map(|(n, _)| n).collect())
        .unwrap_or_default();
    let n = dofs.len();
    d.set_item("dofs", dofs)?;
    let values = s
        .poincare
        .iter()
        .flat_map(|p| p.q.0.iter().chain(&p.qd.0).map(|(_, v)| v.0));
    let poincare = floats(py, values)?.call_method1("reshape", ((s.poincare.len(), 2 * n),))?;
    d.set_item("poincare", poincare)?;
    d.set_item(
        "spectrum_frequency",
        floats(py, s.spectrum_frequency.iter().map(|x| x.0))?,
    )?;
    d.set_item(
        "spectrum_amplitude",
        floats(py, s.spectrum_amplitude.iter().map(|x| x.0))?,
    )?;
    Ok(d)
}

fn direction<'py>(py: Python<'py>, pts: &[SweepPoint]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("omega", floats(py, pts.iter().map(|p| p.omega.0))?)?;
    d.set_item("lyapunov", floats(py, pts.iter().map(|p| p.lyapunov.0))?)?;
    d.set_item(
        "lyapunov_error",
        floats(
            py,
            pts.iter()
                .map(|p| p.lyapunov_error.map_or(f64::NAN, |e| e.0)),
        )?,
    )?;
    d.set_item("settled", bools(py, pts.iter().map(|p| p.settled))?)?;
    d.set_item(
        "transient_periods",
        ints(py, pts.iter().map(|p| p.transient_periods))?,
    )?;
    let motion: Vec<&String> = pts.iter().map(|p| &p.motion).collect();
    d.set_item("motion", motion)?;
    let x = pts
        .iter()
        .map(|p| floats(py, p.x.iter().map(|v| v.0)))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("x", PyList::new(py, x)?)?;
    Ok(d)
}

/// A sweep: `up` and `down`.
pub fn sweep<'py>(py: Python<'py>, s: &SweepJson) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("up", direction(py, &s.up)?)?;
    d.set_item("down", direction(py, &s.down)?)?;
    Ok(d)
}

/// A chart: `parameter`, `value`, `curves` (id -> curve with arrays along it), `codim2`.
pub fn chart<'py>(py: Python<'py>, c: &ChartJson) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("parameter", &c.parameter)?;
    d.set_item("value", c.value.0)?;
    let curves = PyDict::new(py);
    for k in &c.curves {
        let e = PyDict::new(py);
        e.set_item("id", &k.id)?;
        e.set_item("kind", k.kind)?;
        e.set_item("period", k.period)?;
        e.set_item("through", &k.through)?;
        e.set_item("start", (k.start.parameter.0, k.start.omega.0))?;
        e.set_item("omega", floats(py, k.points.iter().map(|p| p.omega.0))?)?;
        e.set_item(
            "parameter",
            floats(py, k.points.iter().map(|p| p.parameter.0))?,
        )?;
        e.set_item(
            "multiplier",
            complexes(py, k.points.iter().map(|p| complex(&p.multiplier)), None)?,
        )?;
        e.set_item("ends", k.ends.to_vec())?;
        e.set_item("at_omega", floats(py, k.at.iter().map(|p| p.omega.0))?)?;
        e.set_item(
            "at_parameter",
            floats(py, k.at.iter().map(|p| p.parameter.0))?,
        )?;
        e.set_item("json", plain(py, k)?)?;
        curves.set_item(&k.id, e)?;
    }
    d.set_item("curves", curves)?;
    d.set_item("codim2", plain(py, &c.codim2)?)?;
    Ok(d)
}
