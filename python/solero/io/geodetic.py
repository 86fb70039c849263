"""Geodetic fixes into solero's world frame: WGS84 latitude/longitude/height and UTM to local ENU.

With GNSS the world frame is **local East-North-Up at an origin** ``(lat_deg, lon_deg, alt_m)``: x east,
y north, z up (metres), tangent to the WGS84 ellipsoid at the origin. Heights are ellipsoidal (as
``sensor_msgs/NavSatFix`` reports them), not above mean sea level. The origin is, in order of
precedence, the ``origin`` argument, ``log.meta["enu_origin"]`` (which :func:`solero.io.read_rosbag`
sets to the first fix it keeps), or the first fix.

Conversions go through ``pymap3d`` (geodetic <-> ENU through ECEF, exact up to float rounding) and
``pyproj`` (UTM <-> geodetic, PROJ's transverse Mercator); nothing here re-derives them.

A fix's covariance is NavSatFix's ``position_covariance``: 3x3 in m², row-major, over (east, north,
up) of the tangent plane at the fix. :func:`gnss_fixes` rotates it into the tangent plane at the
origin (a rotation of the angle between the two verticals: 1.6e-4 rad per km of separation).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymap3d

from .._validate import float_array
from ..errors import InputError
from ..log import SensorLog

__all__ = ["enu_from_geodetic", "enu_from_utm", "geodetic_from_utm", "gnss_fixes"]

#: NavSatFix.position_covariance_type for "unknown" (the covariance is then meaningless, often zeros).
COVARIANCE_TYPE_UNKNOWN = 0


def _coordinates(value: object, name: str) -> np.ndarray:
    """A scalar or ``(N,)`` of finite floats as ``(N,)``."""
    arr = np.asarray(value) if not isinstance(value, (str, bytes)) and value is not None else value
    if isinstance(arr, np.ndarray) and arr.ndim == 0:
        arr = arr.reshape(1)
    return float_array(arr, name, (None,), min_rows=1)


def _check_geodetic(lat: np.ndarray, lon: np.ndarray, alt: np.ndarray, names: Sequence[str]) -> None:
    """Ranges of latitude/longitude (deg) and lengths; the arrays are already finite ``(N,)``."""
    if not (len(lat) == len(lon) == len(alt)):
        raise InputError(
            f"{', '.join(names)}: expected arrays of one length, got {len(lat)}, {len(lon)} and {len(alt)}"
        )
    for arr, name, bound in ((lat, names[0], 90.0), (lon, names[1], 180.0)):
        bad = np.abs(arr) > bound
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(f"{name}: expected degrees in [-{bound:g}, {bound:g}], got {float(arr[i])!r} at index {i}")


def _origin(origin: object, name: str = "origin") -> tuple[float, float, float]:
    """``(lat_deg, lon_deg, alt_m)`` validated."""
    o = float_array(origin, name, (3,))
    _check_geodetic(o[:1], o[1:2], o[2:], (f"{name}[0] (latitude)", f"{name}[1] (longitude)", f"{name}[2]"))
    return float(o[0]), float(o[1]), float(o[2])


def enu_from_geodetic(
    latitude: object, longitude: object, altitude: object, origin: object | None = None
) -> np.ndarray:
    """East-north-up positions ``(N, 3)``, metres, of WGS84 points in the tangent frame at ``origin``.

    Args:
        latitude: ``(N,)`` (or a scalar) degrees, in [-90, 90].
        longitude: ``(N,)`` degrees, in [-180, 180].
        altitude: ``(N,)`` metres above the WGS84 ellipsoid.
        origin: ``(lat_deg, lon_deg, alt_m)`` of the frame's origin; default the first point.

    Raises:
        InputError: non-finite values, arrays of different lengths, or angles out of range.
    """
    lat = _coordinates(latitude, "latitude")
    lon = _coordinates(longitude, "longitude")
    alt = _coordinates(altitude, "altitude")
    _check_geodetic(lat, lon, alt, ("latitude", "longitude", "altitude"))
    lat0, lon0, alt0 = (float(lat[0]), float(lon[0]), float(alt[0])) if origin is None else _origin(origin)
    e, n, u = pymap3d.geodetic2enu(lat, lon, alt, lat0, lon0, alt0, deg=True)
    return np.column_stack([e, n, u]).astype(np.float64, copy=False)


def _enu_rotations(lat: np.ndarray, lon: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """``(N, 3, 3)`` rotations ``enu_origin_from_enu_fix``: each fix's tangent axes in the origin's."""
    out = np.empty((len(lat), 3, 3))
    for k, axis in enumerate(np.eye(3)):
        # pymap3d rotates vectors (no translation): ENU at the fix -> ECEF -> ENU at the origin.
        u, v, w = pymap3d.enu2uvw(axis[0], axis[1], axis[2], lat, lon, deg=True)
        e, n, up = pymap3d.uvw2enu(u, v, w, origin[0], origin[1], deg=True)
        out[:, :, k] = np.column_stack([e, n, up])
    return out


def _check_covariances(cov: np.ndarray, name: str) -> None:
    """Symmetric positive semi-definite ``(N, 3, 3)`` (m²)."""
    scale = np.maximum(1e-300, np.max(np.abs(cov), axis=(1, 2)))
    asym = np.max(np.abs(cov - np.swapaxes(cov, 1, 2)), axis=(1, 2)) / scale
    if np.any(asym > 1e-9):
        i = int(np.argmax(asym))
        raise InputError(
            f"{name}: expected symmetric 3x3 covariances (m²), matrix {i} has |C - C^T| / |C| = {asym[i]:.3g}"
        )
    low = np.linalg.eigvalsh(0.5 * (cov + np.swapaxes(cov, 1, 2)))[:, 0]
    if np.any(low < -1e-9 * scale):
        i = int(np.argmax(low < -1e-9 * scale))
        raise InputError(
            f"{name}: expected positive semi-definite covariances, matrix {i} has eigenvalue {low[i]:.3g} m²"
        )


def gnss_fixes(
    log: object,
    origin: object | None = None,
    *,
    default_cov: object | None = None,
    stream: str = "gnss",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A log's GNSS fixes as :func:`solero.fusion.run` takes them: ``fixes=(t, position, cov)``.

    Args:
        log: a :class:`~solero.SensorLog` with a ``gnss`` stream (``latitude``, ``longitude``,
            ``altitude``, ``cov``; see :mod:`solero.log`).
        origin: ``(lat_deg, lon_deg, alt_m)`` of the ENU world frame; default ``log.meta["enu_origin"]``,
            else the first fix.
        default_cov: ``(3, 3)`` m² (ENU) for fixes whose covariance is unknown: ``cov_type`` 0
            (NavSatFix's COVARIANCE_TYPE_UNKNOWN) or an all-zero matrix. Without it such fixes are refused.
        stream: the stream to read.

    Returns:
        ``t`` ``(K,)`` s; ``position`` ``(K, 3)`` m, east-north-up at the origin; ``cov`` ``(K, 3, 3)``
        m², in the origin's ENU axes, positive definite.

    Raises:
        InputError: no such stream, angles out of range, covariances that are not symmetric
            positive definite, unknown covariances without ``default_cov``, or a bad ``origin``.
    """
    if not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    if stream not in log:
        raise InputError(f"log: expected a {stream!r} stream of GNSS fixes; the log has {list(log.streams)}")
    s = log[stream]
    for key in ("latitude", "longitude", "altitude", "cov"):
        if key not in s:
            raise InputError(f"{stream}: expected a field {key!r}; the stream has {sorted(s)}")
    lat = float_array(s.latitude, f"{stream}.latitude", (None,), min_rows=1)
    lon = float_array(s.longitude, f"{stream}.longitude", (len(lat),))
    alt = float_array(s.altitude, f"{stream}.altitude", (len(lat),))
    cov = float_array(s.cov, f"{stream}.cov", (len(lat), 3, 3), copy=True)
    _check_geodetic(lat, lon, alt, (f"{stream}.latitude", f"{stream}.longitude", f"{stream}.altitude"))
    if origin is None and "enu_origin" in log.meta:
        o = _origin(log.meta["enu_origin"], "log.meta['enu_origin']")
    elif origin is None:
        o = (float(lat[0]), float(lon[0]), float(alt[0]))
    else:
        o = _origin(origin)
    unknown = np.all(cov == 0.0, axis=(1, 2))
    if "cov_type" in s:
        unknown |= np.asarray(s.cov_type) == COVARIANCE_TYPE_UNKNOWN
    if np.any(unknown):
        if default_cov is None:
            i = int(np.argmax(unknown))
            raise InputError(
                f"{stream}.cov: {int(unknown.sum())} of {len(lat)} fixes have an unknown covariance (first: fix {i}, "
                f"t = {float(s.t[i])!r}); pass default_cov=(3, 3) m² to weigh them"
            )
        d = float_array(default_cov, "default_cov", (3, 3))
        _check_covariances(d[None], "default_cov")
        cov[unknown] = d
    _check_covariances(cov, f"{stream}.cov")
    low = np.linalg.eigvalsh(cov)[:, 0]
    if np.any(low <= 0):
        i = int(np.argmax(low <= 0))
        raise InputError(
            f"{stream}.cov: expected positive-definite covariances (a zero variance would weigh the fix as exact), "
            f"fix {i} has eigenvalue {low[i]:.3g} m²"
        )
    position = enu_from_geodetic(lat, lon, alt, o)
    rot = _enu_rotations(lat, lon, o)
    cov = rot @ cov @ np.swapaxes(rot, 1, 2)
    return np.array(s.t, dtype=np.float64), position, cov


# ------------------------------------------------------------------------------------------- UTM
def _utm_crs(zone: object, hemisphere: object) -> str:
    if isinstance(zone, bool) or not isinstance(zone, (int, np.integer)) or not 1 <= int(zone) <= 60:
        raise InputError(f"zone: expected a UTM zone number, an integer in 1..60, got {zone!r}")
    if hemisphere not in ("north", "south"):
        raise InputError(f"hemisphere: expected 'north' or 'south', got {hemisphere!r}")
    # EPSG 326zz / 327zz: WGS84 / UTM zone zz north / south.
    return f"EPSG:{(32600 if hemisphere == 'north' else 32700) + int(zone)}"


def geodetic_from_utm(
    easting: object, northing: object, zone: int, hemisphere: str = "north"
) -> tuple[np.ndarray, np.ndarray]:
    """WGS84 latitude and longitude ``(N,)`` in degrees of UTM coordinates, through pyproj.

    Args:
        easting: ``(N,)`` metres (false easting 500 km at the zone's central meridian).
        northing: ``(N,)`` metres (false northing 10 000 km in the south).
        zone: the UTM zone, 1..60.
        hemisphere: ``"north"`` or ``"south"`` (not the latitude band letter).

    Raises:
        InputError: non-finite values, arrays of different lengths, a bad zone or hemisphere, or
            coordinates outside the UTM grid (easting in (0, 1000 km), northing in [0, 10 000 km]).
    """
    from pyproj import Transformer

    e = _coordinates(easting, "easting")
    n = _coordinates(northing, "northing")
    if len(e) != len(n):
        raise InputError(f"easting, northing: expected arrays of one length, got {len(e)} and {len(n)}")
    crs = _utm_crs(zone, hemisphere)
    for arr, name, lo, hi in ((e, "easting", 0.0, 1e6), (n, "northing", 0.0, 1e7)):
        bad = (arr < lo) | (arr > hi) if name == "northing" else (arr <= lo) | (arr >= hi)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InputError(f"{name}: expected UTM metres in [{lo:g}, {hi:g}], got {float(arr[i])!r} at index {i}")
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(e, n)
    return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)


def enu_from_utm(
    easting: object,
    northing: object,
    altitude: object,
    zone: int,
    hemisphere: str = "north",
    origin: object | None = None,
) -> np.ndarray:
    """East-north-up positions ``(N, 3)``, metres, of UTM points (the same frame as
    :func:`enu_from_geodetic`: the UTM grid's axes are not east and north away from the central
    meridian, and its scale is not 1, so the points go through latitude and longitude).

    Args:
        easting, northing: ``(N,)`` UTM metres; zone, hemisphere: as :func:`geodetic_from_utm`.
        altitude: ``(N,)`` metres above the WGS84 ellipsoid (UTM carries no height).
        origin: ``(lat_deg, lon_deg, alt_m)``; default the first point.

    Raises:
        InputError: as :func:`geodetic_from_utm` and :func:`enu_from_geodetic`.
    """
    lat, lon = geodetic_from_utm(easting, northing, zone, hemisphere)
    return enu_from_geodetic(lat, lon, altitude, origin)
