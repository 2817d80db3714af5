"""Result objects: the command line's JSON documents, with numpy arrays for the numbers.

Each keeps the exact text of its document: ``to_json()`` returns the bytes the command line
writes (as ``str``), and ``.json`` the parsed document for anything not wrapped here.
"""

from __future__ import annotations

import json
from typing import Dict, List, Optional

import numpy as np


class _Document:
    """A JSON document of the command line, with its fields (built in Rust from the document's
    own numbers); the text is parsed only when ``.json`` is asked for."""

    def __init__(self, text: str) -> None:
        self._text = text
        self._json: Optional[dict] = None

    @property
    def json(self) -> dict:
        """The parsed document, for anything not wrapped here."""
        if self._json is None:
            self._json = json.loads(self._text)
        return self._json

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

    def __init__(
        self, text: Optional[str], fields: dict, branch: Optional["Branch"] = None, index: int = 0
    ) -> None:
        super().__init__(text)  # type: ignore[arg-type]
        self._branch, self._index = branch, index
        self.omega: float = fields["omega"]
        self.parameter: float = fields["parameter"]
        self.period = fields["period"]
        self.dofs: List[str] = list(fields["dofs"])
        self.mean: Dict[str, float] = fields["mean"]
        self.cos: Dict[str, np.ndarray] = fields["cos"]
        self.sin: Dict[str, np.ndarray] = fields["sin"]
        self.peak: Dict[str, float] = fields["peak"]
        self.amplitude: Dict[str, float] = fields["amplitude"]
        self.multipliers: np.ndarray = fields["multipliers"]
        self.stable: bool = fields["stable"]
        self.error_estimate = fields["error_estimate"]

    @property
    def json(self) -> dict:
        if self._json is None and self._text is None and self._branch is not None:
            self._json = self._branch.json["points"][self._index]
        return super().json

    def to_json(self) -> str:
        """The document as the command line writes it (a branch's point: its object)."""
        if self._text is None:
            return json.dumps(self.json)
        return self._text

    def __repr__(self) -> str:
        peaks = ", ".join(f"{d}={v:.6g}" for d, v in self.peak.items())
        lead = abs(self.multipliers[0]) if len(self.multipliers) else float("nan")
        return (
            f"<Orbit period {self.period or (self._branch.period if self._branch else 1)} at Omega = {self.omega:.10g}: peak {peaks}; "
            f"{'stable' if self.stable else 'unstable'}, |mu_1| = {lead:.6g}>"
        )


class Branch(_Document):
    """One branch of a diagram (its ``<id>.json`` file).

    Arrays over the branch's points: ``omega``, ``parameter``, ``peak[d]``, ``amplitude[d]``,
    ``multipliers`` (points x multipliers, complex; NaN where a point has fewer than the most),
    ``leading_modulus``, ``stable`` (bool); also ``id``, ``period``, ``termination``, and
    ``points`` (each an :class:`Orbit`).
    """

    def __init__(self, text: str, fields: dict) -> None:
        super().__init__(text)
        self.id: str = fields["id"]
        self.period: int = fields["period"]
        self.termination: str = fields["termination"]
        self.omega: np.ndarray = fields["omega"]
        self.parameter: np.ndarray = fields["parameter"]
        self.peak: Dict[str, np.ndarray] = fields["peak"]
        self.amplitude: Dict[str, np.ndarray] = fields["amplitude"]
        self.multipliers: np.ndarray = fields["multipliers"]
        self.leading_modulus: np.ndarray = fields["leading_modulus"]
        self.stable: np.ndarray = fields["stable"]
        self._points = [Orbit(None, p, self, i) for i, p in enumerate(fields["points"])]

    @property
    def points(self) -> List[Orbit]:
        """The branch's orbits."""
        return self._points

    def __len__(self) -> int:
        return len(self.omega)

    def __repr__(self) -> str:
        span = (
            f"{self.parameter[0]:.6g} -> {self.parameter[-1]:.6g}" if len(self) else "no points"
        )
        return (
            f"<Branch {self.id!r}, period {self.period}, {len(self)} points "
            f"({int(self.stable.sum())} stable), parameter {span}: {self.termination}>"
        )


class SpecialPoint:
    """A fold, branch, period-doubling (pd) or Neimark-Sacker (ns) point of a diagram:
    ``id``, ``kind``, ``branch``, ``omega``, ``parameter``, ``parameter_error`` (its
    discretisation error, ``None`` for branch points), ``multiplier`` (complex), ``peak``,
    ``child`` (the branch switched onto, for a pd point) and the whole entry as ``json``."""

    def __init__(self, fields: dict) -> None:
        self.json: dict = fields["json"]
        self.id: str = fields["id"]
        self.kind: str = fields["kind"]
        self.branch: str = fields["branch"]
        self.omega: float = fields["omega"]
        self.parameter: float = fields["parameter"]
        self.parameter_error: Optional[float] = fields["parameter_error"]
        self.multiplier: complex = fields["multiplier"]
        self.peak: Dict[str, float] = fields["peak"]
        self.child = fields["child"]

    def __repr__(self) -> str:
        return f"SpecialPoint({self.id!r}, {self.kind!r}, branch={self.branch!r}, parameter={self.parameter!r})"


class Diagram(_Document):
    """The result of ``branches`` (``diagram.json`` and one file per branch).

    ``branches`` maps ids to :class:`Branch`; ``special_points`` is a list of
    :class:`SpecialPoint`; ``complete``, ``problems``, ``zones``, ``settings`` are as in
    ``diagram.json``. ``files()`` gives every file the command line writes (the JSON ones; the
    plots are the CLI's), ``to_json()`` diagram.json itself.
    """

    def __init__(self, files: Dict[str, str], fields: dict) -> None:
        super().__init__(files["diagram.json"])
        self._files = dict(files)
        self.branches: Dict[str, Branch] = {
            id: Branch(files[f"{id}.json"], b) for id, b in fields["branches"].items()
        }
        self.special_points: List[SpecialPoint] = [
            SpecialPoint(s) for s in fields["special_points"]
        ]
        self.complete: bool = fields["complete"]
        self.problems: List[dict] = fields["problems"]
        self.zones: List[dict] = fields["zones"]
        self.settings: dict = fields["settings"]

    def files(self) -> Dict[str, str]:
        """Every JSON file of the run, by name, as the command line writes them."""
        return dict(self._files)

    def __repr__(self) -> str:
        kinds: Dict[str, int] = {}
        for sp in self.special_points:
            kinds[sp.kind] = kinds.get(sp.kind, 0) + 1
        specials = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no special points"
        return (
            f"<Diagram: {len(self.branches)} branches ({', '.join(self.branches)}), {specials}"
            f"{'' if self.complete else '; INCOMPLETE: ' + '; '.join(p['reason'] for p in self.problems)}>"
        )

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

    def __init__(self, text: str, fields: dict) -> None:
        super().__init__(text)
        self.omega: float = fields["omega"]
        self.motion: str = fields["motion"]
        self.lyapunov: float = fields["lyapunov"]
        self.lyapunov_error = fields["lyapunov_error"]
        self.lyapunov_monodromy = fields["lyapunov_monodromy"]
        self.settled: bool = fields["settled"]
        self.transient_periods: int = fields["transient_periods"]
        self.dofs: List[str] = list(fields["dofs"])
        self.poincare: np.ndarray = fields["poincare"]
        self.spectrum_frequency: np.ndarray = fields["spectrum_frequency"]
        self.spectrum_amplitude: np.ndarray = fields["spectrum_amplitude"]

    def __repr__(self) -> str:
        err = "" if self.lyapunov_error is None else f" +- {self.lyapunov_error:.2g}"
        return (
            f"<Simulation at Omega = {self.omega:.10g}: {self.motion}, largest Lyapunov "
            f"exponent {self.lyapunov:.4g}{err} 1/s, {len(self.poincare)} Poincare points>"
        )


class SweepDirection:
    """One direction of a sweep: arrays ``omega``, ``lyapunov``, ``lyapunov_error`` (NaN where
    absent), ``settled``, ``transient_periods``; ``motion`` (list of str) and ``x`` (list of
    arrays: the Poincare x samples at each speed)."""

    def __init__(self, fields: dict) -> None:
        self.omega: np.ndarray = fields["omega"]
        self.lyapunov: np.ndarray = fields["lyapunov"]
        self.lyapunov_error: np.ndarray = fields["lyapunov_error"]
        self.settled: np.ndarray = fields["settled"]
        self.transient_periods: np.ndarray = fields["transient_periods"]
        self.motion: List[str] = list(fields["motion"])
        self.x: List[np.ndarray] = list(fields["x"])


class Sweep(_Document):
    """A brute-force sweep (``sweep``): ``up`` and ``down``, each a :class:`SweepDirection`."""

    def __init__(self, text: str, fields: dict) -> None:
        super().__init__(text)
        self.up = SweepDirection(fields["up"])
        self.down = SweepDirection(fields["down"])

    def __repr__(self) -> str:
        w = self.up.omega
        span = f"{w[0]:.6g} .. {w[-1]:.6g}" if len(w) else "no speeds"
        chaotic = sum(m == "chaotic" for m in self.up.motion + self.down.motion)
        return f"<Sweep {span}: {len(w)} speeds each way, {chaotic} chaotic runs>"


class Curve:
    """A fold, period-doubling or Neimark-Sacker curve of a chart: ``id``, ``kind``
    (``"fold"``, ``"pd"``, ``"ns"``), ``period``, ``through`` (the diagram's special points on
    it; empty for an instability absent at the model's value), ``start`` (``(parameter,
    omega)`` where it was started: a special point of the diagram at the model's value or of a
    region level's diagram), arrays ``omega``,
    ``parameter``, ``multiplier`` (complex, the one nearest the critical value) along it,
    ``ends``, and ``at`` (its points exactly at the requested values: arrays ``omega``,
    ``parameter``)."""

    def __init__(self, fields: dict) -> None:
        self.json: dict = fields["json"]
        self.id: str = fields["id"]
        self.kind: str = fields["kind"]
        self.period: int = fields["period"]
        self.through: List[str] = list(fields["through"])
        self.start = tuple(fields["start"])
        self.omega: np.ndarray = fields["omega"]
        self.parameter: np.ndarray = fields["parameter"]
        self.multiplier: np.ndarray = fields["multiplier"]
        self.ends: List[str] = list(fields["ends"])
        self.at_omega: np.ndarray = fields["at_omega"]
        self.at_parameter: np.ndarray = fields["at_parameter"]

    def __repr__(self) -> str:
        return f"Curve({self.id!r}, {self.kind!r}, period={self.period}, points={len(self.omega)})"


class Chart(_Document):
    """A design chart (``chart``): ``curves`` (id -> :class:`Curve`), ``codim2`` (the
    codimension-2 points: dicts with ``kind`` (``turning``, ``fold-flip``, ``resonance-1:k``,
    ``corner``), ``curve``, ``omega``, ``parameter``, ``located`` and ``multipliers``, the
    critical multipliers as dicts with ``re`` and ``im``), ``parameter`` (the pointer) and its
    ``value`` in the model."""

    def __init__(self, text: str, fields: dict) -> None:
        super().__init__(text)
        self.parameter: str = fields["parameter"]
        self.value: float = fields["value"]
        self.curves: Dict[str, Curve] = {id: Curve(c) for id, c in fields["curves"].items()}
        self.codim2: List[dict] = fields["codim2"]

    def __repr__(self) -> str:
        kinds: Dict[str, int] = {}
        for c in self.curves.values():
            kinds[c.kind] = kinds.get(c.kind, 0) + 1
        curves = ", ".join(f"{n} {k}" for k, n in kinds.items()) or "no curves"
        return (
            f"<Chart of {self.parameter} (model value {self.value:.6g}): {curves}, "
            f"{len(self.codim2)} codimension-2 points>"
        )
