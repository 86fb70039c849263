"""Wheel-slip minimisation (the paper's Sect. 4): the quasi-static model, the torque optimiser and
the two controllers, predictive and reactive.

- :func:`quasi_static_model`: ``M (15, 20)`` and ``R (15,)`` of Eq. 1, ``M @ U = R``, with
  ``U = [T_0..T_5, N_0..N_5, L_front, L_rear, tau_0..tau_5]`` (traction, normal and lateral
  forces in N, wheel torques in N·m; ``WHEEL_NAMES`` order). ``variant="full3d"`` adds a lateral
  force at every wheel (24 unknowns).
- :func:`optimise_torques` / :class:`TorqueOptimizer`: the torques minimising the largest
  traction-to-normal ratio ``max_i |T_i| / N_i`` (Eq. 2) under equilibrium, ``N_i >= 0`` and the
  motors' limits, in Rust (a Dinkelbach-type iteration of LPs solved by solero's own dense simplex,
  clarabel the fallback, warm-started between cycles). A lifted wheel, an infeasible state or a solver failure gives a flagged result
  with a reason, never NaN torques.
- :class:`PredictiveController` (the paper's, Fig. 5): optimal torques plus the rolling-resistance
  torque of a PID loop on the rover's speed, shared as ``M_wi = (N_i / N_m) M_c`` (Eq. 3). The
  contact angles come from 3D-Odometry (:class:`solero.odometry.Odometry`) fed with the readings.
  It optimises with full 3D contact forces by default (``variant="full3d"``); the paper's
  20-unknown model is ``variant="paper"`` (``make_controller("predictive_paper")``). It needs the
  rover's :class:`PartMasses` and :class:`ForkSpring`.
- :class:`ReactiveController`: the baseline of NASA's FIDO rover (Baumgartner et al. 2000),
  per-wheel speed control to set points consistent with the rover's motion, with the wheels that
  deviate from the nominal velocity profile detected and their set points corrected by a vote.

Both controllers implement the controller interface of :mod:`solero.control`, so
``Rover(terrain, controller="predictive")`` works. This module reads no rover model: the geometry,
the part masses and the fork spring are arguments (for the simulated SOLERO:
:func:`solero.sim.load_geometry`, :func:`solero.sim.part_masses`, :func:`solero.sim.fork_spring`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._validate import float_array
from .control import ControlInput, ControlOutput, pi_torque
from .errors import InputError
from .odometry import Odometry

__all__ = [
    "CONTROLLER_NAMES",
    "ForkSpring",
    "PartMasses",
    "PredictiveController",
    "ReactiveController",
    "TorqueOptimizer",
    "TorqueResult",
    "TractionState",
    "make_controller",
    "optimise_torques",
    "quasi_static_model",
]

VARIANTS = ("paper", "full3d")
#: The names of :func:`make_controller`.
CONTROLLER_NAMES: tuple[str, ...] = ("predictive", "predictive_paper", "predictive_oracle", "reactive")


# ------------------------------------------------------------------------------------ the state
@dataclass(frozen=True)
class TractionState:
    """What the model depends on (body frame, SI units).

    Attributes:
        bogie: ``(2,)`` bogie angles [left, right], rad.
        fork: fork angle, rad.
        steering: ``(2,)`` steering angles [front, rear], rad.
        roll, pitch: attitude (Z-Y-X), rad.
        contact_angle: ``(6,)`` ground contact angle under each wheel, rad (3D-Odometry's
            convention: elevation of the ground tangent relative to body x, positive rising ahead).
        in_contact: ``(6,)`` booleans, which wheels touch the ground (default all).
        fork_spring_torque_nm: generalised force of the fork spring on the fork angle, N·m
            (a :class:`ForkSpring` at the fork angle).

    Raises:
        InputError: wrong shapes, NaN or infinite values.
    """

    bogie: np.ndarray
    fork: float
    steering: np.ndarray
    roll: float
    pitch: float
    contact_angle: np.ndarray
    in_contact: np.ndarray = field(default_factory=lambda: np.ones(6, bool))
    fork_spring_torque_nm: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "bogie", float_array(self.bogie, "state.bogie", (2,), copy=True))
        object.__setattr__(self, "steering", float_array(self.steering, "state.steering", (2,), copy=True))
        object.__setattr__(
            self, "contact_angle", float_array(self.contact_angle, "state.contact_angle", (6,), copy=True)
        )
        c = np.asarray(self.in_contact)
        if c.shape != (6,) or c.dtype != bool:
            raise InputError(f"state.in_contact: expected 6 booleans, got {c.dtype} array of shape {c.shape}")
        object.__setattr__(self, "in_contact", c.copy())
        for name in ("fork", "roll", "pitch", "fork_spring_torque_nm"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise InputError(f"state.{name}: expected a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))

    @classmethod
    def level(cls, **kw: object) -> TractionState:
        """All angles zero (standing on flat level ground), overridden by ``kw``."""
        base: dict[str, object] = {
            "bogie": np.zeros(2),
            "fork": 0.0,
            "steering": np.zeros(2),
            "roll": 0.0,
            "pitch": 0.0,
            "contact_angle": np.zeros(6),
        }
        base.update(kw)
        return cls(**base)  # type: ignore[arg-type]

    def _kwargs(self) -> dict[str, object]:
        return {
            "bogie": self.bogie.tolist(),
            "fork": self.fork,
            "steering": self.steering.tolist(),
            "roll": self.roll,
            "pitch": self.pitch,
            "contact_angle": self.contact_angle.tolist(),
            "in_contact": [bool(b) for b in self.in_contact],
            "fork_spring_torque_nm": self.fork_spring_torque_nm,
        }


@dataclass(frozen=True)
class PartMasses:
    """Masses of the parts the model needs, kg: the whole rover and its centre of mass at the
    nominal pose (body frame, m); each bogie wheel unit (carrier and wheel); what moves with the
    fork's coupler (coupler, steering yoke, front wheel), lumped at the front wheel centre.

    Raises:
        InputError: negative or non-finite masses, parts heavier than the whole.
    """

    total_kg: float
    centre_of_mass: tuple[float, float, float]
    carrier_kg: float = 0.0
    fork_kg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("total_kg", "carrier_kg", "fork_kg"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v) or v < 0:
                raise InputError(f"masses.{name}: expected a finite mass >= 0 kg, got {v!r}")
        if self.total_kg <= 0:
            raise InputError(f"masses.total_kg: expected a mass > 0 kg, got {self.total_kg!r}")
        if 4 * self.carrier_kg + self.fork_kg >= self.total_kg:
            raise InputError("masses: expected four carriers and the fork to weigh less than the whole rover")
        com = float_array(self.centre_of_mass, "masses.centre_of_mass", (3,))
        object.__setattr__(self, "centre_of_mass", tuple(com.tolist()))


class ForkSpring:
    """The fork spring's generalised force on the fork angle, N·m, as a table over the fork's travel,
    interpolated linearly: ``spring(fork)`` (positive: the front wheel is pushed down). For the
    simulated SOLERO, :func:`solero.sim.fork_spring` computes it from the MuJoCo model's spring and
    four-bar.

    Args:
        angle: ``(K,)`` fork angles, rad, increasing (K >= 2).
        torque: ``(K,)`` the generalised force at each, N·m.

    Raises:
        InputError: wrong shapes, non-finite values, angles that do not increase.
    """

    def __init__(self, angle: object, torque: object) -> None:
        q = float_array(angle, "angle", (None,), copy=True)
        if len(q) < 2:
            raise InputError(f"angle: expected at least two fork angles, got {len(q)}")
        if not np.all(np.diff(q) > 0):
            raise InputError("angle: expected strictly increasing fork angles")
        tau = float_array(torque, "torque", (len(q),), copy=True)
        q.setflags(write=False)
        tau.setflags(write=False)
        self.angle, self.torque = q, tau

    def __call__(self, fork: float) -> float:
        """The generalised force at fork angle ``fork`` (rad), N·m (held at the ends of the table)."""
        if isinstance(fork, bool) or not (isinstance(fork, (int, float, np.floating)) and math.isfinite(fork)):
            raise InputError(f"fork: expected a finite fork angle (rad), got {fork!r}")
        return float(np.interp(fork, self.angle, self.torque))

    def __repr__(self) -> str:
        return f"ForkSpring({len(self.angle)} angles in [{self.angle[0]:.3f}, {self.angle[-1]:.3f}] rad)"


# ---------------------------------------------------------------------------- model and optimiser
@dataclass(frozen=True)
class TorqueResult:
    """The optimiser's answer for one state.

    Attributes:
        torques: ``(6,)`` wheel torques, N·m (zeros in a fallback; never NaN).
        normal: ``(6,)`` normal forces, N (a fallback: the weight shared among the wheels in contact).
        traction: ``(6,)`` traction forces, N.
        lateral: ``(6,)`` lateral forces, N (zero where the model has none).
        unknowns: ``(n,)`` the whole vector ``U``.
        ratio: the optimum ``max_i |T_i| / N_i`` (``inf`` in a fallback).
        ok: True when the torques are the optimum with all six wheels in contact.
        flag: ``"optimal"``, ``"lifted_wheel"``, ``"infeasible"`` or ``"solver_failed"``.
        reason: why, in words (empty when optimal).
        lp_solves: LPs solved.
        solve_time_s: wall time in Rust, s.
    """

    torques: np.ndarray
    normal: np.ndarray
    traction: np.ndarray
    lateral: np.ndarray
    unknowns: np.ndarray
    ratio: float
    ok: bool
    flag: str
    reason: str
    lp_solves: int
    solve_time_s: float


class TorqueOptimizer:
    """The slip-minimising torque optimiser (Eq. 2) for one rover, warm-started between calls.

    Args:
        geometry: the rover's geometry.
        masses: its part masses (for the simulated SOLERO: :func:`solero.sim.part_masses`).
        variant: ``"paper"`` (20 unknowns) or ``"full3d"`` (24).
        tolerance: stop when the scaled LP optimum is below this (a ratio).
        warm_start: start each solve from the last optimum.
        max_lp_solves: largest number of LPs per solve.
        refine: second stage, among the optimal torque sets the one with the least total
            traction (one more LP; without it the LP's vertex puts every wheel at the limit ratio).

    Raises:
        InputError: a bad geometry, masses or settings.
    """

    def __init__(
        self,
        geometry: _core.RoverGeometry,
        masses: PartMasses,
        *,
        variant: str = "paper",
        tolerance: float = 1e-8,
        warm_start: bool = True,
        max_lp_solves: int = 30,
        refine: bool = True,
    ) -> None:
        if not isinstance(geometry, _core.RoverGeometry):
            raise InputError(f"geometry: expected a solero.RoverGeometry, got {type(geometry).__name__}")
        if variant not in VARIANTS:
            raise InputError(f"variant: expected 'paper' or 'full3d', got {variant!r}")
        if not isinstance(masses, PartMasses):
            raise InputError(f"masses: expected a solero.traction.PartMasses, got {type(masses).__name__}")
        self.geometry, self.masses, self.variant = geometry, masses, variant
        self._inner = _core.TorqueOptimizer(
            geometry,
            total_kg=masses.total_kg,
            centre_of_mass=list(masses.centre_of_mass),
            carrier_kg=masses.carrier_kg,
            fork_kg=masses.fork_kg,
            variant=variant,
            max_lp_solves=int(max_lp_solves),
            tolerance=float(tolerance),
            warm_start=bool(warm_start),
            refine=bool(refine),
        )

    def model(self, state: TractionState) -> tuple[np.ndarray, np.ndarray]:
        """``(M, R)`` at ``state``."""
        d = self.model_details(state)
        return d["M"], d["R"]

    def model_details(self, state: TractionState) -> dict[str, object]:
        """``M``, ``R``, and per wheel ``wheel_centre``, ``contact_point``, ``tangent``, ``normal``,
        ``axle`` ``(6, 3)`` (body frame) and ``weight_n``."""
        if not isinstance(state, TractionState):
            raise InputError(f"state: expected a solero.traction.TractionState, got {type(state).__name__}")
        return self._inner.model(**state._kwargs())

    def solve(self, state: TractionState) -> TorqueResult:
        """The slip-minimising torques at ``state``."""
        if not isinstance(state, TractionState):
            raise InputError(f"state: expected a solero.traction.TractionState, got {type(state).__name__}")
        d = self._inner.solve(**state._kwargs())
        return TorqueResult(
            d["torques"],
            d["normal"],
            d["traction"],
            d["lateral"],
            d["unknowns"],
            float(d["ratio"]),
            bool(d["ok"]),
            str(d["flag"]),
            str(d["reason"]),
            int(d["lp_solves"]),
            float(d["solve_time_s"]),
        )

    def reset(self) -> None:
        """Forget the warm start."""
        self._inner.reset()


def quasi_static_model(
    geometry: _core.RoverGeometry,
    state: TractionState,
    *,
    masses: PartMasses,
    variant: str = "paper",
) -> tuple[np.ndarray, np.ndarray]:
    """``M (15, n)`` and ``R (15,)`` of Eq. 1 at ``state`` (``n`` = 20, or 24 for ``"full3d"``)."""
    return TorqueOptimizer(geometry, masses, variant=variant).model(state)


def optimise_torques(
    geometry: _core.RoverGeometry,
    state: TractionState,
    *,
    masses: PartMasses,
    variant: str = "paper",
) -> TorqueResult:
    """The slip-minimising torques (Eq. 2) at one state (a cold start; keep a
    :class:`TorqueOptimizer` to warm-start a sequence)."""
    return TorqueOptimizer(geometry, masses, variant=variant).solve(state)


# ----------------------------------------------------------------------------------- controllers
def _check_gain(name: str, v: object, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise InputError(f"{name}: expected a finite number {'> 0' if positive else '>= 0'}, got {v!r}")
    return float(v)


#: The attitude (roll, pitch) and fork angle (rad) beyond which the controller does not ask the
#: quasi-static model for torques (it refuses angles of pi/2 and more): a rover tipping over, or a
#: fork forced past its stop (the simulated fork read -1.577 rad against its -1.500 rad stop when a
#: wheel was jammed under an edge), gets the speed loop's torques alone that cycle.
MODEL_ATTITUDE_RAD = 1.4
MODEL_FORK_RAD = 1.55


class PredictiveController:
    """The paper's slip-minimising controller (Fig. 5, Eq. 2-3).

    Each cycle: 3D-Odometry (fed with the readings) updates the contact angles; the rover's speed
    ``V_r`` is the median rim speed of the wheels that do not spin freely; the optimiser gives the torques that keep static equilibrium with the smallest
    largest ``T/N``; a PID on ``V_d - V_r`` estimates the rolling resistance ``M_c``, shared among
    the wheels in proportion to their normal forces, ``M_wi = (N_i / N_m) M_c`` (Eq. 3).

    Args:
        kp, ki, kd: PID gains on the speed error, N·m per m/s, per m, per m/s².
        rate_hz: control rate, Hz.
        variant: the optimiser's model: ``"full3d"`` (default: a lateral force at every wheel) or
            ``"paper"`` (lateral forces at the front and rear wheels only). On 3D ground the paper's
            variant has to carry every side load on the front and rear wheels, whose ratios then
            limit the optimum (hills at μ = 0.3: 3.5 % mean slip against 0.5 % with ``"full3d"``).
        speed_filter_s: time constant of the speed estimate's low-pass filter, s.
        contact_filter_s: time constant of the low-pass filter on 3D-Odometry's contact angles, s
            (they carry the encoders' quantisation and the angle sensors' noise).
        contacts: ``"odometry"`` (the paper's: 3D-Odometry's estimates) or ``"oracle"`` (the
            simulator's true contact angles, ``ControlInput.contact_angle``; for comparison only).
        spin_factor: a wheel whose rim speed exceeds this times the second slowest wheel's (or the
            command, whichever is larger; plus 3 cm/s) is taken as carrying no load that cycle.
        wheel_damping: viscous torque per rad/s of a wheel's deviation from its kinematic set point,
            N·m·s/rad: the back-EMF damping of a DC motor in a voltage-driven current loop. Small
            (0.1: 0.05 N·m at 0.5 rad/s) next to the optimal torques, it keeps an unloaded wheel
            from spinning up; 0 gives pure torque control.
        torque_filter_s: time constant of a low-pass filter on the optimal torques, s (the
            optimum jumps between vertices from one cycle to the next; unfiltered, the jumps excite
            the wheels on slippery ground).
        masses: the rover's part masses (for the simulated SOLERO: :func:`solero.sim.part_masses`).
        fork_spring: the rover's fork spring (:func:`solero.sim.fork_spring`). Both are needed by
            :meth:`reset`; ``Rover(terrain, controller="predictive")`` passes the simulated rover's.

    Attributes (after each cycle): ``last`` (the :class:`TorqueResult`), ``solve_times`` (s).
    """

    def __init__(
        self,
        kp: float = 0.8,
        ki: float = 5.0,
        kd: float = 0.0,
        rate_hz: float = 50.0,
        *,
        variant: str = "full3d",
        speed_filter_s: float = 0.05,
        contact_filter_s: float = 0.2,
        contacts: str = "odometry",
        spin_factor: float = 1.5,
        wheel_damping: float = 0.1,
        torque_filter_s: float = 0.3,
        masses: PartMasses | None = None,
        fork_spring: ForkSpring | None = None,
    ) -> None:
        self.kp, self.ki, self.kd = _check_gain("kp", kp), _check_gain("ki", ki), _check_gain("kd", kd)
        self.rate_hz = _check_gain("rate_hz", rate_hz, positive=True)
        self.speed_filter_s = _check_gain("speed_filter_s", speed_filter_s)
        self.contact_filter_s = _check_gain("contact_filter_s", contact_filter_s)
        if contacts not in ("odometry", "oracle"):
            raise InputError(f"contacts: expected 'odometry' or 'oracle', got {contacts!r}")
        self.contacts = contacts
        self.spin_factor = _check_gain("spin_factor", spin_factor, positive=True)
        self.wheel_damping = _check_gain("wheel_damping", wheel_damping)
        self.torque_filter_s = _check_gain("torque_filter_s", torque_filter_s)
        if variant not in VARIANTS:
            raise InputError(f"variant: expected 'paper' or 'full3d', got {variant!r}")
        self.variant = variant
        if masses is not None and not isinstance(masses, PartMasses):
            raise InputError(f"masses: expected a solero.traction.PartMasses, got {type(masses).__name__}")
        if fork_spring is not None and not isinstance(fork_spring, ForkSpring):
            raise InputError(f"fork_spring: expected a solero.traction.ForkSpring, got {type(fork_spring).__name__}")
        self.masses, self.fork_spring = masses, fork_spring
        self._geometry: _core.RoverGeometry | None = None
        self.solve_times: list[float] = []
        self.flags: dict[str, int] = {}

    def reset(self, geometry: _core.RoverGeometry) -> None:
        if self.masses is None or self.fork_spring is None:
            raise InputError(
                "PredictiveController: needs the rover's masses= and fork_spring= (for the simulated SOLERO: "
                "solero.sim.part_masses(), solero.sim.fork_spring(); Rover(terrain, controller='predictive') "
                "passes them)"
            )
        self._geometry = geometry
        self._optimizer = TorqueOptimizer(geometry, self.masses, variant=self.variant)
        # Contact angles for control: a kinematic step every 4 mm (the odometry's default, 8 mm,
        # trades their latency for precision in the pose; at a 16 cm step the controller needs
        # them within a wheel's first centimetres up the face: with 8 mm it stalled there).
        self._odometry = Odometry(geometry, "3d", min_step_m=4e-3)
        self._integral = 0.0
        self._last_error: float | None = None
        self._speed = 0.0
        self._contact = np.zeros(6)
        self._tau_opt: np.ndarray | None = None
        self.last: TorqueResult | None = None
        self.solve_times = []
        self.flags = {}

    def __call__(self, u: ControlInput) -> ControlOutput:
        if self._geometry is None:
            raise InputError("controller: call reset(geometry) before the first cycle")
        g = self._geometry
        step = self._odometry.update(
            u.t, u.wheel_angle.tolist(), u.bogie.tolist(), u.fork, u.steering.tolist(), u.roll, u.pitch
        )
        # Wheels turning much faster than the second slowest carry no load (lifted or spinning):
        # the optimiser holds their forces at zero (flag "lifted_wheel") and they get no torque.
        # The rover's speed V_r is the median rim speed of the others (slip only overstates a
        # wheel's speed; one blocked or lifted wheel does not count), low-pass filtered.
        rim = u.wheel_speed * g.wheel_radius_m
        second = float(np.sort(np.abs(rim))[1])
        free = np.abs(rim) > self.spin_factor * max(second, abs(u.speed)) + 0.03
        v = float(np.median(rim[~free]))
        a = u.dt / (self.speed_filter_s + u.dt) if u.dt > 0 else 1.0
        self._speed += a * (v - self._speed)
        if self.contacts == "oracle":
            if u.contact_angle is None:
                raise InputError("contacts='oracle': the ControlInput carries no true contact angles")
            raw = np.clip(np.asarray(u.contact_angle, dtype=float), -1.2, 1.2)
        else:
            raw = np.clip(np.asarray(step["contact_angle"], dtype=float), -1.2, 1.2)
        b = u.dt / (self.contact_filter_s + u.dt) if u.dt > 0 else 1.0
        self._contact += b * (raw - self._contact)
        contact = self._contact
        in_contact = ~free if np.count_nonzero(free) <= 2 else np.ones(6, bool)
        state = TractionState(
            u.bogie,
            u.fork,
            u.steering,
            u.roll,
            u.pitch,
            contact,
            in_contact=in_contact,
            fork_spring_torque_nm=self.fork_spring(u.fork),
        )
        if max(abs(u.roll), abs(u.pitch)) < MODEL_ATTITUDE_RAD and abs(u.fork) < MODEL_FORK_RAD:
            res = self._optimizer.solve(state)
        else:  # tipped over, or the fork forced past its stop: no static equilibrium to optimise
            res = TorqueResult(
                np.zeros(6), np.ones(6), np.zeros(6), np.zeros(6), np.zeros(0), math.inf, False, "infeasible",
                f"state beyond the model's range (roll {u.roll:.2f}, pitch {u.pitch:.2f}, fork {u.fork:.2f} rad)", 0, 0.0,
            )  # fmt: skip
        self.last = res
        self.solve_times.append(res.solve_time_s)
        self.flags[res.flag] = self.flags.get(res.flag, 0) + 1
        # The PID on the rover's speed: M_c, the rolling resistance as the loop sees it.
        tau_max = g.max_wheel_torque_nm
        err = u.speed - self._speed
        de = 0.0 if self._last_error is None or u.dt <= 0 else (err - self._last_error) / u.dt
        self._last_error = err
        trial = self._integral + err * u.dt
        m_c = self.kp * err + self.ki * trial + self.kd * de
        if abs(m_c) < tau_max or np.sign(err) != np.sign(m_c):  # anti-windup
            self._integral = trial
        if err * self._integral < 0:
            # Past a crest the torque wound up to climb it must go at once, or the rover runs away
            # downhill: the integral decays fast while the error has the other sign.
            self._integral *= 0.8
        m_c = self.kp * err + self.ki * self._integral + self.kd * de
        normal = np.maximum(res.normal, 0.0)
        n_m = float(np.mean(normal))
        share = normal / n_m if n_m > 0 else np.ones(6)
        w_ref, s_front, s_rear = _core.wheel_setpoints(g, u.speed, u.curvature)
        damping = -self.wheel_damping * (u.wheel_speed - np.asarray(w_ref))
        c = u.dt / (self.torque_filter_s + u.dt) if u.dt > 0 else 1.0
        self._tau_opt = (
            res.torques.copy() if self._tau_opt is None else self._tau_opt + c * (res.torques - self._tau_opt)
        )
        torque = np.where(free, 0.0, self._tau_opt + share * m_c) + damping
        torque = np.clip(torque, -tau_max, tau_max)
        return ControlOutput(torque, np.array([s_front, s_rear]))


class ReactiveController:
    """The reactive baseline: FIDO's velocity synchronisation (Baumgartner et al. 2000).

    Per-wheel PI speed control to the set points of one centre of rotation
    (:func:`solero._core.wheel_setpoints`). Each cycle, every wheel's speed is compared with its
    nominal set point, ``r_i = w_i / w_ref_i``; wheels whose ratio deviates from the median by more
    than ``threshold`` are flagged (spinning or stalling against the others); the others vote on
    how fast the rover really moves (their mean ratio); the flagged wheels' set points are
    corrected to that consensus, so that they stop fighting the rest.

    Args:
        kp, ki: PI gains, N·m·s/rad and N·m/rad.
        threshold: deviation of a wheel's speed ratio from the median that flags it.
        rate_hz: control rate, Hz.

    Attributes: ``corrections`` (cycles in which each wheel was corrected, ``(6,)``).
    """

    def __init__(self, kp: float = 0.08, ki: float = 1.0, threshold: float = 0.1, rate_hz: float = 50.0) -> None:
        self.kp, self.ki = _check_gain("kp", kp), _check_gain("ki", ki)
        self.threshold = _check_gain("threshold", threshold, positive=True)
        self.rate_hz = _check_gain("rate_hz", rate_hz, positive=True)
        self._geometry: _core.RoverGeometry | None = None
        self.corrections = np.zeros(6, int)

    def reset(self, geometry: _core.RoverGeometry) -> None:
        self._geometry = geometry
        self._integral = np.zeros(6)
        self._scale = np.ones(6)
        self.corrections = np.zeros(6, int)

    def __call__(self, u: ControlInput) -> ControlOutput:
        if self._geometry is None:
            raise InputError("controller: call reset(geometry) before the first cycle")
        w_ref, s_front, s_rear = _core.wheel_setpoints(self._geometry, u.speed, u.curvature)
        w_ref = np.asarray(w_ref, dtype=float)
        moving = np.abs(w_ref) > 1e-3
        if np.count_nonzero(moving) >= 3:
            ratio = np.where(moving, u.wheel_speed / np.where(moving, w_ref, 1.0), 1.0)
            med = float(np.median(ratio[moving]))
            deviating = moving & (np.abs(ratio - med) > self.threshold)
            voters = moving & ~deviating
            consensus = float(np.mean(ratio[voters])) if voters.any() else med
            consensus = min(max(consensus, 0.0), 1.0)
            target = np.where(deviating, consensus, 1.0)
            self.corrections += deviating
        else:
            target = np.ones(6)
        # The set-point correction is smoothed over a few cycles (the vote is noisy).
        self._scale += 0.3 * (target - self._scale)
        torque, self._integral = pi_torque(
            w_ref * self._scale - u.wheel_speed,
            self._integral,
            u.dt,
            self.kp,
            self.ki,
            self._geometry.max_wheel_torque_nm,
        )
        return ControlOutput(torque, np.array([s_front, s_rear]))


def make_controller(name: str, **kwargs: object) -> PredictiveController | ReactiveController:
    """``"predictive"`` (full 3D contact forces), ``"predictive_paper"`` (the paper's 20 unknowns),
    ``"predictive_oracle"`` (true contact angles) or ``"reactive"`` (:data:`CONTROLLER_NAMES`), with
    keyword arguments for its constructor (a predictive controller's ``masses`` and
    ``fork_spring`` among them)."""
    if name == "predictive":
        return PredictiveController(**kwargs)  # type: ignore[arg-type]
    if name == "predictive_oracle":
        return PredictiveController(contacts="oracle", **kwargs)  # type: ignore[arg-type]
    if name == "predictive_paper":
        return PredictiveController(variant="paper", **kwargs)  # type: ignore[arg-type]
    if name == "reactive":
        return ReactiveController(**kwargs)  # type: ignore[arg-type]
    raise InputError(
        f"name: expected 'predictive', 'predictive_paper', 'predictive_oracle' or 'reactive', got {name!r}"
    )
