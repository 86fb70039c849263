"""Errors of an estimated trajectory against ground truth, as the paper reports them and as the field does.

- :func:`goal_error`: the paper's metric (Sects. 3 and 5): the error at the goal per axis as a
  percentage of the path length travelled, and the yaw error.
- :func:`ate` and :func:`rpe`: absolute and relative pose errors with evo's definitions, association
  and alignment, so that the numbers agree with ``evo_ape``/``evo_rpe`` on the same files.
- :func:`segment_drift`: KITTI-style drift over path-length segments (% translation and deg/m), with
  KITTI's 100-800 m lengths or the short rover-scale ones.

The computations run in solero's Rust core; this module validates, pairs and summarises.

Time spans (one rule, :func:`common_span`): an estimate is evaluated over the time span it shares
with the truth, ``[max(first times), min(last times)]``, whichever of the two extends beyond the
other. Estimators stamp their outputs with their own sensors' times, which need not fall inside the
truth's samples (a fused trajectory ends with the IMU's last sample, stamped half an IMU period
after the last true pose). Where the estimate extends beyond the truth, it is cut at the end of the
shared span and its pose there interpolated between its own samples (positions linearly, attitudes
by slerp); where the truth extends beyond the estimate, the truth is interpolated at the
estimate's ends. :func:`goal_error` and :func:`position_errors` follow this rule; an estimate with
no time in common with the truth (or a single instant) is refused. :func:`ate`, :func:`rpe` and
:func:`segment_drift` pair poses by nearest timestamp within ``max_dt`` as evo does, so that their
numbers agree with evo's on the same files (a pose with no true pose within ``max_dt`` is unpaired).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .errors import InputError
from .trajectory import Trajectory

__all__ = [
    "KITTI_SEGMENTS_M",
    "ROVER_SEGMENTS_M",
    "YAW_PERCENT_DEFINITION",
    "DriftResult",
    "ErrorStats",
    "associate",
    "ate",
    "common_span",
    "goal_error",
    "position_errors",
    "rpe",
    "segment_drift",
]

#: KITTI odometry benchmark segment lengths, metres.
KITTI_SEGMENTS_M: tuple[float, ...] = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)
#: Short segments for rover-scale paths (the paper's runs are 1-3.5 m long), metres.
ROVER_SEGMENTS_M: tuple[float, ...] = (0.25, 0.5, 1.0, 1.5, 2.0)

#: How solero defines the paper's yaw percentage, which the paper leaves unstated.
YAW_PERCENT_DEFINITION = (
    "yaw error at the goal (absolute, degrees) as a percentage of the accumulated absolute heading "
    "change of the true path (sum of |wrapped yaw increments|)"
)

_UNITS = {
    "translation": "m",
    "rotation_deg": "deg",
    "rotation_rad": "rad",
    "rotation_part": "",
    "full": "",
}


def _check_traj(value: object, name: str) -> Trajectory:
    if not isinstance(value, Trajectory):
        raise InputError(f"{name}: expected a solero.Trajectory, got {type(value).__name__}")
    return value


def _check_relation(relation: str) -> str:
    if relation not in _UNITS:
        raise InputError(f"relation: expected one of {sorted(_UNITS)}, got {relation!r}")
    return relation


@dataclass(frozen=True)
class ErrorStats:
    """Per-pair errors and their statistics (evo's: rmse, mean, median, std (population), min, max, sse).

    Attributes:
        errors: ``(M,)`` error of each pair, in ``unit``.
        t: ``(M,)`` timestamps (s) of the estimate poses the errors belong to (the later pose of an
            RPE pair).
        unit: ``"m"``, ``"deg"``, ``"rad"`` or ``""``.
        alignment: the similarity applied to the estimate, ``{"rotation", "translation", "scale"}``.
    """

    errors: np.ndarray
    t: np.ndarray
    unit: str
    alignment: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of pairs."""
        return int(self.errors.size)

    @property
    def rmse(self) -> float:
        return float(math.sqrt(np.mean(self.errors**2)))

    @property
    def mean(self) -> float:
        return float(np.mean(self.errors))

    @property
    def median(self) -> float:
        return float(np.median(self.errors))

    @property
    def std(self) -> float:
        return float(np.std(self.errors))

    @property
    def min(self) -> float:
        return float(np.min(self.errors))

    @property
    def max(self) -> float:
        return float(np.max(self.errors))

    @property
    def sse(self) -> float:
        return float(np.sum(self.errors**2))

    def summary(self) -> dict[str, float]:
        """The statistics as a dict (keys as evo's ``get_all_statistics``)."""
        return {
            "rmse": self.rmse,
            "mean": self.mean,
            "median": self.median,
            "std": self.std,
            "min": self.min,
            "max": self.max,
            "sse": self.sse,
        }


def associate(
    traj: Trajectory, truth: Trajectory, *, max_dt: float = 0.01, offset: float = 0.0
) -> tuple[Trajectory, Trajectory]:
    """The poses of ``traj`` and ``truth`` paired by nearest timestamp within ``max_dt`` seconds
    (``truth`` shifted by ``offset``), as evo's ``associate_trajectories`` pairs them.

    Raises:
        InputError: no pair within ``max_dt``, or a negative or non-finite ``max_dt``.
    """
    _check_traj(traj, "traj")
    _check_traj(truth, "truth")
    pairs = _core.associate(traj.t, truth.t, float(max_dt), float(offset))
    return traj[pairs[:, 0]], truth[pairs[:, 1]]


def _aligned(est: Trajectory, ref: Trajectory, align: str, n_align: int | None) -> tuple[np.ndarray, dict]:
    aligned, r, t, s = _core.align_poses(est.poses, ref.poses, align, n_align)
    return aligned, {"rotation": r, "translation": t, "scale": s, "mode": align}


def ate(
    traj: Trajectory,
    truth: Trajectory,
    *,
    align: str = "se3",
    relation: str = "translation",
    max_dt: float = 0.01,
    offset: float = 0.0,
    n_align: int | None = None,
) -> ErrorStats:
    """Absolute trajectory error: the APE ``E_i = Q_i^-1 P_i`` over timestamp-associated pairs.

    Args:
        traj: the estimate ``P``.
        truth: the reference ``Q``.
        align: ``"se3"`` (Umeyama, evo's ``--align``), ``"sim3"`` (``--align --correct_scale``),
            ``"scale"`` (``--correct_scale``), ``"origin"`` (``--align_origin``) or ``"none"``.
        relation: ``"translation"`` (m, the usual ATE), ``"rotation_deg"``, ``"rotation_rad"``,
            ``"rotation_part"`` or ``"full"`` (as evo's pose relations).
        max_dt: association tolerance, seconds.
        offset: time offset added to ``truth``'s timestamps for the association, seconds.
        n_align: fit the alignment on the first ``n_align`` pairs only (None: all).

    Returns:
        The per-pair errors and their statistics.

    Raises:
        InputError: bad arguments, no associated pairs, or a degenerate alignment (e.g. collinear
            positions for ``"se3"``).
    """
    _check_relation(relation)
    est, ref = associate(traj, truth, max_dt=max_dt, offset=offset)
    aligned, info = _aligned(est, ref, align, n_align)
    err = _core.ape(aligned, ref.poses, relation)
    return ErrorStats(err, est.t.copy(), _UNITS[relation], info)


def rpe(
    traj: Trajectory,
    truth: Trajectory,
    *,
    delta: float = 1.0,
    unit: str = "frames",
    relation: str = "translation",
    all_pairs: bool = False,
    rel_tol: float = 0.1,
    pairs_from: str = "estimate",
    align: str = "none",
    max_dt: float = 0.01,
    offset: float = 0.0,
) -> ErrorStats:
    """Relative pose error ``E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)`` over pose pairs ``delta`` apart.

    Args:
        delta: the pair spacing, in ``unit``.
        unit: ``"frames"`` (index distance, ``delta`` a whole number) or ``"m"`` (travelled path).
        relation: as for :func:`ate`.
        all_pairs: every pose with its partner ``delta`` ahead (within ``rel_tol * delta`` for
            metres), instead of consecutive non-overlapping pairs.
        pairs_from: ``"estimate"`` (evo's default) or ``"reference"``: whose path the pairs are
            chosen on.
        align: as for :func:`ate`; rigid alignments do not change the RPE, a scale does.

    Raises:
        InputError: bad arguments, no associated pairs, or a delta that selects no pairs.
    """
    _check_relation(relation)
    if pairs_from not in ("estimate", "reference"):
        raise InputError(f"pairs_from: expected 'estimate' or 'reference', got {pairs_from!r}")
    est, ref = associate(traj, truth, max_dt=max_dt, offset=offset)
    aligned, info = _aligned(est, ref, align, None)
    basis = aligned if pairs_from == "estimate" else ref.poses
    pairs = _core.relative_pairs(basis, float(delta), unit, float(rel_tol), bool(all_pairs))
    err = _core.rpe(aligned, ref.poses, pairs, relation)
    return ErrorStats(err, est.t[pairs[:, 1]], _UNITS[relation], info)


@dataclass(frozen=True)
class DriftResult:
    """KITTI-style segment drift.

    Attributes:
        lengths: ``(L,)`` segment lengths, metres.
        translation_pct: ``(L,)`` mean translation error per length, % of the segment length.
        rotation_deg_per_m: ``(L,)`` mean rotation error per length, deg/m.
        segments: per-segment arrays ``first``, ``last`` (pose indices), ``length``,
            ``translation_per_m``, ``rotation_per_m`` (rad/m).
    """

    lengths: np.ndarray
    translation_pct: np.ndarray
    rotation_deg_per_m: np.ndarray
    segments: dict

    @property
    def mean_translation_pct(self) -> float:
        """Mean over all segments of the translation error, % (KITTI's headline number)."""
        return float(np.mean(self.segments["translation_per_m"]) * 100.0)

    @property
    def mean_rotation_deg_per_m(self) -> float:
        """Mean over all segments of the rotation error, deg/m."""
        return float(np.degrees(np.mean(self.segments["rotation_per_m"])))


def segment_drift(
    traj: Trajectory,
    truth: Trajectory,
    *,
    lengths: tuple[float, ...] | np.ndarray = ROVER_SEGMENTS_M,
    step: int = 10,
    max_dt: float = 0.01,
) -> DriftResult:
    """Drift over path-length segments, as the KITTI odometry devkit computes it.

    Segments start every ``step`` associated poses; a segment of length ``L`` ends at the first pose
    whose reference path distance from its start exceeds ``L``. Lengths no segment fits are left out.
    Use ``lengths=KITTI_SEGMENTS_M`` for KITTI's benchmark numbers.

    Raises:
        InputError: bad arguments, or a reference path shorter than every length.
    """
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise InputError(f"step: expected an integer >= 1 (poses), got {step!r}")
    est, ref = associate(traj, truth, max_dt=max_dt)
    lens = np.asarray(lengths, dtype=np.float64).ravel()
    seg = _core.segment_drift(est.poses, ref.poses, np.ascontiguousarray(lens), int(step))
    present = np.array([length for length in lens if np.any(seg["length"] == length)])
    t_pct = np.array([np.mean(seg["translation_per_m"][seg["length"] == length]) * 100 for length in present])
    r_deg = np.array([np.degrees(np.mean(seg["rotation_per_m"][seg["length"] == length])) for length in present])
    return DriftResult(present, t_pct, r_deg, seg)


def common_span(traj: Trajectory, truth: Trajectory) -> Trajectory:
    """The estimate ``traj`` over the time span it shares with ``truth`` (the module's rule, above).

    Its samples inside ``[max(traj.t[0], truth.t[0]), min(traj.t[-1], truth.t[-1])]``; where it
    extends beyond the truth at an end, its pose at that end of the span is interpolated and added
    (the result then carries no covariances, which are not interpolated). An estimate that lies
    within the truth's span comes back as it is.

    Raises:
        InputError: not Trajectories, or less than two instants in common (no shared span).
    """
    _check_traj(traj, "traj")
    _check_traj(truth, "truth")
    t0 = max(float(traj.t[0]), float(truth.t[0]))
    t1 = min(float(traj.t[-1]), float(truth.t[-1]))
    if not t1 > t0:
        raise InputError(
            f"traj: expected an estimate sharing a time span with the truth; the estimate spans "
            f"[{traj.t[0]:.3f}, {traj.t[-1]:.3f}] s, the truth [{truth.t[0]:.3f}, {truth.t[-1]:.3f}] s"
        )
    if traj.t[0] >= t0 and traj.t[-1] <= t1:
        return traj
    inside = np.flatnonzero((traj.t > t0) & (traj.t < t1))
    times = np.concatenate([[t0], traj.t[inside], [t1]])
    return Trajectory(times, _core.interpolate_poses(traj.t, traj.poses, times), name=traj.name)


def position_errors(traj: Trajectory, truth: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Estimated minus true position at each time of the estimate over the shared span
    (:func:`common_span`): ``(t (M,), errors (M, 3))``, seconds and metres, world frame; the truth
    interpolated at the estimate's times.

    Raises:
        InputError: as :func:`common_span`.
    """
    est = common_span(traj, truth)
    return est.t.copy(), est.positions - truth.interpolate(est.t).positions


def goal_error(traj: Trajectory, truth: Trajectory, *, align: str = "origin") -> dict[str, float | str | None]:
    """The paper's error at the goal.

    Over the time span the estimate shares with the truth (:func:`common_span`): the goal is the
    end of that span, the start its beginning; the true poses there are interpolated from
    ``truth`` and the estimate's, where it extends beyond the truth, from the estimate. The path
    length is that of the true path over the span. ``t_start`` and ``t_end`` report the span.

    Args:
        align: ``"origin"`` moves the estimate rigidly so that its first pose is the true one (a no-op
            for an estimator started from the true pose, necessary for one started at identity);
            ``"none"`` compares as given.

    Returns:
        ``x``, ``y``, ``z``: |error| per world axis at the goal, % of the path length; ``x_m``, ``y_m``,
        ``z_m``: signed error (estimate - truth), m; ``yaw``: |yaw error|, degrees; ``yaw_signed``:
        degrees; ``yaw_pct``: see :data:`YAW_PERCENT_DEFINITION` (None when the true heading does
        not change); ``path_length`` (m); ``heading_change`` (degrees); ``yaw_pct_definition``;
        ``t_start``, ``t_end``: the span compared (s).

    Raises:
        InputError: fewer than two estimated poses, an estimate sharing no time span with the
            truth, a true path of zero length, or an alignment other than ``"origin"``/``"none"``.
    """
    _check_traj(traj, "traj")
    _check_traj(truth, "truth")
    if len(traj) < 2:
        raise InputError(f"traj: expected at least 2 estimated poses for a goal error, got {len(traj)}")
    traj = common_span(traj, truth)
    g = _core.goal_error(traj.t, traj.poses, truth.t, truth.poses, align)
    length = g["path_length"]
    if length <= 1e-12:
        raise InputError(
            "truth: the true path has zero length over the estimate's time span; a percentage is undefined"
        )
    dp = g["position_error"]
    heading = g["heading_change"]
    yaw = abs(g["yaw_error"])
    return {
        "x": abs(dp[0]) / length * 100.0,
        "y": abs(dp[1]) / length * 100.0,
        "z": abs(dp[2]) / length * 100.0,
        "x_m": float(dp[0]),
        "y_m": float(dp[1]),
        "z_m": float(dp[2]),
        "yaw": math.degrees(yaw),
        "yaw_signed": math.degrees(g["yaw_error"]),
        "yaw_pct": (yaw / heading * 100.0) if heading > 1e-9 else None,
        "path_length": float(length),
        "heading_change": math.degrees(heading),
        "yaw_pct_definition": YAW_PERCENT_DEFINITION,
        "t_start": float(traj.t[0]),
        "t_end": float(traj.t[-1]),
    }
