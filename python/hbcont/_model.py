"""`Model`: a system to compute, from a model file, a dict or arrays."""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _hbcont

PathLike = Union[str, "os.PathLike[str]"]


def _matrix(value: Any, field: str) -> Any:
    """A matrix in the model file's forms: a dict passes as it is, a scipy.sparse matrix becomes
    triplets (duplicates summed), a 1-D array a diagonal, a 2-D array dense rows."""
    if isinstance(value, Mapping):
        return dict(value)
    if hasattr(value, "tocoo") and hasattr(value, "nnz"):
        coo = value.tocoo()
        if np.iscomplexobj(coo.data):
            raise ValueError(f"{field}: complex entries; a model's matrices are real")
        coo.sum_duplicates()
        return {
            "triplets": [
                [int(i), int(j), float(v)] for i, j, v in zip(coo.row, coo.col, coo.data)
            ]
        }
    raw = np.asarray(value)
    if np.iscomplexobj(raw):
        raise ValueError(f"{field}: complex entries; a model's matrices are real")
    a = np.asarray(raw, dtype=float)
    if a.ndim == 1:
        return {"diagonal": [float(v) for v in a]}
    if a.ndim == 2:
        return {"dense": [[float(v) for v in row] for row in a]}
    raise ValueError(f"{field}: must be a matrix (2-D array, 1-D diagonal, scipy.sparse or a dict), got {a.ndim}-D")


def _plain(value: Any) -> Any:
    """numpy scalars and arrays inside dicts and lists as plain Python numbers and lists."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


class Model:
    """A system for every job: ``M q'' + (C + Omega G) q' + K q + sum f_e = f_ex``.

    Three ways to make one:

    * ``Model("data/models/duffing.json")``: a model file (``hbcont.model`` or the six-field
      bearing file), read exactly as the command line reads ``--model``;
    * ``Model({...})``: the same content as a dict;
    * ``Model(mass=M, damping=C, stiffness=K, elements=[...], excitation={...}, dofs=[...])``:
      arrays (numpy arrays, 1-D for a diagonal, or scipy.sparse matrices, so a rotor assembled
      in ROSS or any FE code goes straight in), with the elements and excitation as in a model
      file (``../README.md`` and the model-file page list them).

    ``Model()`` is the command line's default bearing (``data/bearing.json``). The model is
    checked when made: a bad field raises ``ValueError`` naming its JSON pointer.
    """

    def __init__(
        self,
        source: Union[None, PathLike, Mapping[str, Any]] = None,
        *,
        mass: Any = None,
        damping: Any = None,
        stiffness: Any = None,
        gyroscopic: Any = None,
        dofs: Optional[Sequence[str]] = None,
        elements: Iterable[Mapping[str, Any]] = (),
        excitation: Optional[Mapping[str, Any]] = None,
        name: str = "",
        omega: Optional[Union[Sequence[float], Mapping[str, Any]]] = None,
        base_dir: Optional[PathLike] = None,
    ) -> None:
        given = {
            k: v
            for k, v in (
                ("damping", damping),
                ("stiffness", stiffness),
                ("gyroscopic", gyroscopic),
                ("dofs", dofs),
                ("excitation", excitation),
                ("omega", omega),
            )
            if v is not None
        }
        if elements:
            given["elements"] = elements
        if name:
            given["name"] = name
        arrays = mass is not None
        if source is not None and arrays:
            raise ValueError("give either a model file or dict, or the arrays (mass=...), not both")
        if not arrays and given:
            # Without `mass` these would build nothing (they were ignored, and the model was
            # the default bearing or the file as it is).
            what = "the model file or dict" if source is not None else "the default bearing"
            raise ValueError(
                f"{', '.join(sorted(given))} given without mass=...: a model from arrays needs "
                f"its mass matrix; {what} takes none of them (edit the file or dict instead)"
            )
        self._path: Optional[str] = None
        if source is None and not arrays:
            self._text = _hbcont.DEFAULT_MODEL
            self._base = "."
            self._label = _hbcont.DEFAULT_MODEL_LABEL
        elif isinstance(source, (str, os.PathLike)):
            path = os.fspath(source)
            self._path = path
            try:
                with open(path, encoding="utf-8") as f:
                    self._text = f.read()
            except OSError as e:
                raise ValueError(f"cannot read config `{path}`: {e.strerror}") from None
            self._base = os.path.dirname(path) or "."
            self._label = path
        elif isinstance(source, Mapping):
            self._text = json.dumps(_plain(source))
            self._base = os.fspath(base_dir) if base_dir is not None else "."
            self._label = str(source.get("name") or "<dict>")
        elif arrays:
            m = _matrix(mass, "mass")
            n = len(m.get("diagonal") or m.get("dense") or [])
            if n == 0 and "triplets" in m:
                n = int(np.asarray(mass.shape)[0]) if hasattr(mass, "shape") else 0
            doc: dict = {
                "schema": "hbcont.model",
                "schema_version": 1,
                "name": name,
                "dofs": list(dofs) if dofs is not None else [f"q{i + 1}" for i in range(n)],
                "mass": m,
            }
            for key, value in (("damping", damping), ("stiffness", stiffness), ("gyroscopic", gyroscopic)):
                if value is not None:
                    doc[key] = _matrix(value, key)
            if excitation is not None:
                doc["excitation"] = _plain(excitation)
            elements = [_plain(e) for e in elements]
            if elements:
                doc["elements"] = elements
            if omega is not None:
                doc["omega"] = (
                    _plain(omega)
                    if isinstance(omega, Mapping)
                    else {"min": float(omega[0]), "max": float(omega[1])}
                )
            self._text = json.dumps(doc)
            self._base = os.fspath(base_dir) if base_dir is not None else "."
            self._label = name or "<arrays>"
        else:
            raise ValueError(f"a model is a file path, a dict or arrays, not {type(source).__name__}")
        self._loaded = _hbcont.load(self._text, self._base, self._label)

    @property
    def definition(self) -> dict:
        """The model's definition as a dict (the model file's content)."""
        return json.loads(self._text)

    @property
    def dofs(self) -> list:
        """The names of the degrees of freedom."""
        d = self.definition
        return list(d.get("dofs", ["x", "y"]))

    def _source(self) -> tuple:
        """`(text, base folder, label)` for the extension."""
        return (self._text, self._base, self._label)

    def _handle(self) -> "_hbcont.LoadedModel":
        """The model as the extension read and checked it (once; again after unpickling)."""
        if self._loaded is None:
            self._loaded = _hbcont.load(self._text, self._base, self._label)
        return self._loaded

    def __repr__(self) -> str:
        return f"Model({self._label!r}, dofs={self.dofs})"

    def __getstate__(self) -> dict:
        return {"text": self._text, "base": self._base, "label": self._label, "path": self._path}

    def __setstate__(self, state: dict) -> None:
        self._text, self._base, self._label = state["text"], state["base"], state["label"]
        self._path = state.get("path")
        self._loaded = None
