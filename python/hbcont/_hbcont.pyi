"""Type stubs of the extension module (crates/hbcont-py)."""

from typing import Any, Callable, Dict, List, Optional, Tuple

__version__: str
DEFAULT_MODEL: str
DEFAULT_MODEL_LABEL: str

class LoadedModel:
    """A model read and checked once by the library."""

    @property
    def ndof(self) -> int: ...
    @property
    def dofs(self) -> List[str]: ...

def load(text: str, base: str, label: str) -> LoadedModel:
    """Reads and checks a model; raises ValueError naming the JSON pointer of a bad field."""

def branches(
    model: LoadedModel,
    options: Optional[Dict[str, Any]] = None,
    progress: Optional[Callable[..., Any]] = None,
) -> Tuple[List[Tuple[str, str]], Dict[str, Any]]:
    """The diagram: its files as `(name, JSON text)` and its fields (numpy arrays)."""

def chart(
    model: LoadedModel,
    options: Optional[Dict[str, Any]] = None,
    progress: Optional[Callable[..., Any]] = None,
) -> Tuple[str, Dict[str, Any]]:
    """The design chart: `chart.json` and its fields."""

def solve(model: LoadedModel, options: Optional[Dict[str, Any]] = None) -> Tuple[str, Dict[str, Any]]:
    """One orbit: the point as `solve --json` prints it, and its fields."""

def simulate(
    model: LoadedModel, options: Optional[Dict[str, Any]] = None
) -> Tuple[str, Dict[str, Any]]:
    """A time-domain run: its document and fields."""

def sweep(
    model: LoadedModel,
    options: Optional[Dict[str, Any]] = None,
    progress: Optional[Callable[..., Any]] = None,
) -> Tuple[str, Dict[str, Any]]:
    """A sweep up and down: its document and fields."""
