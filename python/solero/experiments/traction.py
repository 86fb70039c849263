"""Experiments of the paper's Sect. 4: wheel-slip minimisation, predictive against reactive control.

- ``traction_slip`` (Figs. 6-7): about 3.5 m over 3D surfaces, both controllers (the predictive one
  with full 3D contact forces; the paper's 20-unknown variant is run beside it), a friction sweep;
  an experiment is valid when the two final positions are within 0.1 m (the paper's rule); slip
  per wheel over distance (Fig. 7) and a table of mean and peak slip, climbing success and energy.
  Answers ``S4.predictive_less_slip`` and ``S4.low_friction``.
- ``traction_climbing``: box steps of increasing height, both controllers (``S4.climbing``).
- ``traction_statics``: the quasi-static model against MuJoCo: in static poses on slopes and rough
  ground, MuJoCo's contact forces and actuator torques satisfy ``M U = R`` (residual per weight).

Also :func:`static_check`, used by the tests, and :func:`drive_cell`, one run of the sweep.
"""

from __future__ import annotations

import math
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np

from .. import WHEEL_NAMES, traction
from ..errors import InputError
from ..log import SensorLog
from ..sim import Rover, Terrain, fork_spring, part_masses
from ..sim.control import PurePursuit
from . import (
    ClaimResult,
    Context,
    Experiment,
    ExperimentResult,
    UnsoundRunError,
    register,
    require_sound,
    sound_run,
)
from .parallel import parallel_map
from .rover import monotone_climbing

FRICTIONS = (1.0, 0.8, 0.6, 0.4, 0.3)
VALID_DISTANCE_M = 0.1  # the paper's validity rule: final positions within 0.1 m


# --------------------------------------------------------------------------- the model vs MuJoCo
def _slope(pitch_deg: float = 0.0, roll_deg: float = 0.0, friction: float = 1.0) -> Terrain:
    n = 101
    x = np.linspace(-2.0, 2.0, n)
    xx, yy = np.meshgrid(x, x)
    z = math.tan(math.radians(pitch_deg)) * xx + math.tan(math.radians(roll_deg)) * yy
    return Terrain.heightfield(z - z.min(), (4.0, 4.0), friction=friction)


#: The static poses of the check, each built when used: flat, a 12° climb, a 10° side slope, and
#: rough ground.
STATIC_TERRAINS = {
    "flat": lambda: Terrain.flat(friction=1.0),
    "climb 12°": lambda: _slope(pitch_deg=12.0),
    "side slope 10°": lambda: _slope(roll_deg=10.0),
    "rocks": lambda: Terrain.rocks(seed=3, friction=1.0, flat_start=0.0),
    "hills": lambda: Terrain.hills(seed=5, amplitude=0.06, wavelength=0.8, friction=1.0, flat_start=0.0),
}


def static_terrains() -> dict[str, Terrain]:
    """The static poses of the check (:data:`STATIC_TERRAINS`), built."""
    return {name: make() for name, make in STATIC_TERRAINS.items()}


def _wheel_forces(rover: Rover) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The contact forces on each wheel ``(6, 3)`` (world frame, N), their normal-force-weighted
    contact normals ``(6, 3)`` (MuJoCo's; the net force's direction is not the normal, traction
    tilts it) and which wheels touch."""
    force = np.zeros((6, 3))
    normals = np.zeros((6, 3))
    in_contact = np.zeros(6, bool)
    for w, _, n, f, fn in rover.wheel_contacts():
        force[w] += f
        normals[w] += fn * n
        in_contact[w] = True
    return force, normals, in_contact


def static_check(
    rover: Rover, *, hold_s: float = 1.0, variant: str = "paper", average_s: float = 0.2
) -> dict[str, object]:
    """Holds ``rover`` still (speed 0) for ``hold_s`` seconds and evaluates ``M U - R`` with MuJoCo's
    contact forces and actuator torques in ``U`` and the true joint angles, attitude and contact
    angles in the state.

    The forces and torques are averaged over the last ``average_s`` seconds of the hold: at any one
    instant the contacts' chatter accelerates the rover by up to 0.2 % of g, which a snapshot
    counts as a force residual.

    Returns a dict: ``state`` (TractionState), ``U``, ``M``, ``R``, ``residual`` (15,), and the
    largest residuals per group relative to the weight ``W``: ``force`` (N/W), ``moment``
    (N·m/(W·wheelbase)), ``wheel`` (N·m/(W·r)), ``joints`` (N·m/(W·bogie half length)).
    """
    cycles = round(hold_s * rover.controller.rate_hz)
    n_avg = max(1, min(cycles, round(average_s * rover.controller.rate_hz)))
    force = np.zeros((6, 3))
    normals = np.zeros((6, 3))
    torque = np.zeros(6)
    for k in range(cycles):
        rover.step(0.0, 0.0)
        if k >= cycles - n_avg:
            f, nrm, in_contact = _wheel_forces(rover)
            force += f / n_avg
            normals += nrm / n_avg
            torque += rover.data.actuator_force[rover._drive] / n_avg
    m, d = rover.model, rover.data
    g = rover.geometry
    body_from_world = d.xmat[rover._chassis].reshape(3, 3).T
    q = d.xquat[rover._chassis]
    roll = math.atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] ** 2 + q[2] ** 2))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (q[0] * q[2] - q[3] * q[1]))))

    def qpos(name: str) -> float:
        return float(d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]])

    bogie = np.array([qpos("bogie_left"), qpos("bogie_right")])
    fork = qpos("fork_upper")
    steering = np.array([qpos("steer_front"), qpos("steer_rear")])
    in_contact = np.linalg.norm(normals, axis=1) > 0
    force_b = force @ body_from_world.T
    n_b = normals @ body_from_world.T
    angle = np.zeros(6)
    for i in range(6):
        psi = steering[0] if i == 0 else steering[1] if i == 5 else 0.0
        h = np.array([math.cos(psi), math.sin(psi), 0.0])
        if in_contact[i]:
            angle[i] = math.atan2(-float(n_b[i] @ h), float(n_b[i][2]))
    state = traction.TractionState(
        bogie,
        fork,
        steering,
        roll,
        pitch,
        angle,
        in_contact=in_contact,
        fork_spring_torque_nm=fork_spring()(fork),
    )
    opt = traction.TorqueOptimizer(g, part_masses(), variant=variant)
    det = opt.model_details(state)
    M, R = det["M"], det["R"]
    tan, nor, axl = det["tangent"], det["normal"], det["axle"]
    n = M.shape[1]
    U = np.zeros(n)
    U[0:6] = np.einsum("ij,ij->i", force_b, tan)
    U[6:12] = np.einsum("ij,ij->i", force_b, nor)
    lat = np.einsum("ij,ij->i", force_b, axl)
    if variant == "paper":
        U[12], U[13] = lat[0], lat[5]
    else:
        U[12:18] = lat
    U[n - 6 :] = torque
    res = M @ U - R
    W = float(det["weight_n"])
    return {
        "state": state,
        "U": U,
        "M": M,
        "R": R,
        "residual": res,
        "weight_n": W,
        "force": float(np.max(np.abs(res[6:9])) / W),
        "moment": float(np.max(np.abs(res[9:12])) / (W * g.wheelbase_m)),
        "wheel": float(np.max(np.abs(res[0:6])) / (W * g.wheel_radius_m)),
        "joints": float(np.max(np.abs(res[12:15])) / (W * g.bogie_half_length_m)),
        "lateral_bogie_n": lat[1:5].tolist(),
    }


def run_statics(ctx: Context) -> ExperimentResult:
    rows = {}
    names = list(STATIC_TERRAINS)
    if ctx.quick:
        names = ["climb 12°", "rocks"]
    for name in names:
        terrain = STATIC_TERRAINS[name]()
        row = {}
        for variant in ("paper", "full3d"):
            rover = Rover(terrain, seed=ctx.seed, start=(0.0, 0.0, 0.0))
            r = static_check(rover, variant=variant)
            row[variant] = {k: r[k] for k in ("force", "moment", "wheel", "joints")}
        rows[name] = row
    text = "; ".join(
        f"{n}: paper force {r['paper']['force'] * 100:.2f} % / moment {r['paper']['moment'] * 100:.2f} % / "
        f"joints {r['paper']['joints'] * 100:.1f} %, full3d force {r['full3d']['force'] * 100:.2f} %"
        for n, r in rows.items()
    )
    return ExperimentResult({"residuals": rows}, [], [], notes=f"Largest |M U - R| relative to the weight: {text}.")


# ---------------------------------------------------------------------------------- driving runs
def check_surface(name: str) -> None:
    """Raises :class:`~solero.errors.InputError` unless ``name`` is a terrain :func:`surface` knows
    (without building it)."""
    if name in ("hills", "rocks"):
        return
    if isinstance(name, str) and name.startswith("step"):
        try:
            float(name.removeprefix("step"))
            return
        except ValueError:
            pass
    raise InputError(f"terrain: expected 'hills', 'rocks' or 'stepNN' (NN cm), got {name!r}")


def surface(name: str, friction: float, seed: int = 0) -> Terrain:
    """The 3D surfaces of the sweep (Fig. 6's kind): ``"hills"`` and ``"rocks"``; ``"stepNN"``, a
    box step NN cm high."""
    check_surface(name)
    if name == "hills":
        return Terrain.hills(seed=seed + 11, amplitude=0.04, wavelength=1.2, friction=friction, size=9.0)
    if name == "rocks":
        return Terrain.rocks(seed=seed + 12, friction=friction, size=9.0)
    h = float(name.removeprefix("step")) / 100.0
    return Terrain.steps([h], [0.8], lengths=0.6, friction=friction)


RUN_OUT_M = 0.7  # how far past the end of the measured run the path goes (twice the look-ahead)


def drive_straight(rover: Rover, distance_m: float, speed: float = 0.1, timeout: float | None = None) -> SensorLog:
    """Drives ``rover`` along the world x axis until its centre has passed ``x = distance_m`` (or
    ``timeout`` s) and returns the log (``meta["completed"]``: the distance was reached;
    ``meta["outcome"]``: ``"reached"``, ``"timeout"`` or the rover's halt, e.g. ``"stalled"``).

    The path follower aims at a point :data:`RUN_OUT_M` beyond the end, so the run ends at cruise
    speed on the straight line. Aimed at the end itself (``Rover.drive``), pure pursuit homes onto
    the goal point: once the goal is inside its look-ahead, the curvature ``2 sin(a) / d`` grows
    as the distance ``d`` shrinks, and a lateral offset of 3-4 cm turns into a 0.5 m-radius turn
    (curvature at its 2 /m limit, 28° steering) over the last 0.3 m, with a slow-down below
    0.07 m. That skid-steered hook is not the paper's straight traverse of a 3D surface (Fig. 7);
    on the hills it made 30-45 % of both controllers' mean slip."""
    follower = PurePursuit([(distance_m + RUN_OUT_M, 0.0)], speed)
    limit = timeout if timeout is not None else distance_m / speed * 1.8 + 10
    reached = False
    for _ in range(int(limit * rover.controller.rate_hz)):
        x, y, yaw = rover.true_pose()
        if x >= distance_m:
            reached = True
            break
        v, k, _ = follower.command(x, y, yaw)
        rover.step(v, k)
        if rover.halted is not None:  # stalled, off the terrain or tipped over: the log says which
            break
    reason = f"passed x = {distance_m:g} m" if reached else f"timeout after {limit:.1f} s"
    return rover.log(completed=reached, reason=reason, outcome="reached" if reached else "timeout")


SLIP_BIN_M = 0.01  # distance bin of the slip-over-distance curve (Fig. 7's axis)


def slip_over_distance(progress: np.ndarray, slip: np.ndarray, bin_m: float = SLIP_BIN_M) -> np.ndarray:
    """Fig. 7's curve: ``(K, 6)`` mean slip of each wheel in each ``bin_m`` of progress along the
    path (NaN where a wheel had no contact in a bin), from ``progress (N,)`` (m, non-decreasing)
    and ``slip (N, 6)`` (NaN where not counted).

    Its mean weighs every stretch of the traverse alike, as the paper's slip-over-distance figure
    does. A mean over time instead weighs each place by the time spent there: a rover stalled at a
    rock, wheels spinning, adds |s| = 1 (the ground speed is zero, whatever the wheels do) for as
    long as the run lasts, so in a run that ends stalled the time mean is the stalled fraction of
    the run (55 % at the rocks at μ 0.3 for both controllers) and says nothing of the traverse."""
    k = np.floor(np.asarray(progress) / bin_m).astype(int)
    k -= k.min()
    counts = np.zeros((k.max() + 1, slip.shape[1]))
    sums = np.zeros_like(counts)
    ok = ~np.isnan(slip)
    for i in range(slip.shape[1]):
        np.add.at(counts[:, i], k[ok[:, i]], 1.0)
        np.add.at(sums[:, i], k[ok[:, i]], slip[ok[:, i], i])
    return np.where(counts > 0, sums / np.maximum(counts, 1.0), np.nan)


def drive_cell(terrain: str, friction: float, controller: str, seed: int = 0, distance_m: float = 3.5) -> dict:
    """One run: ``controller`` drives ``distance_m`` straight ahead over ``surface(terrain,
    friction, seed)`` at 0.1 m/s (:func:`drive_straight`). Returns the numbers of the table (slip
    at cruise speed; ``mean_slip_per_wheel`` is -1 for a wheel never in contact) and the slip
    series."""
    rover = Rover(surface(terrain, friction, seed), controller=controller, seed=seed)
    log = drive_straight(rover, distance_m, 0.1)
    w = log.wheels
    # Slip counts where a wheel touches the ground while the rover is commanded its cruise speed
    # (a slow-down would make the slip ratio's denominator tiny, |s| -> 1 on millimetres, which
    # says nothing about traction).
    cruise = np.asarray(log.commands.speed) >= 0.095
    contact = w.in_contact & cruise[:, None]
    slip = np.where(contact, np.abs(w.slip), np.nan)
    pos = log.truth.positions
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1))])
    # Energy: mechanical work of the wheel motors (positive part), J.
    enc = log.encoders.wheel_angle
    torque = log.commands.torque
    work = np.sum(np.clip(torque[:-1] * np.diff(enc, axis=0), 0, None))
    progress = np.maximum.accumulate(pos[:, 0] - pos[0, 0])  # along the path (world x), never back
    with warnings.catch_warnings():  # a wheel that never touched: NaN, on purpose
        warnings.simplefilter("ignore", RuntimeWarning)
        binned = slip_over_distance(progress, slip)
        mean_slip, peak_slip = float(np.nanmean(binned)), float(np.nanmax(slip))
        per_wheel = np.nanmean(binned, axis=0)
        mean_slip_time = float(np.nanmean(slip))
    cell = {
        "terrain": terrain,
        "friction": float(friction),
        "controller": controller,
        "seed": int(seed),
        "completed": bool(log.meta["completed"]),
        "outcome": log.meta["outcome"],
        "sound": sound_run(log),
        "final_x": float(pos[-1, 0]),
        "final_y": float(pos[-1, 1]),
        "distance_m": float(travelled[-1]),
        "mean_slip": mean_slip,
        "peak_slip": peak_slip,
        "mean_slip_per_wheel": np.nan_to_num(per_wheel, nan=-1.0).tolist(),
        "mean_slip_time": mean_slip_time,
        "energy_j": float(work),
        "duration_s": float(log.truth.t[-1] - log.truth.t[0]),
    }
    if hasattr(rover.controller, "solve_times") and rover.controller.solve_times:
        cell["median_solve_us"] = float(np.median(rover.controller.solve_times) * 1e6)
        cell["optimiser_flags"] = dict(rover.controller.flags)
    # Slip over distance, decimated for the figure (Fig. 7).
    k = max(1, len(progress) // 400)
    cell["series"] = {"distance": progress[::k].tolist(), "slip": np.nan_to_num(slip[::k]).tolist()}
    return cell


def _pairs(cells: list[dict]) -> list[dict]:
    """Predictive vs reactive per (terrain, friction, seed), with the validity rule applied."""
    by = {}
    for c in cells:
        by.setdefault((c["terrain"], c["friction"], c["seed"]), {})[c["controller"]] = c
    out = []
    for (t, f, s), pair in sorted(by.items(), key=lambda kv: (kv[0][0], -kv[0][1], kv[0][2])):
        if {"predictive", "reactive"} - set(pair):
            continue
        p, r = pair["predictive"], pair["reactive"]
        gap = math.hypot(p["final_x"] - r["final_x"], p["final_y"] - r["final_y"])
        # the paper's validity rule, on runs that stayed on their terrain and on their wheels
        sound = bool(p.get("sound", True) and r.get("sound", True))
        out.append(
            {
                "terrain": t,
                "friction": f,
                "seed": s,
                "final_gap_m": gap,
                "valid": bool(gap < VALID_DISTANCE_M and sound),
                "sound": sound,
                "predictive_completed": p["completed"],
                "reactive_completed": r["completed"],
                "mean_slip": {"predictive": p["mean_slip"], "reactive": r["mean_slip"]},
                "mean_slip_time": {"predictive": p.get("mean_slip_time"), "reactive": r.get("mean_slip_time")},
                "peak_slip": {"predictive": p["peak_slip"], "reactive": r["peak_slip"]},
                "energy_j": {"predictive": p["energy_j"], "reactive": r["energy_j"]},
                "advantage": r["mean_slip"] - p["mean_slip"],
            }
        )
    return out


def slip_claims(cells: list[dict]) -> tuple[list[ClaimResult], list[dict]]:
    """The verdicts of ``S4.predictive_less_slip`` and ``S4.low_friction`` from finished cells."""
    pairs = _pairs(cells)
    valid = [p for p in pairs if p["valid"]]
    less = [p["mean_slip"]["predictive"] < p["mean_slip"]["reactive"] for p in valid]
    text = ", ".join(
        f"{p['terrain']} μ={p['friction']:g}: {p['mean_slip']['predictive'] * 100:.2f} vs "
        f"{p['mean_slip']['reactive'] * 100:.2f} %"
        + (
            ""
            if p["valid"]
            else f" (invalid, gap {p['final_gap_m']:.2f} m)"
            if p["sound"]
            else " (invalid: a run left its terrain or tipped over)"
        )
        for p in pairs
    )
    c1 = ClaimResult(
        "S4.predictive_less_slip",
        f"mean slip predictive vs reactive — {text}; lower in {sum(less)}/{len(valid)} valid experiments",
        (all(less) if valid else None),
        "Straight 3.5 m at 0.1 m/s (quick: 1.2 m) over solero.sim 3D surfaces; slip = |s| of each wheel "
        "in contact at cruise speed, averaged over wheels and over distance (the mean of Fig. 7's slip-over-distance "
        "curves, 1 cm bins of progress along the path; the time means are in the table as mean_slip_time); valid "
        "when the final positions are within 0.1 m.",
    )
    # Advantage against friction: the mean advantage per friction (over terrains and seeds).
    fr = sorted({p["friction"] for p in pairs}, reverse=True)
    adv = {f: float(np.mean([p["advantage"] for p in pairs if p["friction"] == f])) for f in fr}
    holds = None
    if len(fr) >= 3:
        rho = np.corrcoef(fr, [adv[f] for f in fr])[0, 1]
        holds = bool(rho < 0 and adv[fr[-1]] > adv[fr[0]])
    per_terrain = "; ".join(
        f"{t}: "
        + ", ".join(
            f"μ={p['friction']:g} {p['advantage'] * 100:+.2f}"
            + ("" if p["predictive_completed"] and p["reactive_completed"] else " (both stuck)")
            for p in pairs
            if p["terrain"] == t
        )
        for t in sorted({p["terrain"] for p in pairs})
    )
    c2 = ClaimResult(
        "S4.low_friction",
        "advantage (reactive − predictive mean slip) by friction, mean over terrains: "
        + ", ".join(f"μ={f:g}: {a * 100:+.2f} pts" for f, a in adv.items())
        + f"; per terrain (pts): {per_terrain}",
        holds,
        "Grows as friction falls when the advantage is negatively correlated with μ and larger at the "
        "lowest μ than at the highest (not judged with fewer than 3 frictions).",
    )
    return [c1, c2], pairs


def _slip_figure(ctx: Context, cells: list[dict], terrain: str, friction: float) -> str:
    pair = {c["controller"]: c for c in cells if c["terrain"] == terrain and c["friction"] == friction}
    fig, axes = plt.subplots(6, 1, figsize=(7, 9), sharex=True)
    for i, ax in enumerate(axes):
        for name, colour in (("reactive", "tab:red"), ("predictive", "tab:green")):
            if name in pair:
                s = pair[name]["series"]
                ax.plot(s["distance"], np.asarray(s["slip"])[:, i], colour, lw=0.8, label=name)
        ax.set_ylabel(WHEEL_NAMES[i], fontsize=8)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"wheel slip |s| over distance, {terrain}, μ = {friction:g} (Fig. 7)", fontsize=9)
    axes[-1].set_xlabel("distance [m]")
    return ctx.save_figure(fig, f"traction_slip_{terrain}_{friction:g}")


def _advantage_figure(ctx: Context, pairs: list[dict]) -> str:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for t in sorted({p["terrain"] for p in pairs}):
        ps = [p for p in pairs if p["terrain"] == t]
        fr = [p["friction"] for p in ps]
        ax.plot(fr, [p["mean_slip"]["reactive"] * 100 for p in ps], "o--", color="tab:red", label=f"reactive, {t}")
        ax.plot(fr, [p["mean_slip"]["predictive"] * 100 for p in ps], "o-", color="tab:green", label=f"predictive, {t}")
    ax.set_xlabel("friction coefficient μ")
    ax.set_ylabel("mean slip [%]")
    ax.invert_xaxis()
    ax.legend(fontsize=7)
    return ctx.save_figure(fig, "traction_slip_vs_friction")


def run_slip(ctx: Context) -> ExperimentResult:
    terrains = ["hills"] if ctx.quick else ["hills", "rocks"]
    frictions = (0.8, 0.3) if ctx.quick else FRICTIONS
    distance = 1.2 if ctx.quick else 3.5
    controllers = ("predictive", "reactive") if ctx.quick else ("predictive", "reactive", "predictive_paper")
    runs = [(t, f, c, ctx.seed, distance) for t in terrains for f in frictions for c in controllers]
    cells = parallel_map(drive_cell, runs, ctx.workers)
    claims, pairs = slip_claims([c for c in cells if c["controller"] in ("predictive", "reactive")])
    figures = [_slip_figure(ctx, cells, terrains[0], frictions[-1]), _advantage_figure(ctx, pairs)]
    table = [{k: v for k, v in c.items() if k != "series"} for c in cells]
    return ExperimentResult({"cells": table, "pairs": pairs, "distance_m": distance}, claims, figures)


CLIMB_HEIGHTS_CM = (6, 8, 10, 12, 14, 16, 18, 20)
CLIMB_FRICTIONS = (0.8, 0.6)
CLIMB_CONTROLLERS = ("predictive", "reactive")
#: Beside the judged ladders, a diagnostic one: the predictive controller with the simulator's true
#: contact angles, which shows what 3D-Odometry's estimates cost it (not part of the verdict).
CLIMB_DIAGNOSTIC = "predictive_oracle"


def run_climbing(ctx: Context) -> ExperimentResult:
    """Both controllers over a ladder of blocks at each friction: the highest block each climbs
    with every lower one climbed too (a ladder that is not monotone measures something other than
    climbing, and is reported as such)."""
    heights = (8, 12) if ctx.quick else CLIMB_HEIGHTS_CM
    frictions = (0.8,) if ctx.quick else CLIMB_FRICTIONS
    controllers = (*CLIMB_CONTROLLERS, CLIMB_DIAGNOSTIC)
    runs = [(f"step{h}", friction, c, ctx.seed, 2.0) for friction in frictions for h in heights for c in controllers]
    cells = iter(parallel_map(drive_cell, runs, ctx.workers))
    rows = []
    for friction in frictions:
        for h in heights:
            row = {"height_cm": h, "friction": friction}
            for c in controllers:
                cell = next(cells)
                if not cell["sound"] and cell["outcome"] != "tipped_over":
                    raise UnsoundRunError(f"traction_climbing: {c} at {h} cm, mu {friction}: ended {cell['outcome']!r}")
                row[c] = {
                    "climbed": bool(cell["outcome"] == "reached" and cell["final_x"] > 1.5),
                    "outcome": cell["outcome"],
                    "final_x": cell["final_x"],
                    "mean_slip": cell["mean_slip"],
                }
            rows.append(row)
    summary = {}
    for friction in frictions:
        ladder = [r for r in rows if r["friction"] == friction]
        summary[friction] = {}
        for c in controllers:
            climbed = [r[c]["climbed"] for r in ladder]
            best = 0
            for r, ok in zip(ladder, climbed, strict=True):
                if not ok:
                    break
                best = r["height_cm"]
            summary[friction][c] = {"highest_cm": best, "monotone": monotone_climbing(climbed)}
    # a friction's ladders are judged only when both are monotone in height
    judged = [f for f, s in summary.items() if all(s[c]["monotone"] for c in CLIMB_CONTROLLERS)]
    monotone = len(judged) == len(summary)
    better = [f for f in judged if summary[f]["predictive"]["highest_cm"] > summary[f]["reactive"]["highest_cm"]]
    worse = [f for f in judged if summary[f]["predictive"]["highest_cm"] < summary[f]["reactive"]["highest_cm"]]
    text = "; ".join(
        f"μ {f:g}: highest climbed (every lower one too) predictive {s['predictive']['highest_cm']} cm, "
        f"reactive {s['reactive']['highest_cm']} cm"
        + ("" if f in judged else " (not judged: a ladder is not monotone in height)")
        for f, s in summary.items()
    )
    ladders = "; ".join(
        f"μ {f:g} "
        + ", ".join(
            f"{r['height_cm']} cm {'Y' if r['predictive']['climbed'] else 'n'}/{'Y' if r['reactive']['climbed'] else 'n'}"
            for r in rows
            if r["friction"] == f
        )
        for f in frictions
    )
    oracle = "; ".join(
        f"μ {f:g} "
        + ", ".join(
            f"{r['height_cm']} cm {'Y' if r[CLIMB_DIAGNOSTIC]['climbed'] else 'n'}" for r in rows if r["friction"] == f
        )
        for f in frictions
    )
    claim = ClaimResult(
        "S4.climbing",
        f"{text}; judged at μ {judged or 'none'}: predictive higher at {better or 'none'}, reactive higher at "
        f"{worse or 'none'}; climbed (predictive/reactive): {ladders}; every ladder monotone in height: {monotone}. "
        f"Diagnostic, not judged: predictive control with the simulator's true contact angles instead of "
        f"3D-Odometry's climbed {oracle}",
        (bool(better) and not worse) if judged else None,
        f"Terrain.steps([h], [0.8], lengths=0.6) (a block: up and down again), heights {list(heights)} cm at "
        f"μ {list(frictions)}, 2 m at 0.1 m/s; climbed = the run reached x = 2 m. Holds when predictive control "
        "climbs higher than reactive at some friction and lower at none, over the frictions where both ladders are "
        "monotone in height (the others are reported, not judged). The diagnostic ladder (predictive_oracle) shows "
        "what the contact angles cost: a front wheel stalled against a face does not move, so 3D-Odometry's "
        "kinematics cannot see the face's angle.",
    )
    return ExperimentResult({"steps": rows, "summary": {str(k): v for k, v in summary.items()}}, [claim], [])


def run_timing(ctx: Context) -> ExperimentResult:
    """S4.online: the optimiser's time per cycle in the control loop against the 50 Hz period."""
    rover = Rover(surface("hills", 0.8, ctx.seed), controller="predictive", seed=ctx.seed)
    log = require_sound(rover.drive([(0.6 if ctx.quick else 2.0, 0.0)], speed=0.1, timeout=40), "optimiser timing run")
    t = np.asarray(rover.controller.solve_times) * 1e6
    period_us = 1e6 / rover.controller.rate_hz
    med, p95 = float(np.median(t)), float(np.percentile(t, 95))
    claim = ClaimResult(
        "S4.online",
        f"optimiser (Rust, own simplex, clarabel the fallback) median {med:.0f} µs, 95th percentile {p95:.0f} µs per cycle, "
        f"{med / period_us * 100:.1f} % of the {period_us / 1000:.0f} ms control period",
        bool(p95 < 0.25 * period_us) if log.meta["completed"] else None,
        "Predictive controller over hills at 0.1 m/s; holds when the 95th percentile is under a quarter of "
        "the control period (judged on a drive that reached its goal). benches/bench_traction.py measures the "
        "same against scipy.",
    )
    metrics = {"median_us": med, "p95_us": p95, "cycles": int(t.size), "completed": bool(log.meta["completed"])}
    return ExperimentResult(metrics, [claim], [])


register(
    Experiment(
        "traction_timing",
        "Sect. 4",
        "Optimiser time per control cycle in the loop",
        run_timing,
        {"speed_m_s": 0.1, "control_hz": 50},
    )
)
register(
    Experiment(
        "traction_statics",
        "Sect. 4, Eq. 1",
        "The quasi-static model M·U = R against MuJoCo's contact forces in static poses",
        run_statics,
        {"terrains": list(STATIC_TERRAINS)},
    )
)
register(
    Experiment(
        "traction_slip",
        "Sect. 4, Figs. 6-7",
        "Predictive vs reactive control: slip over 3D surfaces, friction sweep",
        run_slip,
        {"frictions": list(FRICTIONS), "distance_m": 3.5, "speed_m_s": 0.1, "quick": {"frictions": [0.8, 0.3]}},
    )
)
register(
    Experiment(
        "traction_climbing",
        "Sect. 4",
        "Predictive vs reactive control on box steps",
        run_climbing,
        {
            "heights_cm": list(CLIMB_HEIGHTS_CM),
            "frictions": list(CLIMB_FRICTIONS),
            "quick": {"heights_cm": [8, 12], "frictions": [0.8]},
        },
    )
)
