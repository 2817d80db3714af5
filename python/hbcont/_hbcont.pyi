"""Type stubs of the extension module (crates/hbcont-py)."""

from typing import Any, Callable, List, Optional, Tuple

__version__: str
DEFAULT_MODEL: str
DEFAULT_MODEL_LABEL: str

def run(
    command: str,
    argv: List[str],
    model: Optional[Tuple[str, str, str]] = None,
    progress: Optional[Callable[..., Any]] = None,
) -> List[Tuple[str, str]]:
    """Runs one job of the command line (`branches`, `solve`, `simulate`, `sweep`) on the
    options `argv` and returns its documents as `(file name, JSON text)`."""

def check_model(text: str, base: str, label: str) -> None:
    """Reads and checks a model; raises ValueError naming the JSON pointer of a bad field."""
