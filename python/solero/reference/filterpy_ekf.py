"""The rover filter's model (see :mod:`solero.fusion`) as a covariance-form EKF on filterpy.

Written independently of the Rust core, in numpy, from the model's equations: the same 30-value
state, Gauss-Markov processes, both ways the IMU enters (as the prediction's input, strapdown, or as
the paper's measurements of Gauss-Markov rates and accelerations), the IMU's mounting, sensors,
gates and camera clone. It is the reference the Extended Information Filter must reproduce (to 1e-6
relative, state and covariance, at every step), and the baseline of the speed benchmark. The still
detector, its motion constraints and the window-based accelerometer noise are not modelled here:
compare with them off (``zero_velocity=False, nonholonomic=False, accel_noise_from_window=False``).
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from .. import _core
from ..errors import InputError
from ..fusion import RoverFilter, _with, initial_state

__all__ = ["ReferenceEKF", "model_monte_carlo", "simulate_model"]

N = 30
P_, V_, ATT, W, A, BG, BA, SGZ, SOX, SOZ, CP, CATT = 0, 3, 6, 9, 12, 15, 18, 21, 22, 23, 24, 27


def _rx(a: float) -> tuple[np.ndarray, np.ndarray]:
    s, c = np.sin(a), np.cos(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), np.array([[0, 0, 0], [0, -s, -c], [0, c, -s]])


def _ry(a: float) -> tuple[np.ndarray, np.ndarray]:
    s, c = np.sin(a), np.cos(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]), np.array([[-s, 0, c], [0, 0, 0], [-c, 0, -s]])


def _rz(a: float) -> tuple[np.ndarray, np.ndarray]:
    s, c = np.sin(a), np.cos(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 0]])


def rotation(att: np.ndarray) -> np.ndarray:
    """``world_from_body`` of roll, pitch, yaw (Z-Y-X)."""
    return _rz(att[2])[0] @ _ry(att[1])[0] @ _rx(att[0])[0]


def rotate_back(att: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R(att)^T u`` and its Jacobian with respect to ``att``."""
    (x, dx), (y, dy), (z, dz) = _rx(att[0]), _ry(att[1]), _rz(att[2])
    value = x.T @ y.T @ z.T @ u
    jac = np.column_stack([dx.T @ y.T @ z.T @ u, x.T @ dy.T @ z.T @ u, x.T @ y.T @ dz.T @ u])
    return value, jac


def rotate(att: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R(att) u`` and its Jacobian with respect to ``att``."""
    (x, dx), (y, dy), (z, dz) = _rx(att[0]), _ry(att[1]), _rz(att[2])
    return z @ y @ x @ u, np.column_stack([z @ y @ dx @ u, z @ dy @ x @ u, dz @ y @ x @ u])


def euler_rates(att: np.ndarray) -> np.ndarray:
    sr, cr, sp, cp = np.sin(att[0]), np.cos(att[0]), np.sin(att[1]), np.cos(att[1])
    return np.array([[1, sr * sp / cp, cr * sp / cp], [0, cr, -sr], [0, sr / cp, cr / cp]])


def euler_rates_jacobian(att: np.ndarray, w: np.ndarray) -> np.ndarray:
    sr, cr, sp, cp = np.sin(att[0]), np.cos(att[0]), np.sin(att[1]), np.cos(att[1])
    k = sr * w[1] + cr * w[2]
    return np.array(
        [
            [(cr * w[1] - sr * w[2]) * sp / cp, k / cp**2, 0],
            [-sr * w[1] - cr * w[2], 0, 0],
            [(cr * w[1] - sr * w[2]) / cp, k * sp / cp**2, 0],
        ]
    )


def euler_rates_inverse(att: np.ndarray) -> np.ndarray:
    sr, cr, sp, cp = np.sin(att[0]), np.cos(att[0]), np.sin(att[1]), np.cos(att[1])
    return np.array([[1, 0, -sp], [0, cr, sr * cp], [0, -sr, cr * cp]])


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _log(r: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(r).as_rotvec()


def _jr_inv(phi: np.ndarray) -> np.ndarray:
    th = np.linalg.norm(phi)
    k = _skew(phi)
    c = 1 / 12 + th**2 / 720 if th < 1e-4 else 1 / th**2 - (1 + np.cos(th)) / (2 * th * np.sin(th))
    return np.eye(3) + 0.5 * k + c * k @ k


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class _EKF(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear state prediction given by the caller."""

    x_pred: np.ndarray

    def predict_x(self, u=0):
        self.x = self.x_pred.copy()


class ReferenceEKF:
    """The rover filter on filterpy: same constructor arguments and update methods as
    :class:`solero.fusion.RoverFilter` (parameters from a :class:`solero.fusion.FilterParams`)."""

    def __init__(self, t0: float, x0: np.ndarray, P0: np.ndarray, params: _core.FilterParams | None = None) -> None:
        self.p = (params or _core.FilterParams()).to_dict()
        self.lever = np.array([self.p["lever_arm_x"], self.p["lever_arm_y"], self.p["lever_arm_z"]])
        self.antenna = np.array([self.p["antenna_x"], self.p["antenna_y"], self.p["antenna_z"]])
        from scipy.spatial.transform import Rotation

        q = [self.p["imu_qx"], self.p["imu_qy"], self.p["imu_qz"], self.p["imu_qw"]]
        self.body_from_imu = Rotation.from_quat(q).as_matrix()
        self.means = {b: np.array([self.p[f"{b}_mean_{c}"] for c in "xyz"]) for b in ("gyro_bias", "accel_bias")}
        self.ekf = _EKF(dim_x=N, dim_z=3)
        self.ekf.x = np.array(x0, dtype=float).reshape(N, 1)
        self.ekf.P = np.array(P0, dtype=float)
        self.t = float(t0)
        self.clone_pending = False
        self.clone_t: float | None = None

    @property
    def x(self) -> np.ndarray:
        return self.ekf.x.ravel().copy()

    @property
    def P(self) -> np.ndarray:
        return self.ekf.P.copy()

    def _gm(self, name: str, dt: float) -> tuple[float, float]:
        phi = np.exp(-dt / self.p[f"{name}_tau_s"])
        return phi, self.p[f"{name}_sigma"] ** 2 * (1 - phi**2)

    def _refresh(self, x: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> tuple:
        """The input-driven states from one IMU sample (body frame): x, F and Q of the refresh."""
        p = self.p
        xr, F, Q = x.copy(), np.eye(N), np.zeros((N, N))
        if p["gyro_input"]:
            d = 1.0 / max(1.0 + x[SGZ], 0.5)
            wm = gyro - x[BG : BG + 3]
            scale = np.array([1.0, 1.0, d])
            xr[W : W + 3] = wm * scale
            F[W : W + 3, :] = 0.0
            F[W : W + 3, BG : BG + 3] = -np.diag(scale)
            F[W + 2, SGZ] = -wm[2] * d * d
            Q[W : W + 3, W : W + 3] = np.diag(p["gyro_sigma"] ** 2 * scale**2)
        if p["accel_input"]:
            att = x[ATT : ATT + 3]
            fm = accel - x[BA : BA + 3]
            ra, jatt = rotate(att, fm)
            xr[A : A + 3] = ra - np.array([0, 0, p["gravity"]])
            F[A : A + 3, :] = 0.0
            F[A : A + 3, ATT : ATT + 3] = jatt
            F[A : A + 3, BA : BA + 3] = -rotation(att)
            Q[A : A + 3, A : A + 3] = np.eye(3) * p["accel_sigma"] ** 2
        return xr, F, Q

    def _integrate(self, x: np.ndarray, dt: float, clone: bool) -> tuple:
        p = self.p
        att, w = x[ATT : ATT + 3], x[W : W + 3]
        e = euler_rates(att)
        xn = x.copy()
        F = np.eye(N)
        Q = np.zeros((N, N))
        for i in range(3):
            xn[P_ + i] = x[P_ + i] + x[V_ + i] * dt + 0.5 * x[A + i] * dt * dt
            xn[V_ + i] = x[V_ + i] + x[A + i] * dt
            F[P_ + i, V_ + i] = dt
            F[P_ + i, A + i] = 0.5 * dt * dt
            F[V_ + i, A + i] = dt
            Q[P_ + i, P_ + i] = p["position_noise"] * dt
            Q[V_ + i, V_ + i] = p["velocity_noise"] * dt
            Q[ATT + i, ATT + i] = p["attitude_noise"] * dt
        if p["velocity_turns_with_heading"] and p["nonholonomic"] and not p["accel_input"]:
            # the velocity's horizontal part turns about the vertical by the body's rotation about
            # it, (R w)_z dt (a ground vehicle)
            vxy = x[V_ : V_ + 2]
            om, jom = rotate(att, w)
            th = om[2] * dt
            rz = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            drz = np.array([[-np.sin(th), -np.cos(th)], [np.cos(th), -np.sin(th)]])
            xn[V_ : V_ + 2] += rz @ vxy - vxy
            F[V_ : V_ + 2, V_ : V_ + 2] = rz
            F[V_ : V_ + 2, W : W + 3] = np.outer(drz @ vxy, rotation(att)[2]) * dt
            F[V_ : V_ + 2, ATT : ATT + 3] = np.outer(drz @ vxy, jom[2]) * dt
        xn[ATT : ATT + 3] = att + e @ w * dt
        xn[ATT + 2] = _wrap(xn[ATT + 2])
        F[ATT : ATT + 3, ATT : ATT + 3] = np.eye(3) + euler_rates_jacobian(att, w) * dt
        F[ATT : ATT + 3, W : W + 3] = e * dt
        blocks = [(BG, 3, "gyro_bias"), (BA, 3, "accel_bias"), (SGZ, 1, "gyro_scale"), (SOX, 2, "odometry_scale")]
        if not p["gyro_input"]:
            blocks.append((W, 3, "rate"))
        if not p["accel_input"]:
            blocks.append((A, 3, "acceleration"))
        for start, n, name in blocks:
            phi, q = self._gm(name, dt)
            mean = self.means.get(name, np.zeros(3))
            for i in range(start, start + n):
                xn[i] = mean[i - start] + phi * (x[i] - mean[i - start])
                F[i, i] = phi
                Q[i, i] = q
        if clone:
            xn[CP : CP + 3] = x[P_ : P_ + 3]
            xn[CATT : CATT + 3] = x[ATT : ATT + 3]
            F[CP : CP + 6, :] = 0.0
            F[CP : CP + 3, P_ : P_ + 3] = np.eye(3)
            F[CATT : CATT + 3, ATT : ATT + 3] = np.eye(3)
            Q[CP : CP + 6, CP : CP + 6] = np.eye(6) * 1e-12  # the core's CLONE_JITTER, squared
        return xn, F, Q

    def predict_to(self, t: float, imu: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Predicts to ``t``; an IMU sample ``(gyro, accel)`` (body frame) drives the step where the
        parameters make it the input (then also at the current time)."""
        if t < self.t - 1e-9:
            raise InputError(f"t: {t} is before the filter's time {self.t}")
        driven = imu is not None and (self.p["gyro_input"] or self.p["accel_input"])
        same = t - self.t <= 1e-9  # one instant (the Rust core's SAME_INSTANT_S)
        if same and not driven:
            return
        dt = 0.0 if same else t - self.t
        clone = self.clone_pending and not same
        x = self.x
        if driven:
            xr, Fr, Qr = self._refresh(x, *imu)
            xn, Fi, Qi = self._integrate(xr, dt, clone)
            F, Q = Fi @ Fr, Fi @ Qr @ Fi.T + Qi
        else:
            xn, F, Q = self._integrate(x, dt, clone)
        if clone:
            self.clone_t = self.t
            self.clone_pending = False
        self.ekf.F = F
        self.ekf.Q = Q
        self.ekf.x_pred = xn.reshape(N, 1)
        self.ekf.predict()
        if not same:
            self.t = t

    def _update(self, t, z, h, H, R, gate, residual=np.subtract) -> dict:
        self.predict_to(t)
        z = np.asarray(z, dtype=float)
        nu = residual(z, h)
        S = H @ self.ekf.P @ H.T + R
        nis = float(nu @ np.linalg.solve(S, nu))
        if gate is not None and nis > gate:
            return {"innovation": nu, "nis": nis, "accepted": False}
        self.ekf.update(
            z.reshape(-1, 1),
            lambda _x: H,
            lambda _x: h.reshape(-1, 1),
            R=R,
            residual=lambda a, b: residual(a.ravel(), b.ravel()).reshape(-1, 1),
        )
        return {"innovation": nu, "nis": nis, "accepted": True}

    def update_imu(self, t: float, gyro, accel) -> dict:
        """An IMU sample in the IMU's frame, as :meth:`solero.fusion.RoverFilter.update_imu` (without
        the detector: ``still`` is False and no constraint is applied)."""
        gyro = self.body_from_imu @ np.asarray(gyro, dtype=float)
        accel = self.body_from_imu @ np.asarray(accel, dtype=float)
        self.predict_to(t, (gyro, accel))
        p = self.p
        rg = ra = None
        if not p["gyro_input"]:
            x = self.x
            w = x[W : W + 3]
            h = w + x[BG : BG + 3] + np.array([0, 0, x[SGZ] * w[2]])
            H = np.zeros((3, N))
            H[:, W : W + 3] = np.eye(3)
            H[:, BG : BG + 3] = np.eye(3)
            H[2, W + 2] += x[SGZ]
            H[2, SGZ] = w[2]
            rg = self._update(t, gyro, h, H, np.eye(3) * p["gyro_sigma"] ** 2, p["gate_gyro"])
        if not p["accel_input"]:
            x = self.x
            att = x[ATT : ATT + 3]
            f, jatt = rotate_back(att, x[A : A + 3] + np.array([0, 0, p["gravity"]]))
            H = np.zeros((3, N))
            H[:, ATT : ATT + 3] = jatt
            H[:, A : A + 3] = rotation(att).T
            H[:, BA : BA + 3] = np.eye(3)
            ra = self._update(t, accel, f + x[BA : BA + 3], H, np.eye(3) * p["accel_sigma"] ** 2, p["gate_accel"])
        return {"gyro": rg, "accel": ra, "still": False, "constraints": {}}

    def update_inclinometer(self, t: float, roll: float, pitch: float) -> dict:
        self.predict_to(t)
        x = self.x
        H = np.zeros((2, N))
        H[0, ATT] = H[1, ATT + 1] = 1.0
        R = np.eye(2) * self.p["inclinometer_sigma"] ** 2
        return self._update(
            t, [roll, pitch], x[ATT : ATT + 2], H, R, self.p["gate_inclinometer"], lambda a, b: _wrap(a - b)
        )

    def update_odometry(self, t: float, velocity, yaw_rate: float) -> dict:
        self.predict_to(t)
        x, p = self.x, self.p
        att, w = x[ATT : ATT + 3], x[W : W + 3]
        vi, jatt = rotate_back(att, x[V_ : V_ + 3])
        vb = vi - np.cross(w, self.lever)
        scale = np.array([1 + x[SOX], 1.0, 1 + x[SOZ]])
        e = euler_rates(att)
        h = np.concatenate([scale * vb, [(e @ w)[2]]])
        H = np.zeros((4, N))
        H[:3, V_ : V_ + 3] = scale[:, None] * rotation(att).T
        H[:3, ATT : ATT + 3] = scale[:, None] * jatt
        H[:3, W : W + 3] = scale[:, None] * _skew(self.lever)
        H[0, SOX] = vb[0]
        H[2, SOZ] = vb[2]
        H[3, ATT : ATT + 3] = euler_rates_jacobian(att, w)[2]
        H[3, W : W + 3] += e[2]
        var_v = (
            p["odometry_sigma"] ** 2
            + p["odometry_accel_gain"] * np.linalg.norm(x[A : A + 3])
            + p["odometry_rate_gain"] * np.linalg.norm(w)
        )
        var_y = p["odometry_yaw_sigma"] ** 2 + p["odometry_yaw_gain"] * np.linalg.norm(w)
        R = np.diag([var_v, var_v, var_v, var_y])
        return self._update(t, [*velocity, yaw_rate], h, H, R, p["gate_odometry"])

    def mark_image(self, t: float) -> None:
        self.predict_to(t)
        self.clone_pending = True

    def update_vme(self, t0: float, t1: float, translation, rotation_vector, cov) -> dict:
        clone_t = self.t if self.clone_pending else self.clone_t
        if clone_t is None or abs(clone_t - t0) > 1e-9 * max(abs(clone_t), 1.0):
            raise InputError(f"t0: the VME motion starts at {t0} but the clone is of {clone_t}")
        self.predict_to(t1)
        x = self.x
        att, catt = x[ATT : ATT + 3], x[CATT : CATT + 3]
        tr, jc = rotate_back(catt, x[P_ : P_ + 3] - x[CP : CP + 3])
        rct = rotation(catt).T
        rrel = rct @ rotation(att)
        tr = tr - rrel @ self.lever + self.lever
        r = _log(rrel)
        jr = _jr_inv(r)
        rl, jrl = rotate(att, self.lever)
        _, jcl = rotate_back(catt, rl)
        H = np.zeros((6, N))
        H[:3, P_ : P_ + 3] = rct
        H[:3, CP : CP + 3] = -rct
        H[:3, CATT : CATT + 3] = jc - jcl
        H[:3, ATT : ATT + 3] = -(rct @ jrl)
        H[3:, ATT : ATT + 3] = jr @ euler_rates_inverse(att)
        H[3:, CATT : CATT + 3] = -(jr @ rrel.T @ euler_rates_inverse(catt))
        rep = self._update(
            t1, [*translation, *rotation_vector], np.concatenate([tr, r]), H, np.asarray(cov), self.p["gate_vme"]
        )
        self.clone_pending = True
        return rep

    def update_position(self, t: float, position, cov) -> dict:
        self.predict_to(t)
        x = self.x
        ro, jro = rotate(x[ATT : ATT + 3], self.antenna - self.lever)
        H = np.zeros((3, N))
        H[:, P_ : P_ + 3] = np.eye(3)
        H[:, ATT : ATT + 3] = jro
        return self._update(t, position, x[P_ : P_ + 3] + ro, H, np.asarray(cov), self.p["gate_position"])


def simulate_model(params: _core.FilterParams, seed: int, duration: float = 30.0) -> tuple:
    """Truth and measurements drawn from the filter's own model (IMU at 100 Hz, inclinometer 50 Hz,
    odometry 10 Hz, white sensor noise), for a consistency check of an implementation. The truth's
    rates and accelerations are the paper's Gauss-Markov processes; an IMU half that the parameters
    make the prediction's input measures the rate (or acceleration) that drove the step ending at
    its sample, a measured half the state after it. Returns ``x0, P0, rows`` (one dict per IMU time:
    ``t``, true ``x``, ``imu``, and ``incl``/``odo`` where present)."""
    rng = np.random.default_rng(seed)
    p = params.to_dict()
    x0, P0 = initial_state(params=params)
    truth_model = ReferenceEKF(0.0, x0, P0, _with(params, gyro_input=False, accel_input=False))
    x = x0 + rng.normal(0, 1, 30) * np.sqrt(np.diag(P0))
    x[24:30] = x[[0, 1, 2, 6, 7, 8]]
    out = []
    dt = 0.01
    for k in range(1, int(duration / dt) + 1):
        before = x.copy()
        truth_model.ekf.x = x.reshape(30, 1)
        truth_model.t = (k - 1) * dt
        truth_model.predict_to(k * dt)  # sets F, Q and the mean prediction
        q = np.diag(truth_model.ekf.Q)
        x = truth_model.x + rng.normal(0, 1, 30) * np.sqrt(q)
        gx = before if p["gyro_input"] else x
        ax = before if p["accel_input"] else x
        w = gx[9:12]
        gyro = w + gx[15:18] + np.array([0, 0, gx[21] * w[2]]) + rng.normal(0, p["gyro_sigma"], 3)
        accel = rotate_back(ax[6:9], ax[12:15] + np.array([0, 0, p["gravity"]]))[0] + ax[18:21]
        accel = accel + rng.normal(0, p["accel_sigma"], 3)
        imu_from_body = truth_model.body_from_imu.T
        row = {"t": k * dt, "x": x.copy(), "imu": (imu_from_body @ gyro, imu_from_body @ accel)}
        att, w = x[6:9], x[9:12]
        if k % 2 == 0:
            row["incl"] = att[:2] + rng.normal(0, p["inclinometer_sigma"], 2)
        if k % 10 == 0:
            vb = rotate_back(att, x[3:6])[0]
            sv = np.sqrt(
                p["odometry_sigma"] ** 2
                + p["odometry_accel_gain"] * np.linalg.norm(x[12:15])
                + p["odometry_rate_gain"] * np.linalg.norm(w)
            )
            sy = np.sqrt(p["odometry_yaw_sigma"] ** 2 + p["odometry_yaw_gain"] * np.linalg.norm(w))
            v = np.array([(1 + x[22]) * vb[0], vb[1], (1 + x[23]) * vb[2]]) + rng.normal(0, sv, 3)
            row["odo"] = (v, (euler_rates(att) @ w)[2] + rng.normal(0, sy))
        out.append(row)
    return x0, P0, out


def model_monte_carlo(params: _core.FilterParams, runs: int = 20, duration: float = 30.0, seed: int = 0) -> dict:
    """:class:`solero.fusion.RoverFilter`'s consistency on data drawn from its own model (``runs`` runs
    of ``duration`` s, IMU 100 Hz, inclinometer 50 Hz, odometry 10 Hz; :func:`simulate_model`):
    the NEES of position, velocity and attitude (9 dof) every 0.1 s, averaged over the runs, against
    the two-sided 95% chi-square bounds of that average.

    Returns:
        ``t``, ``nees`` (run-averaged), ``lo``, ``hi``, ``inside`` (fraction of times within the
        bounds), ``runs``.
    """
    if not (isinstance(runs, int) and runs >= 1):
        raise InputError(f"runs: expected an integer >= 1, got {runs!r}")
    # the model's own data: no still phases or wheels, so no motion constraints or vibration
    params = _with(params, zero_velocity=False, nonholonomic=False, accel_noise_from_window=False)
    series, times = [], []
    for k in range(runs):
        x0, P0, rows = simulate_model(params, seed + k, duration)
        f = RoverFilter(0.0, x0, P0, params)
        nees, ts = [], []
        for r in rows:
            f.update_imu(r["t"], *r["imu"])
            if "incl" in r:
                f.update_inclinometer(r["t"], *r["incl"])
            if "odo" in r:
                f.update_odometry(r["t"], *r["odo"])
                e = f.x[:9] - r["x"][:9]
                e[8] = (e[8] + np.pi) % (2 * np.pi) - np.pi
                nees.append(float(e @ np.linalg.solve(f.P[:9, :9], e)))
                ts.append(r["t"])
        series.append(nees)
        times = ts
    avg = np.mean(series, axis=0)
    lo, hi = chi2.ppf(0.025, runs * 9) / runs, chi2.ppf(0.975, runs * 9) / runs
    return {
        "t": np.asarray(times),
        "nees": avg,
        "lo": float(lo),
        "hi": float(hi),
        "inside": float(np.mean((avg >= lo) & (avg <= hi))),
        "runs": runs,
    }
