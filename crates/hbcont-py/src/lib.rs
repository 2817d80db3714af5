//! `hbcont._hbcont`: the Python extension module. It runs the command line's own jobs
//! (`hbcont::cmd`) on options parsed by the command line's own parser, so that the documents it
//! returns are the files the CLI writes, byte for byte, and a bad option gets the CLI's message.
//! The pure-Python package (`python/hbcont`) turns them into result objects with numpy arrays.
//!
//! The GIL is released while a job runs; the progress callback, when given, reacquires it.

use std::path::{Path, PathBuf};

use clap::Parser;
use hbcont::cmd::branches::BranchesArgs;
use hbcont::cmd::simulate::{SimulateArgs, SweepArgs};
use hbcont::cmd::solve::SolveArgs;
use hbcont::error::{Error, Kind, Result};
use hbcont::io::{model_from_text, read_model, Loaded};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

#[derive(Parser)]
#[command(name = "branches")]
struct Branches {
    #[command(flatten)]
    args: BranchesArgs,
}

#[derive(Parser)]
#[command(name = "chart")]
struct Chart {
    #[command(flatten)]
    args: hbcont::cmd::chart::ChartArgs,
}

#[derive(Parser)]
#[command(name = "solve")]
struct Solve {
    #[command(flatten)]
    args: SolveArgs,
}

#[derive(Parser)]
#[command(name = "simulate")]
struct Simulate {
    #[command(flatten)]
    args: SimulateArgs,
}

#[derive(Parser)]
#[command(name = "sweep")]
struct Sweep {
    #[command(flatten)]
    args: SweepArgs,
}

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

/// The options as the command line parses them; a bad one is a `ValueError` with clap's
/// message (its first line, as the CLI prints it).
fn parse<T: Parser>(command: &str, argv: &[String]) -> PyResult<T> {
    T::try_parse_from(std::iter::once(command.to_string()).chain(argv.iter().cloned())).map_err(
        |e| {
            let text = e.to_string();
            let first = text
                .lines()
                .next()
                .unwrap_or("")
                .trim_start_matches("error: ");
            PyValueError::new_err(first.to_string())
        },
    )
}

/// The model: from `(text, base folder, label)` when given in memory, else the file at
/// `config` as the CLI reads it.
fn load(model: Option<(String, String, String)>, config: &Path) -> Result<Loaded> {
    match model {
        Some((text, base, label)) => model_from_text(&text, Path::new(&base), &label),
        None => read_model(config),
    }
}

/// Calls the Python progress callback (if any) with `args`, holding the GIL for the call; an
/// exception in it is printed and otherwise ignored (it must not abort the job half-way).
fn report<A>(progress: &Option<Py<PyAny>>, args: A)
where
    A: for<'py> pyo3::call::PyCallArgs<'py>,
{
    if let Some(cb) = progress {
        Python::attach(|py| {
            if let Err(e) = cb.call1(py, args) {
                e.print(py);
            }
        });
    }
}

/// Runs one job of the command line and returns its documents as `(file name, JSON text)`.
///
/// * `command`: `branches`, `chart`, `solve`, `simulate` or `sweep`.
/// * `argv`: the command's options, as on the command line (`["--omega", "500"]`).
/// * `model`: `(text, base folder for Matrix Market files, label)` for a model given in
///   memory (the label stands for the file name in messages and in `diagram.json`); `None`
///   reads `--model` (default `data/bearing.json`) as the CLI does.
/// * `progress`: called as `progress(branch_id, parameter)` (branches), `progress(curve_id,
///   parameter, omega)` (chart) or `progress(done, total)` (sweep).
///
/// Raises `ValueError` for bad input (the CLI's message), `ConvergenceError` for a numerical
/// failure.
#[pyfunction]
#[pyo3(signature = (command, argv, model=None, progress=None))]
fn run(
    py: Python<'_>,
    command: &str,
    argv: Vec<String>,
    model: Option<(String, String, String)>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Vec<(String, String)>> {
    let text = |bytes: Vec<u8>| String::from_utf8(bytes).expect("JSON is UTF-8");
    match command {
        "branches" => {
            let mut args = parse::<Branches>(command, &argv)?.args;
            py.detach(|| {
                let label = model.as_ref().map(|m| m.2.clone());
                let loaded = load(model, &args.config)?;
                if let Some(l) = label {
                    args.config = PathBuf::from(l);
                }
                let out = hbcont::cmd::branches::outputs(&args, loaded, &mut |id, w| {
                    report(&progress, (id.to_string(), w))
                })?;
                Ok(out
                    .files
                    .into_iter()
                    .map(|(p, b)| {
                        let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
                        (name.unwrap_or_default(), text(b))
                    })
                    .collect())
            })
            .map_err(to_py)
        }
        "chart" => {
            let mut args = parse::<Chart>(command, &argv)?.args;
            py.detach(|| {
                let label = model.as_ref().map(|m| m.2.clone());
                let loaded = load(model, &args.config)?;
                if let Some(l) = label {
                    args.config = PathBuf::from(l);
                }
                let req = hbcont::cmd::chart::request(&args, loaded)?;
                let c = hbcont::jobs::chart::chart(req, &mut |id, p, w| {
                    report(&progress, (id.to_string(), p, w))
                })?;
                Ok(vec![(
                    "chart.json".to_string(),
                    text(hbcont::cmd::chart::document(&args, &c)?),
                )])
            })
            .map_err(to_py)
        }
        "solve" => {
            let args = parse::<Solve>(command, &argv)?.args;
            py.detach(|| {
                let loaded = load(model, &args.config)?;
                let preset = hbcont::cmd::solve::check(&args, &loaded)?;
                let s = hbcont::cmd::solve::solution(&args, loaded.model, preset)?;
                Ok(vec![("point.json".to_string(), s.json()?)])
            })
            .map_err(to_py)
        }
        "simulate" => {
            let args = parse::<Simulate>(command, &argv)?.args;
            py.detach(|| {
                let loaded = load(model, &args.config)?;
                hbcont::cmd::simulate::check_args(&args, &loaded)?;
                let s = hbcont::cmd::simulate::simulation(&args, &loaded.model)?;
                Ok(vec![(
                    "simulation.json".to_string(),
                    text(hbcont::io::to_json(&s.json)?),
                )])
            })
            .map_err(to_py)
        }
        "sweep" => {
            let args = parse::<Sweep>(command, &argv)?.args;
            py.detach(|| {
                let loaded = load(model, &args.config)?;
                let up = hbcont::cmd::simulate::check_sweep(&args, &loaded.model)?;
                let total = 2 * up.len();
                let done = std::sync::atomic::AtomicUsize::new(0);
                let step = || {
                    let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    report(&progress, (k, total));
                };
                let s = hbcont::cmd::simulate::sweep_of(&args, &loaded.model, up, &step)?;
                Ok(vec![(
                    "sweep.json".to_string(),
                    text(hbcont::io::to_json(&s.json)?),
                )])
            })
            .map_err(to_py)
        }
        other => Err(PyValueError::new_err(format!(
            "unknown job `{other}`: must be branches, chart, solve, simulate or sweep"
        ))),
    }
}

/// Reads and checks a model given as `(text, base folder, label)`; raises `ValueError` naming
/// the JSON pointer of a bad field, as the CLI does.
#[pyfunction]
fn check_model(py: Python<'_>, text: String, base: String, label: String) -> PyResult<()> {
    py.detach(|| model_from_text(&text, Path::new(&base), &label).map(|_| ()))
        .map_err(to_py)
}

/// The extension module.
#[pymodule]
fn _hbcont(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(check_model, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The default bearing of the command line (`data/bearing.json`), for runs outside the
    // workspace: the same model under the same name, so the same files.
    m.add("DEFAULT_MODEL", hbcont::io::DEFAULT_MODEL)?;
    m.add("DEFAULT_MODEL_LABEL", hbcont::io::DEFAULT_CONFIG)?;
    Ok(())
}
