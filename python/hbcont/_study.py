"""Parameter studies: one job over many models, in local processes or on a Dask cluster."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterable, List, Optional, Union

from . import _jobs

JOBS = {
    "branches": _jobs.branches,
    "chart": _jobs.chart,
    "solve": _jobs.solve,
    "simulate": _jobs.simulate,
    "sweep": _jobs.sweep,
}


def _resolve(job: Union[str, Callable[..., Any]]) -> Callable[..., Any]:
    if callable(job):
        return job
    try:
        return JOBS[job]
    except KeyError:
        raise ValueError(f"unknown job `{job}`: must be one of {', '.join(JOBS)} or a function") from None


def _one(job: Union[str, Callable[..., Any]], model: Any, options: dict) -> Any:
    """Runs one model; an exception is returned in the result's place, not raised."""
    try:
        return _resolve(job)(model, **options)
    except Exception as e:  # noqa: BLE001 - the study reports every failure in its slot
        return e


def study(
    models: Iterable[Any],
    job: Union[str, Callable[..., Any]],
    *,
    client: Any = None,
    processes: Optional[int] = None,
    **options: Any,
) -> List[Any]:
    """Maps ``job`` over ``models`` and returns the results in input order.

    * ``job``: ``"branches"``, ``"solve"``, ``"simulate"``, ``"sweep"``, or a function
      ``job(model, **options)`` defined at module level (it is pickled to the workers).
    * ``options``: passed to every call (``omega_min=600``, ``omega=750``, ...).
    * ``client``: a ``dask.distributed.Client``; the models then run on its cluster (a
      ``LocalCluster``, or Slurm, PBS, Kubernetes through dask-jobqueue or dask-kubernetes).
      Without one, ``processes`` local worker processes (default: the machine's cores) run
      them, started by ``spawn`` (a script calling ``study`` needs the usual
      ``if __name__ == "__main__":`` guard).

    A model whose job fails gives its exception (``ValueError``, ``ConvergenceError``) in its
    slot; the others go on.
    """
    models = list(models)
    _resolve(job)  # an unknown job fails here, not once per model
    if client is not None:
        futures = client.map(_one, [job] * len(models), models, [options] * len(models), pure=False)
        return client.gather(futures)
    workers = processes or os.cpu_count() or 1
    if workers == 1 or len(models) <= 1:
        return [_one(job, m, options) for m in models]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(models)), mp_context=ctx) as pool:
        return list(pool.map(_one, [job] * len(models), models, [options] * len(models)))
