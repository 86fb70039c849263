"""One stateful object shared by several threads: every call runs whole, serialised, and returns what
the same call made serially returns.

The extension's stateful classes hold their state behind a mutex; those whose calls release the
GIL (``StereoVME.process``, ``TorqueOptimizer.solve``, ``fusion_run``) used to refuse a second
thread with ``RuntimeError: Already borrowed``, which each test here would raise.
"""

from __future__ import annotations

import itertools
import threading
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
import pytest

from solero import _core, vision
from solero import fusion as F
from solero import traction as tr
from solero.errors import InputError
from solero.sim import fork_spring, load_geometry, part_masses

THREADS = 8


def run_threads(work, calls_per_thread: int) -> list:
    """``work(thread, k)`` from ``THREADS`` threads at once (released together), every result."""
    start = threading.Barrier(THREADS)

    def worker(thread: int) -> list:
        start.wait()
        return [work(thread, k) for k in range(calls_per_thread)]

    with ThreadPoolExecutor(THREADS) as pool:
        return [r for rs in pool.map(worker, range(THREADS)) for r in rs]


@pytest.fixture(scope="module")
def geometry():
    return load_geometry()


# ------------------------------------------------------------------------------------ StereoVME
def textured_pair(cam: vision.StereoCamera) -> tuple[np.ndarray, np.ndarray]:
    """A fronto-parallel textured wall at 2 m: the right image is the left shifted by the disparity."""
    rng = np.random.default_rng(3)
    noise = rng.uniform(0, 255, (cam.height, cam.width + 64)).astype(np.float32)
    tex = cv2.GaussianBlur(noise, (0, 0), 2.0)
    tex = (255 * (tex - tex.min()) / (tex.max() - tex.min())).astype(np.uint8)
    d = round(cam.fx * cam.baseline_m / 2.0)
    return np.ascontiguousarray(tex[:, 32 : 32 + cam.width]), np.ascontiguousarray(tex[:, 32 + d : 32 + d + cam.width])


def estimate_fields(e) -> tuple:
    return (e.ok, e.reliable, e.reason, e.n_features, e.n_stereo, e.n_tracked, e.n_tracked3, e.n_inliers,
            None if e.rotation is None else e.rotation.tobytes(),
            None if e.translation is None else e.translation.tobytes(),
            None if e.covariance is None else e.covariance.tobytes())  # fmt: skip


def test_one_stereo_vme_from_eight_threads_gives_the_serial_estimates():
    cam = vision.StereoCamera(300.0, 300.0, 159.5, 119.5, 0.1, 320, 240)
    left, right = textured_pair(cam)
    # Serially: the first pair has no previous frame; from the third on (tracks three images long,
    # the constant-velocity prediction in use) every pair gives the same estimate.
    serial = vision.StereoVME(cam)
    steady = [estimate_fields(serial.process(t, left, right)) for t in (0.0, 0.1, 0.2, 0.35, 0.4)]
    assert steady[0][0] is False and steady[2][0] is True
    assert steady[2] == steady[3] == steady[4]

    vme = vision.StereoVME(cam)
    clock = itertools.count()  # the times, drawn in order; the calls may reach the VME out of it

    def call(thread: int, k: int):
        t = 0.1 * next(clock)
        try:
            return t, vme.process(t, left, right)
        except InputError as err:
            # a later time reached the VME first: what a serial call with this time would say
            assert "expected a time after the previous frame's" in str(err)
            return t, None

    results = run_threads(call, 6)
    accepted = sorted(((e.t1, e) for _, e in results if e is not None), key=lambda te: te[0])
    assert len(accepted) >= 5, f"{len(accepted)} of {len(results)} pairs in time order"
    # the accepted calls form one chain of frames, each measured from the one before it
    assert accepted[0][1].t0 == accepted[0][1].t1  # the first frame
    for (t_prev, _), (t1, e) in itertools.pairwise(accepted):
        assert e.t0 == t_prev and e.t1 == t1
    assert [estimate_fields(e) for _, e in accepted[2:]] == [steady[2]] * (len(accepted) - 2)
    # every refused time was behind a frame already taken
    latest = accepted[-1][0]
    assert all(t < latest for t, e in results if e is None)


# ------------------------------------------------------------------------------ TorqueOptimizer
def states(n: int) -> list[tr.TractionState]:
    rng = np.random.default_rng(11)
    return [
        tr.TractionState(
            bogie=rng.uniform(-0.2, 0.2, 2),
            fork=float(rng.uniform(-0.2, 0.2)),
            steering=rng.uniform(-0.2, 0.2, 2),
            roll=float(rng.uniform(-0.15, 0.15)),
            pitch=float(rng.uniform(-0.2, 0.2)),
            contact_angle=rng.uniform(-0.3, 0.3, 6),
            fork_spring_torque_nm=fork_spring()(0.0),
        )
        for _ in range(n)
    ]


def solution(r: tr.TorqueResult) -> tuple:
    return (r.ok, r.flag, r.ratio, r.lp_solves, r.torques.tobytes(), r.normal.tobytes(), r.traction.tobytes())


def test_one_torque_optimizer_from_eight_threads_gives_the_serial_solutions(geometry):
    todo = states(12)
    cold = tr.TorqueOptimizer(geometry, part_masses(), warm_start=False)
    serial = [solution(cold.solve(s)) for s in todo]
    assert [solution(cold.solve(s)) for s in reversed(todo)] == serial[::-1], "cold solves depend on history"
    assert sum(s[0] for s in serial) >= 10

    shared = tr.TorqueOptimizer(geometry, part_masses(), warm_start=False)
    results = run_threads(lambda thread, k: solution(shared.solve(todo[(k + thread) % len(todo)])), 12)
    expected = [serial[(k + thread) % len(todo)] for thread in range(THREADS) for k in range(12)]
    assert results == expected


def test_a_warm_started_torque_optimizer_shared_by_threads_keeps_every_optimum(geometry):
    todo = states(12)
    cold = tr.TorqueOptimizer(geometry, part_masses(), warm_start=False)
    optima = [cold.solve(s) for s in todo]
    warm = tr.TorqueOptimizer(geometry, part_masses())  # each solve warm-starts from whichever solve came before

    def call(thread: int, k: int):
        i = (3 * thread + k) % len(todo)
        if k == 5:
            warm.reset()
        return i, warm.solve(todo[i])

    for i, r in run_threads(call, 12):
        assert r.ok == optima[i].ok
        if r.ok:
            assert r.ratio == pytest.approx(optima[i].ratio, rel=1e-6, abs=1e-9)


# ----------------------------------------------------------------------------------- RoverFilter
def test_one_rover_filter_updated_from_eight_threads_ends_where_the_serial_updates_end():
    x0, P0 = F.initial_state()
    shared, serial = F.RoverFilter(0.0, x0, P0), F.RoverFilter(0.0, x0, P0)
    # all at the filter's time (no prediction): the state after n of these updates depends on n only
    for _ in range(THREADS // 2 * 50):
        serial.update_inclinometer(0.0, 0.01, -0.02)

    def call(thread: int, k: int) -> None:
        if thread % 2:
            shared.update_inclinometer(0.0, 0.01, -0.02)
        P = shared.P
        assert np.isfinite(shared.x).all() and np.isfinite(P).all() and np.array_equal(P, P.T)

    run_threads(call, 50)
    assert np.array_equal(shared.x, serial.x)
    assert np.array_equal(shared.P, serial.P)


def run_log(filt: F.RoverFilter) -> dict:
    """``fusion_run`` over 0.5 s of a still rover's IMU and inclinometer (100 Hz and 10 Hz)."""
    imu_t = np.arange(1, 51) * 0.01
    gyro, accel = np.zeros((50, 3)), np.tile([0.0, 0.0, 9.81], (50, 1))
    incl_t = np.arange(1, 6) * 0.1
    incl = np.tile([0.01, -0.02], (5, 1))
    e = np.zeros(0)
    return _core.fusion_run(filt, imu_t, gyro, accel, incl_t, incl, e, np.zeros((0, 4)), e, e, e, np.zeros((0, 6)),
                            np.zeros((0, 36)), e, np.zeros((0, 3)), np.zeros((0, 9)))  # fmt: skip


def test_fusion_run_beside_updates_of_its_filter_runs_from_the_filter_as_it_was_at_its_start():
    x0, P0 = F.initial_state()
    updaters, calls = THREADS // 2, 10
    # serially: the run from the filter after each number of updates (all at the filter's time)
    reference, serial = {}, F.RoverFilter(0.0, x0, P0)
    for n in range(updaters * calls + 1):
        reference[run_log(serial)["x"].tobytes()] = n
        if n < updaters * calls:
            serial.update_inclinometer(0.0, 0.01, -0.02)
    assert len(reference) == updaters * calls + 1

    shared = F.RoverFilter(0.0, x0, P0)

    def call(thread: int, k: int):
        if thread < updaters:
            shared.update_inclinometer(0.0, 0.01, -0.02)
            return "update", None
        return "run", reference.get(run_log(shared)["x"].tobytes(), "no serial run")

    runs = [n for kind, n in run_threads(call, calls) if kind == "run"]
    assert len(runs) == (THREADS - updaters) * calls
    assert all(isinstance(n, int) for n in runs), runs
    assert np.array_equal(shared.x, serial.x) and np.array_equal(shared.P, serial.P)


# ----------------------------------------------------------------------- InformationFilter, Odometry
def test_one_information_filter_updated_from_eight_threads_ends_where_the_serial_updates_end():
    x0, P0 = np.zeros(4), np.eye(4)
    H, R = np.array([[1.0, 0.0, 0.5, 0.0]]), np.array([[0.2]])
    z = np.array([0.3])

    shared, serial = F.InformationFilter(x0, P0), F.InformationFilter(x0, P0)
    for _ in range(THREADS * 30):
        # the same update each time (the model evaluated once, at x0): the state after n of them
        # depends on n only
        serial.update(z, np.zeros(1), H, R)

    def call(thread: int, k: int) -> None:
        shared.update(z, np.zeros(1), H, R)
        assert np.isfinite(shared.P).all()

    run_threads(call, 30)
    assert np.array_equal(shared.x, serial.x) and np.array_equal(shared.P, serial.P)
    assert np.allclose(shared.Y, np.linalg.inv(shared.P))


def test_odometry_read_from_seven_threads_while_one_feeds_it_shows_only_whole_cycles(geometry):
    readings = [
        (0.02 * k, [0.05 * k] * 6, [0.1 * np.sin(0.1 * k), -0.1 * np.sin(0.1 * k)], 0.0, [0.0, 0.0], 0.01, 0.02)
        for k in range(400)
    ]
    serial = _core.Odometry(geometry)
    poses = {serial.pose.tobytes()}
    for r in readings:
        poses.add(np.asarray(serial.update(*r)["pose"]).tobytes())
    shared = _core.Odometry(geometry)

    def call(thread: int, k: int):
        if thread == 0:
            for r in readings[k * 20 : (k + 1) * 20]:
                shared.update(*r)
        return [shared.pose.tobytes() for _ in range(20)]

    seen = [p for ps in run_threads(call, 20) for p in ps]
    assert set(seen) <= poses, "a reader saw a pose no cycle produced"
    assert np.array_equal(shared.pose, serial.pose)
