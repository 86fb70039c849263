"""``solero sweep``: the terrain x friction x controller x seed grid of the Sect. 4 study.

Each cell is one run of :func:`solero.experiments.traction.drive_cell`. Cells run on a local
process pool (:class:`concurrent.futures.ProcessPoolExecutor`) by default, or on a Dask cluster
when a scheduler address is given. Every finished cell is written at once, atomically, to
``OUT/cells/<key>.json``; a rerun skips the cells already there, so an interrupted sweep loses at
most the cells that were running. At the end: a tidy table ``OUT/results.csv`` (one row per cell)
and the plots ``OUT/slip_vs_friction.png`` and ``OUT/advantage.png``.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import atomic_write, open_regular
from ._validate import output_dir
from .errors import InputError
from .experiments.traction import _pairs, check_surface, drive_cell
from .traction import CONTROLLER_NAMES

__all__ = ["Cell", "grid", "run_sweep", "tidy_table"]

CONTROLLERS = CONTROLLER_NAMES
COLUMNS = (
    "terrain",
    "friction",
    "controller",
    "seed",
    "distance_m",
    "completed",
    "final_x",
    "final_y",
    "mean_slip",
    "peak_slip",
    "energy_j",
    "duration_s",
    "median_solve_us",
)


@dataclass(frozen=True)
class Cell:
    """One run of the grid."""

    terrain: str
    friction: float
    controller: str
    seed: int
    distance_m: float

    @property
    def key(self) -> str:
        """The file name of the cell's result (stable across runs)."""
        return f"{self.terrain}_mu{self.friction:g}_{self.controller}_s{self.seed}_d{self.distance_m:g}"


def grid(
    terrains: Sequence[str],
    frictions: Sequence[float],
    controllers: Sequence[str],
    seeds: Sequence[int],
    distance_m: float = 3.5,
) -> list[Cell]:
    """Every combination, validated.

    Raises:
        InputError: an empty axis, an unknown terrain or controller, a bad friction, seed or distance.
    """
    for name, axis in (
        ("terrains", terrains),
        ("frictions", frictions),
        ("controllers", controllers),
        ("seeds", seeds),
    ):
        if len(axis) == 0:
            raise InputError(f"{name}: expected at least one value")
    for t in terrains:
        check_surface(t)
    for c in controllers:
        if c not in CONTROLLERS:
            raise InputError(f"controllers: expected names from {CONTROLLERS}, got {c!r}")
    for f in frictions:
        if not (isinstance(f, (int, float)) and math.isfinite(f) and 0 < f <= 5):
            raise InputError(f"frictions: expected coefficients in (0, 5], got {f!r}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise InputError(f"seeds: expected integers >= 0, got {s!r}")
    if not (math.isfinite(distance_m) and 0.2 <= distance_m <= 4.0):
        raise InputError(f"distance_m: expected a distance in [0.2, 4] m, got {distance_m!r}")
    return [
        Cell(t, float(f), c, int(s), float(distance_m))
        for t, f, c, s in itertools.product(terrains, frictions, controllers, seeds)
    ]


def run_cell(cell: Cell) -> dict:
    """Runs one cell (in a worker process)."""
    out = drive_cell(cell.terrain, cell.friction, cell.controller, cell.seed, cell.distance_m)
    out["distance_commanded_m"] = cell.distance_m
    return out


def _save(out_dir: Path, cell: Cell, result: dict) -> None:
    with atomic_write(out_dir / "cells" / f"{cell.key}.json") as fh:
        json.dump(result, fh)


def _load(path: Path) -> dict | None:
    try:
        with open_regular(path, "a cell's JSON result") as fh:
            result = json.load(fh)
    except (OSError, ValueError, RecursionError):  # FileFormatError (a FIFO, say) and JSON errors are ValueErrors
        return None  # missing, foreign or damaged: the cell runs again (and its file is replaced)
    return result if isinstance(result, dict) else None


def run_sweep(
    cells: Iterable[Cell],
    out_dir: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[int, int, Cell], None] | None = None,
    runner: Callable[[Cell], dict] = run_cell,
) -> dict[str, object]:
    """Runs the cells not yet in ``out_dir`` and writes each as it finishes; then the table and plots.

    Args:
        cells: the grid (:func:`grid`).
        out_dir: the output folder.
        workers: local processes (ignored with ``scheduler``).
        scheduler: a Dask scheduler address (``tcp://host:port``) or a ``distributed.Client``;
            None runs on a local process pool.
        progress: called with (done, total, cell) after each cell.
        runner: the function that runs one cell (a picklable top-level function).

    Returns:
        ``{"ran": [...keys], "skipped": [...keys], "table": path, "figures": [...]}``.

    Raises:
        InputError: ``workers`` not an integer >= 1, or an ``out_dir`` that is an existing file (or
            under one) or cannot be created.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    out = output_dir(out_dir, "out_dir")
    output_dir(out / "cells", "out_dir")
    cells = list(cells)
    todo = [c for c in cells if _load(out / "cells" / f"{c.key}.json") is None]
    skipped = [c.key for c in cells if c not in todo]
    ran: list[str] = []
    total = len(todo)

    def finished(c: Cell, result: dict) -> None:
        _save(out, c, result)
        ran.append(c.key)
        if progress:
            progress(len(ran), total, c)

    if todo:
        if scheduler is None:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = {pool.submit(runner, c): c for c in todo}
                for f in as_completed(futures):
                    finished(futures[f], f.result())
        else:
            from distributed import Client
            from distributed import as_completed as dask_completed

            client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
            try:
                futures = {client.submit(runner, c, pure=False): c for c in todo}
                for f in dask_completed(list(futures)):
                    finished(futures[f], f.result())
            finally:
                if not isinstance(scheduler, Client):
                    client.close()
    results = [r for c in cells if (r := _load(out / "cells" / f"{c.key}.json")) is not None]
    table = tidy_table(results, out / "results.csv")
    figures = _plots(results, out)
    return {"ran": ran, "skipped": skipped, "table": str(table), "figures": figures}


def tidy_table(results: Sequence[dict], path: str | Path) -> Path:
    """One row per cell, the columns of :data:`COLUMNS`, written atomically as CSV."""
    p = Path(path)
    with atomic_write(p) as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in sorted(results, key=lambda r: (r["terrain"], -r["friction"], r["controller"], r["seed"])):
            w.writerow([r.get(c, "") for c in COLUMNS])
    return p


def _plots(results: Sequence[dict], out: Path) -> list[str]:
    if not results:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = []
    fig, ax = plt.subplots(figsize=(6, 3.8))
    keys = sorted({(r["terrain"], r["controller"]) for r in results})
    for t, c in keys:
        rows = [r for r in results if r["terrain"] == t and r["controller"] == c]
        fr = sorted({r["friction"] for r in rows}, reverse=True)
        mean = [100 * np.mean([r["mean_slip"] for r in rows if r["friction"] == f]) for f in fr]
        ax.plot(fr, mean, "o-" if c.startswith("predictive") else "s--", label=f"{c}, {t}")
    ax.set_xlabel("friction coefficient μ")
    ax.set_ylabel("mean slip [%] (mean over seeds)")
    ax.invert_xaxis()
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = out / "slip_vs_friction.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    figures.append(str(p))
    pairs = _pairs([r for r in results if r["controller"] in ("predictive", "reactive")])
    if pairs:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for t in sorted({p["terrain"] for p in pairs}):
            ps = [p for p in pairs if p["terrain"] == t]
            ax.scatter(
                [p["friction"] for p in ps],
                [100 * p["advantage"] for p in ps],
                marker="o",
                label=t,
                c=["tab:green" if p["valid"] else "tab:grey" for p in ps],
            )
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("friction coefficient μ")
        ax.set_ylabel("reactive − predictive mean slip [pts]")
        ax.set_title("advantage of predictive control (grey: invalid pair)", fontsize=9)
        ax.invert_xaxis()
        fig.tight_layout()
        p2 = out / "advantage.png"
        fig.savefig(p2, dpi=100)
        plt.close(fig)
        figures.append(str(p2))
    return figures
