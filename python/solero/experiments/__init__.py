"""The registry of experiments behind ``solero reproduce``, and the paper's claims they answer.

Each paper section's module (``solero.experiments.odometry``, ``.traction``, ``.fusion``, ...) defines
:class:`Experiment` objects and :func:`register` s them. :data:`PAPER_CLAIMS` lists every claim of the
paper once, with the experiment that measures it, so that the report has a row for each claim whether
or not its experiment exists yet: a claim nobody measured says so, it is never left out.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError, SoleroError
from .parallel import default_workers

__all__ = [
    "EXPERIMENT_MODULES",
    "PAPER_CLAIMS",
    "UNSOUND_OUTCOMES",
    "Claim",
    "ClaimResult",
    "Context",
    "Experiment",
    "ExperimentResult",
    "UnsoundRunError",
    "load_all",
    "register",
    "registry",
    "require_sound",
    "sound_run",
]


#: How a simulated run can end without measuring anything (``log.meta["outcome"]``, see
#: :data:`solero.sim.rover.OUTCOMES`): the rover left its terrain or tipped over. A run that stalled
#: at an obstacle or ran out of time did measure something (that the rover could not go on); a run
#: off its ground or on its side did not.
UNSOUND_OUTCOMES: tuple[str, ...] = ("left_terrain", "tipped_over")


class UnsoundRunError(SoleroError, RuntimeError):
    """An experiment was given a run it must not measure on (it left its terrain or tipped over)."""


def sound_run(log, *, allow: tuple[str, ...] = ()) -> bool:
    """Whether a simulated run can be measured on: its outcome is not one of
    :data:`UNSOUND_OUTCOMES` (less those in ``allow``). A log without an outcome (a real rover's,
    or an older simulator's) is taken as it is."""
    outcome = log.meta.get("outcome")
    return outcome is None or outcome not in UNSOUND_OUTCOMES or outcome in allow


def require_sound(log, what: str, *, allow: tuple[str, ...] = ()):
    """``log`` if :func:`sound_run`, else :class:`UnsoundRunError` naming the run (``what``), how it
    ended and why: an experiment refuses to measure on it."""
    if not sound_run(log, allow=allow):
        raise UnsoundRunError(
            f"{what}: the run ended {log.meta.get('outcome')!r} ({log.meta.get('reason', '')}); "
            "an experiment does not measure on it"
        )
    return log


@dataclass(frozen=True)
class Claim:
    """One claim of the paper.

    Attributes:
        id: stable identifier, e.g. ``"S3.sharp_edges"``.
        section: the paper's section and figure, e.g. ``"Sect. 3, Fig. 3"``.
        statement: what the paper says, in its words or numbers.
        experiment: name of the experiment that measures it.
    """

    id: str
    section: str
    statement: str
    experiment: str


@dataclass(frozen=True)
class ClaimResult:
    """What an experiment measured for one claim.

    Attributes:
        claim: the claim's id.
        measured: solero's number or finding, as a short text with units.
        holds: True / False when the claim was tested, None when it cannot be judged from the run
            (e.g. a ``--quick`` run too short for the claim).
        detail: how it was measured (parameters, seeds), one or two sentences.
    """

    claim: str
    measured: str
    holds: bool | None
    detail: str = ""

    def __post_init__(self) -> None:
        # numpy booleans compare but are not `True`/`False`: keep the verdict a plain bool.
        if self.holds is not None:
            object.__setattr__(self, "holds", bool(self.holds))


@dataclass
class Context:
    """What an experiment gets: where to write, how long to run, which seed, and how many worker
    processes its independent runs may use (:func:`solero.experiments.parallel.default_workers`)."""

    out_dir: Path
    quick: bool
    seed: int = 0
    workers: int = field(default_factory=default_workers)

    def figure_path(self, name: str) -> Path:
        """Where to save a figure called ``name`` (PNG)."""
        path = self.out_dir / "figures" / f"{name}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def save_figure(self, fig, name: str, dpi: int = 100) -> str:
        """Lay out, save and close a matplotlib figure; returns its path relative to the report."""
        import matplotlib.pyplot as plt

        fig.tight_layout()
        path = self.figure_path(name)
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        return str(path.relative_to(self.out_dir))


@dataclass
class ExperimentResult:
    """The outcome of one experiment: numbers, claim verdicts, figures (paths relative to the report)."""

    metrics: dict
    claims: list[ClaimResult] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    notes: str = ""


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes:
        name: short unique name (``solero reproduce --only NAME``).
        section: the paper section it reproduces.
        title: one line for the report.
        run: ``run(context) -> ExperimentResult``.
        parameters: the parameters it runs with (recorded in the report), full and quick.
    """

    name: str
    section: str
    title: str
    run: Callable[[Context], ExperimentResult]
    parameters: dict = field(default_factory=dict)


_REGISTRY: dict[str, Experiment] = {}

#: Modules that register experiments, imported by :func:`load_all`. Each paper section adds its own.
EXPERIMENT_MODULES: tuple[str, ...] = (
    "solero.experiments.rover",
    "solero.experiments.odometry",
    "solero.experiments.vision",
    "solero.experiments.fusion",
    "solero.experiments.traction",
)


def register(experiment: Experiment) -> Experiment:
    """Add ``experiment`` to the registry.

    Raises:
        InputError: an experiment with that name is already registered.
    """
    if experiment.name in _REGISTRY and _REGISTRY[experiment.name] is not experiment:
        raise InputError(f"experiment: the name {experiment.name!r} is already registered")
    _REGISTRY[experiment.name] = experiment
    return experiment


def load_all() -> None:
    """Import every module of :data:`EXPERIMENT_MODULES`, which registers their experiments."""
    for module in EXPERIMENT_MODULES:
        importlib.import_module(module)


def registry() -> dict[str, Experiment]:
    """The registered experiments by name, in registration order."""
    load_all()
    return dict(_REGISTRY)


#: Every claim of the paper, in the order the paper makes them.
PAPER_CLAIMS: tuple[Claim, ...] = (
    Claim(
        "S2.six_wheel_contact",
        "Sect. 2",
        "The parallel bogies and the spring-suspended fork keep all six wheels in ground contact at any time.",
        "rover_contact",
    ),
    Claim(
        "S2.climbing",
        "Sect. 2",
        "Passive climbing of obstacles up to two times the wheel diameter.",
        "rover_climbing",
    ),
    Claim(
        "S3.sharp_edges",
        "Sect. 3, Fig. 3",
        "3D-Odometry produces much better results than the standard method on obstacles of known shape; "
        "the difference grows with the difficulty of the obstacles.",
        "odometry_sharp_edges",
    ),
    Claim(
        "S3.full_3d",
        "Sect. 3, Fig. 4",
        "Full 3D experiment, about 2 m: error at the goal εx = 1.4%, εy = 2%, εz = 2.8%, εψ = 4%.",
        "odometry_full_3d",
    ),
    Claim(
        "S4.predictive_less_slip",
        "Sect. 4, Fig. 7",
        "In every valid experiment (final positions within 0.1 m over about 3.5 m) predictive control "
        "slips less than reactive control.",
        "traction_slip",
    ),
    Claim(
        "S4.low_friction",
        "Sect. 4",
        "The advantage of predictive (torque) control grows as the friction coefficient gets lower.",
        "traction_slip",
    ),
    Claim(
        "S4.climbing",
        "Sect. 4",
        "Predictive control improves climbing: driven reactively, the rover sometimes cannot climb an obstacle.",
        "traction_climbing",
    ),
    Claim(
        "S4.online",
        "Sect. 4",
        "The needed processing power remains relatively low, which makes online computation feasible.",
        "traction_timing",
    ),
    Claim(
        "S5.imu_odometry",
        "Sect. 5, Fig. 9",
        "Fusing the IMU with 3D-Odometry corrects odometric errors, mainly locally on sharp obstacles (z); "
        "the improvement grows with the path length.",
        "fusion_imu_odometry",
    ),
    Claim(
        "S5.all_wheel_slip",
        "Sect. 5",
        "When all the wheels slip, odometry and IMU alone do not detect it; VME corrects the error.",
        "fusion_all_wheel_slip",
    ),
    Claim(
        "S5.vme_better",
        "Sect. 5",
        "In general, VME produces better estimates than the other sensors (but at a much slower rate).",
        "vision_vme",
    ),
    Claim(
        "S5.vme_rejection",
        "Sect. 5, Fig. 10",
        "With fewer than thirty features matched over three images VME is bad and uncertain; the filter "
        "gives it little weight and still estimates well.",
        "fusion_vme",
    ),
    Claim(
        "S5.consistency",
        "Sect. 5 (issue #7)",
        "The filter is consistent: NEES inside its 95% chi-square bounds at least 90% of the time in Monte Carlo runs.",
        "fusion_consistency",
    ),
    Claim(
        "S5.final_error",
        "Sect. 5, Fig. 10",
        "With 3D-Odometry, IMU and VME: 4 mm final error over a trajectory longer than 1 m (0.4%).",
        "fusion_vme",
    ),
)
