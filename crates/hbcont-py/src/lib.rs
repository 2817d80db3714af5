//! `hbcont._hbcont`: the Python extension module, bound to the `hbcont` library directly.
//!
//! A job's keyword arguments become its typed request here ([`options`]), checked by the
//! library as on the command line; the job runs with the GIL released; its result comes back
//! as the documents the command line writes (byte for byte, for `.to_json()`) beside the
//! fields of the Python result objects, numbers as numpy arrays built from the documents'
//! structs ([`arrays`]). Exceptions are chosen by the error's kind.
//!
//! The progress callback, when given, reacquires the GIL for each call.

mod arrays;
mod options;

use std::path::Path;
use std::sync::Mutex;

use hbcont::error::{Error, Kind, Result};
use hbcont::io::{model_from_text, Loaded};
use hbcont::wire::{
    chart_json, diagram_documents, files_of, point_document, to_json, PointJson, SimulationJson,
    SweepJson,
};
use options::Keywords;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The Python exception of an error, by its kind, with the CLI's message: a numerical failure
/// is `hbcont.ConvergenceError`, a plain Python class (so it pickles to and from worker
/// processes); bad input `ValueError`; a file that cannot be read or written `OSError`.
fn to_py(e: Error) -> PyErr {
    let message = e.message().to_string();
    match e.kind() {
        Kind::Numerics => Python::attach(|py| {
            match py
                .import("hbcont._errors")
                .and_then(|m| m.getattr("ConvergenceError"))
            {
                Ok(class) => PyErr::from_type(class.cast_into().expect("a class"), message),
                Err(_) => PyRuntimeError::new_err(message),
            }
        }),
        Kind::Io => PyOSError::new_err(message),
        Kind::Input => PyValueError::new_err(message),
    }
}

/// The unwinding payload of a job interrupted from Python (Ctrl-C, or a progress callback
/// that raised `KeyboardInterrupt`).
struct Interrupted;

/// What a running job shares with the Python thread that waits for it: the Python progress
/// callback, and the exception of an interruption once there is one.
struct Control {
    progress: Option<Py<PyAny>>,
    interrupt: Mutex<Option<PyErr>>,
}

impl Control {
    fn new(progress: Option<Py<PyAny>>) -> Self {
        Self {
            progress,
            interrupt: Mutex::new(None),
        }
    }

    /// Reports progress (from any of the job's threads): calls the Python callback, if any,
    /// holding the GIL for the call; an interruption (Ctrl-C, seen by the waiting thread, or
    /// `KeyboardInterrupt` from the callback) unwinds the job from here. Any other exception
    /// in the callback is printed and otherwise ignored (it must not abort the job half-way).
    fn report<A>(&self, args: A)
    where
        A: for<'py> pyo3::call::PyCallArgs<'py>,
    {
        if let Some(cb) = &self.progress {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, args) {
                    if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) {
                        self.interrupt_with(e);
                    } else {
                        e.print(py);
                    }
                }
            });
        }
        if self.interrupted() {
            std::panic::panic_any(Interrupted);
        }
    }

    fn interrupt_with(&self, e: PyErr) {
        let mut slot = self.interrupt.lock().unwrap_or_else(|p| p.into_inner());
        slot.get_or_insert(e);
    }

    fn interrupted(&self) -> bool {
        self.interrupt.lock().map(|s| s.is_some()).unwrap_or(true)
    }
}

/// Runs `job` on a thread of its own, the GIL released, while this (Python's) thread checks
/// for signals every 20 ms: Ctrl-C interrupts the job at its next progress report (its
/// threads unwind and end; the jobs write no files) and raises `KeyboardInterrupt` here, as
/// does a progress callback that raises it.
fn run_job<T: Send>(
    py: Python<'_>,
    control: &Control,
    job: impl FnOnce() -> Result<T> + Send,
) -> PyResult<T> {
    let outcome = py.detach(|| {
        std::thread::scope(|s| {
            let waiter = std::thread::current();
            let worker = s.spawn(move || {
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                waiter.unpark();
                r
            });
            while !worker.is_finished() {
                std::thread::park_timeout(std::time::Duration::from_millis(20));
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    control.interrupt_with(e);
                }
            }
            worker.join().unwrap_or_else(|p| Err(p))
        })
    });
    let interrupt = control
        .interrupt
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take();
    match (outcome, interrupt) {
        (_, Some(e)) => Err(e),
        (Ok(r), None) => r.map_err(to_py),
        (Err(payload), None) => std::panic::resume_unwind(payload),
    }
}

/// A model read and checked once, kept parsed for every job run on it.
#[pyclass(module = "hbcont._hbcont", frozen)]
struct LoadedModel {
    loaded: Loaded,
}

#[pymethods]
impl LoadedModel {
    /// The number of degrees of freedom.
    #[getter]
    fn ndof(&self) -> usize {
        self.loaded.model.dofs.len()
    }

    /// The names of the degrees of freedom.
    #[getter]
    fn dofs(&self) -> Vec<String> {
        self.loaded.model.dofs.clone()
    }
}

/// Reads and checks a model given as `(text, base folder, label)` (the label names it in
/// messages and in `diagram.json`); raises `ValueError` naming the JSON pointer of a bad
/// field, as the CLI does.
#[pyfunction]
fn load(py: Python<'_>, text: String, base: String, label: String) -> PyResult<LoadedModel> {
    py.detach(|| model_from_text(&text, Path::new(&base), &label))
        .map(|loaded| LoadedModel { loaded })
        .map_err(to_py)
}

fn utf8(bytes: Vec<u8>) -> String {
    String::from_utf8(bytes).expect("JSON is UTF-8")
}

/// `branches`: the documents as `(file name, JSON text)` and the diagram's fields.
#[pyfunction]
#[pyo3(signature = (model, options=None, progress=None))]
fn branches<'py>(
    py: Python<'py>,
    model: &LoadedModel,
    options: Option<Bound<'py, PyDict>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Vec<(String, String)>, Bound<'py, PyDict>)> {
    let req = options::branches(Keywords::new("branches", options, py))?;
    let loaded = model.loaded.clone();
    let control = Control::new(progress);
    let (files, diagram, branches) = run_job(py, &control, || {
        let c = hbcont::jobs::branches::branches(&req, loaded, &mut |id, w| {
            control.report((id.to_string(), w))
        })?;
        let zones = hbcont::jobs::branches::zones_of(&c)?;
        let (diagram, branches) = diagram_documents(&c, &zones);
        let files = files_of(&diagram, &branches)?;
        Ok((files, diagram, branches))
    })?;
    let files = files.into_iter().map(|(n, b)| (n, utf8(b))).collect();
    Ok((files, arrays::diagram(py, &diagram, &branches)?))
}

/// `chart`: `chart.json` and the chart's fields.
#[pyfunction]
#[pyo3(signature = (model, options=None, progress=None))]
fn chart<'py>(
    py: Python<'py>,
    model: &LoadedModel,
    options: Option<Bound<'py, PyDict>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let req = options::chart(Keywords::new("chart", options, py))?;
    let loaded = model.loaded.clone();
    let control = Control::new(progress);
    let (text, doc) = run_job(py, &control, || {
        let c = hbcont::jobs::chart::chart(req.plan(loaded)?, &mut |id, p, w| {
            control.report((id.to_string(), p, w))
        })?;
        let doc = chart_json(&c);
        Ok((utf8(to_json(&doc)?), doc))
    })?;
    Ok((text, arrays::chart(py, &doc)?))
}

/// `solve`: the point as `solve --json` prints it, and the orbit's fields.
#[pyfunction]
#[pyo3(signature = (model, options=None))]
fn solve<'py>(
    py: Python<'py>,
    model: &LoadedModel,
    options: Option<Bound<'py, PyDict>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let req = options::solve(Keywords::new("solve", options, py))?;
    // One orbit reports no progress to interrupt at: it runs on this thread.
    let (text, point) = py
        .detach(|| -> Result<_> {
            let solved = hbcont::jobs::solve::solve(&req.plan(model.loaded.model.clone())?)?;
            Ok((point_document(&solved)?, PointJson::from(&solved)))
        })
        .map_err(to_py)?;
    Ok((text, arrays::orbit(py, &point)?))
}

/// `simulate`: the `hbcont.simulation` document and its fields.
#[pyfunction]
#[pyo3(signature = (model, options=None))]
fn simulate<'py>(
    py: Python<'py>,
    model: &LoadedModel,
    options: Option<Bound<'py, PyDict>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let req = options::simulate(Keywords::new("simulate", options, py))?;
    let (text, doc) = py
        .detach(|| -> Result<_> {
            let m = &model.loaded.model;
            req.check(m)?;
            let s = hbcont::jobs::simulate::simulate(m, req.omega, req.settings)?;
            let doc = SimulationJson::from(&s);
            Ok((utf8(to_json(&doc)?), doc))
        })
        .map_err(to_py)?;
    Ok((text, arrays::simulation(py, &doc)?))
}

/// `sweep`: the `hbcont.sweep` document and its fields; `progress(done, total)` per speed.
#[pyfunction]
#[pyo3(signature = (model, options=None, progress=None))]
fn sweep<'py>(
    py: Python<'py>,
    model: &LoadedModel,
    options: Option<Bound<'py, PyDict>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let req = options::sweep(Keywords::new("sweep", options, py))?;
    let control = Control::new(progress);
    let (text, doc) = run_job(py, &control, || {
        let m = &model.loaded.model;
        let up = req.speeds(m)?;
        let total = 2 * up.len();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let step = || {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            control.report((k, total));
        };
        let both = hbcont::jobs::simulate::sweep_both(&req, m, &up, &step)?;
        let doc = SweepJson::from(&both);
        Ok((utf8(to_json(&doc)?), doc))
    })?;
    Ok((text, arrays::sweep(py, &doc)?))
}

/// The extension module.
#[pymodule]
fn _hbcont(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // An interruption unwinds a job without the panic message (this module's own hook).
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if info.payload().downcast_ref::<Interrupted>().is_none() {
            default(info);
        }
    }));
    m.add_class::<LoadedModel>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(branches, m)?)?;
    m.add_function(wrap_pyfunction!(chart, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The default bearing of the command line (`data/bearing.json`), for runs outside the
    // workspace: the same model under the same name, so the same files.
    m.add("DEFAULT_MODEL", hbcont::io::DEFAULT_MODEL)?;
    m.add("DEFAULT_MODEL_LABEL", hbcont::io::DEFAULT_CONFIG)?;
    Ok(())
}
