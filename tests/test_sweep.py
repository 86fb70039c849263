"""``solero sweep``: the grid, resumable cell files, the tidy table, and a Dask cluster on loopback."""

from __future__ import annotations

import csv
import json

import pytest

from solero import sweep
from solero.errors import InputError


def fake_runner(cell: sweep.Cell) -> dict:
    """A stand-in for a simulation: numbers derived from the cell, so results are checkable."""
    slip = 0.01 / cell.friction * (0.5 if cell.controller == "predictive" else 1.0)
    return {
        "terrain": cell.terrain,
        "friction": cell.friction,
        "controller": cell.controller,
        "seed": cell.seed,
        "distance_m": cell.distance_m,
        "completed": True,
        "final_x": cell.distance_m,
        "final_y": 0.0,
        "mean_slip": slip,
        "peak_slip": 3 * slip,
        "energy_j": 10.0,
        "duration_s": 35.0,
    }


def failing_runner(cell: sweep.Cell) -> dict:
    if cell.friction < 0.5:
        raise RuntimeError("interrupted")
    return fake_runner(cell)


def test_grid_is_the_product_and_validates():
    cells = sweep.grid(["hills"], [1.0, 0.3], ["predictive", "reactive"], [0, 1], 2.0)
    assert len(cells) == 8 and len({c.key for c in cells}) == 8
    with pytest.raises(InputError, match="controllers"):
        sweep.grid(["hills"], [1.0], ["pid"], [0])
    with pytest.raises(InputError, match="terrain"):
        sweep.grid(["moon"], [1.0], ["reactive"], [0])
    with pytest.raises(InputError, match="frictions"):
        sweep.grid(["hills"], [-1.0], ["reactive"], [0])
    with pytest.raises(InputError, match="seeds"):
        sweep.grid(["hills"], [1.0], ["reactive"], [])


def test_interrupted_sweep_resumes_and_skips_finished_cells(tmp_path):
    cells = sweep.grid(["hills", "rocks"], [1.0, 0.3], ["predictive", "reactive"], [0], 1.0)
    with pytest.raises(RuntimeError, match="interrupted"):
        sweep.run_sweep(cells, tmp_path, workers=1, runner=failing_runner)
    saved = sorted(p.name for p in (tmp_path / "cells").glob("*.json"))
    assert saved and all("mu1_" in n for n in saved)  # what finished before the failure is kept
    assert not list((tmp_path / "cells").glob(".*.tmp"))  # no half-written files
    r = sweep.run_sweep(cells, tmp_path, workers=2, runner=fake_runner)
    assert set(r["skipped"]) == {n.removesuffix(".json") for n in saved}
    assert len(r["ran"]) + len(r["skipped"]) == len(cells)
    again = sweep.run_sweep(cells, tmp_path, workers=2, runner=fake_runner)
    assert again["ran"] == [] and len(again["skipped"]) == len(cells)
    with open(r["table"]) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(cells) and set(rows[0]) >= {"terrain", "friction", "controller", "seed", "mean_slip"}
    assert len(r["figures"]) == 2


def test_a_damaged_cell_file_runs_again(tmp_path):
    cells = sweep.grid(["hills"], [1.0], ["reactive"], [0], 1.0)
    (tmp_path / "cells").mkdir()
    (tmp_path / "cells" / f"{cells[0].key}.json").write_text("{truncated")
    r = sweep.run_sweep(cells, tmp_path, workers=1, runner=fake_runner)
    assert r["ran"] == [cells[0].key]
    assert json.loads((tmp_path / "cells" / f"{cells[0].key}.json").read_text())["mean_slip"] > 0


def test_dask_local_cluster_on_loopback(tmp_path):
    distributed = pytest.importorskip("distributed", reason="Dask's distributed is not installed")
    cells = sweep.grid(["hills"], [1.0, 0.6, 0.3], ["predictive", "reactive"], [0], 1.0)
    with (
        distributed.LocalCluster(
            processes=True, n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        r = sweep.run_sweep(cells[:3], tmp_path, scheduler=cluster.scheduler_address, runner=fake_runner)
        assert len(r["ran"]) == 3
        r2 = sweep.run_sweep(cells, tmp_path, scheduler=client, runner=fake_runner)
    assert sorted(r2["skipped"]) == sorted(c.key for c in cells[:3]) and len(r2["ran"]) == 3
    with open(r2["table"]) as fh:
        rows = list(csv.DictReader(fh))
    pred = {float(x["friction"]): float(x["mean_slip"]) for x in rows if x["controller"] == "predictive"}
    assert pred[0.3] == pytest.approx(0.01 / 0.3 * 0.5)


def test_a_real_cell_through_the_process_pool(tmp_path):
    cells = sweep.grid(["hills"], [0.8], ["reactive"], [0], 0.3)
    r = sweep.run_sweep(cells, tmp_path, workers=1)
    cell = json.loads((tmp_path / "cells" / f"{cells[0].key}.json").read_text())
    assert r["ran"] == [cells[0].key] and cell["completed"]
    assert 0.2 < cell["final_x"] < 0.4 and 0 <= cell["mean_slip"] < 0.2
