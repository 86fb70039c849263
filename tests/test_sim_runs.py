"""How a simulated run goes and how it ends: path following over polylines, and the halts
(stalled, left the terrain, tipped over) that end a run with a reason in its log.

Each MuJoCo run here is short (a few seconds of wall time); the path follower's geometry is also
checked on a kinematic unicycle, without physics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solero import InputError
from solero.experiments.traction import drive_straight
from solero.sim import PurePursuit, Rover, Terrain
from solero.sim.rover import OUTCOMES, STALL_WINDOW_S, TIP_LIMIT_RAD


def _unicycle(follower: PurePursuit, pose=(0.0, 0.0, 0.0), dt=0.02, limit_s=200.0) -> np.ndarray:
    """Drives a kinematic unicycle (the commanded speed and curvature, exactly) with ``follower``."""
    x, y, yaw = pose
    path = [(x, y)]
    for _ in range(int(limit_s / dt)):
        v, k, done = follower.command(x, y, yaw)
        if done:
            break
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + v * k * dt
        path.append((x, y))
    return np.array(path)


@pytest.mark.parametrize(
    "waypoints",
    [
        [(1.2, 0.5), (2.6, 0.2)],  # issue #16: the second leg is longer than twice the look-ahead
        [(1.0, 0.0), (1.0, 1.5), (-0.5, 1.5), (-0.5, -1.0)],  # square corners, legs of 1.5-2.5 m
        [(1.0, 0.8), (2.0, -0.8), (3.0, 0.8), (4.0, -0.8)],  # a zigzag
    ],
)
def test_the_follower_takes_every_leg_of_a_polyline_in_turn(waypoints):
    follower = PurePursuit(waypoints, 0.1, goal_tolerance=0.01)
    path = _unicycle(follower)
    nearest = [float(np.min(np.hypot(*(path - w).T))) for w in waypoints]
    # the index of the closest approach to each waypoint: they come in order
    order = [int(np.argmin(np.hypot(*(path - w).T))) for w in waypoints]
    print(f"closest approach to each waypoint {np.round(nearest, 3)} m, in order {order}")
    assert all(n < follower.lookahead for n in nearest)
    assert order == sorted(order)
    assert nearest[-1] < 0.02
    assert follower.segment == len(waypoints) - 1


def test_a_waypoint_the_turning_circle_cannot_reach_is_passed_not_circled():
    # (0, 0.5) is the centre of the rover's tightest left turn from the start: pursued, it stays
    # 0.5 m away (beyond the 0.35 m look-ahead) for ever. Once passed along its leg, the follower
    # moves on to the goal.
    follower = PurePursuit([(0.0, 0.5), (1.5, 0.5)], 0.1, goal_tolerance=0.01)
    path = _unicycle(follower, limit_s=120.0)
    turned = np.unwrap(np.arctan2(np.diff(path[:, 1]), np.diff(path[:, 0])))
    print(f"{len(path) * 0.02:.0f} s, total turn {math.degrees(turned.max() - turned.min()):.0f}°, end {path[-1]}")
    assert np.hypot(*(path[-1] - (1.5, 0.5))) < 0.1  # Rover.drive's goal tolerance
    assert turned.max() - turned.min() < math.radians(270), "no full circle"


@pytest.mark.parametrize("mirror", [1.0, -1.0])
def test_the_two_leg_flat_path_of_issue_16_reaches_its_goal(mirror):
    waypoints = [(1.2, 0.5 * mirror), (2.6, 0.2 * mirror)]
    log = Rover(Terrain.flat(), seed=11).drive(waypoints=waypoints, speed=0.1)
    p = log.truth.positions[:, :2]
    miss = float(np.hypot(*(p[-1] - waypoints[-1])))
    first = float(np.min(np.hypot(*(p - waypoints[0]).T)))
    print(f"{log.meta['reason']}; passed {first * 100:.1f} cm from the first waypoint, {log.truth.t[-1]:.1f} s")
    assert log.meta["outcome"] == "reached" and log.meta["completed"]
    assert miss < 0.1 and log.meta["goal_distance_m"] == pytest.approx(miss, abs=0.01)
    assert first < 0.35


def test_a_run_that_leaves_its_terrain_ends_with_that_reason():
    # a 3 m x 3 m heightfield from x = -0.5 to 2.5: driven straight on, the rover reaches its edge
    terrain = Terrain.heightfield(np.zeros((31, 31)), size=(3.0, 3.0), centre=(1.0, 0.0))
    rover = Rover(terrain, seed=0)
    log = rover.run(40.0, (0.1, 0.0))
    p = log.truth.positions
    print(log.meta["reason"], f"at x = {p[-1, 0]:.2f} m, z = {p[-1, 2]:.3f} m")
    assert log.meta["outcome"] == "left_terrain" and not log.meta["completed"]
    assert "front wheel left the terrain" in log.meta["reason"]
    assert 2.1 < p[-1, 0] < 2.5 and p[-1, 2] > 0.15, "stopped at the edge, not after a fall"
    assert log.truth.t[-1] < 30.0


def test_a_rover_that_tips_over_ends_its_run_with_that_reason():
    rover = Rover(Terrain.flat(), seed=0)
    rover.data.xfrc_applied[rover._chassis, 3] = 20.0  # a roll torque (N m) the chassis cannot resist
    log = rover.drive([(1.5, 0.0)], speed=0.1)
    roll = log.diagnostics.rpy_true[:, 0]
    print(log.meta["reason"], f"largest logged roll {math.degrees(np.abs(roll).max()):.0f}°")
    assert log.meta["outcome"] == "tipped_over" and not log.meta["completed"]
    assert np.abs(roll).max() > TIP_LIMIT_RAD - 0.2
    assert log.truth.t[-1] < 5.0


def test_a_stalled_rover_ends_its_run_with_that_reason_and_so_does_a_straight_traverse():
    wall = Terrain.steps([0.4], [0.5], lengths=1.0)  # 40 cm: 3.4 wheel diameters, beyond climbing
    log = Rover(wall, seed=0).drive([(1.5, 0.0)], speed=0.1)
    print(log.meta["reason"])
    assert log.meta["outcome"] == "stalled" and not log.meta["completed"]
    assert STALL_WINDOW_S < log.truth.t[-1] < STALL_WINDOW_S + 8.0
    straight = drive_straight(Rover(wall, seed=0), 1.5)
    assert straight.meta["outcome"] == "stalled" and not straight.meta["completed"]


def test_a_halt_overrides_what_the_caller_says_of_the_run():
    rover = Rover(Terrain.flat(), seed=0)
    rover.data.xfrc_applied[rover._chassis, 4] = -25.0  # pitch it over backwards
    for _ in range(100):
        rover.step(0.1, 0.0)
    assert rover.halted is not None and rover.halted[0] == "tipped_over"
    log = rover.log(completed=True, reason="my loop ended", outcome="ran")
    assert log.meta["outcome"] == "tipped_over" and not log.meta["completed"]
    assert log.meta["reason"] == rover.halted[1]
    rover.data.xfrc_applied[:] = 0.0
    rover.reset()
    assert rover.halted is None


def test_standing_still_is_no_stall():
    rover = Rover(Terrain.flat(), seed=0)
    log = rover.run(STALL_WINDOW_S + 2.0, (0.0, 0.0))
    assert log.meta["outcome"] == "ran" and log.meta["completed"]


def test_outcomes_and_bad_run_arguments_are_refused_by_name():
    rover = Rover(Terrain.flat(size=3.0), seed=0)
    rover.run(0.1)
    with pytest.raises(InputError, match="outcome"):
        rover.log(outcome="crashed")
    for bad in (0.0, -0.1, float("nan"), True):
        with pytest.raises(InputError, match="goal_tolerance"):
            rover.drive([(1.0, 0.0)], goal_tolerance=bad)
    assert set(OUTCOMES) >= {"reached", "timeout", "stalled", "left_terrain", "tipped_over", "missed_goal"}


def test_a_run_that_studies_a_stall_can_turn_the_stall_halt_off():
    wall = Terrain.steps([0.4], [0.5], lengths=1.0)
    log = Rover(wall, seed=0, stall_s=None).drive([(1.5, 0.0)], speed=0.1, timeout=20.0)
    assert log.meta["outcome"] == "timeout" and log.truth.t[-1] > 19.0
    for bad in (0.0, -1.0, True, "10"):
        with pytest.raises(InputError, match="stall_s"):
            Rover(Terrain.flat(), stall_s=bad)
