"""Six-wheel ground contact over a simulated run, and where the terrain is beyond the chassis' travel.

The paper (Sect. 2): "the parallel architecture of the bogies and the spring suspended fork provide a
high ground clearance while keeping all six motorized wheels in ground-contact at any time". A
suspension keeps a wheel on the ground only within its travel: a dip deeper than the fork lets the
front wheel drop, or a crest that needs more than a bogie's stop, leaves a wheel in the air
whatever the design. :func:`contact_report` tells the two apart from the log alone: a wheel's stretch
off the ground during which the joint that would bring it down sat on its stop (at any time in the
stretch) is *beyond the chassis' travel*; every other cycle with a wheel off the ground is a loss
the suspension should have prevented.

Which stop explains which wheel (``meta["joint_ranges"]``, the model's stops; the true joint angles
in the ``diagnostics`` stream):

- the front wheel: the fork on its lower stop (a dip deeper than the front wheel's downward travel)
  or on its upper stop (an obstacle beyond its upward travel: the rigid fork lifts the body);
- a bogie wheel: its bogie on a stop;
- the rear wheel (fixed to the body): the fork on either stop (the body's pitch about the bogie
  pivots is then no longer held by the spring: on its upper stop the body cannot pitch further to
  bring the rear down; on its lower stop the hanging front lets the body tip forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import WHEEL_NAMES
from ..errors import InputError
from ..log import SensorLog

__all__ = ["BeyondTravel", "ContactReport", "contact_report"]


@dataclass(frozen=True)
class BeyondTravel:
    """A stretch of the run where a wheel was off the ground with the joint that carries it on a stop.

    Attributes:
        t_start, t_end: first and last control cycle, s.
        x, y: where the rover centre O was at ``t_start`` (world, m).
        wheels: the wheels off the ground (``WHEEL_NAMES``).
        stop: which stop, e.g. ``"fork lower"``, ``"fork upper"``, ``"bogie_left"``.
    """

    t_start: float
    t_end: float
    x: float
    y: float
    wheels: tuple[str, ...]
    stop: str

    def __str__(self) -> str:
        return (
            f"{', '.join(self.wheels)} off the ground at ({self.x:.2f}, {self.y:.2f}) m, "
            f"t {self.t_start:.2f}-{self.t_end:.2f} s, {self.stop} stop"
        )


@dataclass(frozen=True)
class ContactReport:
    """Six-wheel contact over a run (control cycles).

    Attributes:
        cycles: control cycles in the run.
        six_wheels: fraction of all cycles with all six wheels on the ground.
        within_travel: the same fraction over the cycles where the terrain is within the chassis'
            travel (every cycle but those of ``beyond_travel``); 1.0 when there are none.
        beyond_travel_fraction: fraction of the cycles that are beyond the travel.
        wheel_off: ``(6,)`` fraction of all cycles each wheel was off the ground.
        beyond_travel: the stretches beyond the travel, in time order.
    """

    cycles: int
    six_wheels: float
    within_travel: float
    beyond_travel_fraction: float
    wheel_off: np.ndarray
    beyond_travel: tuple[BeyondTravel, ...]

    def summary(self) -> str:
        """One line: the fractions and the stretches beyond the travel."""
        text = (
            f"six wheels on the ground {self.six_wheels:.1%} of {self.cycles} cycles, "
            f"{self.within_travel:.1%} where the terrain is within the chassis' travel"
        )
        if self.beyond_travel:
            text += f"; beyond it {self.beyond_travel_fraction:.1%}: " + "; ".join(str(b) for b in self.beyond_travel)
        return text


def contact_report(log: SensorLog, *, stop_margin_rad: float = 0.01) -> ContactReport:
    """Six-wheel contact of a simulated run, within the chassis' travel and beyond it.

    Args:
        log: a log of :class:`solero.sim.Rover` (streams ``wheels``, ``diagnostics`` with the true
            ``fork_true`` and ``bogie_true``, ``truth``; ``meta["joint_ranges"]``).
        stop_margin_rad: a joint within this of a stop is on it, rad.

    Raises:
        InputError: not a simulator log with those streams, or a negative margin.
    """
    if not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    ranges = log.meta.get("joint_ranges")
    if "wheels" not in log or "diagnostics" not in log or not isinstance(ranges, dict):
        raise InputError("log: expected a solero.sim log (streams 'wheels', 'diagnostics'; meta['joint_ranges'])")
    diag = log.diagnostics
    if "fork_true" not in diag or "bogie_true" not in diag:
        raise InputError("log: its 'diagnostics' stream has no true joint angles (a log of an older solero.sim)")
    if not (isinstance(stop_margin_rad, (int, float)) and stop_margin_rad >= 0):
        raise InputError(f"stop_margin_rad: expected an angle >= 0 rad, got {stop_margin_rad!r}")
    off = ~np.asarray(log.wheels.in_contact, dtype=bool)
    n = off.shape[0]
    fork = np.asarray(diag.fork_true, dtype=float)
    bogie = np.asarray(diag.bogie_true, dtype=float)
    f_lo, f_hi = ranges["fork"]
    b_lo, b_hi = ranges["bogie"]
    fork_lower = fork >= f_hi - stop_margin_rad  # positive fork angle: the front wheel down
    fork_upper = fork <= f_lo + stop_margin_rad
    bogie_stop = (bogie <= b_lo + stop_margin_rad) | (bogie >= b_hi - stop_margin_rad)  # (N, 2)
    explained = np.zeros_like(off)
    explained[:, 0] = fork_lower | fork_upper
    explained[:, 5] = fork_lower | fork_upper
    for w, side in ((1, 0), (3, 0), (2, 1), (4, 1)):  # front_left, rear_left: left bogie
        explained[:, w] = bogie_stop[:, side]
    # A wheel's whole stretch off the ground counts as beyond the travel when the stop engaged at
    # any time in it: the wheel left the ground (or could not reach it) because of the stop, and it
    # comes back as soon as the chassis allows, which may be a few cycles after the joint left it.
    marked = np.zeros_like(off)
    for w in range(6):
        idx = np.flatnonzero(off[:, w])
        if idx.size:
            for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
                if explained[run, w].any():
                    marked[run, w] = True
    beyond = marked.any(axis=1)
    six = ~off.any(axis=1)
    within = ~beyond
    stretches = []
    t = log.wheels.t
    pos = log.truth.positions
    idx = np.flatnonzero(beyond)
    if idx.size:
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            k = int(run[0])
            wheels = tuple(WHEEL_NAMES[w] for w in np.flatnonzero(marked[run].any(axis=0)))
            if fork_lower[run].any():
                stop = "fork lower"
            elif fork_upper[run].any():
                stop = "fork upper"
            else:
                stop = " and ".join(
                    b for b, s in zip(("bogie_left", "bogie_right"), bogie_stop[run].any(axis=0), strict=True) if s
                )
            stretches.append(
                BeyondTravel(float(t[k]), float(t[run[-1]]), float(pos[k, 0]), float(pos[k, 1]), wheels, stop)
            )
    return ContactReport(
        cycles=int(n),
        six_wheels=float(six.mean()) if n else 1.0,
        within_travel=float(six[within].mean()) if within.any() else 1.0,
        beyond_travel_fraction=float(beyond.mean()) if n else 0.0,
        wheel_off=off.mean(axis=0),
        beyond_travel=tuple(stretches),
    )
