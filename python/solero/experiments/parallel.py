"""Independent runs of an experiment on the machine's cores.

``solero reproduce`` runs its experiments one after the other; inside an experiment, the runs that do
not depend on each other (the cells of a friction sweep, the heights of a climbing ladder, the seeds
of a family of terrains) go to a pool of worker processes, one per usable core
(:func:`default_workers`). Each run is deterministic given its arguments, so the results are the
same, in the same order, whatever the number of workers.

The workers are forked from a server process started for them (multiprocessing's ``"forkserver"``,
with solero's simulator and experiments imported once in it): the experiments' own process holds
OpenGL contexts and their threads, which a plain fork would copy half-alive.

A :class:`~solero.SensorLog` crosses the process boundary as plain arrays (:func:`log_parts`,
:func:`log_from_parts`).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from ..errors import InputError
from ..log import SensorLog

__all__ = ["WORKERS_ENV", "default_workers", "log_from_parts", "log_parts", "parallel_map"]

#: Environment variable that sets the number of worker processes (an integer >= 1; 1 runs every
#: run in the experiment's own process).
WORKERS_ENV = "SOLERO_WORKERS"

# Imported once in the fork server, so that each worker starts with them loaded.
_PRELOAD = ["solero.sim", "solero.experiments.odometry", "solero.experiments.rover", "solero.experiments.traction"]


def default_workers() -> int:
    """The number of worker processes: ``$SOLERO_WORKERS`` if set, else the cores this process may
    run on.

    Raises:
        InputError: ``SOLERO_WORKERS`` is not an integer >= 1.
    """
    value = os.environ.get(WORKERS_ENV)
    if value is not None:
        try:
            n = int(value)
        except ValueError:
            n = 0
        if n < 1:
            raise InputError(f"{WORKERS_ENV}: expected an integer >= 1, got {value!r}")
        return n
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def parallel_map(fn: Callable[..., Any], args: Iterable[Sequence[Any]], workers: int) -> list[Any]:
    """``[fn(*a) for a in args]``, on ``workers`` processes when there is more than one run.

    ``fn`` must be a module-level function and its arguments and results picklable. An exception
    in a run is raised here, as the serial loop would raise it (the first in ``args``' order).

    Raises:
        InputError: ``workers`` is not an integer >= 1.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    args = [tuple(a) for a in args]
    if workers == 1 or len(args) <= 1:
        return [fn(*a) for a in args]
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_PRELOAD)
    with ProcessPoolExecutor(max_workers=min(workers, len(args)), mp_context=ctx) as pool:
        futures = [pool.submit(fn, *a) for a in args]
        return [f.result() for f in futures]


def log_parts(log) -> tuple[dict, dict]:
    """A :class:`~solero.SensorLog` as ``(streams, meta)`` of plain arrays (picklable; the log's own
    class is not)."""
    return {name: {"t": log[name].t, **{k: log[name][k] for k in log[name]}} for name in log.streams}, log.meta


def log_from_parts(parts: tuple[dict, dict]):
    """The :class:`~solero.SensorLog` of :func:`log_parts`."""
    return SensorLog(*parts)
