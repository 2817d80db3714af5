"""Result objects: the command line's JSON documents, with numpy arrays for the numbers.

Each keeps the exact text of its document: ``to_json()`` returns the bytes the command line
writes (as ``str``), and ``.json`` the parsed document for anything not wrapped here.
"""

from __future__ import annotations

import json
from typing import Dict, List, Optional

import numpy as np


def _complex(values: List[dict]) -> np.ndarray:
    return np.array([complex(v["re"], v["im"]) for v in values], dtype=complex)


def _named(points: List[dict], key: str, dofs: List[str]) -> Dict[str, np.ndarray]:
    return {d: np.array([p[key][d] for p in points], dtype=float) for d in dofs}


class _Document:
    """A JSON document of the command line."""

    def __init__(self, text: str) -> None:
        self._text = text
        self.json: dict = json.loads(text)

    def to_json(self) -> str:
        """The document exactly as the command line writes it."""
        return self._text

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.json.get('schema', '')}>"


class Orbit(_Document):
    """One periodic orbit (``solve``; also every point of a branch).

    Attributes: ``omega``, ``parameter``, ``period``, ``dofs`` (names), ``mean`` / ``cos`` /
    ``sin`` (per dof: the Fourier coefficients, ``cos[d][k-1]`` of harmonic ``k``), ``peak`` and
    ``amplitude`` (per dof), ``multipliers`` (complex, modulus descending), ``stable``,
    ``error_estimate`` (dict).
    """

    def __init__(self, text: str, point: Optional[dict] = None) -> None:
        if point is None:
            super().__init__(text)
            point = self.json
        else:
            self._text = text
            self.json = point
        self.omega: float = point["omega"]
        self.parameter: float = point["parameter"]
        self.period = point.get("period")
        self.dofs: List[str] = list(point["dofs"])
        self.mean = {d: point["dofs"][d]["mean"] for d in self.dofs}
        self.cos = {d: np.array(point["dofs"][d]["cos"], dtype=float) for d in self.dofs}
        self.sin = {d: np.array(point["dofs"][d]["sin"], dtype=float) for d in self.dofs}
        self.peak: Dict[str, float] = dict(point["peak"])
        self.amplitude: Dict[str, float] = dict(point["amplitude"])
        self.multipliers = _complex(point["multipliers"])
        self.stable: bool = point["stable"]
        self.error_estimate = point.get("error_estimate")


class Branch(_Document):
    """One branch of a diagram (its ``<id>.json`` file).

    Arrays over the branch's points: ``omega``, ``parameter``, ``peak[d]``, ``amplitude[d]``,
    ``multipliers`` (points x 2n, complex), ``leading_modulus``, ``stable`` (bool); also ``id``,
    ``period``, ``termination``, and ``points`` (each an :class:`Orbit`).
    """

    def __init__(self, text: str) -> None:
        super().__init__(text)
        d = self.json
        pts = d["points"]
        self.id: str = d["id"]
        self.period: int = d["period"]
        self.termination: str = d["termination"]
        dofs = list(pts[0]["dofs"]) if pts else []
        self.omega = np.array([p["omega"] for p in pts], dtype=float)
        self.parameter = np.array([p["parameter"] for p in pts], dtype=float)
        self.peak = _named(pts, "peak", dofs)
        self.amplitude = _named(pts, "amplitude", dofs)
        self.multipliers = np.array(
            [[complex(m["re"], m["im"]) for m in p["multipliers"]] for p in pts], dtype=complex
        ).reshape(len(pts), -1)
        self.leading_modulus = np.array([p["leading_modulus"] for p in pts], dtype=float)
        self.stable = np.array([p["stable"] for p in pts], dtype=bool)

    @property
    def points(self) -> List[Orbit]:
        """The branch's orbits."""
        return [Orbit(json.dumps(p), p) for p in self.json["points"]]

    def __len__(self) -> int:
        return len(self.omega)


class SpecialPoint:
    """A fold, branch, period-doubling (pd) or Neimark-Sacker (ns) point of a diagram:
    ``id``, ``kind``, ``branch``, ``omega``, ``parameter``, ``parameter_error`` (its
    discretisation error, ``None`` for branch points), ``multiplier`` (complex), ``peak``,
    ``child`` (the branch switched onto, for a pd point) and the whole entry as ``json``."""

    def __init__(self, entry: dict) -> None:
        self.json = entry
        self.id: str = entry["id"]
        self.kind: str = entry["kind"]
        self.branch: str = entry["branch"]
        self.omega: float = entry["omega"]
        self.parameter: float = entry["parameter"]
        self.parameter_error: Optional[float] = entry.get("parameter_error")
        self.multiplier = complex(entry["multiplier"]["re"], entry["multiplier"]["im"])
        self.peak: Dict[str, float] = dict(entry["peak"])
        self.child = entry.get("child")

    def __repr__(self) -> str:
        return f"SpecialPoint({self.id!r}, {self.kind!r}, branch={self.branch!r}, parameter={self.parameter!r})"


class Diagram(_Document):
    """The result of ``branches`` (``diagram.json`` and one file per branch).

    ``branches`` maps ids to :class:`Branch`; ``special_points`` is a list of
    :class:`SpecialPoint`; ``complete``, ``problems``, ``zones``, ``settings`` are as in
    ``diagram.json``. ``files()`` gives every file the command line writes (the JSON ones; the
    plots are the CLI's), ``to_json()`` diagram.json itself.
    """

    def __init__(self, files: Dict[str, str]) -> None:
        super().__init__(files["diagram.json"])
        self._files = dict(files)
        d = self.json
        self.branches: Dict[str, Branch] = {
            b["id"]: Branch(files[b["file"]]) for b in d["branches"]
        }
        self.special_points: List[SpecialPoint] = [SpecialPoint(s) for s in d["special_points"]]
        self.complete: bool = d["complete"]
        self.problems: List[dict] = d["problems"]
        self.zones: List[dict] = d["zones"]
        self.settings: dict = d["settings"]

    def files(self) -> Dict[str, str]:
        """Every JSON file of the run, by name, as the command line writes them."""
        return dict(self._files)

    def special(self, id: str) -> SpecialPoint:
        """The special point with this id (``"pd-1"``)."""
        for s in self.special_points:
            if s.id == id:
                return s
        raise KeyError(id)


class Simulation(_Document):
    """A time-domain run (``simulate``): ``motion``, ``lyapunov`` and ``lyapunov_error``
    (1/s), ``lyapunov_monodromy``, ``poincare`` (points x 2n: q then q' at each period),
    ``spectrum_frequency`` and ``spectrum_amplitude``, ``settled``, ``transient_periods``."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        d = self.json
        self.omega: float = d["omega"]
        self.motion: str = d["motion"]
        self.lyapunov: float = d["lyapunov"]
        self.lyapunov_error = d.get("lyapunov_error")
        self.lyapunov_monodromy = d.get("lyapunov_monodromy")
        self.settled: bool = d["settled"]
        self.transient_periods: int = d["transient_periods"]
        pts = d["poincare"]
        dofs = list(pts[0]["q"]) if pts else []
        self.dofs: List[str] = dofs
        self.poincare = np.array(
            [[p["q"][n] for n in dofs] + [p["qd"][n] for n in dofs] for p in pts], dtype=float
        ).reshape(len(pts), 2 * len(dofs))
        self.spectrum_frequency = np.array(d["spectrum_frequency"], dtype=float)
        self.spectrum_amplitude = np.array(d["spectrum_amplitude"], dtype=float)


class SweepDirection:
    """One direction of a sweep: arrays ``omega``, ``lyapunov``, ``lyapunov_error`` (NaN where
    absent), ``settled``, ``transient_periods``; ``motion`` (list of str) and ``x`` (list of
    arrays: the Poincare x samples at each speed)."""

    def __init__(self, points: List[dict]) -> None:
        self.omega = np.array([p["omega"] for p in points], dtype=float)
        self.lyapunov = np.array([p["lyapunov"] for p in points], dtype=float)
        self.lyapunov_error = np.array(
            [p.get("lyapunov_error", np.nan) for p in points], dtype=float
        )
        self.settled = np.array([p["settled"] for p in points], dtype=bool)
        self.transient_periods = np.array([p["transient_periods"] for p in points], dtype=np.int64)
        self.motion: List[str] = [p["motion"] for p in points]
        self.x: List[np.ndarray] = [np.array(p["x"], dtype=float) for p in points]


class Sweep(_Document):
    """A brute-force sweep (``sweep``): ``up`` and ``down``, each a :class:`SweepDirection`."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.up = SweepDirection(self.json["up"])
        self.down = SweepDirection(self.json["down"])


class Curve:
    """A fold, period-doubling or Neimark-Sacker curve of a chart: ``id``, ``kind``
    (``"fold"``, ``"pd"``, ``"ns"``), ``period``, ``through`` (the diagram's special points on
    it; empty for an instability absent at the model's value), ``start`` (``(parameter,
    omega)`` where it was started: a special point of the diagram at the model's value or of a
    region level's diagram), arrays ``omega``,
    ``parameter``, ``multiplier`` (complex, the one nearest the critical value) along it,
    ``ends``, and ``at`` (its points exactly at the requested values: arrays ``omega``,
    ``parameter``)."""

    def __init__(self, entry: dict) -> None:
        self.json = entry
        self.id: str = entry["id"]
        self.kind: str = entry["kind"]
        self.period: int = entry["period"]
        self.through: List[str] = list(entry["through"])
        self.start = (float(entry["start"]["parameter"]), float(entry["start"]["omega"]))
        pts = entry["points"]
        self.omega = np.array([p["omega"] for p in pts], dtype=float)
        self.parameter = np.array([p["parameter"] for p in pts], dtype=float)
        self.multiplier = _complex([p["multiplier"] for p in pts])
        self.ends: List[str] = list(entry["ends"])
        self.at_omega = np.array([p["omega"] for p in entry["at"]], dtype=float)
        self.at_parameter = np.array([p["parameter"] for p in entry["at"]], dtype=float)

    def __repr__(self) -> str:
        return f"Curve({self.id!r}, {self.kind!r}, period={self.period}, points={len(self.omega)})"


class Chart(_Document):
    """A design chart (``chart``): ``curves`` (id -> :class:`Curve`), ``codim2`` (the
    codimension-2 points: dicts with ``kind`` (``turning``, ``fold-flip``, ``resonance-1:k``,
    ``corner``), ``curve``, ``omega``, ``parameter``, ``located`` and ``multipliers``, the
    critical multipliers as dicts with ``re`` and ``im``), ``parameter`` (the pointer) and its
    ``value`` in the model."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        d = self.json
        self.parameter: str = d["parameter"]
        self.value: float = d["value"]
        self.curves: Dict[str, Curve] = {c["id"]: Curve(c) for c in d["curves"]}
        self.codim2: List[dict] = d["codim2"]
