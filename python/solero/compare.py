"""Two reports of ``solero reproduce`` compared field by field (``solero compare A B``).

Every number, string, boolean and null of the two ``metrics.json`` files is matched by its path
(``experiments.odometry_full_3d.metrics.errors[0].rms_m``; a list of records with an ``id``,
``claim`` or ``name`` is matched by that key, ``claims[S4.online].holds``, so that a claim added or
removed does not shift the others). Two numbers agree when ``|a - b| <= atol + rtol * max(|a|,
|b|)``; NaN agrees with NaN only, an infinity with the same infinity; strings, booleans and nulls
must be equal. A field on one side only is a difference.

The provenance (commit, date, host, Python) and the wall times (each experiment's ``seconds``, the
optimiser's solve times in microseconds, every field ending in ``_us``, and the claim judged on
them, ``S4.online``) differ from run to run whatever the code does: they are left out (:data:`DEFAULT_IGNORE`), and more can be left out
by pattern (``*`` matches any run of characters, the rest literally).

>>> a = {"provenance": {"git_commit": "a"}, "x": {"rms_m": 0.1, "runs": [1, 2]}}
>>> b = {"provenance": {"git_commit": "b"}, "x": {"rms_m": 0.1 + 1e-12, "runs": [1, 3]}}
>>> [d.path for d in compare(a, b, rtol=1e-9)]
['x.runs[1]']
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ._io import open_regular
from .errors import FileFormatError, InputError

__all__ = ["DEFAULT_IGNORE", "Comparison", "Difference", "compare", "compare_reports", "load_metrics"]

#: Fields that change from run to run whatever the code computes: where and when it ran, and how
#: long it took.
DEFAULT_IGNORE: tuple[str, ...] = (
    "provenance",
    "experiments.*.seconds",
    "experiments.*_us",  # the optimiser's solve times, µs (traction_timing, traction_slip's cells)
    "claims[S4.online].measured",
    "claims[S4.online].holds",
    "claims[S4.online].verdict",
    "experiments.traction_timing.claims[S4.online].measured",
    "experiments.traction_timing.claims[S4.online].holds",
)

#: Keys by which a list of records is matched, in order of preference.
_RECORD_KEYS = ("id", "claim", "name")


@dataclass(frozen=True)
class Difference:
    """One field that differs: its path, the two values (``None`` where absent) and why."""

    path: str
    a: object
    b: object
    why: str  # "value", "type" (a number against a string, ...), "only in A", "only in B"

    def __str__(self) -> str:
        if self.why == "only in A":
            return f"{self.path}: only in A ({_short(self.a)})"
        if self.why == "only in B":
            return f"{self.path}: only in B ({_short(self.b)})"
        text = f"{self.path}: A {_short(self.a)}, B {_short(self.b)}"
        if _is_number(self.a) and _is_number(self.b) and math.isfinite(self.a) and math.isfinite(self.b):
            delta = abs(self.a - self.b)
            scale = max(abs(self.a), abs(self.b))
            text += f" (|A - B| {delta:.3g}" + (f", relative {delta / scale:.3g})" if scale > 0 else ")")
        elif self.why != "value":
            text += f" ({self.why})"
        return text


@dataclass(frozen=True)
class Comparison:
    """The outcome: the differences, the number of values compared and the paths left out."""

    differences: tuple[Difference, ...]
    compared: int
    ignored: tuple[str, ...]

    @property
    def equal(self) -> bool:
        return not self.differences


def _short(v: object, width: int = 100) -> str:
    text = json.dumps(v, ensure_ascii=False, allow_nan=True) if not isinstance(v, str) else repr(v)
    return text if len(text) <= width else text[: width - 3] + "..."


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _pattern(p: str) -> re.Pattern[str]:
    if not isinstance(p, str) or not p:
        raise InputError(f"ignore: expected non-empty path patterns, got {p!r}")
    return re.compile(".*".join(re.escape(part) for part in p.split("*")))


def _record_key(items: list) -> str | None:
    """The key a list of records is matched by, or None (matched by position)."""
    if not items or not all(isinstance(x, dict) for x in items):
        return None
    for key in _RECORD_KEYS:
        values = [x.get(key) for x in items]
        if all(isinstance(v, str) for v in values) and len(set(values)) == len(values):
            return key
    return None


def _numbers_agree(a: float, b: float, rtol: float, atol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= atol + rtol * max(abs(a), abs(b))


def compare(
    a: object,
    b: object,
    *,
    rtol: float = 1e-9,
    atol: float = 1e-9,
    ignore: Iterable[str] = DEFAULT_IGNORE,
) -> list[Difference]:
    """The differences between two parsed ``metrics.json`` documents (see the module's
    documentation); :func:`compare_reports` also counts what was compared and left out."""
    return list(_compare(a, b, rtol=rtol, atol=atol, ignore=ignore).differences)


class _Missing:
    def __repr__(self) -> str:
        return "absent"


_MISSING = _Missing()


def _compare(a: object, b: object, *, rtol: float, atol: float, ignore: Iterable[str]) -> Comparison:
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not _is_number(tol) or not math.isfinite(tol) or tol < 0:
            raise InputError(f"{name}: expected a finite tolerance >= 0, got {tol!r}")
    patterns = [_pattern(p) for p in ignore]
    out: list[Difference] = []
    ignored: list[str] = []
    count = 0

    def children(x: dict, y: dict, fmt: str) -> None:
        for k in list(x) + [k for k in y if k not in x]:
            walk(x.get(k, _MISSING), y.get(k, _MISSING), fmt.format(k))

    def walk(x: object, y: object, path: str) -> None:
        nonlocal count
        if path and any(p.fullmatch(path) for p in patterns):
            ignored.append(path)
            return
        if x is _MISSING:
            out.append(Difference(path, None, y, "only in B"))
            return
        if y is _MISSING:
            out.append(Difference(path, x, None, "only in A"))
            return
        if isinstance(x, dict) and isinstance(y, dict):
            children(x, y, f"{path}.{{}}" if path else "{}")
            return
        if isinstance(x, list) and isinstance(y, list):
            key = _record_key(x)
            if key is not None and _record_key(y) == key:
                children({r[key]: r for r in x}, {r[key]: r for r in y}, f"{path}[{{}}]")
            else:
                children(dict(enumerate(x)), dict(enumerate(y)), f"{path}[{{}}]")
            return
        count += 1
        if _is_number(x) and _is_number(y):
            if not _numbers_agree(float(x), float(y), rtol, atol):
                out.append(Difference(path, x, y, "value"))
        elif type(x) is not type(y):
            out.append(Difference(path, x, y, "type"))
        elif x != y:
            out.append(Difference(path, x, y, "value"))

    walk(a, b, "")
    return Comparison(tuple(out), count, tuple(ignored))


def load_metrics(path: str | os.PathLike[str]) -> dict:
    """A report's ``metrics.json`` (``path`` may be the report's folder).

    Raises:
        FileNotFoundError: no such file.
        FileFormatError: not JSON, or not a JSON object.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "metrics.json"
    with open_regular(p, "a metrics.json file") as f:
        raw = f.read()
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise FileFormatError(f"{p}: not a metrics.json (invalid JSON: {exc})") from None
    if not isinstance(doc, dict):
        raise FileFormatError(f"{p}: not a metrics.json (expected a JSON object, got {type(doc).__name__})")
    return doc


def compare_reports(
    a: str | os.PathLike[str],
    b: str | os.PathLike[str],
    *,
    rtol: float = 1e-9,
    atol: float = 1e-9,
    ignore: Sequence[str] = DEFAULT_IGNORE,
) -> Comparison:
    """Two reports' ``metrics.json`` compared (paths to the files or to the report folders)."""
    return _compare(load_metrics(a), load_metrics(b), rtol=rtol, atol=atol, ignore=ignore)
