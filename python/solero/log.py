"""``SensorLog``: everything one run recorded, from the simulator or from a real rover.

A log is a set of named **streams**. Each stream has its own timestamps ``t`` (seconds, strictly
increasing) and one or more **fields**, arrays whose first axis matches ``t``. Estimators read only
sensor streams, never simulator state, so a real rover's log can replace the simulator's.

Standard streams (the fields listed are required; extra fields are kept):

===============  ==============================================================================
stream           fields (shape per sample, unit)
===============  ==============================================================================
``encoders``     ``wheel_angle`` (6,) rad: accumulated wheel rotation, in ``WHEEL_NAMES`` order
``joints``       ``bogie`` (2,) rad [left, right]; ``fork`` () rad; ``steering`` (2,) rad [front, rear]
``imu``          ``gyro`` (3,) rad/s; ``accel`` (3,) m/s² (specific force), both in the IMU frame
``inclinometer`` ``roll`` () rad; ``pitch`` () rad (gravity-referenced attitude of the body)
``stereo``       ``left``, ``right`` (H, W) uint8: rectified grey images
``truth``        ``poses`` (7,): ``world_from_body`` as ``x y z qw qx qy qz`` (simulator or mocap)
``wheels``       ``slip`` (6,) (longitudinal slip ratio); ``normal_force`` (6,) N (simulator only).
                 The simulator adds ``in_contact`` (6,) bool, ``contact_point`` and
                 ``contact_normal`` (6, 3) (world frame, the normal terrain to wheel; zero where
                 unknown), ``contact_spread`` (6,) rad (how far apart a wheel's contact normals
                 are) and ``centre`` (6, 3) m (each wheel's centre, world frame)
``commands``     ``speed`` () m/s: the commanded speed of O along body x; ``curvature`` () 1/m: the
                 commanded path curvature (positive turns left): what the rover was told to do (its
                 navigation's command), at the control rate. The simulator adds the controller's
                 output: ``torque`` (6,) N·m, ``steering`` (2,) rad [front, rear]. Read by the
                 fusion's still detector and frozen-encoder check.
``gnss``         ``latitude`` () deg; ``longitude`` () deg (WGS84); ``altitude`` () m above the WGS84
                 ellipsoid (as ``sensor_msgs/NavSatFix``, not above sea level); ``cov`` (3, 3) m²:
                 NavSatFix's ``position_covariance``, row-major over east, north, up. Optional:
                 ``status`` () NavSatStatus (-1 no fix, 0 fix, 1 SBAS, 2 GBAS); ``cov_type`` ()
                 NavSatFix's ``position_covariance_type`` (0 unknown, 1 approximated, 2 diagonal, 3 known)
===============  ==============================================================================

Without ``commands``, the fusion cannot tell frozen encoders from a commanded stop:
:attr:`solero.fusion.FusionResult.encoder_check` then says the check did not run.

With GNSS the world frame is local east-north-up at ``meta["enu_origin"]`` = ``[lat_deg, lon_deg,
alt_m]`` (x east, y north, z up): :func:`solero.io.gnss_fixes` turns a ``gnss`` stream into the
position fixes the filter takes.

Any other stream name (a Python identifier) is accepted with the same generic rules. ``meta`` is a
JSON-serialisable dict (rover geometry, camera calibration, noise settings, seed, source, ...).

File format (``.npz``, a zip of ``.npy`` arrays; no pickles): a member ``__header__`` holding UTF-8
JSON ``{"format": "solero.SensorLog", "schema_version": 1, "solero_version": ..., "streams": {name:
[field, ...]}, "meta": {...}}``, and one member per array named ``<stream>/<field>`` (``t`` included).
Writes are atomic; loading checks the format name, the schema version, every member's CRC (zip) and
every stream's shapes and timestamps.
"""

from __future__ import annotations

import json
import math
import os
import re
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from . import _core
from ._io import atomic_write, open_regular
from ._validate import timestamps
from .errors import FileFormatError, InputError
from .trajectory import Trajectory

__all__ = ["SCHEMA_VERSION", "STANDARD_STREAMS", "SensorLog", "Stream"]

#: Version of the on-disk layout. Bumped when a reader of the old version could misread a new file.
SCHEMA_VERSION = 1
FORMAT_NAME = "solero.SensorLog"
_HEADER = "__header__"
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

#: Required fields of the standard streams: name -> {field: (dtype kinds, per-sample shape)}.
#: ``None`` in a shape means any size; "f" accepts any real number, "u1" only uint8.
STANDARD_STREAMS: dict[str, dict[str, tuple[str, tuple[int | None, ...]]]] = {
    "encoders": {"wheel_angle": ("f", (6,))},
    "joints": {"bogie": ("f", (2,)), "fork": ("f", ()), "steering": ("f", (2,))},
    "imu": {"gyro": ("f", (3,)), "accel": ("f", (3,))},
    "inclinometer": {"roll": ("f", ()), "pitch": ("f", ())},
    "stereo": {"left": ("u1", (None, None)), "right": ("u1", (None, None))},
    "truth": {"poses": ("f", (7,))},
    "wheels": {"slip": ("f", (6,)), "normal_force": ("f", (6,))},
    "gnss": {"latitude": ("f", ()), "longitude": ("f", ()), "altitude": ("f", ()), "cov": ("f", (3, 3))},
    "commands": {"speed": ("f", ()), "curvature": ("f", ())},
}


class Stream(Mapping):
    """One timestamped stream: ``t`` (N,) and fields with first axis N. Fields are attributes too
    (``log.imu.gyro``). Arrays are read-only."""

    __slots__ = ("_fields", "name", "t")

    def __init__(self, name: str, t: object, fields: Mapping[str, object]) -> None:
        if not isinstance(name, str) or not _NAME.match(name):
            raise InputError(f"stream name: expected a Python identifier, got {name!r}")
        self.name = name
        self.t = timestamps(t, f"{name}.t", copy=True)
        self.t.flags.writeable = False
        if not fields:
            raise InputError(f"{name}: expected at least one field besides t")
        spec = STANDARD_STREAMS.get(name, {})
        missing = sorted(set(spec) - set(fields))
        if missing:
            raise InputError(f"{name}: missing required field(s) {missing}; a {name!r} stream needs {sorted(spec)}")
        out: dict[str, np.ndarray] = {}
        for key, value in fields.items():
            label = f"{name}.{key}"
            if not isinstance(key, str) or not _NAME.match(key) or key == "t":
                raise InputError(f"{name}: field names must be Python identifiers other than 't', got {key!r}")
            arr = np.asarray(value)
            if arr.dtype.kind not in "fiub":
                raise InputError(f"{label}: expected a numeric or boolean array, got dtype {arr.dtype}")
            if arr.ndim == 0 or arr.shape[0] != len(self.t):
                raise InputError(
                    f"{label}: expected first axis of length {len(self.t)} (one row per timestamp), got shape {arr.shape}"
                )
            if key in spec:
                kinds, shape = spec[key]
                if kinds == "u1" and arr.dtype != np.uint8:
                    raise InputError(f"{label}: expected uint8 images, got dtype {arr.dtype}")
                if kinds == "f":
                    if arr.dtype.kind not in "fiu":
                        raise InputError(f"{label}: expected real numbers, got dtype {arr.dtype}")
                    arr = arr.astype(np.float64, copy=False)
                per_sample = arr.shape[1:]
                if len(per_sample) != len(shape) or any(
                    e is not None and a != e for a, e in zip(per_sample, shape, strict=True)
                ):
                    want = "(N" + "".join(f", {e if e is not None else '?'}" for e in shape) + ")"
                    raise InputError(f"{label}: expected shape {want}, got {arr.shape}")
            if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
                raise InputError(f"{label}: expected finite values, found NaN or infinity")
            # Own the data: the caller's array must stay writeable and must not change under us.
            arr = np.array(arr, order="C", copy=True)
            arr.flags.writeable = False
            out[key] = arr
        self._fields = out

    def __reduce__(self) -> tuple:
        # rebuilt through the constructor: the copy's arrays are owned and read-only as the original's
        return (Stream, (self.name, self.t, self._fields))

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "t":
            return self.t
        return self._fields[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._fields)

    def __len__(self) -> int:
        return len(self._fields)

    def __getattr__(self, key: str) -> np.ndarray:
        # only called for names not found normally: a private name (``_fields`` itself while a
        # copy or an unpickling builds the object) is not a field and must not recurse
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self._fields[key]
        except KeyError:
            raise AttributeError(f"stream {self.name!r} has no field {key!r}; it has {sorted(self._fields)}") from None

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.t)

    @property
    def rate_hz(self) -> float:
        """Mean sample rate, Hz (0 for a single sample)."""
        return 0.0 if self.n < 2 else (self.n - 1) / float(self.t[-1] - self.t[0])

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}{tuple(v.shape[1:])}" for k, v in self._fields.items())
        return f"<Stream {self.name}: {self.n} samples at {self.rate_hz:.1f} Hz; {fields}>"


class SensorLog:
    """All streams of one run, plus metadata.

    Args:
        streams: ``{name: {"t": (N,), field: (N, ...), ...}}`` or ``{name: Stream}``.
        meta: JSON-serialisable metadata (geometry, calibration, noise settings, seed, source).

    Raises:
        InputError: a stream or field that breaks the rules in the module docstring, or ``meta`` that
            is not a mapping JSON can represent.
    """

    __slots__ = ("_streams", "meta")

    def __init__(self, streams: Mapping[str, Mapping[str, object] | Stream], meta: Mapping | None = None) -> None:
        if not isinstance(streams, Mapping) or not streams:
            raise InputError("streams: expected a non-empty mapping {name: {'t': ..., field: ...}}")
        built: dict[str, Stream] = {}
        for name, value in streams.items():
            if isinstance(value, Stream):
                built[name] = value if value.name == name else Stream(name, value.t, dict(value._fields))
                continue
            if not isinstance(value, Mapping) or "t" not in value:
                raise InputError(f"streams[{name!r}]: expected a mapping with timestamps 't' and fields")
            fields = {k: v for k, v in value.items() if k != "t"}
            built[name] = Stream(name, value["t"], fields)
        if meta is not None and not isinstance(meta, Mapping):
            raise InputError(f"meta: expected a mapping (a dict), got {type(meta).__name__}")
        meta = {} if meta is None else dict(meta)
        try:
            json.dumps(meta, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise InputError(f"meta: expected JSON-serialisable values without NaN ({exc})") from None
        except RecursionError:
            raise InputError("meta: nested too deeply to be written as JSON") from None
        self._streams = built
        self.meta = meta

    # --------------------------------------------------------------------------------------- access
    def __getitem__(self, name: str) -> Stream:
        try:
            return self._streams[name]
        except KeyError:
            raise KeyError(f"this log has no stream {name!r}; it has {sorted(self._streams)}") from None

    def __getattr__(self, name: str) -> Stream:
        if name.startswith("_"):
            raise AttributeError(name)
        streams = object.__getattribute__(self, "_streams")
        if name in streams:
            return streams[name]
        raise AttributeError(f"this log has no stream {name!r}; it has {sorted(streams)}")

    def __contains__(self, name: object) -> bool:
        return name in self._streams

    @property
    def streams(self) -> tuple[str, ...]:
        """Names of the streams."""
        return tuple(self._streams)

    @property
    def truth(self) -> Trajectory:
        """Ground truth as a :class:`~solero.Trajectory` (from the ``truth`` stream).

        Raises:
            KeyError: the log has no ground truth.
        """
        s = self["truth"]
        return Trajectory(s.t, s.poses, name="truth")

    @property
    def duration(self) -> float:
        """Time from the earliest to the latest sample of any stream, seconds."""
        t0 = min(float(s.t[0]) for s in self._streams.values())
        t1 = max(float(s.t[-1]) for s in self._streams.values())
        return t1 - t0

    def __eq__(self, other: object) -> bool:
        """Exact equality of every stream, field (values and dtypes) and the metadata."""
        if not isinstance(other, SensorLog):
            return NotImplemented
        if self.streams != other.streams or self.meta != other.meta:
            return False
        for name, s in self._streams.items():
            o = other._streams[name]
            if list(s) != list(o) or not np.array_equal(s.t, o.t):
                return False
            for key in s:
                if s[key].dtype != o[key].dtype or not np.array_equal(s[key], o[key]):
                    return False
        return True

    __hash__ = None  # type: ignore[assignment]

    def shift_clock(self, stream: str, seconds: float) -> SensorLog:
        """A copy with ``stream``'s timestamps moved by ``seconds`` (the offset between its clock and
        the others': a GNSS receiver's time ``= IMU time + d`` is put on the IMU's clock by
        ``shift_clock("gnss", -d)``); ``meta["clock_shifts"]`` records every shift applied.

        Raises:
            InputError: no such stream, or a shift that is not a finite number.
        """
        if stream not in self._streams:
            raise InputError(f"stream: expected one of {sorted(self._streams)}, got {stream!r}")
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float, np.floating)) or not np.isfinite(seconds):
            raise InputError(f"seconds: expected a finite number, got {seconds!r}")
        s = self._streams[stream]
        streams: dict[str, Stream | Mapping[str, object]] = dict(self._streams)
        streams[stream] = {"t": s.t + float(seconds), **s._fields}
        meta = dict(self.meta)
        shifts = dict(meta.get("clock_shifts", {}))
        shifts[stream] = float(shifts.get(stream, 0.0)) + float(seconds)
        meta["clock_shifts"] = shifts
        return SensorLog(streams, meta)

    def __repr__(self) -> str:
        lines = [f"<SensorLog: {len(self._streams)} streams over {self.duration:.2f} s"]
        lines += [f"  {s!r}" for s in self._streams.values()]
        return "\n".join(lines) + ">"

    # ---------------------------------------------------------------------------------------- files
    def save(self, path: str | os.PathLike[str], *, compress: bool = False) -> None:
        """Write to ``path`` (``.npz``) atomically: a temporary file beside it, then a rename, so that a
        crash mid-write leaves any previous file intact.

        Args:
            compress: deflate the arrays (smaller, slower; images compress well).
        """
        header = {
            "format": FORMAT_NAME,
            "schema_version": SCHEMA_VERSION,
            "solero_version": _core.__version__,
            "streams": {name: list(s) for name, s in self._streams.items()},
            "meta": self.meta,
        }
        arrays: dict[str, np.ndarray] = {
            _HEADER: np.frombuffer(json.dumps(header, allow_nan=False).encode("utf-8"), dtype=np.uint8)
        }
        for name, s in self._streams.items():
            arrays[f"{name}/t"] = s.t
            for key in s:
                arrays[f"{name}/{key}"] = s[key]
        saver = np.savez_compressed if compress else np.savez
        with atomic_write(path, "wb") as fh:
            saver(fh, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SensorLog:
        """Read a log written by :meth:`save`.

        Nothing is allocated before it is checked: every member's declared shape must match the bytes
        the zip says it holds, those bytes must fit the file's real size, and the whole log must fit
        in this machine's memory.

        Raises:
            FileNotFoundError: no such file.
            FileFormatError: not a regular file (a directory, FIFO or device), truncated or corrupt
                (bad zip, CRC mismatch), not a solero log, written by a newer schema, declaring more
                data than the file can hold or the machine's memory, or with streams that break the
                rules; the message names the file.
        """
        p = Path(path)
        with open_regular(p, "a SensorLog .npz file") as fh:
            try:
                with zipfile.ZipFile(fh) as zf:
                    members = _Members(zf, p, os.fstat(fh.fileno()).st_size)
                    header = _read_header(members, p)
                    names = [f"{name}/{key}" for name, fields in header["streams"].items() for key in ["t", *fields]]
                    members.check_budget(names)
                    streams = {
                        name: {key: members.read(f"{name}/{key}") for key in ["t", *fields]}
                        for name, fields in header["streams"].items()
                    }
            except FileFormatError:
                raise
            except (
                zipfile.BadZipFile,
                EOFError,
                OSError,
                KeyError,
                ValueError,
                TypeError,
                UnicodeDecodeError,
                AttributeError,
                RecursionError,
            ) as exc:
                raise FileFormatError(
                    f"{p}: truncated, corrupt or not a solero SensorLog ({type(exc).__name__}: {exc})"
                ) from None
        try:
            return cls(streams, header["meta"])
        except InputError as exc:
            raise FileFormatError(f"{p}: {exc}") from None


#: Largest ``__header__`` accepted, bytes: the JSON of stream names and metadata, kilobytes in practice.
MAX_HEADER_BYTES = 64 * 2**20
#: Deflate cannot expand data more than 1032-fold; a member declaring more is lying about its size.
_MAX_DEFLATE_RATIO = 1100


def _memory_bytes() -> int | None:
    """This machine's physical memory, bytes (None where the platform does not say)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


class _Members:
    """The ``.npy`` members of a SensorLog's zip, each checked before a byte of it is allocated."""

    def __init__(self, zf: zipfile.ZipFile, path: Path, archive_bytes: int) -> None:
        self.zf, self.path, self.archive_bytes = zf, path, archive_bytes
        self._declared: dict[str, tuple[tuple[int, ...], bool, np.dtype, int]] = {}

    def declared(self, name: str) -> tuple[tuple[int, ...], bool, np.dtype, int]:
        """``(shape, fortran_order, dtype, data bytes)`` from the member's ``.npy`` header, checked
        against the sizes in the zip's directory and the file's own size."""
        if name in self._declared:
            return self._declared[name]
        p = self.path
        try:
            info = self.zf.getinfo(f"{name}.npy")
        except KeyError:
            raise FileFormatError(f"{p}: member {name!r} is missing (the header lists it)") from None
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise FileFormatError(
                f"{p}: member {name!r} uses zip compression method {info.compress_type}; expected stored or deflated"
            )
        limit = (
            info.compress_size if info.compress_type == zipfile.ZIP_STORED else _MAX_DEFLATE_RATIO * info.compress_size
        )
        if info.compress_size > self.archive_bytes or info.file_size > limit + 1024:
            raise FileFormatError(
                f"{p}: member {name!r} declares {info.file_size} bytes from {info.compress_size} stored bytes "
                f"in a {self.archive_bytes}-byte file; it cannot hold them"
            )
        with self.zf.open(info) as m:
            version = np.lib.format.read_magic(m)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(m)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(m)
            else:
                raise FileFormatError(f"{p}: member {name!r} is .npy format {version}, expected 1.0 or 2.0")
            header_bytes = m.tell()
        if dtype.hasobject or dtype.kind not in "fiub" or dtype.itemsize == 0:
            raise FileFormatError(
                f"{p}: member {name!r} has dtype {dtype}; a SensorLog holds numbers and booleans only"
            )
        if any(d < 0 for d in shape):
            raise FileFormatError(f"{p}: member {name!r} declares a negative shape {shape}")
        nbytes = math.prod(shape) * dtype.itemsize  # Python integers: no overflow
        if nbytes != info.file_size - header_bytes:
            raise FileFormatError(
                f"{p}: member {name!r} declares shape {shape} of {dtype} ({nbytes} bytes) but holds "
                f"{info.file_size - header_bytes} bytes"
            )
        self._declared[name] = (shape, fortran, dtype, nbytes)
        return self._declared[name]

    def check_budget(self, names: list[str]) -> None:
        """Refuse a log whose arrays together exceed this machine's memory, before reading any."""
        total = sum(self.declared(n)[3] for n in names)
        memory = _memory_bytes()
        if memory is not None and total > memory:
            raise FileFormatError(
                f"{self.path}: its arrays need {total / 2**30:.1f} GiB, more than this machine's "
                f"{memory / 2**30:.1f} GiB of memory"
            )

    def read(self, name: str) -> np.ndarray:
        """The member's array, of the checked shape and dtype."""
        shape, _, dtype, _ = self.declared(name)
        with self.zf.open(f"{name}.npy") as m:
            arr = np.lib.format.read_array(m, allow_pickle=False)
        if arr.shape != shape or arr.dtype != dtype:  # the header did not change between two reads
            raise FileFormatError(f"{self.path}: member {name!r} changed while it was read")
        return arr


def _read_header(members: _Members, p: Path) -> dict:
    """The ``__header__`` JSON, its format name, schema version, streams and meta checked."""
    if f"{_HEADER}.npy" not in members.zf.namelist():
        raise FileFormatError(f"{p}: not a solero SensorLog (no {_HEADER} member; a foreign .npz file?)")
    shape, _, dtype, nbytes = members.declared(_HEADER)
    if dtype != np.uint8 or len(shape) != 1:
        raise FileFormatError(f"{p}: {_HEADER} is not UTF-8 JSON bytes (dtype {dtype}, shape {shape})")
    if nbytes > MAX_HEADER_BYTES:
        raise FileFormatError(f"{p}: {_HEADER} is {nbytes} bytes, more than the {MAX_HEADER_BYTES} a header may have")
    try:
        header = json.loads(members.read(_HEADER).tobytes().decode("utf-8"))
    except RecursionError:
        raise FileFormatError(f"{p}: {_HEADER} nests its JSON too deeply to be a SensorLog header") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileFormatError(f"{p}: {_HEADER} is not UTF-8 JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        fmt = header.get("format") if isinstance(header, dict) else type(header).__name__
        raise FileFormatError(f"{p}: not a solero SensorLog (format {fmt!r})")
    version = header.get("schema_version")
    # bool is an int in Python: `true` must not read as version 1.
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise FileFormatError(f"{p}: invalid schema version {version!r}; expected an integer >= 1")
    if version > SCHEMA_VERSION:
        raise FileFormatError(
            f"{p}: written with SensorLog schema {version}, newer than this solero's {SCHEMA_VERSION}; upgrade solero to read it"
        )
    streams = header.get("streams")
    if not isinstance(streams, dict) or not all(
        isinstance(k, str) and isinstance(v, list) and all(isinstance(f, str) for f in v) for k, v in streams.items()
    ):
        raise FileFormatError(f"{p}: header 'streams': expected {{name: [field, ...]}}")
    meta = header.setdefault("meta", {})
    if not isinstance(meta, dict):
        raise FileFormatError(f"{p}: header 'meta': expected a JSON object, got {type(meta).__name__}")
    return header
