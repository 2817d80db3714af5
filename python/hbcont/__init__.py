"""hbcont: periodic responses of periodically forced and parametrically excited nonlinear
vibration systems, by harmonic balance (HB-AFT), pseudo-arclength continuation and Floquet
stability, cross-checked in the time domain.

>>> import hbcont
>>> d = hbcont.branches()                       # the default ball bearing, 480..1000 rad/s
>>> d.special("pd-1").omega                      # doctest: +ELLIPSIS
697.50343...
>>> d.branches["p1"].peak["x"].shape             # doctest: +SKIP
(32,)

The jobs (`solve`, `branches`, `simulate`, `sweep`) run the command line's jobs in Rust with
the GIL released, take options named like its flags, and return objects whose numbers are
numpy arrays and whose ``to_json()`` is the file the command line writes. `study` maps a job
over many models, locally or on a Dask cluster.
"""

from ._errors import ConvergenceError
from ._hbcont import __version__
from ._jobs import branches, chart, simulate, solve, sweep
from ._model import Model
from ._results import (
    Branch,
    Chart,
    Curve,
    Diagram,
    Orbit,
    Simulation,
    SpecialPoint,
    Sweep,
    SweepDirection,
)
from ._study import study

__all__ = [
    "Branch",
    "Chart",
    "ConvergenceError",
    "Curve",
    "Diagram",
    "Model",
    "Orbit",
    "Simulation",
    "SpecialPoint",
    "Sweep",
    "SweepDirection",
    "__version__",
    "branches",
    "chart",
    "simulate",
    "solve",
    "study",
    "sweep",
]
