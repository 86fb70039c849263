"""Experiments of the paper's Sect. 3: 3D-Odometry against the standard method.

- ``odometry_sharp_edges`` (Fig. 3): the rover drives over box obstacles of increasing height;
  both odometries against the ground truth, x-z profiles and errors per height.
- ``odometry_full_3d`` (Fig. 4): about 2 m over a 3D surface with slope changes and a heading
  change; the error at the goal per axis beside the paper's.

Sensor noise and encoder resolution are the simulator's defaults (``solero.sim.SensorNoise()``).
"""

from __future__ import annotations

import functools
import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .. import WHEEL_NAMES, InputError, odometry
from .. import evaluate as ev
from ..sim import Rover, SensorNoise, Terrain, contact_report
from . import ClaimResult, Context, Experiment, ExperimentResult, register, require_sound
from .parallel import parallel_map

PAPER_FULL_3D = {"x": 1.4, "y": 2.0, "z": 2.8, "yaw": 4.0}


def _profile_rms(traj, truth) -> dict[str, float]:
    _, e = ev.position_errors(traj, truth)
    return {"x": float(np.sqrt(np.mean(e[:, 0] ** 2))), "z": float(np.sqrt(np.mean(e[:, 2] ** 2)))}


SHARP_EDGE_RUNS = 3  # sensor-noise seeds per height: one inclinometer bias alone moves z by 2 mm/m
# Every run aims this far past its goal: aimed at the goal itself, pure pursuit ends in a turn at its
# curvature limit (``Rover.drive``); the traverses of Figs. 3-4 are straight or gently curved.
RUN_OUT_M = 0.7


def sharp_edge_run(height: float, seed: int) -> tuple[dict, object, dict]:
    """One run of the sharp-edges experiment: both odometries over a ``height`` m block (sensor-noise
    seed ``seed``). Returns the run's numbers, the truth and the two trajectories."""
    log = require_sound(
        Rover(Terrain.steps([height], [0.6], lengths=0.5), seed=seed).drive(
            [(1.8, 0.0)], speed=0.1, timeout=80, run_out=RUN_OUT_M
        ),
        f"sharp edges, {height * 100:.1f} cm block, seed {seed}",
    )
    run = {"seed": seed, "completed": log.meta["completed"]}
    trajs = {}
    for method in ("3d", "standard"):
        tr = odometry.run(log, method)
        trajs[method] = tr
        g = ev.goal_error(tr, log.truth)
        rms = _profile_rms(tr, log.truth)
        run[method] = {"goal_x_pct": g["x"], "goal_z_pct": g["z"], "rms_x_m": rms["x"], "rms_z_m": rms["z"]}
    return run, log.truth, trajs


def run_sharp_edges(ctx: Context) -> ExperimentResult:
    # Heights the rover crosses with its default controller (6-10 cm blocks stop its rear wheel: #5).
    heights = [0.03, 0.116] if ctx.quick else [0.02, 0.035, 0.05, 0.116, 0.13]
    seeds = [ctx.seed] if ctx.quick else [ctx.seed + k for k in range(SHARP_EDGE_RUNS)]
    results = iter(parallel_map(sharp_edge_run, [(h, seed) for h in heights for seed in seeds], ctx.workers))
    rows, profiles = [], []
    for h in heights:
        runs = []
        for seed in seeds:
            run, truth, trajs = next(results)
            runs.append(run)
            if seed == seeds[0]:
                profiles.append((h, truth, trajs))
        done = [r for r in runs if r["completed"]]
        row = {"height_m": h, "completed": len(done) == len(runs), "runs": runs}
        for method in ("3d", "standard"):
            row[method] = {
                k: float(np.mean([r[method][k] for r in done])) if done else float("nan") for k in runs[0][method]
            }
        rows.append(row)
    fig, axes = plt.subplots(len(profiles), 1, figsize=(7, 2.3 * len(profiles)), squeeze=False)
    for ax, (h, truth, trajs) in zip(axes[:, 0], profiles, strict=True):
        ax.plot(truth.positions[:, 0], truth.positions[:, 2], "k", label="truth")
        ax.plot(trajs["3d"].positions[:, 0], trajs["3d"].positions[:, 2], "tab:green", label="3D-Odometry")
        ax.plot(trajs["standard"].positions[:, 0], trajs["standard"].positions[:, 2], "tab:red", label="standard")
        ax.set_title(f"block {h * 100:.1f} cm high", fontsize=9)
        ax.set_ylabel("z [m]")
    axes[-1, 0].set_xlabel("x [m]")
    axes[0, 0].legend(fontsize=8)
    figure = ctx.save_figure(fig, "odometry_sharp_edges", dpi=100)
    valid = [r for r in rows if r["completed"]]
    # every height must have completed all its runs: a claim over the heights that happened to finish is none
    better = len(valid) == len(rows) and all(
        r["3d"]["rms_x_m"] < r["standard"]["rms_x_m"] and r["3d"]["rms_z_m"] < r["standard"]["rms_z_m"] for r in valid
    )
    # The x gap per height (standard minus 3D), its mean over the noise seeds and the standard error
    # of that mean. "Grows" allows a step down within twice the standard error of the difference:
    # a decrease the sensor noise alone produces is no evidence that the gap shrinks.
    per_run = [
        np.array([q["standard"]["rms_x_m"] - q["3d"]["rms_x_m"] for q in r["runs"] if q["completed"]]) for r in valid
    ]
    gaps = [float(g.mean()) for g in per_run]
    errors = [float(g.std(ddof=1) / np.sqrt(len(g))) if len(g) > 1 else 0.0 for g in per_run]
    strictly = len(gaps) >= 2 and all(b >= a for a, b in itertools.pairwise(gaps))
    growing = len(gaps) >= 2 and all(
        gaps[k + 1] >= gaps[k] - 2 * float(np.hypot(errors[k], errors[k + 1])) for k in range(len(gaps) - 1)
    )
    text = "; ".join(
        f"{r['height_m'] * 100:.1f} cm: RMS x {r['3d']['rms_x_m'] * 1e3:.0f}/{r['standard']['rms_x_m'] * 1e3:.0f} mm, "
        f"z {r['3d']['rms_z_m'] * 1e3:.0f}/{r['standard']['rms_z_m'] * 1e3:.0f} mm"
        for r in valid
    )
    claim = ClaimResult(
        "S3.sharp_edges",
        f"3D/standard profile errors — {text}; 3D better in x and z everywhere: {better}; x gap "
        f"{' / '.join(f'{g * 1e3:.1f}±{e * 1e3:.1f}' for g, e in zip(gaps, errors, strict=True))} mm grows with height "
        f"(within twice its standard error): {growing} (strictly: {strictly})",
        better and growing,
        f"Terrain.steps(block 0.5 m long at x = 0.6 m), 1.8 m at 0.1 m/s, default sensor noise; profile RMS against the truth, "
        f"the mean of {len(seeds)} runs with sensor-noise seeds {seeds[0]}-{seeds[-1]} per height (profiles: seed {seeds[0]}).",
    )
    return ExperimentResult({"heights": rows, "x_gap_m": gaps, "x_gap_se_m": errors}, [claim], [figure])


FULL_3D_WAYPOINTS = [(0.6, 0.0), (1.2, 0.1), (1.7, 0.35), (2.1, 0.7)]
FULL_3D_OTHER_TERRAINS = 5  # hills drawn with the next seeds: how far the one run generalises


#: The calibration drive of the effective track (:func:`track_calibration_log`): on flat ground at
#: 0.1 m/s, this long at each of these curvatures (1/m), a left turn then a right one.
TRACK_CALIBRATION_S = 25.0
TRACK_CALIBRATION_CURVATURES = (1.0, -1.0)


def track_calibration_log(seed: int):
    """The effective track's calibration drive: flat ground, two 25 s turns of 1 m radius, left then
    right (:data:`TRACK_CALIBRATION_CURVATURES`), the rover's own sensors (seed ``seed``)."""
    k1, k2 = TRACK_CALIBRATION_CURVATURES
    log = Rover(Terrain.flat(), seed=seed).run(
        2 * TRACK_CALIBRATION_S, lambda t: (0.1, k1 if t < TRACK_CALIBRATION_S else k2)
    )
    return require_sound(log, "the effective track's calibration drive")


@functools.lru_cache(maxsize=4)
def track_calibration(seed: int) -> odometry.TrackCalibration:
    """The effective track fitted to :func:`track_calibration_log` against the rover's gyro (one
    drive per seed and process: the full-3D and the random-ground experiments share it)."""
    return odometry.calibrate_track_scale(track_calibration_log(seed), reference="imu")


def _full_3d_run(
    terrain_seed: int, seed: int, track_scale: float
) -> tuple[object, dict[str, dict[str, float]], dict[str, object]]:
    """The full-3D path over ``Terrain.hills(terrain_seed)``: (whether the run completed and its
    truth, the goal errors of both odometries and of 3D-Odometry with the calibrated effective
    track, ``"3d_calibrated"``, their trajectories)."""
    terrain = Terrain.hills(seed=terrain_seed, amplitude=0.05, wavelength=0.8, size=6.0)
    log = require_sound(
        Rover(terrain, seed=seed).drive(FULL_3D_WAYPOINTS, speed=0.1, timeout=90, run_out=RUN_OUT_M),
        f"full 3D over Terrain.hills(seed={terrain_seed})",
    )
    trajs = {method: odometry.run(log, method) for method in ("3d", "standard")}
    trajs["3d_calibrated"] = odometry.run(log, "3d", track_scale=track_scale)
    res = {}
    for method, tr in trajs.items():
        g = ev.goal_error(tr, log.truth)
        res[method] = {k: g[k] for k in ("x", "y", "z", "yaw", "yaw_pct", "path_length", "heading_change")}
    return (bool(log.meta["completed"]), log.truth), res, trajs


def _within_twice_paper(r: dict) -> bool:
    """Whether a goal error (``x``, ``y``, ``z`` in %, ``yaw_pct``) is within twice the paper's on every axis."""
    return (
        r["x"] <= 2 * PAPER_FULL_3D["x"]
        and r["y"] <= 2 * PAPER_FULL_3D["y"]
        and r["z"] <= 2 * PAPER_FULL_3D["z"]
        and r["yaw_pct"] is not None
        and r["yaw_pct"] <= 2 * PAPER_FULL_3D["yaw"]
    )


def run_full_3d(ctx: Context) -> ExperimentResult:
    waypoints = FULL_3D_WAYPOINTS
    # The same path over other hills (terrain seeds after the claim's): the paper reports one run;
    # these say how typical it is.
    terrain_seeds = [ctx.seed + 4] + [ctx.seed + 5 + k for k in range(0 if ctx.quick else FULL_3D_OTHER_TERRAINS)]
    # The effective track, calibrated as a field team would: a drive on flat ground against the
    # rover's own gyro (its four fixed bogie wheels scrub sideways in turns).
    calibration = track_calibration(ctx.seed)
    scale = calibration.track_scale
    results = parallel_map(_full_3d_run, [(s, ctx.seed, scale) for s in terrain_seeds], ctx.workers)
    ((completed, truth), res, trajs), rest = results[0], results[1:]
    others = [other["3d"] for (done, _), other, _ in rest if done]
    others_cal = [other["3d_calibrated"] for (done, _), other, _ in rest if done]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for method, colour in (("3d", "tab:green"), ("3d_calibrated", "tab:blue"), ("standard", "tab:red")):
        tr = trajs[method]
        axes[0].plot(
            tr.positions[:, 0],
            tr.positions[:, 1],
            colour,
            label=method.replace("_", ", ") + (" track" if "cal" in method else ""),
        )
        axes[1].plot(tr.distances(), tr.positions[:, 2], colour, label=method)
    axes[0].plot(truth.positions[:, 0], truth.positions[:, 1], "k", label="truth")
    axes[1].plot(truth.distances(), truth.positions[:, 2], "k", label="truth")
    axes[0].set_aspect("equal")
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[1].set_xlabel("distance travelled [m]")
    axes[1].set_ylabel("z [m]")
    axes[0].legend(fontsize=8)
    figure = ctx.save_figure(fig, "odometry_full_3d", dpi=100)
    r = res["3d"]
    yaw_pct = r["yaw_pct"] if r["yaw_pct"] is not None else float("inf")
    within = _within_twice_paper(r)
    spread = ""
    summary = {}
    if others:
        for axis in ("x", "y", "z", "yaw", "yaw_pct"):
            values = np.array([o[axis] for o in others], dtype=float)
            summary[axis] = {"median": float(np.median(values)), "max": float(np.max(values))}
        passing = sum(_within_twice_paper(o) for o in others)
        spread = (
            f"; on {len(others)} other hills, median (worst) εx {summary['x']['median']:.1f} ({summary['x']['max']:.1f}) %, "
            f"εy {summary['y']['median']:.1f} ({summary['y']['max']:.1f}) %, εz {summary['z']['median']:.1f} ({summary['z']['max']:.1f}) %, "
            f"εψ {summary['yaw']['median']:.1f}° ({summary['yaw']['max']:.1f}°) = {summary['yaw_pct']['median']:.1f} ({summary['yaw_pct']['max']:.1f}) %, "
            f"{passing} of {len(others)} within twice the paper's"
        )
    rc = res["3d_calibrated"]
    within_cal = _within_twice_paper(rc)
    spread_cal = ""
    if others_cal:
        med = {axis: float(np.median([o[axis] for o in others_cal])) for axis in ("yaw", "yaw_pct")}
        worst = {axis: float(np.max([o[axis] for o in others_cal])) for axis in ("yaw", "yaw_pct")}
        spread_cal = (
            f"; on the other hills median (worst) εψ {med['yaw']:.1f}° ({worst['yaw']:.1f}°) = {med['yaw_pct']:.1f} "
            f"({worst['yaw_pct']:.1f}) %, {sum(_within_twice_paper(o) for o in others_cal)} of {len(others_cal)} within twice the paper's"
        )
    claim = ClaimResult(
        "S3.full_3d",
        f"3D-Odometry over {r['path_length']:.2f} m: εx {r['x']:.1f} %, εy {r['y']:.1f} %, εz {r['z']:.1f} %, "
        f"εψ {r['yaw']:.1f}° = {yaw_pct:.1f} % of {r['heading_change']:.0f}° turned "
        f"(standard: {res['standard']['x']:.1f} / {res['standard']['y']:.1f} / {res['standard']['z']:.1f} %); within twice the paper's: {within}"
        f"{spread}. With the effective track calibrated on flat ground against the gyro (track_scale {scale:.3f}): "
        f"εx {rc['x']:.1f} %, εy {rc['y']:.1f} %, εz {rc['z']:.1f} %, εψ {rc['yaw']:.1f}° = {rc['yaw_pct']:.1f} %; "
        f"within twice the paper's: {within_cal}{spread_cal}",
        within,
        f"Terrain.hills(seed={ctx.seed + 4}, 5 cm, 0.8 m), waypoints {waypoints}, 0.1 m/s, default noise; yaw % of the accumulated heading change. "
        f"The claim is the one run, as the paper's, with the paper's kinematics (the geometric track); the other hills (seeds "
        f"{ctx.seed + 5}-{ctx.seed + 4 + FULL_3D_OTHER_TERRAINS}, same path) are reported beside it, and 3D-Odometry with the "
        f"effective track fitted to a calibration drive on flat ground (two 25 s turns of 1 m radius, left and right, against the "
        f"rover's gyro: odometry.calibrate_track_scale; its z-gyro bias fitted {calibration.gyro_bias_rad_s:.2e} rad/s).",
    )
    metrics = {
        "methods": res,
        "completed": completed,
        "other_terrains": {"runs": others, "summary": summary, "calibrated_runs": others_cal},
        "track_calibration": {
            "track_scale": scale,
            "gyro_bias_rad_s": calibration.gyro_bias_rad_s,
            "turned_rad": calibration.turned_rad,
            "residual_rad": calibration.residual_rad,
        },
    }
    return ExperimentResult(metrics, [claim], [figure])


#: Contact normals of one wheel further apart than this touch two surfaces, rad.
ONE_SURFACE_RAD = float(np.radians(10.0))


def true_contact_angles(log) -> tuple[np.ndarray, np.ndarray]:
    """The simulator's contact angles ``(N, 6)`` in the convention of the estimate (the elevation of
    the ground tangent relative to the body x axis in the body x-z plane), and where they exist.

    A wheel's contact angle exists where it touches one surface: MuJoCo reports its contact (so
    there is a normal) and its contacts' normals agree within :data:`ONE_SURFACE_RAD`. At a step's
    foot a wheel touches the ground and the face at once; the force-weighted mean of the two normals
    is no wheel-ground contact angle (the paper's footnote: "the wheel-ground contact angles", one
    per wheel and contact), and neither is an angle where only the distance says the wheel touches.
    """
    w = log.wheels
    normals = w.contact_normal  # world frame, terrain -> wheel
    rot = log.truth.rotation_matrices()  # world_from_body
    n_body = np.einsum("nji,nwj->nwi", rot, normals)
    known = np.linalg.norm(normals, axis=-1) > 0.5
    one_surface = w.contact_spread <= ONE_SURFACE_RAD if "contact_spread" in w else np.ones_like(known)
    return np.arctan2(-n_body[..., 0], n_body[..., 2]), w.in_contact & known & one_surface


#: The largest slip of any wheel at which :func:`kinematics_holds` still counts a sample.
KINEMATICS_SLIP = 0.05
#: A wheel carries load above this normal force, N.
LOADED_N = 0.5


def kinematics_holds(log) -> np.ndarray:
    """Where the premises of 3D-Odometry's kinematics hold in a simulator log ``(N,)``: all six
    wheels on the ground (normal force above :data:`LOADED_N`) and none slipping by more than
    :data:`KINEMATICS_SLIP` (the simulator's truth, not a sensor). Outside it a bogie whose wheels
    hang in the air or spin moves as its rolling does not say, and the angles it gives are no
    measurement."""
    w = log.wheels
    return (w.normal_force > LOADED_N).all(axis=1) & (np.abs(w.slip) <= KINEMATICS_SLIP).all(axis=1)


#: The rolling over which :func:`contact_angles_from_true_motion` takes a wheel centre's motion, m.
TRUE_MOTION_STEP_M = 0.002
#: How far the centre's motion over that rolling may differ from it (a fraction of the rolling)
#: for the motion to be the wheel's path; beyond it the wheel slips or is stalled and the last
#: angle is held.
TRUE_MOTION_TOLERANCE = 0.5


def contact_angles_from_true_motion(log) -> np.ndarray:
    """The contact angles ``(N, 6)`` (rad, the convention of the estimate) that the wheels' motion
    gives where it is known exactly: the reference for a kinematic estimator such as 3D-Odometry,
    whose angle is the direction of a wheel centre's motion (a wheel rolling on rigid ground moves
    along its tangent). It is one rule, not a proven limit: another step or tolerance, or a rule
    that reads more than the motion (a stall taken for a face), can do better or worse.

    Per wheel, causally: each time the wheel has rolled :data:`TRUE_MOTION_STEP_M` (encoders), the
    simulator's true centre displacement since the last such time, in the body's x-z plane at the
    sample, is the ground's tangent, where its length is the rolling's within
    :data:`TRUE_MOTION_TOLERANCE`; otherwise (a wheel spinning against a face, slipping, or in the
    air) the last angle is held; before a wheel's first such step it is 0 (level). Needs the
    simulator's wheel centres (``log.wheels.centre``) and a truth that spans the wheels' times."""
    for stream in ("wheels", "truth", "encoders"):
        if stream not in log:
            raise InputError(
                f"log: the true-motion reference needs a {stream!r} stream; the log has {list(log.streams)}"
            )
    w = log.wheels
    if "centre" not in w:
        raise InputError(
            "log: expected the simulator's wheel centres (log.wheels.centre, world frame); this log has none"
        )
    centre = np.asarray(w.centre, dtype=float)
    body_from_world = np.transpose(log.truth.interpolate(w.t).rotation_matrices(), (0, 2, 1))
    enc = log.encoders
    radius = log.meta["geometry"]["wheel_radius_m"]
    rolled = np.stack([np.interp(w.t, enc.t, a) for a in np.asarray(enc.wheel_angle).T], axis=1) * radius
    angles = np.zeros(centre.shape[:2])
    for wheel in range(centre.shape[1]):
        anchor, angle = 0, 0.0
        for k in range(len(w.t)):
            rolling = rolled[k, wheel] - rolled[anchor, wheel]
            if abs(rolling) >= TRUE_MOTION_STEP_M:
                motion = body_from_world[k] @ (centre[k, wheel] - centre[anchor, wheel])
                if abs(np.linalg.norm(motion) - abs(rolling)) <= TRUE_MOTION_TOLERANCE * abs(rolling):
                    x, z = np.sign(rolling) * motion[[0, 2]]
                    angle = float(np.arctan2(z, x))
                anchor = k
            angles[k, wheel] = angle
    return angles


def _contact_rms_deg(est: np.ndarray, true: np.ndarray, mask: np.ndarray) -> dict[str, float]:
    """Per wheel, the RMS of ``est - true`` (rad, ``(N, 6)``) over ``mask`` (``(N, 6)``), degrees."""
    return {
        w: float(np.degrees(np.sqrt(np.mean((est[mask[:, i], i] - true[mask[:, i], i]) ** 2))))
        for i, w in enumerate(WHEEL_NAMES)
    }


def _per_wheel_text(rows: dict[str, dict[str, float]], head=lambda r: "") -> str:
    """``name<head>: wheel x°, ...; ...`` (``head(row)`` after each name)."""
    return "; ".join(f"{n}{head(r)}: " + ", ".join(f"{w} {r[w]:.1f}°" for w in WHEEL_NAMES) for n, r in rows.items())


def _fork_free(log) -> np.ndarray:
    """Where the fork is off its stops in a simulator log ``(N,)`` (within its travel)."""
    lo, hi = log.meta["joint_ranges"]["fork"]
    fork = log.diagnostics.fork_true
    return (fork > lo + 0.01) & (fork < hi - 0.01)


def run_contact_angles(ctx: Context) -> ExperimentResult:
    """The footnote of Sect. 3: 3D-Odometry also computes the wheel-ground contact angles."""
    terrains = {"block 11.6 cm": Terrain.steps([0.116], [0.6], lengths=0.5)}
    if not ctx.quick:
        terrains["hills"] = Terrain.hills(seed=ctx.seed + 4, amplitude=0.05, wavelength=0.8, size=6.0)
    rows, within, exact, domain, motion = {}, {}, {}, {}, {}

    def drive(terrain: Terrain, what: str, **rover: object) -> tuple:
        log = require_sound(
            Rover(terrain, seed=ctx.seed, **rover).drive([(1.8, 0.0)], speed=0.1, timeout=80, run_out=RUN_OUT_M),
            f"contact angles over the {what}",
        )
        return (log, odometry.run_with_contacts(log, "3d").contact_angle, *true_contact_angles(log))

    for name, terrain in terrains.items():
        # the same drive with exact sensors: what the kinematics itself gets wrong
        _, est, true, valid = drive(terrain, f"{name}, exact sensors", noise=SensorNoise.exact())
        exact[name] = _contact_rms_deg(est, true, valid)
        log, est, true, valid = drive(terrain, name)
        free = _fork_free(log)  # where the chassis is within its travel
        holds = kinematics_holds(log) & free
        rows[name] = _contact_rms_deg(est, true, valid)
        motion[name] = _contact_rms_deg(contact_angles_from_true_motion(log), true, valid)
        within[name] = {
            **_contact_rms_deg(est, true, valid & free[:, None]),
            "fork_on_a_stop": float(1.0 - free.mean()),
        }
        domain[name] = {**_contact_rms_deg(est, true, valid & holds[:, None]), "share_of_the_run": float(holds.mean())}
    # hills the experiment was not built on: the full-3D experiment's other hills, on this path
    others = []
    for seed in range(ctx.seed + 5, ctx.seed + 5 + (0 if ctx.quick else FULL_3D_OTHER_TERRAINS)):
        terrain = Terrain.hills(seed=seed, amplitude=0.05, wavelength=0.8, size=6.0)
        log, est, true, valid = drive(terrain, f"hills of seed {seed}")
        others.append(
            {
                "terrain_seed": seed,
                "rms_deg": _contact_rms_deg(est, true, valid),
                "rms_deg_from_the_true_motion": _contact_rms_deg(contact_angles_from_true_motion(log), true, valid),
                "fork_on_a_stop": float(1.0 - _fork_free(log).mean()),
            }
        )
    text_others = "; ".join(
        f"seed {r['terrain_seed']}: {min(r['rms_deg'].values()):.1f}-{max(r['rms_deg'].values()):.1f}° "
        f"(true motion {max(r['rms_deg_from_the_true_motion'].values()):.1f}° at most, fork on a stop "
        f"{r['fork_on_a_stop']:.0%})"
        for r in others
    )
    text, text_exact = _per_wheel_text(rows), _per_wheel_text(exact)
    text_free = _per_wheel_text(within, lambda r: f" (fork on a stop {r['fork_on_a_stop']:.0%} of the time)")
    text_domain = _per_wheel_text(domain, lambda r: f" ({r['share_of_the_run']:.0%} of the run)")
    text_motion = _per_wheel_text(motion)
    return ExperimentResult(
        {
            "rms_deg": rows,
            "rms_deg_fork_off_its_stops": within,
            "rms_deg_exact_sensors": exact,
            "rms_deg_where_the_kinematics_holds": domain,
            "rms_deg_from_the_true_motion": motion,
            "other_hills": others,
        },
        [],
        [],
        notes=f"Contact-angle RMS error per wheel where the wheel touches one surface (goal: 5°): {text}. "
        f"With the fork off its stops as well: {text_free}. The same drives with exact sensors (no noise, "
        f"bias or quantisation; what 3D-Odometry's no-slip kinematics itself gets wrong at faces, landings and "
        f"slip): {text_exact}. Where the kinematics' premises hold (all six wheels loaded, none slipping more "
        f"than {KINEMATICS_SLIP:.0%}, the fork off its stops): {text_domain}. The angles from the wheels' "
        f"true motion (each wheel centre's true motion over every {TRUE_MOTION_STEP_M * 1e3:.0f} mm of rolling, "
        f"held where it differs from the rolling by over {TRUE_MOTION_TOLERANCE:.0%}; about what 3D-Odometry would "
        f"give if it knew every wheel's motion exactly): {text_motion}."
        + (f" Over {len(others)} other hills (same path and amplitude), per wheel: {text_others}." if others else ""),
    )


#: The random-ground family's path: an S-bend through the generator's corridor (heading changes of
#: about ±28°), 3 m; each surface is ``Terrain.random(seed)`` at its defaults.
RANDOM_GROUND_WAYPOINTS = [(1.0, 0.0), (2.0, 0.25), (3.0, 0.0)]
RANDOM_GROUND_SEEDS = 10


def random_ground_run(seed: int, track_scale: float | None = None) -> dict:
    """One run of the random-ground family: both odometries over ``Terrain.random(seed)`` along
    :data:`RANDOM_GROUND_WAYPOINTS` (sensor-noise seed = terrain seed), and with ``track_scale``
    3D-Odometry with that effective track as well (``"3d_calibrated"``). Returns per method the z
    profile RMS (m) and the goal errors (%, yaw in degrees and ``yaw_pct`` of the heading change),
    and the run's contact report."""
    log = require_sound(
        Rover(Terrain.random(seed), seed=seed).drive(RANDOM_GROUND_WAYPOINTS, speed=0.1, run_out=RUN_OUT_M),
        f"random ground seed {seed}",
    )
    row: dict = {"seed": seed, "outcome": log.meta["outcome"]}
    runs = {"3d": ("3d", 1.0), "standard": ("standard", 1.0)}
    if track_scale is not None:
        runs["3d_calibrated"] = ("3d", float(track_scale))
    for name, (method, scale) in runs.items():
        tr = odometry.run(log, method, track_scale=scale)
        _, e = ev.position_errors(tr, log.truth)
        g = ev.goal_error(tr, log.truth)
        row[name] = {
            "z_rms_m": float(np.sqrt(np.mean(e[:, 2] ** 2))),
            **{k: float(g[k]) for k in ("x", "y", "z", "yaw", "path_length")},
            "yaw_pct": float(g["yaw_pct"]) if g["yaw_pct"] is not None else None,
        }
    report = contact_report(log)
    row["six_wheels"] = report.six_wheels
    row["beyond_travel"] = report.beyond_travel_fraction
    return row


def run_random_ground(ctx: Context) -> ExperimentResult:
    """3D-Odometry on ground no experiment was tuned on (issue #16): the random-heightfield family."""
    seeds = [ctx.seed + k for k in range(2 if ctx.quick else RANDOM_GROUND_SEEDS)]
    # the effective track from the full-3D experiment's calibration drive (flat ground, the gyro)
    scale = track_calibration(ctx.seed).track_scale
    rows = parallel_map(random_ground_run, [(s, scale) for s in seeds], ctx.workers)
    done = [r for r in rows if r["outcome"] == "reached"]
    z_better = [r["3d"]["z_rms_m"] < r["standard"]["z_rms_m"] for r in done]
    within = [all(r["3d"][a] <= 2 * PAPER_FULL_3D[a] for a in ("x", "y", "z")) for r in done]
    worst = {a: max(r["3d"][a] for r in done) for a in ("x", "y", "z", "yaw")} if done else {}

    def within_paper(r: dict) -> bool:  # the paper's own errors (not twice), heading included
        return (
            all(r[a] <= PAPER_FULL_3D[a] for a in ("x", "y", "z"))
            and r["yaw_pct"] is not None
            and r["yaw_pct"] <= PAPER_FULL_3D["yaw"]
        )

    paper = {m: sum(within_paper(r[m]) for r in done) for m in ("3d", "3d_calibrated")}
    median_yaw = {
        m: float(np.median([r[m]["yaw"] for r in done])) if done else float("nan") for m in ("3d", "3d_calibrated")
    }
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(seeds, [r["standard"]["z_rms_m"] * 1e3 for r in rows], "o", color="tab:red", label="standard")
    ax.plot(seeds, [r["3d"]["z_rms_m"] * 1e3 for r in rows], "o", color="tab:green", label="3D-Odometry")
    ax.set_xlabel("Terrain.random seed")
    ax.set_ylabel("z profile RMS error [mm]")
    ax.legend(fontsize=8)
    figure = ctx.save_figure(fig, "odometry_random_ground", dpi=100)
    notes = (
        f"Random ground (Terrain.random seeds {seeds[0]}-{seeds[-1]}, defaults; S-bend {RANDOM_GROUND_WAYPOINTS}, "
        f"0.1 m/s; {len(done)} of {len(rows)} runs reached the goal): 3D-Odometry's z profile better than the "
        f"standard method's in {sum(z_better)} of {len(done)}; its goal error within twice the paper's on x, y and z in "
        f"{sum(within)} of {len(done)} (worst εx {worst.get('x', float('nan')):.2f} %, εy {worst.get('y', float('nan')):.2f} %, "
        f"εz {worst.get('z', float('nan')):.2f} %, εψ {worst.get('yaw', float('nan')):.1f}°); the front wheel beyond the "
        f"fork's travel in {np.mean([r['beyond_travel'] for r in rows]):.0%} of the cycles on average (contact_report). "
        f"Within the paper's own errors (εx 1.4, εy 2, εz 2.8 %, εψ 4 % of the turn): {paper['3d']} of {len(done)} with the "
        f"geometric track (median εψ {median_yaw['3d']:.1f}°), {paper['3d_calibrated']} of {len(done)} with the effective track "
        f"calibrated on flat ground against the gyro (track_scale {scale:.3f}; median εψ {median_yaw['3d_calibrated']:.1f}°)."
    )
    metrics = {
        "runs": rows,
        "z_better": int(sum(z_better)),
        "within_twice_paper": int(sum(within)),
        "n": len(done),
        "track_scale": scale,
        "within_paper": paper,
    }
    return ExperimentResult(metrics, [], [figure], notes=notes)


register(
    Experiment(
        "odometry_random_ground",
        "Sect. 3 (issue #16)",
        "3D-Odometry against the standard method on seeded random heightfields",
        run_random_ground,
        {"seeds": RANDOM_GROUND_SEEDS, "waypoints": RANDOM_GROUND_WAYPOINTS, "quick": {"seeds": 2}},
    )
)
register(
    Experiment(
        "odometry_contact_angles",
        "Sect. 3 (footnote)",
        "Wheel-ground contact angles against the simulator's contact normals",
        run_contact_angles,
        {"speed_m_s": 0.1},
    )
)
register(
    Experiment(
        "odometry_sharp_edges",
        "Sect. 3, Fig. 3",
        "3D-Odometry vs the standard method over box obstacles",
        run_sharp_edges,
        {"speed_m_s": 0.1},
    )
)
register(
    Experiment(
        "odometry_full_3d",
        "Sect. 3, Fig. 4",
        "3D-Odometry on a 3D surface with a heading change",
        run_full_3d,
        {"speed_m_s": 0.1},
    )
)
