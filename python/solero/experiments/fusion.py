"""Experiments of the paper's Sect. 5: the Extended Information Filter fusing 3D-Odometry, the IMU
(and the inclinometer) and stereo VME.

- ``fusion_imu_odometry`` (Fig. 9): 3D-Odometry alone against 3D-Odometry + IMU on sharp edges
  and on the full-3D surface: error at the goal, x-z profiles, and the error along the path.
- ``fusion_vme`` (Fig. 10): the three sensors over an 11.6 cm block, where the rover tilts forward
  as its rear wheel climbs and VME tracks few points across three images (the paper's zone C):
  final error beside the paper's 0.4%, VME's weight and the filter's gate decisions.
- ``fusion_all_wheel_slip``: a slippery ramp on which all wheels slip: odometry and IMU alone
  overestimate the distance, VME corrects it.
- ``fusion_consistency``: NEES on the model's own Monte Carlo against its 95% chi-square bounds,
  and NEES/NIS on the simulator's runs (where the model is only an approximation).

Sensor noise is the simulator's default; the filter runs with :func:`solero.fusion.params_for` the
log (its default parameters and the IMU's lever arm).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.stats import chi2

from .. import evaluate, fusion, odometry, vision
from ..reference import filterpy_ekf
from ..sim import Rover, Terrain
from . import ClaimResult, Context, Experiment, ExperimentResult, register, require_sound
from .odometry import FULL_3D_WAYPOINTS, RANDOM_GROUND_WAYPOINTS, RUN_OUT_M, SHARP_EDGE_RUNS
from .parallel import log_from_parts, log_parts, parallel_map

FUSED = ("imu", "inclinometer", "odometry")
PAPER_FINAL_PCT = 0.4


#: Block heights of :func:`imu_odometry_comparison_runs`, m (the sharp-edge experiment's).
COMPARISON_HEIGHTS = (0.02, 0.035, 0.05, 0.116, 0.13)


def imu_odometry_comparison_runs() -> dict[str, tuple]:
    """The runs on which issue #15 compares 3D-Odometry + IMU with 3D-Odometry alone at the goal:
    every sharp-edge run of the experiments (5 heights x 3 sensor seeds), the full-3D run and five
    seeded random heightfields. Name -> (terrain, sensor-noise seed, waypoints, ``drive`` options);
    each is driven at 0.1 m/s with the experiments' run-out (``tests/test_fusion_sim.py``,
    ``benches/fusion_seed_spread.py --test-runs``)."""
    runs: dict[str, tuple] = {}
    for h in COMPARISON_HEIGHTS:
        for seed in range(SHARP_EDGE_RUNS):
            block = Terrain.steps([h], [0.6], lengths=0.5)
            runs[f"block {100 * h:.1f} cm, seed {seed}"] = (block, seed, [(1.8, 0.0)], {"timeout": 80})
    hills = Terrain.hills(seed=4, amplitude=0.05, wavelength=0.8, size=6.0)
    runs["full 3D"] = (hills, 0, FULL_3D_WAYPOINTS, {"timeout": 90})
    for k in range(5):
        runs[f"random {k}"] = (Terrain.random(k), k, RANDOM_GROUND_WAYPOINTS, {})
    return runs


def _within(traj, truth):
    return evaluate.common_span(traj, truth)


def _final_error(traj, truth) -> float:
    """|position error| at the end of the span shared with the truth, m."""
    return float(np.linalg.norm(_profile(traj, truth)[-1]))


def _profile(traj, truth) -> np.ndarray:
    return evaluate.position_errors(traj, truth)[1]


def _summary(final_m: float, profile: np.ndarray, length: float) -> dict:
    """The goal error, its percentage of the path, the z profile RMS and the final per-axis error."""
    return {
        "final_m": final_m,
        "final_pct": 100 * final_m / length,
        "rms_z_m": float(np.sqrt(np.mean(profile[:, 2] ** 2))),
        "final_xyz_m": np.abs(profile[-1]).tolist(),
    }


def _edge_log(height: float, seed: int):
    log = Rover(Terrain.steps([height], [0.6], lengths=0.5), seed=seed).drive(
        [(1.8, 0.0)], speed=0.1, timeout=80, run_out=RUN_OUT_M
    )
    return require_sound(log, f"block {height * 100:.1f} cm, seed {seed}")


def _hills_log(seed: int):
    terrain = Terrain.hills(seed=seed + 4, amplitude=0.05, wavelength=0.8, size=6.0)
    log = Rover(terrain, seed=seed).drive(FULL_3D_WAYPOINTS, speed=0.1, timeout=90, run_out=RUN_OUT_M)
    return require_sound(log, f"full 3D, seed {seed}")


def _edge_log_parts(height: float, seed: int) -> tuple[dict, dict]:
    return log_parts(_edge_log(height, seed))


def _hills_log_parts(seed: int) -> tuple[dict, dict]:
    return log_parts(_hills_log(seed))


def _logs(runs: list[tuple], workers: int) -> list:
    """The logs of ``runs``, ``(_edge_log_parts, height, seed)`` or ``(_hills_log_parts, seed)``
    each, on ``workers`` processes."""
    return [log_from_parts(p) for p in parallel_map(_run, runs, workers)]


def _run(fn, *args):
    return fn(*args)


def run_imu_odometry(ctx: Context) -> ExperimentResult:
    heights = [0.116] if ctx.quick else [0.05, 0.116, 0.13]
    logs = _logs([(_edge_log_parts, h, ctx.seed) for h in heights] + [(_hills_log_parts, ctx.seed)], ctx.workers)
    cases = {f"block {h * 100:.1f} cm": log for h, log in zip(heights, logs, strict=False)}
    cases["full 3D (hills)"] = logs[-1]
    rows, plots = {}, {}
    for name, log in cases.items():
        odo = odometry.run(log, "3d")
        fused = fusion.run(log, FUSED, odometry=odo).trajectory
        truth = log.truth
        e_odo, e_fus = _profile(odo, truth), _profile(fused, truth)
        length = truth.path_length
        rows[name] = {
            "path_length_m": length,
            "completed": bool(log.meta["completed"]),
            "odometry": _summary(_final_error(odo, truth), e_odo, length),
            "odometry_imu": _summary(_final_error(fused, truth), e_fus, length),
        }
        plots[name] = (truth, odo, _within(fused, truth))
    # improvement along the path (full 3D): error of each at quarters of the distance travelled
    truth, odo, fused = plots["full 3D (hills)"]
    d = truth.distances()
    along = []
    for q in (0.25, 0.5, 0.75, 1.0):
        t_q = float(np.interp(q * d[-1], d, truth.t))
        t_q = min(max(t_q, fused.t[0]), fused.t[-1], odo.t[-1])
        p_true = truth.interpolate([t_q]).positions[0]
        along.append(
            {
                "fraction": q,
                "odometry_m": float(np.linalg.norm(odo.interpolate([t_q]).positions[0] - p_true)),
                "odometry_imu_m": float(np.linalg.norm(fused.interpolate([t_q]).positions[0] - p_true)),
            }
        )
    gains = [a["odometry_m"] - a["odometry_imu_m"] for a in along]
    fig, axes = plt.subplots(len(plots), 1, figsize=(7, 2.3 * len(plots)), squeeze=False)
    for ax, (name, (truth, odo, fused)) in zip(axes[:, 0], plots.items(), strict=True):
        s = truth.distances()
        ax.plot(s, truth.positions[:, 2], "k", label="truth")
        ax.plot(odo.distances(), odo.positions[:, 2], "tab:green", label="3D-Odometry")
        ax.plot(fused.distances(), fused.positions[:, 2], "tab:blue", label="3D-Odometry + IMU")
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("z [m]")
    axes[-1, 0].set_xlabel("distance travelled [m]")
    axes[0, 0].legend(fontsize=8)
    figure = ctx.save_figure(fig, "fusion_imu_odometry", dpi=100)
    valid = {k: r for k, r in rows.items() if r["completed"]}
    better = all(r["odometry_imu"]["final_m"] < r["odometry"]["final_m"] for r in valid.values())
    growing = gains[-1] > gains[1]
    # the paper's "mainly locally on sharp obstacles (z)": the z profile over the edges improves
    local_z = all(
        r["odometry_imu"]["rms_z_m"] < r["odometry"]["rms_z_m"] for k, r in valid.items() if k.startswith("block")
    )
    text = "; ".join(
        f"{k}: {r['odometry']['final_m'] * 1e3:.0f} → {r['odometry_imu']['final_m'] * 1e3:.0f} mm at the goal, "
        f"z RMS {r['odometry']['rms_z_m'] * 1e3:.0f} → {r['odometry_imu']['rms_z_m'] * 1e3:.0f} mm"
        for k, r in valid.items()
    )
    claim = ClaimResult(
        "S5.imu_odometry",
        f"odometry → odometry + IMU: {text}; better at every goal: {better}; z profile better over every edge: "
        f"{local_z}; full-3D improvement at half/whole path {gains[1] * 1e3:.0f}/{gains[-1] * 1e3:.0f} mm "
        f"(grows: {growing})",
        better and growing and local_z,
        "Sharp edges: Terrain.steps(block at x = 0.6 m), 1.8 m at 0.1 m/s; full 3D: the odometry_full_3d run; "
        "solero.fusion.run(log, ('imu', 'inclinometer', 'odometry')) with its default parameters.",
    )
    return ExperimentResult({"runs": rows, "full_3d_along_path": along}, [claim], [figure])


def _stereo_log(terrain, waypoints, seed: int, timeout: float = 90.0, **rover):
    """A run with the stereo head; ``rover`` keywords go to :class:`~solero.sim.Rover` (the slippery
    ramp's run studies a stall, so it passes ``stall_s=None``). Unsound runs are refused."""
    r = Rover(terrain, stereo=True, seed=seed, **rover)
    try:
        log = r.drive(waypoints, speed=0.1, timeout=timeout)
    finally:
        r.close()
    return require_sound(log, f"stereo run over {terrain!r}")


def _three_ways(log) -> dict:
    """Odometry; odometry + IMU; odometry + IMU + VME: trajectories, the VME run and its fusion."""
    odo = odometry.run(log, "3d")
    vr = vision.run(log)
    cam = vision.StereoCamera.from_calibration(log.meta["stereo_camera"])
    vm = fusion.vme_measurements(vr.estimates, cam)
    imu = fusion.run(log, FUSED, odometry=odo)
    full = fusion.run(log, (*FUSED, "vme"), odometry=odo, vme=vm)
    return {"odometry": odo, "vme_run": vr, "vme": vm, "odometry_imu": imu, "all": full}


def run_vme(ctx: Context) -> ExperimentResult:
    log = _stereo_log(Terrain.steps([0.116], [0.6], lengths=0.5), [(1.8, 0.0)], ctx.seed)
    r = _three_ways(log)
    truth = log.truth
    length = truth.path_length
    finals = {
        "odometry": _final_error(r["odometry"], truth),
        "odometry_imu": _final_error(r["odometry_imu"].trajectory, truth),
        "vme_alone": _final_error(r["vme_run"].trajectory, truth),
        "odometry_imu_vme": _final_error(r["all"].trajectory, truth),
    }
    est = r["vme_run"].estimates
    ok = [e for e in est if e.ok]
    zone_c = [e for e in ok if not e.reliable]
    good = [e for e in ok if e.reliable]
    sd = lambda es: float(np.median([np.sqrt(np.trace(e.covariance[:3, :3])) for e in es])) if es else float("nan")  # noqa: E731
    diag = r["all"].sensor("vme")
    gate = fusion.FilterParams().to_dict()["gate_vme"]
    rejected = int((~diag["accepted"]).sum())
    final_pct = 100 * finals["odometry_imu_vme"] / length
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5))
    axes[0].plot(truth.positions[:, 0], truth.positions[:, 2], "k", label="truth")
    axes[0].plot(r["odometry"].positions[:, 0], r["odometry"].positions[:, 2], "tab:green", label="3D-Odometry")
    for key, colour, label in (("odometry_imu", "tab:blue", "+ IMU"), ("all", "tab:purple", "+ IMU + VME")):
        tr = _within(r[key].trajectory, truth)
        axes[0].plot(tr.positions[:, 0], tr.positions[:, 2], colour, label=label)
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("z [m]")
    axes[0].legend(fontsize=8)
    t_img = np.array([e.t1 for e in est])
    n3 = np.array([e.n_tracked3 for e in est])
    axes[1].plot(t_img, n3, "o-", ms=3)
    axes[1].axhline(30, color="tab:red", ls="--", lw=1, label="30 points (zone C below)")
    axes[1].set_ylabel("tracked over 3 images")
    axes[1].legend(fontsize=8)
    sig = np.array([np.sqrt(np.trace(e.covariance[:3, :3])) * 1e3 if e.ok else np.nan for e in est])
    axes[2].semilogy(t_img, sig, "s", ms=3, color="tab:orange", label="VME translation σ [mm]")
    axes[2].semilogy(diag["t"], np.maximum(diag["nis"], 1e-3), "o", ms=3, color="tab:blue", label="NIS")
    axes[2].axhline(gate, color="tab:red", ls="--", lw=1, label=f"gate {gate:.1f}")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(fontsize=8)
    figure = ctx.save_figure(fig, "fusion_vme", dpi=100)
    sd_c, sd_good = sd(zone_c), sd(good)
    weighted = bool(zone_c) and sd_c > 2 * sd_good
    claims = [
        ClaimResult(
            "S5.vme_rejection",
            f"{len(zone_c)} of {len(ok)} VME motions with fewer than 30 points over three images (zone C); their "
            f"median translation σ {sd_c * 1e3:.2f} mm against {sd_good * 1e3:.2f} mm for the others "
            f"(down-weighted: {weighted}); gate {gate:.1f}: {rejected} rejected, largest NIS {diag['nis'].max():.1f}; "
            f"final error {finals['odometry_imu_vme'] * 1e3:.1f} mm",
            weighted and final_pct <= 1.0,
            "Terrain.steps(11.6 cm block at x = 0.6 m), 1.8 m at 0.1 m/s, stereo at 2 Hz; solero.vision.run, "
            "solero.fusion.vme_measurements, solero.fusion.run(log, ('imu', 'inclinometer', 'odometry', 'vme')).",
        ),
        ClaimResult(
            "S5.final_error",
            f"3D-Odometry + IMU + VME: {finals['odometry_imu_vme'] * 1e3:.1f} mm over {length:.2f} m = {final_pct:.2f}% "
            f"(paper {PAPER_FINAL_PCT}%; odometry {100 * finals['odometry'] / length:.2f}%, + IMU "
            f"{100 * finals['odometry_imu'] / length:.2f}%, VME alone {100 * finals['vme_alone'] / length:.2f}%)",
            final_pct <= PAPER_FINAL_PCT,
            "As S5.vme_rejection.",
        ),
    ]
    metrics = {
        "path_length_m": length,
        "final_error_m": finals,
        "final_error_pct": {k: 100 * v / length for k, v in finals.items()},
        "vme": {
            "motions": len(ok),
            "zone_c": len(zone_c),
            "median_sigma_m": {"zone_c": sd_c, "reliable": sd_good},
            "gate": gate,
            "rejected": rejected,
            "max_nis": float(diag["nis"].max()),
        },
    }
    return ExperimentResult(metrics, claims, [figure])


def _slippery_ramp(rise: float = 0.2, friction: float = 0.25) -> Terrain:
    """A 14° ramp (x 0.5-1.3 m, rising ``rise``) on low-friction ground, a heightfield."""
    n, size = 150, 6.0
    x = np.tile(np.linspace(-size / 2, size / 2, n), (n, 1))
    return Terrain.heightfield(np.clip((x - 0.5) / 0.8, 0.0, 1.0) * rise, size, friction=friction)


def run_all_wheel_slip(ctx: Context) -> ExperimentResult:
    friction = 0.25
    log = _stereo_log(_slippery_ramp(friction=friction), [(1.8, 0.0)], ctx.seed, timeout=30.0, stall_s=None)
    r = _three_ways(log)
    truth = log.truth
    slip = np.abs(log.wheels.slip)
    all_slip = float(np.mean(np.all(slip > 0.1, axis=1)))
    finals = {
        "odometry": _final_error(r["odometry"], truth),
        "odometry_imu": _final_error(r["odometry_imu"].trajectory, truth),
        "odometry_imu_vme": _final_error(r["all"].trajectory, truth),
    }
    fig, ax = plt.subplots(figsize=(7, 3))
    e_odo = _profile(r["odometry"], truth)
    ax.plot(_within(r["odometry"], truth).t, np.linalg.norm(e_odo, axis=1), "tab:green", label="3D-Odometry")
    for key, colour, label in (("odometry_imu", "tab:blue", "+ IMU"), ("all", "tab:purple", "+ IMU + VME")):
        tr = _within(r[key].trajectory, truth)
        ax.plot(tr.t, np.linalg.norm(_profile(tr, truth), axis=1), colour, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|position error| [m]")
    ax.legend(fontsize=8)
    figure = ctx.save_figure(fig, "fusion_all_wheel_slip", dpi=100)
    unseen = finals["odometry_imu"] > 0.5 * finals["odometry"]
    corrected = finals["odometry_imu_vme"] < 0.25 * finals["odometry_imu"]
    claim = ClaimResult(
        "S5.all_wheel_slip",
        f"slippery 14° ramp (μ {friction}): all six wheels slip by more than 10% during {100 * all_slip:.0f}% of the run; final "
        f"error odometry {finals['odometry'] * 1e3:.0f} mm, + IMU {finals['odometry_imu'] * 1e3:.0f} mm (not seen: "
        f"{unseen}), + VME {finals['odometry_imu_vme'] * 1e3:.0f} mm (corrected: {corrected})",
        unseen and corrected,
        f"A heightfield ramp rising 0.2 m over x 0.5-1.3 m, friction {friction}, driven to x = 1.8 m at 0.1 m/s "
        "(the rover stalls on it with its wheels spinning; 30 s timeout), stereo 2 Hz.",
    )
    return ExperimentResult({"final_error_m": finals, "all_wheels_slipping_fraction": all_slip}, [claim], [figure])


def run_consistency(ctx: Context) -> ExperimentResult:
    runs = 5 if ctx.quick else 20
    params = fusion.FilterParams(rate_sigma=0.2, acceleration_sigma=0.2, gyro_bias_sigma=0.005, accel_bias_sigma=0.05)
    mc = filterpy_ekf.model_monte_carlo(params, runs=runs, duration=20.0 if ctx.quick else 30.0, seed=ctx.seed)
    # on the simulator: position NEES (3 dof) and odometry NIS (4 dof) of single runs
    logs = _logs([(_edge_log_parts, 0.116, ctx.seed + k) for k in range(1 if ctx.quick else 3)], ctx.workers)
    sim_nees, sim_nis = [], []
    for log in logs:
        res = fusion.run(log, FUSED)
        tr = res.trajectory
        keep = (tr.t >= log.truth.t[0]) & (tr.t <= log.truth.t[-1])
        err = tr.positions[keep] - log.truth.interpolate(tr.t[keep]).positions
        cov = res.pose_cov[keep][:, :3, :3]
        sim_nees.append(np.einsum("ni,ni->n", err, np.linalg.solve(cov, err[..., None])[..., 0]))
        sim_nis.append(res.sensor("odometry")["nis"])
    nees = np.concatenate(sim_nees)
    nis = np.concatenate(sim_nis)
    lo3, hi3 = chi2.ppf(0.025, 3), chi2.ppf(0.975, 3)
    lo4, hi4 = chi2.ppf(0.025, 4), chi2.ppf(0.975, 4)
    sim_inside = float(np.mean((nees >= lo3) & (nees <= hi3)))
    nis_inside = float(np.mean((nis >= lo4) & (nis <= hi4)))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3))
    axes[0].plot(mc["t"], mc["nees"], lw=0.8)
    axes[0].axhline(mc["lo"], color="tab:red", ls="--", lw=1)
    axes[0].axhline(mc["hi"], color="tab:red", ls="--", lw=1)
    axes[0].set_title(f"model Monte Carlo, {runs} runs: NEES (9 dof)", fontsize=9)
    axes[0].set_xlabel("t [s]")
    axes[1].hist(np.log10(np.maximum(nees, 1e-6)), bins=40, color="tab:blue")
    axes[1].axvline(np.log10(lo3), color="tab:red", ls="--", lw=1)
    axes[1].axvline(np.log10(hi3), color="tab:red", ls="--", lw=1)
    axes[1].set_title("simulator: position NEES (3 dof), log10", fontsize=9)
    figure = ctx.save_figure(fig, "fusion_consistency", dpi=100)
    claim = ClaimResult(
        "S5.consistency",
        f"NEES on the model's Monte Carlo ({runs} runs): inside its 95% bounds {100 * mc['inside']:.0f}% of the time "
        f"(mean {mc['nees'].mean():.2f}, bounds {mc['lo']:.2f}-{mc['hi']:.2f}); on the simulator (model "
        f"approximate): position NEES inside {100 * sim_inside:.0f}% (median {np.median(nees):.2f}, 3 dof), "
        f"odometry NIS inside {100 * nis_inside:.0f}% (median {np.median(nis):.2f}, 4 dof)",
        mc["inside"] >= 0.9,
        "solero.reference.filterpy_ekf.model_monte_carlo (data drawn from the filter's own model); simulator: 11.6 cm block runs, "
        "seeds from the context's.",
    )
    metrics = {
        "model_monte_carlo": {"runs": runs, "inside": mc["inside"], "mean_nees": float(mc["nees"].mean())},
        "simulator": {
            "position_nees_inside": sim_inside,
            "position_nees_median": float(np.median(nees)),
            "odometry_nis_inside": nis_inside,
            "odometry_nis_median": float(np.median(nis)),
        },
    }
    return ExperimentResult(metrics, [claim], [figure])


register(
    Experiment(
        "fusion_imu_odometry",
        "Sect. 5, Fig. 9",
        "3D-Odometry + IMU against 3D-Odometry alone on sharp edges and the full-3D surface",
        run_imu_odometry,
        {"heights_m": [0.05, 0.116, 0.13], "quick_heights_m": [0.116], "speed_mps": 0.1},
    )
)
register(
    Experiment(
        "fusion_vme",
        "Sect. 5, Fig. 10",
        "3D-Odometry + IMU + VME over a block: zone C, the gate, the final error",
        run_vme,
        {"block_m": 0.116, "stereo_hz": 2.0, "speed_mps": 0.1},
    )
)
register(
    Experiment(
        "fusion_all_wheel_slip",
        "Sect. 5",
        "All wheels slipping on a slippery ramp: unseen by odometry and IMU, corrected by VME",
        run_all_wheel_slip,
        {"ramp_rise_m": 0.2, "friction": 0.25, "stereo_hz": 2.0},
    )
)
register(
    Experiment(
        "fusion_consistency",
        "Sect. 5",
        "Filter consistency: NEES on the model's Monte Carlo and NEES/NIS on the simulator",
        run_consistency,
        {"model_runs": 20, "quick_model_runs": 5},
    )
)
