"""Independent simulator runs on worker processes (``solero.experiments.parallel``): the same results,
in the same order, as the serial loop, whatever the number of workers; errors raised as the loop
would raise them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solero import InputError
from solero.experiments import Context
from solero.experiments.parallel import WORKERS_ENV, default_workers, log_from_parts, log_parts, parallel_map
from solero.experiments.rover import contact_run
from solero.sim import Rover, Terrain


def test_runs_on_workers_give_the_serial_results_in_order():
    runs = [(seed, mode, 0.3) for seed in (0, 1) for mode in ("passive", "locked")]
    serial = parallel_map(contact_run, runs, 1)
    parallel = parallel_map(contact_run, runs, 2)
    print(serial)
    assert parallel == serial
    assert [next(iter(r)) for r in parallel] == ["passive", "locked", "passive", "locked"]


def test_an_error_in_a_run_is_raised_as_the_loop_raises_it():
    with pytest.raises(ValueError, match="math domain error"):
        parallel_map(math.sqrt, [(4.0,), (-1.0,), (9.0,)], 2)
    assert parallel_map(math.sqrt, [(4.0,), (9.0,)], 2) == [2.0, 3.0]
    assert parallel_map(math.sqrt, [], 2) == []


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_a_bad_number_of_workers_is_refused(workers):
    with pytest.raises(InputError, match="workers: expected an integer >= 1"):
        parallel_map(math.sqrt, [(4.0,)], workers)


def test_the_workers_default_to_the_usable_cores_or_the_environment(monkeypatch):
    monkeypatch.delenv(WORKERS_ENV, raising=False)
    assert default_workers() >= 1
    monkeypatch.setenv(WORKERS_ENV, "3")
    assert default_workers() == 3
    assert Context(out_dir=".", quick=True).workers == 3
    monkeypatch.setenv(WORKERS_ENV, "none")
    with pytest.raises(InputError, match=f"{WORKERS_ENV}: expected an integer >= 1, got 'none'"):
        default_workers()


def test_a_log_crosses_the_process_boundary_as_arrays():
    log = Rover(Terrain.flat(), seed=0).run(0.5)
    back = log_from_parts(parallel_map(_log_parts_of_a_run, [(0,), (1,)], 2)[0])
    assert back == log
    assert log_from_parts(log_parts(log)) == log
    assert np.array_equal(back.imu.gyro, log.imu.gyro)


def _log_parts_of_a_run(seed: int):
    return log_parts(Rover(Terrain.flat(), seed=seed).run(0.5))
