"""The jobs: ``solve``, ``branches``, ``simulate``, ``sweep``.

Each runs the command line's own job in Rust with the GIL released. The keyword arguments,
named like the command line's flags (``omega_min=500`` is ``--omega-min 500``), become the
job's typed request in Rust (numbers may be numpy scalars), so each option means, defaults
and is checked exactly as there: a bad value raises ``ValueError`` with the CLI's message, an
unknown keyword ``TypeError`` with the job's list.
"""

from __future__ import annotations

import warnings
from typing import Any, Callable, Optional

from . import _hbcont
from ._model import Model
from ._results import Chart, Diagram, Orbit, Simulation, Sweep

Progress = Optional[Callable[..., Any]]


#: Options of the command line that write files or print; the Python jobs return documents.
_NOT_HERE = {"out", "plot", "json", "no_plots", "model", "config"}


def _options(options: dict) -> dict:
    here = sorted(_NOT_HERE & set(options))
    if here:
        raise ValueError(
            f"option `{here[0]}` is the command line's: the Python jobs write no files (use "
            "`.to_json()` or `.files()`) and take the model as their first argument"
        )
    return options


def _model(model: Optional[Model]) -> Model:
    if model is None:
        return Model()
    if not isinstance(model, Model):
        model = Model(model)
    return model


def _bar(progress: Progress, total: Optional[int] = None) -> tuple:
    """The progress callback: the user's, or a tqdm bar when tqdm is installed and
    ``progress=True``; returns the callback and a closer."""
    if progress is not True:
        return progress, lambda: None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None, lambda: None
    bar = tqdm(total=total, leave=False)
    if total is None:

        def update(branch: str, parameter: float) -> None:
            bar.set_description(branch, refresh=False)
            bar.set_postfix_str(f"{parameter:.4f}", refresh=False)
            bar.update(1)

    else:

        def update(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            bar.refresh()

    return update, bar.close


def solve(model: Optional[Model] = None, *, omega: float, **options: Any) -> Orbit:
    """One periodic orbit at the speed ``omega`` (``hbcont solve``): ``period`` (1 or 2),
    ``preset`` (``"converged"`` or ``"paper"``), ``harmonics``, ``samples``,
    ``cage_multipliers``. Raises ``ConvergenceError`` when Newton fails (with its numbers)."""
    m = _model(model)
    text, fields = _hbcont.solve(m._handle(), _options({"omega": omega, **options}))
    return Orbit(text, fields)


def branches(
    model: Optional[Model] = None, *, progress: Progress = None, **options: Any
) -> Diagram:
    """The bifurcation diagram (``hbcont branches``): period-1 and period-2 branches,
    stability at every point, fold, PD and NS points located. Options as the CLI's:
    ``omega_min``, ``omega_max``, ``param`` (a JSON pointer) with ``param_min``, ``param_max``
    and ``omega``, ``preset``, ``max_period``, ``cage_multipliers``, ``zones``,
    ``zone_samples``, ``zone_resolution``.

    ``progress``: a callable ``progress(branch_id, parameter)``, or ``True`` for a tqdm bar.
    An incomplete diagram (``diagram.complete`` false) is returned with a warning that lists
    its problems (the CLI exits non-zero after writing it when period 1 has a gap).
    """
    m = _model(model)
    callback, close = _bar(progress)
    try:
        files, fields = _hbcont.branches(m._handle(), _options(options), callback)
    finally:
        close()
    d = Diagram(dict(files), fields)
    if not d.complete:
        warnings.warn(
            "incomplete diagram: " + "; ".join(p["reason"] for p in d.problems),
            RuntimeWarning,
            stacklevel=2,
        )
    return d


def simulate(model: Optional[Model] = None, *, omega: float, **options: Any) -> Simulation:
    """A time-domain run at ``omega`` (``hbcont simulate``): Poincare points, the class of
    motion, the largest Lyapunov exponent with its error. Options: ``periods``,
    ``max_periods``, ``transient``, ``steps_per_period``, ``lyapunov_error``,
    ``lyapunov_relative``, ``max_transient``, ``max_motion_period``, ``spectrum``."""
    m = _model(model)
    text, fields = _hbcont.simulate(m._handle(), _options({"omega": omega, **options}))
    return Simulation(text, fields)


def sweep(model: Optional[Model] = None, *, progress: Progress = None, **options: Any) -> Sweep:
    """The brute-force sweep up and down (``hbcont sweep``): ``omega_min``,
    ``omega_max``, ``step``, ``transient``, ``periods``, ``max_periods``, ...
    ``progress``: ``progress(done, total)`` per speed, or ``True`` for a tqdm bar."""
    m = _model(model)
    callback, close = _bar(progress, total=0)
    try:
        text, fields = _hbcont.sweep(m._handle(), _options(options), callback)
    finally:
        close()
    return Sweep(text, fields)


def chart(
    model: Optional[Model] = None,
    *,
    param: str,
    param_min: float,
    param_max: float,
    progress: Progress = None,
    **options: Any,
) -> Chart:
    """The design chart (``hbcont chart``): every fold and period-doubling point of the
    diagram at the model's value of ``param`` (a JSON pointer) followed as a curve in the
    (Omega, parameter) plane over ``param_min .. param_max``, with its turning points.
    Options: ``omega_min``, ``omega_max``, ``at`` (a list of values where every curve gets a
    point exactly), ``max_period`` (1 or 2), ``preset``. ``progress(curve_id, parameter,
    omega)``."""
    m = _model(model)
    options = {"param": param, "param_min": param_min, "param_max": param_max, **options}
    text, fields = _hbcont.chart(
        m._handle(), _options(options), None if progress is True else progress
    )
    return Chart(text, fields)
