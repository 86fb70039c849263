"""solero.io's geodetic fixes: WGS84 and UTM into local ENU against the ellipsoid's own radii and UTM's
definitions, the gnss stream into the filter's fixes (covariances carried into the origin's axes),
and every refusal naming the argument."""

from __future__ import annotations

import numpy as np
import pytest

import solero.fusion
import solero.io
from solero import InputError, SensorLog

# WGS84
A = 6378137.0
F = 1 / 298.257223563
E2 = F * (2 - F)
KATWIJK = (52.2141819785, 4.40046094116667, 6.27)


def meridian_radius(lat_deg):
    s = np.sin(np.radians(lat_deg))
    return A * (1 - E2) / (1 - E2 * s**2) ** 1.5


def normal_radius(lat_deg):
    return A / np.sqrt(1 - E2 * np.sin(np.radians(lat_deg)) ** 2)


def test_enu_distances_match_the_ellipsoids_radii():
    """0.001° of latitude is M·dφ north and 0.001° of longitude N·cosφ·dλ east (M, N the WGS84
    radii of curvature), to a millimetre; the tangent plane falls below the ellipsoid by d²/2R."""
    lat0, lon0 = 52.0, 4.0
    enu = solero.io.enu_from_geodetic([lat0, lat0 + 1e-3, lat0], [lon0, lon0, lon0 + 1e-3], [0.0, 0.0, 0.0])
    north = meridian_radius(lat0 + 5e-4) * np.radians(1e-3)
    east = normal_radius(lat0) * np.cos(np.radians(lat0)) * np.radians(1e-3)
    assert np.allclose(enu[0], 0.0, atol=1e-9)
    assert abs(enu[1, 1] - north) < 1e-3 and abs(enu[1, 0]) < 1e-6
    assert abs(enu[2, 0] - east) < 1e-3 and abs(enu[2, 1]) < 1e-3  # a parallel curves north of the east axis
    assert enu[1, 2] == pytest.approx(-(north**2) / (2 * meridian_radius(lat0)), rel=1e-2)
    up = solero.io.enu_from_geodetic(lat0, lon0, 10.0, origin=(lat0, lon0, 0.0))
    assert up.shape == (1, 3) and np.allclose(up, [[0, 0, 10]], atol=1e-9)


def test_default_origin_is_the_first_point():
    lat = KATWIJK[0] + np.array([0.0, 1e-4, 2e-4])
    lon = KATWIJK[1] + np.array([0.0, -1e-4, 3e-4])
    alt = np.array([6.27, 6.3, 6.1])
    a = solero.io.enu_from_geodetic(lat, lon, alt)
    b = solero.io.enu_from_geodetic(lat, lon, alt, origin=(lat[0], lon[0], alt[0]))
    assert np.array_equal(a, b) and np.allclose(a[0], 0.0, atol=1e-9)
    shifted = solero.io.enu_from_geodetic(lat, lon, alt, origin=(lat[1], lon[1], alt[1]))
    # the same shape from another origin 13 m away: the tangent planes differ by 2e-6 rad (0.1 mm here)
    assert np.allclose(shifted - shifted[1], a - a[1], atol=2e-4)
    assert not np.allclose(shifted, a, atol=1.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (([91.0], [0.0], [0.0]), r"latitude: expected degrees in \[-90, 90\], got 91\.0 at index 0"),
        (
            ([0.0, 1.0], [0.0, 181.0], [0.0, 0.0]),
            r"longitude: expected degrees in \[-180, 180\], got 181\.0 at index 1",
        ),
        (([0.0], [np.nan], [0.0]), "longitude: expected finite values"),
        (([0.0, 1.0], [0.0], [0.0, 0.0]), "latitude, longitude, altitude: expected arrays of one length"),
        (([[0.0]], [0.0], [0.0]), r"latitude: expected a float array of shape \(N,\)"),
        ((["a"], [0.0], [0.0]), "latitude: expected a float array"),
        ((None, [0.0], [0.0]), "latitude: expected a float array"),
    ],
)
def test_bad_geodetic_input_is_refused(args, message):
    with pytest.raises(InputError, match=message):
        solero.io.enu_from_geodetic(*args)


def test_bad_origin_is_refused():
    with pytest.raises(InputError, match=r"origin\[0\] \(latitude\): expected degrees in \[-90, 90\]"):
        solero.io.enu_from_geodetic([0.0], [0.0], [0.0], origin=(120.0, 0.0, 0.0))
    with pytest.raises(InputError, match=r"origin: expected a float array of shape \(3,\)"):
        solero.io.enu_from_geodetic([0.0], [0.0], [0.0], origin=(1.0, 2.0))


# ------------------------------------------------------------------------------------------- UTM
def test_utm_definitions_and_a_published_point():
    """The central meridian of zone 31 (3° E) at the equator is (500 000, 0) north and (500 000,
    10 000 000) south; the CN Tower, 17T 630084 4833438, is at 43°38′33.24″N 79°23′13.7″W (1 m grid)."""
    lat, lon = solero.io.geodetic_from_utm([500000.0], [0.0], 31)
    assert abs(lat[0]) < 1e-9 and abs(lon[0] - 3.0) < 1e-9
    lat, lon = solero.io.geodetic_from_utm([500000.0], [10_000_000.0], 31, "south")
    assert abs(lat[0]) < 1e-9 and abs(lon[0] - 3.0) < 1e-9
    lat, lon = solero.io.geodetic_from_utm(630084.0, 4833438.0, 17)
    assert abs(lat[0] - (43 + 38 / 60 + 33.24 / 3600)) < 1.5e-5
    assert abs(lon[0] + (79 + 23 / 60 + 13.7 / 3600)) < 1.5e-5


def test_utm_to_enu_undoes_the_grid_scale():
    """On a central meridian the UTM grid is scaled by k0 = 0.9996: 100 grid metres north are
    100 / 0.9996 m on the ground, which ENU measures (within a millimetre)."""
    enu = solero.io.enu_from_utm([500000.0, 500000.0], [5_785_000.0, 5_785_100.0], [0.0, 0.0], 31)
    assert abs(enu[1, 1] - 100 / 0.9996) < 1e-3 and abs(enu[1, 0]) < 1e-6
    lat, lon = solero.io.geodetic_from_utm([500000.0, 500000.0], [5_785_000.0, 5_785_100.0], 31)
    assert np.array_equal(enu, solero.io.enu_from_geodetic(lat, lon, [0.0, 0.0]))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"zone": 0}, r"zone: expected a UTM zone number, an integer in 1\.\.60, got 0"),
        ({"zone": "31U"}, "zone: expected a UTM zone number"),
        ({"zone": True}, "zone: expected a UTM zone number"),
        ({"zone": 31, "hemisphere": "N"}, "hemisphere: expected 'north' or 'south', got 'N'"),
        ({"zone": 31, "easting": [1.2e6]}, r"easting: expected UTM metres in \[0, 1e\+06\]"),
        ({"zone": 31, "northing": [-1.0]}, r"northing: expected UTM metres in \[0, 1e\+07\]"),
        ({"zone": 31, "northing": [0.0, 1.0]}, "easting, northing: expected arrays of one length"),
    ],
)
def test_bad_utm_input_is_refused(kwargs, message):
    args = {"easting": [500000.0], "northing": [0.0], **kwargs}
    with pytest.raises(InputError, match=message):
        solero.io.geodetic_from_utm(**args)


# ------------------------------------------------------------------------------------ gnss_fixes
def gnss_log(lat, lon, alt, cov, meta=None, **extra):
    n = len(lat)
    return SensorLog(
        {"gnss": {"t": np.arange(n) * 1.0, "latitude": lat, "longitude": lon, "altitude": alt, "cov": cov, **extra}},
        meta=meta,
    )


def test_gnss_fixes_are_the_filters_fixes_in_enu():
    rng = np.random.default_rng(0)
    n = 6
    lat = KATWIJK[0] + rng.normal(size=n) * 1e-5
    lon = KATWIJK[1] + rng.normal(size=n) * 1e-5
    alt = KATWIJK[2] + rng.normal(size=n) * 0.01
    a = rng.normal(size=(n, 3, 3)) * 0.01
    cov = a @ np.swapaxes(a, 1, 2) + np.eye(3) * 1e-6
    log = gnss_log(lat, lon, alt, cov, meta={"enu_origin": list(KATWIJK)})
    t, pos, c = solero.io.gnss_fixes(log)
    assert np.array_equal(t, log.gnss.t)
    assert np.array_equal(pos, solero.io.enu_from_geodetic(lat, lon, alt, KATWIJK))
    # within metres of the origin the tangent planes agree to 1e-6 rad: the covariance is unchanged
    assert np.max(np.abs(c - cov)) < 1e-10
    _, pos2, _ = solero.io.gnss_fixes(log, origin=(lat[0], lon[0], alt[0]))  # the argument wins over meta
    assert np.allclose(pos2[0], 0.0, atol=1e-9) and not np.allclose(pos2, pos)
    no_meta = gnss_log(lat, lon, alt, cov)
    assert np.array_equal(solero.io.gnss_fixes(no_meta)[1], pos2)  # default: the first fix


def test_a_far_fix_covariance_is_turned_into_the_origins_axes():
    """A fix 30 km north-east: its east, north and up axes, seen from the origin (measured by
    nudging the fix along each), carry its covariance: C_origin = M C M^T, to 1e-6."""
    lat = np.array([KATWIJK[0], KATWIJK[0] + 0.2])
    lon = np.array([KATWIJK[1], KATWIJK[1] + 0.3])
    alt = np.array([6.0, 40.0])
    cov = np.array([np.diag([1e-4, 1e-4, 1e-4]), np.diag([0.01, 0.04, 0.25])])
    cov[1, 0, 1] = cov[1, 1, 0] = 0.005
    _, _, c = solero.io.gnss_fixes(gnss_log(lat, lon, alt, cov))
    d = 1e-6  # degrees: about 0.1 m
    base = solero.io.enu_from_geodetic(lat[1], lon[1], alt[1], origin=(lat[0], lon[0], alt[0]))[0]
    nudged = [
        solero.io.enu_from_geodetic(lat[1], lon[1] + d, alt[1], origin=(lat[0], lon[0], alt[0]))[0],
        solero.io.enu_from_geodetic(lat[1] + d, lon[1], alt[1], origin=(lat[0], lon[0], alt[0]))[0],
        solero.io.enu_from_geodetic(lat[1], lon[1], alt[1] + 1.0, origin=(lat[0], lon[0], alt[0]))[0],
    ]
    m = np.column_stack([(p - base) / np.linalg.norm(p - base) for p in nudged])
    assert np.max(np.abs(c[1] - m @ cov[1] @ m.T)) < 1e-6
    assert np.max(np.abs(c[1] - cov[1])) > 1e-4  # the rotation (0.3 mrad per km) is not negligible here


def test_unknown_covariances_need_a_default():
    lat, lon, alt = np.full(3, KATWIJK[0]), np.full(3, KATWIJK[1]), np.full(3, KATWIJK[2])
    cov = np.tile(np.eye(3) * 1e-4, (3, 1, 1))
    cov[1] = 0.0
    log = gnss_log(lat, lon, alt, cov, cov_type=np.array([2, 0, 0], np.uint8))
    with pytest.raises(
        InputError,
        match=r"gnss\.cov: 2 of 3 fixes have an unknown covariance \(first: fix 1, t = 1\.0\); pass default_cov",
    ):
        solero.io.gnss_fixes(log)
    _, _, c = solero.io.gnss_fixes(log, default_cov=np.diag([4.0, 4.0, 9.0]))
    assert np.allclose(c[0], np.eye(3) * 1e-4) and np.allclose(c[1:], np.diag([4.0, 4.0, 9.0]), atol=1e-12)


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (np.array([[1e-4, 1e-3, 0], [0, 1e-4, 0], [0, 0, 1e-4]]), r"gnss\.cov: expected symmetric 3x3 covariances"),
        (np.diag([1e-4, -1e-4, 1e-4]), r"gnss\.cov: expected positive semi-definite covariances, matrix 1"),
        (np.diag([1e-4, 1e-4, 0.0]), r"gnss\.cov: expected positive-definite covariances .* fix 1"),
    ],
)
def test_bad_covariances_are_refused(bad, message):
    cov = np.stack([np.eye(3) * 1e-4, bad])
    log = gnss_log(np.full(2, 52.0), np.full(2, 4.0), np.zeros(2), cov)
    with pytest.raises(InputError, match=message):
        solero.io.gnss_fixes(log)


def test_bad_logs_are_refused():
    with pytest.raises(InputError, match=r"log: expected a solero\.SensorLog, got dict"):
        solero.io.gnss_fixes({"gnss": {}})
    imu = SensorLog({"imu": {"t": [0.0], "gyro": np.zeros((1, 3)), "accel": np.zeros((1, 3))}})
    with pytest.raises(InputError, match=r"log: expected a 'gnss' stream of GNSS fixes; the log has \['imu'\]"):
        solero.io.gnss_fixes(imu)
    far = gnss_log(np.array([95.0]), np.array([0.0]), np.array([0.0]), np.eye(3)[None] * 1e-4)
    with pytest.raises(InputError, match=r"gnss\.latitude: expected degrees in \[-90, 90\]"):
        solero.io.gnss_fixes(far)
    ok = gnss_log(
        np.array([52.0]), np.array([4.0]), np.array([0.0]), np.eye(3)[None] * 1e-4, meta={"enu_origin": [1, 2]}
    )
    with pytest.raises(InputError, match=r"log\.meta\['enu_origin'\]: expected a float array of shape \(3,\)"):
        solero.io.gnss_fixes(ok)


def test_the_gnss_stream_requires_its_fields():
    with pytest.raises(InputError, match=r"gnss: missing required field\(s\) \['cov'\]"):
        SensorLog({"gnss": {"t": [0.0], "latitude": [52.0], "longitude": [4.0], "altitude": [0.0]}})
    with pytest.raises(InputError, match=r"gnss\.cov: expected shape \(N, 3, 3\), got \(1, 9\)"):
        SensorLog(
            {"gnss": {"t": [0.0], "latitude": [52.0], "longitude": [4.0], "altitude": [0.0], "cov": np.zeros((1, 9))}}
        )


def test_the_filter_takes_the_fixes():
    """gnss_fixes feeds fusion.run's fixes= unchanged: a rover at rest under 1 cm fixes stays within
    a centimetre of them."""
    n_imu, n_fix = 500, 6
    t_imu = np.arange(n_imu) * 0.01
    imu = {"t": t_imu, "gyro": np.zeros((n_imu, 3)), "accel": np.tile([0.0, 0.0, 9.81], (n_imu, 1))}
    fixes = {
        "t": np.arange(n_fix) * 1.0,
        "latitude": np.full(n_fix, KATWIJK[0]),
        "longitude": np.full(n_fix, KATWIJK[1]),
        "altitude": np.full(n_fix, KATWIJK[2]),
        "cov": np.tile(np.eye(3) * 1e-4, (n_fix, 1, 1)),
    }
    log = SensorLog({"imu": imu, "gnss": fixes}, meta={"enu_origin": list(KATWIJK)})
    res = solero.fusion.run(log, sensors=("imu", "position"), fixes=solero.io.gnss_fixes(log))
    assert np.max(np.linalg.norm(res.trajectory.positions, axis=1)) < 0.01
    assert np.count_nonzero(res.sensor("position")["accepted"]) == n_fix
