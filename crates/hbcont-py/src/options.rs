//! Keyword arguments to typed requests: each job's keywords read off the dict by name and
//! type (numpy scalars and 0-d arrays as numbers, Python ints for floats, a tuple or list for
//! `at`), every unknown keyword refused with the job's list, and the requests checked by the
//! library exactly as on the command line.

use std::collections::BTreeSet;

use hbcont::jobs::branches::BranchesRequest;
use hbcont::jobs::chart::ChartRequest;
use hbcont::jobs::simulate::{Settings, SimulateRequest, SweepRequest};
use hbcont::jobs::solve::SolveRequest;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

/// The keywords of one call, read one by one; [`Keywords::finish`] refuses what is left.
pub struct Keywords<'py> {
    job: &'static str,
    dict: Bound<'py, PyDict>,
    known: Vec<&'static str>,
}

impl<'py> Keywords<'py> {
    /// The keywords `dict` of the job `job`.
    pub fn new(job: &'static str, dict: Option<Bound<'py, PyDict>>, py: Python<'py>) -> Self {
        Self {
            job,
            dict: dict.unwrap_or_else(|| PyDict::new(py)),
            known: Vec::new(),
        }
    }

    fn take(&mut self, key: &'static str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.known.push(key);
        match self.dict.get_item(key)? {
            Some(v) if v.is_none() => Ok(None),
            other => Ok(other),
        }
    }

    fn type_error(&self, key: &str, want: &str, v: &Bound<'py, PyAny>) -> PyErr {
        let ty = v
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        PyTypeError::new_err(format!(
            "{}(): `{key}` must be {want}, not {ty} ({})",
            self.job,
            v.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    }

    /// A number: a float, an int, a numpy scalar or 0-d array (anything with `__float__`
    /// but a bool or a string).
    pub fn float(&mut self, key: &'static str) -> PyResult<Option<f64>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        if v.is_instance_of::<PyBool>() || v.is_instance_of::<PyString>() {
            return Err(self.type_error(key, "a number", &v));
        }
        if let Ok(f) = v.cast::<PyFloat>() {
            return Ok(Some(f.value()));
        }
        if v.hasattr("__float__")? {
            return v
                .call_method0("__float__")
                .and_then(|f| f.extract::<f64>())
                .map(Some)
                .map_err(|_| self.type_error(key, "a number", &v));
        }
        Err(self.type_error(key, "a number", &v))
    }

    /// An integer >= 0: an int or a numpy integer (anything with `__index__`, not a bool).
    pub fn count(&mut self, key: &'static str) -> PyResult<Option<usize>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        if v.is_instance_of::<PyBool>()
            || !(v.is_instance_of::<PyInt>() || v.hasattr("__index__")?)
        {
            return Err(self.type_error(key, "an integer", &v));
        }
        let i: i128 = v
            .call_method0("__index__")
            .and_then(|i| i.extract())
            .map_err(|_| self.type_error(key, "an integer", &v))?;
        usize::try_from(i).map(Some).map_err(|_| {
            PyValueError::new_err(format!("invalid {key} {i}: must be an integer >= 0"))
        })
    }

    /// A flag: a bool (or a numpy bool).
    pub fn flag(&mut self, key: &'static str) -> PyResult<Option<bool>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        if v.is_instance_of::<PyBool>() || v.get_type().name()?.to_string() == "bool" {
            return v.is_truthy().map(Some);
        }
        Err(self.type_error(key, "True or False", &v))
    }

    /// A string.
    pub fn text(&mut self, key: &'static str) -> PyResult<Option<String>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        v.cast::<PyString>()
            .map(|s| Some(s.to_string()))
            .map_err(|_| self.type_error(key, "a string", &v))
    }

    /// A word of a closed set, parsed as the command line parses it.
    pub fn word<T>(&mut self, key: &'static str) -> PyResult<Option<T>>
    where
        T: std::str::FromStr,
        T::Err: std::fmt::Display,
    {
        match self.text(key)? {
            None => Ok(None),
            Some(s) => s.parse::<T>().map(Some).map_err(|e| {
                PyValueError::new_err(format!("invalid value '{s}' for `{key}`: {e}"))
            }),
        }
    }

    /// A sequence of numbers (a list, a tuple or a 1-d array).
    pub fn floats(&mut self, key: &'static str) -> PyResult<Option<Vec<f64>>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        if v.is_instance_of::<PyString>() {
            return Err(self.type_error(key, "a sequence of numbers", &v));
        }
        let mut out = Vec::new();
        for item in v
            .try_iter()
            .map_err(|_| self.type_error(key, "a sequence of numbers", &v))?
        {
            let item = item?;
            if item.is_instance_of::<PyBool>() || !item.hasattr("__float__")? {
                return Err(self.type_error(key, "a sequence of numbers", &v));
            }
            out.push(item.call_method0("__float__")?.extract::<f64>()?);
        }
        Ok(Some(out))
    }

    /// Refuses every keyword not read, naming the job's keywords.
    pub fn finish(self) -> PyResult<()> {
        let known: BTreeSet<&str> = self.known.iter().copied().collect();
        for key in self.dict.keys() {
            let key = key.to_string();
            if !known.contains(key.as_str()) {
                let mut names: Vec<&str> = known.iter().copied().collect();
                names.sort_unstable();
                return Err(PyTypeError::new_err(format!(
                    "{}() got an unexpected keyword argument `{key}`: its options are {}",
                    self.job,
                    names.join(", ")
                )));
            }
        }
        Ok(())
    }
}

/// `branches`' keywords as a request.
pub fn branches(mut k: Keywords<'_>) -> PyResult<BranchesRequest> {
    let d = BranchesRequest::default();
    let req = BranchesRequest {
        omega_min: k.float("omega_min")?,
        omega_max: k.float("omega_max")?,
        param: k.text("param")?,
        param_min: k.float("param_min")?,
        param_max: k.float("param_max")?,
        omega: k.float("omega")?,
        plot_dof: k.text("plot_dof")?,
        preset: k.word("preset")?.unwrap_or(d.preset),
        aft: k.word("aft")?,
        harmonics: k.count("harmonics")?,
        samples: k.count("samples")?,
        max_period: k.count("max_period")?.unwrap_or(d.max_period),
        cage_multipliers: k.flag("cage_multipliers")?.unwrap_or(d.cage_multipliers),
        zones: k.flag("zones")?.unwrap_or(d.zones),
        zone_samples: k.count("zone_samples")?,
        zone_resolution: k.float("zone_resolution")?,
    };
    k.finish()?;
    Ok(req)
}

/// `chart`'s keywords as a request.
pub fn chart(mut k: Keywords<'_>) -> PyResult<ChartRequest> {
    let (param, min, max) = (
        k.text("param")?,
        k.float("param_min")?,
        k.float("param_max")?,
    );
    let (Some(param), Some(min), Some(max)) = (param, min, max) else {
        return Err(PyTypeError::new_err(
            "chart() needs `param` (a JSON pointer), `param_min` and `param_max`",
        ));
    };
    let d = ChartRequest::new(&param, min, max);
    let req = ChartRequest {
        omega_min: k.float("omega_min")?,
        omega_max: k.float("omega_max")?,
        preset: k.word("preset")?.unwrap_or(d.preset),
        max_period: k.count("max_period")?.unwrap_or(d.max_period),
        at: k.floats("at")?.unwrap_or_default(),
        regions: k.count("regions")?.unwrap_or(d.regions),
        omega_levels: k.count("omega_levels")?.unwrap_or(d.omega_levels),
        ..d
    };
    k.finish()?;
    Ok(req)
}

/// `solve`'s keywords as a request.
pub fn solve(mut k: Keywords<'_>) -> PyResult<SolveRequest> {
    let Some(omega) = k.float("omega")? else {
        return Err(PyTypeError::new_err("solve() needs `omega` (rad/s)"));
    };
    let d = SolveRequest::new(omega);
    let req = SolveRequest {
        period: k.count("period")?.unwrap_or(d.period),
        preset: k.word("preset")?.unwrap_or(d.preset),
        harmonics: k.count("harmonics")?,
        samples: k.count("samples")?,
        aft: k.word("aft")?,
        cage_multipliers: k.flag("cage_multipliers")?.unwrap_or(d.cage_multipliers),
        ..d
    };
    k.finish()?;
    Ok(req)
}

/// The time domain's shared statistics keywords over `d`.
fn stats(k: &mut Keywords<'_>, d: Settings) -> PyResult<Settings> {
    Ok(Settings {
        steps_per_period: k.count("steps_per_period")?.unwrap_or(d.steps_per_period),
        transient: k.count("transient")?.unwrap_or(d.transient),
        periods: k.count("periods")?.unwrap_or(d.periods),
        max_periods: k.count("max_periods")?.unwrap_or(d.max_periods),
        lyapunov_absolute: k.float("lyapunov_error")?.unwrap_or(d.lyapunov_absolute),
        lyapunov_relative: k.float("lyapunov_relative")?.unwrap_or(d.lyapunov_relative),
        spectrum: d.spectrum,
        max_transient: k.count("max_transient")?.unwrap_or(d.max_transient),
        max_motion_period: k.count("max_motion_period")?.unwrap_or(d.max_motion_period),
    })
}

/// `simulate`'s keywords as a request.
pub fn simulate(mut k: Keywords<'_>) -> PyResult<SimulateRequest> {
    let Some(omega) = k.float("omega")? else {
        return Err(PyTypeError::new_err("simulate() needs `omega` (rad/s)"));
    };
    let mut settings = stats(&mut k, Settings::SIMULATE)?;
    settings.spectrum = k.flag("spectrum")?.unwrap_or(false);
    k.finish()?;
    Ok(SimulateRequest { omega, settings })
}

/// `sweep`'s keywords as a request.
pub fn sweep(mut k: Keywords<'_>) -> PyResult<SweepRequest> {
    let d = SweepRequest::DEFAULT;
    let req = SweepRequest {
        omega_min: k.float("omega_min")?.unwrap_or(d.omega_min),
        omega_max: k.float("omega_max")?.unwrap_or(d.omega_max),
        step: k.float("step")?.unwrap_or(d.step),
        settings: stats(&mut k, d.settings)?,
    };
    k.finish()?;
    Ok(req)
}
