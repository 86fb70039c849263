"""Terrains for the rover: flat ground, box steps with sharp edges, and 3D heightfield surfaces.

A :class:`Terrain` is a description (pure data, validated on construction); the simulator turns it
into MuJoCo geoms. Friction is a property of the terrain and of its patches; the simulator gives the
terrain geoms MuJoCo ``priority`` over the wheels, so the terrain's coefficient is the one in force
(MuJoCo otherwise takes the larger of the two).

Sharp steps and edges are boxes (a step in a heightfield would be a one-cell ramp). Heightfields are
for smooth 3D surfaces: hills, bumps and rocks from parameters and a seed, or the user's own array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import float_array
from ..errors import InputError

__all__ = ["DIP_TRAVEL_M", "Box", "Heightfield", "Patch", "Terrain"]

#: The deepest dip :meth:`Terrain.random` digs (m): under the 0.054 m that the front fork lets its
#: wheel drop below the nominal pose (its lower stop, models/solero.xml), the least downward travel
#: of any wheel relative to the others.
DIP_TRAVEL_M = 0.05


def _friction(value: object, name: str) -> float:
    try:
        f = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a friction coefficient (a number > 0), got {value!r}") from None
    if not (math.isfinite(f) and 0.0 < f <= 5.0):
        raise InputError(f"{name}: expected a friction coefficient in (0, 5], got {value!r}")
    return f


@dataclass(frozen=True)
class Patch:
    """A rectangle of the ground with its own friction (a slippery patch), world frame, metres."""

    x0: float
    x1: float
    y0: float
    y1: float
    friction: float

    def __post_init__(self) -> None:
        vals = (self.x0, self.x1, self.y0, self.y1)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            raise InputError(f"patch: expected finite bounds x0, x1, y0, y1 (m), got {vals}")
        if not (self.x1 > self.x0 and self.y1 > self.y0):
            raise InputError(f"patch: expected x1 > x0 and y1 > y0, got {vals}")
        _friction(self.friction, "patch.friction")


@dataclass(frozen=True)
class Box:
    """An obstacle block: centre and half sizes (m), a yaw (rad) about z, and its friction."""

    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]
    friction: float
    yaw: float = 0.0
    pitch: float = 0.0


@dataclass(frozen=True)
class Heightfield:
    """Heights ``z`` (rows along y, columns along x; row 0 at ``y = -size_y / 2``), over a
    ``size_x`` by ``size_y`` rectangle centred at ``centre`` (m)."""

    z: np.ndarray
    size_x: float
    size_y: float
    centre: tuple[float, float] = (0.0, 0.0)

    @property
    def cell(self) -> tuple[float, float]:
        """Cell size (dx, dy), metres."""
        rows, cols = self.z.shape
        return self.size_x / (cols - 1), self.size_y / (rows - 1)

    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear height at world points (as MuJoCo's triangulation, up to its diagonal split)."""
        rows, cols = self.z.shape
        u = (np.asarray(x, float) - self.centre[0] + self.size_x / 2) / self.size_x * (cols - 1)
        v = (np.asarray(y, float) - self.centre[1] + self.size_y / 2) / self.size_y * (rows - 1)
        u = np.clip(u, 0, cols - 1)
        v = np.clip(v, 0, rows - 1)
        i0 = np.clip(np.floor(v).astype(int), 0, rows - 2)
        j0 = np.clip(np.floor(u).astype(int), 0, cols - 2)
        fu, fv = u - j0, v - i0
        z = self.z
        return (
            z[i0, j0] * (1 - fu) * (1 - fv)
            + z[i0, j0 + 1] * fu * (1 - fv)
            + z[i0 + 1, j0] * (1 - fu) * fv
            + z[i0 + 1, j0 + 1] * fu * fv
        )


@dataclass(frozen=True)
class Terrain:
    """The ground the rover drives on. Build one with :meth:`flat`, :meth:`steps`,
    :meth:`heightfield`, :meth:`hills` or :meth:`rocks`.

    Attributes:
        kind: ``"flat"``, ``"steps"`` or ``"heightfield"``.
        friction: Coulomb friction coefficient of the ground (and of the obstacles unless they set
            their own).
        size: half extent of the ground plane or heightfield, metres.
        boxes: obstacle blocks.
        height: the heightfield, if any.
        patches: rectangles with their own friction (flat and step terrains).
        texture_seed: seed of the ground texture the cameras see.
    """

    kind: str
    friction: float
    size: float = 10.0
    boxes: tuple[Box, ...] = ()
    height: Heightfield | None = None
    patches: tuple[Patch, ...] = ()
    texture_seed: int = 0
    description: dict = field(default_factory=dict)

    # ------------------------------------------------------------------------------ constructors
    @classmethod
    def flat(
        cls, friction: float = 0.8, *, size: float = 10.0, patches: tuple[Patch, ...] = (), texture_seed: int = 0
    ) -> Terrain:
        """Flat ground at z = 0, ``2 size`` metres square.

        Raises:
            InputError: a friction outside (0, 5], a bad size or patch.
        """
        f = _friction(friction, "friction")
        size = _positive(size, "size")
        return cls(
            "flat",
            f,
            size,
            patches=_patches(patches),
            texture_seed=int(texture_seed),
            description={"kind": "flat", "friction": f},
        )

    @classmethod
    def steps(
        cls,
        heights: object,
        positions: object,
        *,
        lengths: object = 0.6,
        width: float = 2.0,
        edge: str = "sharp",
        friction: float = 0.8,
        patches: tuple[Patch, ...] = (),
        size: float = 10.0,
        texture_seed: int = 0,
    ) -> Terrain:
        """Box obstacles across the path (the paper's Fig. 3 "sharp edges" experiment).

        Args:
            heights: obstacle heights, metres (> 0).
            positions: x of each obstacle's leading edge, metres, increasing.
            lengths: each obstacle's length along x (a number or one per obstacle), metres; a long one
                is a step up onto a plateau.
            width: extent across the path (centred on y = 0), metres.
            edge: ``"sharp"`` (a vertical face) or ``"ramp"`` (a 45° chamfer leading up to it).

        Raises:
            InputError: mismatched or non-positive sizes, overlapping obstacles, or a bad edge shape.
        """
        f = _friction(friction, "friction")
        h = float_array(np.atleast_1d(heights), "heights", (None,), min_rows=1)
        x = float_array(np.atleast_1d(positions), "positions", (len(h),))
        ln = float_array(np.broadcast_to(np.asarray(lengths, dtype=float), h.shape).copy(), "lengths", (len(h),))
        width = _positive(width, "width")
        if np.any(h <= 0) or np.any(h > 1.0):
            raise InputError(f"heights: expected obstacle heights in (0, 1] m, got {h.tolist()}")
        if np.any(ln <= 0):
            raise InputError(f"lengths: expected lengths > 0 m, got {ln.tolist()}")
        if np.any(x[1:] < x[:-1] + ln[:-1]):
            raise InputError(
                "positions: expected increasing, non-overlapping obstacles (each starts after the previous ends)"
            )
        if edge not in ("sharp", "ramp"):
            raise InputError(f"edge: expected 'sharp' or 'ramp', got {edge!r}")
        boxes = []
        for hi, xi, li in zip(h, x, ln, strict=True):
            boxes.append(Box((xi + li / 2, 0.0, hi / 2), (li / 2, width / 2, hi / 2), f))
            if edge == "ramp":
                # A square bar rotated 45° about y whose top edge meets the step's top edge.
                s = hi / math.sqrt(2)
                boxes.append(Box((xi, 0.0, 0.0), (s, width / 2, s), f, pitch=math.pi / 4))
        size = _positive(size, "size")
        if x[-1] + ln[-1] > size:
            raise InputError(
                f"positions: obstacles extend to x = {x[-1] + ln[-1]:.2f} m, beyond the ground (size {size} m)"
            )
        desc = {
            "kind": "steps",
            "heights": h.tolist(),
            "positions": x.tolist(),
            "lengths": ln.tolist(),
            "edge": edge,
            "friction": f,
        }
        return cls(
            "steps",
            f,
            size,
            boxes=tuple(boxes),
            patches=_patches(patches),
            texture_seed=int(texture_seed),
            description=desc,
        )

    @classmethod
    def heightfield(
        cls,
        z: object,
        size: object,
        friction: float = 0.8,
        *,
        centre: tuple[float, float] = (0.0, 0.0),
        texture_seed: int = 0,
    ) -> Terrain:
        """A 3D surface from the user's own height array.

        Args:
            z: heights ``(rows, cols)``, metres; rows run along y (row 0 at the low-y edge), columns
                along x. At least 2x2, finite.
            size: ``(size_x, size_y)`` extent in metres, or one number for a square.
            centre: world (x, y) of the array's centre, metres.

        Raises:
            InputError: a non-2-D, non-finite or too small array, a non-positive size, or a friction
                outside (0, 5].
        """
        f = _friction(friction, "friction")
        arr = np.asarray(z)
        if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] < 2:
            raise InputError(
                f"z: expected a 2-D height array of at least 2x2 (rows along y, columns along x), got shape {arr.shape}"
            )
        zz = float_array(arr, "z", (None, None), copy=True)
        sx, sy = (float(size), float(size)) if np.isscalar(size) else tuple(float(s) for s in size)  # type: ignore[arg-type]
        sx, sy = _positive(sx, "size[0]"), _positive(sy, "size[1]")
        if np.ptp(zz) > 5.0:
            raise InputError(f"z: height range {np.ptp(zz):.2f} m exceeds 5 m; is the array in metres?")
        cx, cy = (float(c) for c in centre)
        hf = Heightfield(zz, sx, sy, (cx, cy))
        zz.flags.writeable = False
        desc = {"kind": "heightfield", "shape": list(zz.shape), "size": [sx, sy], "friction": f}
        return cls("heightfield", f, max(sx, sy) / 2, height=hf, texture_seed=int(texture_seed), description=desc)

    @classmethod
    def hills(
        cls,
        seed: int = 0,
        *,
        size: float = 8.0,
        amplitude: float = 0.08,
        wavelength: float = 1.2,
        cell: float = 0.04,
        friction: float = 0.8,
        flat_start: float = 0.6,
    ) -> Terrain:
        """Smooth random hills (the paper's Fig. 4 and 6 surfaces): band-limited noise.

        Args:
            seed: random seed; the same seed gives the same surface.
            size: side of the square surface, metres.
            amplitude: standard deviation of the height, metres.
            wavelength: typical distance between hills, metres.
            cell: heightfield cell size, metres (small against the 0.116 m wheel).
            flat_start: radius around the origin kept flat (the start pose), metres.
        """
        z = _smooth_noise(seed, size, cell, wavelength) * _positive(amplitude, "amplitude")
        z = _flatten_start(z, size, cell, flat_start)
        t = cls.heightfield(z, size, friction, texture_seed=seed)
        t.description.update(
            {"kind": "hills", "seed": seed, "amplitude": amplitude, "wavelength": wavelength, "cell": cell}
        )
        return t

    @classmethod
    def rocks(
        cls,
        seed: int = 0,
        *,
        size: float = 8.0,
        amplitude: float = 0.04,
        wavelength: float = 1.5,
        rock_density: float = 3.0,
        rock_height: float = 0.06,
        rock_radius: float = 0.08,
        noise: float = 0.005,
        cell: float = 0.03,
        friction: float = 0.8,
        flat_start: float = 0.6,
    ) -> Terrain:
        """Rough ground: gentle hills, scattered rocks (smooth round bumps) and fine noise.

        Args:
            rock_density: rocks per square metre.
            rock_height: typical rock height, metres (each drawn from 0.5-1.5 times it).
            rock_radius: typical rock radius, metres.
            noise: standard deviation of the per-cell roughness, metres.
        """
        rng = np.random.default_rng(seed)
        base = _smooth_noise(seed, size, cell, wavelength) * _positive(amplitude, "amplitude")
        n = int(rng.poisson(rock_density * size * size))
        c = np.arange(0, size + cell / 2, cell) - size / 2
        xx, yy = np.meshgrid(c, c)
        z = base.copy()
        for _ in range(n):
            x0, y0 = rng.uniform(-size / 2, size / 2, 2)
            r = rock_radius * rng.uniform(0.6, 1.4)
            h = rock_height * rng.uniform(0.5, 1.5)
            d2 = ((xx - x0) ** 2 + (yy - y0) ** 2) / r**2
            z = np.maximum(z, base + h * np.clip(1 - d2, 0, None) ** 2)  # a smooth bump, no cliff at its rim
        z = z + rng.normal(0, noise, z.shape)
        z = _flatten_start(z, size, cell, flat_start)
        t = cls.heightfield(z, size, friction, texture_seed=seed)
        t.description.update(
            {"kind": "rocks", "seed": seed, "rock_density": rock_density, "rock_height": rock_height, "cell": cell}
        )
        return t

    @classmethod
    def random(
        cls,
        seed: int,
        *,
        size: float = 8.0,
        roughness: float = 0.006,
        hills: float = 0.03,
        slope: float = 0.2,
        ridges: int = 2,
        ridge_height: float = 0.05,
        pits: int = 3,
        pit_depth: float = 0.04,
        corridor: tuple[float, float, float] = (1.0, 3.5, 1.0),
        cell: float = 0.03,
        friction: float = 0.8,
        flat_start: float = 0.5,
    ) -> Terrain:
        """A seeded random 3D surface for tests on ground no experiment was tuned on.

        The surface is the sum of five parts, each drawn from ``seed`` (the same arguments give the
        same array, bit for bit):

        - a **slope**: a ramp up or down (sign drawn) of gradient ``slope * U(0.5, 1)`` (rise over
          run) between two straight creases across the path (direction within ±60° of x), the slope
          discontinuities the paper's standard method mis-integrates; before the ramp the ground
          is level, after it a plateau;
        - **hills**: band-limited noise of standard deviation ``hills`` (m) at a 1.2 m wavelength (as
          :meth:`hills`);
        - **roughness**: noise of standard deviation ``roughness`` (m) correlated over about 4 cm (the
          hills' noise filtered at a 0.25 m wavelength: a Gaussian kernel of 4 cm standard deviation);
        - ``ridges`` **ridges**: raised-cosine bars ``ridge_height * U(0.5, 1)`` high, 0.2-0.5 m wide,
          1-2 m long, laid across the path (within ±45° of y) with tapered ends;
        - ``pits`` **pits**: smooth bowls ``pit_depth * U(0.5, 1)`` deep, 0.15-0.35 m in radius.

        Ridges, pits and the ramp's first crease lie in ``corridor = (x0, x1, width)``: centres with
        x in [x0, x1] and |y| <= width / 2, along the +x axis from the start where the experiments
        drive; within ``flat_start`` (m) of the origin the ground is level (the start pose).

        Dips and the chassis' travel: each pit alone is within it by construction: at most
        ``pit_depth`` deep, and ``pit_depth`` may not exceed :data:`DIP_TRAVEL_M` (0.05 m, under the
        fork's 0.054 m downward travel below the nominal pose, the smallest wheel drop the
        suspension allows); the bowls' floors curve less than the wheel (curvature
        ``4 depth / radius^2`` <= 1 / 0.058 m at the limits), so a wheel reaches the bottom of every
        pit. Combined, the parts can still ask more of the front wheel than its drop: a pit in a
        hollow of the hills, the back of a ridge under the bogies, a downward crease (the front
        wheel leads the bogies by 0.27 m). Measured on a straight 3 m drive at the defaults, 8 of
        seeds 0-9 have such stretches (1-21 % of the cycles, the front wheel hanging on the fork's
        lower stop); :func:`solero.sim.contact_report` on a run says where. ``description
        ["features"]`` lists every ridge and pit drawn (centre, size, depth) and
        ``description["max_dip"]`` the deepest pit.

        Args:
            seed: random seed (an integer >= 0).
            size: side of the square surface, centred on the origin, metres.
            roughness, hills, ridge_height, pit_depth: metres (>= 0; 0 leaves the part out).
            slope: largest ramp gradient, rise over run (>= 0, at most 0.5).
            ridges, pits: how many of each (integers >= 0).
            corridor: where ridges, pits and the ramp are placed (see above), metres.
            cell: heightfield cell size, metres.

        Raises:
            InputError: a negative or non-integer seed or count, a negative size, a slope beyond
                0.5, a pit deeper than :data:`DIP_TRAVEL_M`, or a corridor off the surface.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed: expected an integer >= 0, got {seed!r}")
        for name, n in (("ridges", ridges), ("pits", pits)):
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= 100:
                raise InputError(f"{name}: expected an integer count in 0..100, got {n!r}")
        amps = {
            "roughness": roughness,
            "hills": hills,
            "slope": slope,
            "ridge_height": ridge_height,
            "pit_depth": pit_depth,
        }
        for name, v in amps.items():
            if not (
                isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
            ):
                raise InputError(f"{name}: expected a finite number >= 0, got {v!r}")
        if slope > 0.5:
            raise InputError(f"slope: expected a gradient (rise over run) in [0, 0.5], got {slope!r}")
        if pit_depth > DIP_TRAVEL_M:
            raise InputError(
                f"pit_depth: expected at most {DIP_TRAVEL_M} m (within the chassis' travel: the fork lets the front "
                f"wheel drop 0.054 m below its nominal pose), got {pit_depth!r}"
            )
        size = _positive(size, "size")
        cell = _positive(cell, "cell")
        cx0, cx1, cw = (float(v) for v in float_array(corridor, "corridor", (3,)))
        if not (cx1 >= cx0 and cw >= 0 and max(abs(cx0), abs(cx1)) < size / 2 and cw / 2 < size / 2):
            raise InputError(
                f"corridor: expected (x0, x1, width) with x0 <= x1, width >= 0, inside the {size:g} m surface, got {corridor!r}"
            )
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED]))
        n = round(size / cell) + 1
        c = np.linspace(-size / 2, size / 2, n)
        xx, yy = np.meshgrid(c, c)  # rows along y, columns along x
        z = np.zeros((n, n))
        features: list[dict] = []
        # slope: a ramp between two creases square to a direction within ±60° of x
        theta = rng.uniform(-math.pi / 3, math.pi / 3)
        grade = slope * rng.uniform(0.5, 1.0) * rng.choice([-1.0, 1.0])
        s0 = rng.uniform(cx0, max(cx0, 0.5 * (cx0 + cx1)))
        run = rng.uniform(0.5, 1.2)
        s = xx * math.cos(theta) + yy * math.sin(theta)
        z += grade * np.clip(s - s0, 0.0, run)
        features.append({"kind": "ramp", "direction": theta, "gradient": grade, "start": s0, "run": run})
        # hills and roughness (the two noises use streams of their own: changing one leaves the other)
        hill_seed, rough_seed = (int(v) for v in rng.integers(0, 2**31, 2))
        if hills > 0:
            z += hills * _smooth_noise(hill_seed, size, cell, 1.2)[:n, :n]
        if roughness > 0:
            z += roughness * _smooth_noise(rough_seed, size, cell, 0.25)[:n, :n]
        for _ in range(int(ridges)):
            x0, y0 = rng.uniform(cx0, cx1), rng.uniform(-cw / 2, cw / 2)
            phi = math.pi / 2 + rng.uniform(-math.pi / 4, math.pi / 4)  # the ridge's long axis, near y
            h = ridge_height * rng.uniform(0.5, 1.0)
            half_w = rng.uniform(0.10, 0.25)
            half_l = rng.uniform(0.5, 1.0)
            along = (xx - x0) * math.cos(phi) + (yy - y0) * math.sin(phi)
            across = -(xx - x0) * math.sin(phi) + (yy - y0) * math.cos(phi)
            prof = np.where(np.abs(across) < half_w, 0.5 * (1 + np.cos(math.pi * across / half_w)), 0.0)
            taper = np.clip((half_l - np.abs(along)) / 0.2, 0.0, 1.0)  # 0.2 m ramps at the ends
            z += h * prof * taper * taper * (3 - 2 * taper)
            features.append(
                {
                    "kind": "ridge",
                    "centre": [x0, y0],
                    "axis": phi,
                    "height": h,
                    "width": 2 * half_w,
                    "length": 2 * half_l,
                }
            )
        for _ in range(int(pits)):
            x0, y0 = rng.uniform(cx0, cx1), rng.uniform(-cw / 2, cw / 2)
            depth = pit_depth * rng.uniform(0.5, 1.0)
            radius = rng.uniform(0.15, 0.35)
            d2 = ((xx - x0) ** 2 + (yy - y0) ** 2) / radius**2
            z -= depth * np.clip(1 - d2, 0.0, None) ** 2
            features.append({"kind": "pit", "centre": [x0, y0], "depth": depth, "radius": radius})
        z = _flatten_start(z, size, cell, flat_start) if flat_start > 0 else z
        z -= z[n // 2, n // 2]  # the start at z = 0
        t = cls.heightfield(z, size, friction, texture_seed=int(seed))
        t.description.update(
            {
                "kind": "random",
                "seed": int(seed),
                "roughness": float(roughness),
                "hills": float(hills),
                "slope": float(slope),
                "ridges": int(ridges),
                "ridge_height": float(ridge_height),
                "pits": int(pits),
                "pit_depth": float(pit_depth),
                "corridor": [cx0, cx1, cw],
                "cell": cell,
                "features": features,
                "max_dip": max((f["depth"] for f in features if f["kind"] == "pit"), default=0.0),
            }
        )
        return t

    # ----------------------------------------------------------------------------------- queries
    def height_at(self, x: object, y: object) -> np.ndarray:
        """Ground height (m) at world points, obstacles included."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        z = np.zeros(np.broadcast(x, y).shape)
        if self.height is not None:
            z = self.height.height_at(x, y)
        for b in self.boxes:
            if b.pitch:
                continue  # chamfer bars sit below the step they lead to
            inside = (np.abs(x - b.centre[0]) <= b.half_size[0]) & (np.abs(y - b.centre[1]) <= b.half_size[1])
            z = np.where(inside, np.maximum(z, b.centre[2] + b.half_size[2]), z)
        return z

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(centre x, centre y, half size x, half size y)`` of the ground's rectangle, metres."""
        if self.height is not None:
            h = self.height
            return h.centre[0], h.centre[1], h.size_x / 2, h.size_y / 2
        return 0.0, 0.0, self.size, self.size

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether (x, y) lies on the terrain, at least ``margin`` metres from its edge."""
        cx, cy, hx, hy = self.extent
        return abs(x - cx) <= hx - margin and abs(y - cy) <= hy - margin


def _positive(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number > 0, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name}: expected a finite number > 0, got {value!r}")
    return v


def _patches(patches: object) -> tuple[Patch, ...]:
    out = tuple(patches)  # type: ignore[arg-type]
    for p in out:
        if not isinstance(p, Patch):
            raise InputError(f"patches: expected solero.sim.Patch objects, got {type(p).__name__}")
    return out


def _smooth_noise(seed: int, size: float, cell: float, wavelength: float) -> np.ndarray:
    """Zero-mean, unit-std noise band-limited to ``wavelength`` (Gaussian filter in Fourier space)."""
    n = round(_positive(size, "size") / _positive(cell, "cell")) + 1
    if n > 2049:
        raise InputError(
            f"cell: {size} m at {cell} m cells is {n}x{n} samples; use a larger cell (at most 2049 per side)"
        )
    rng = np.random.default_rng(seed)
    white = rng.normal(size=(n, n))
    k = np.fft.fftfreq(n, d=cell)
    kx, ky = np.meshgrid(k, k)
    sigma_k = 1.0 / _positive(wavelength, "wavelength")
    filt = np.exp(-0.5 * (kx**2 + ky**2) / sigma_k**2)
    z = np.real(np.fft.ifft2(np.fft.fft2(white) * filt))
    z -= z.mean()
    return z / (z.std() + 1e-300)


def _flatten_start(z: np.ndarray, size: float, cell: float, radius: float) -> np.ndarray:
    """Blend the surface to its height at the origin within ``radius`` (a level start pose)."""
    if radius <= 0:
        return z
    c = np.arange(z.shape[0]) * cell - size / 2
    xx, yy = np.meshgrid(c, c)
    r = np.hypot(xx, yy)
    centre = z[z.shape[0] // 2, z.shape[1] // 2]
    w = np.clip((r - radius) / radius, 0.0, 1.0)  # 0 inside, ramps to 1 at 2 radius
    w = w * w * (3 - 2 * w)
    return centre + (z - centre) * w
