"""The local AEQD frame: round trips, true distances, antimeridian, high latitude."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod

from sarmission.frame import local_frame
from sarmission.types import LatLon

GEOD = Geod(ellps="WGS84")
CENTRES = [
    LatLon(13.0, 116.5),
    LatLon(0.0, 0.0),
    LatLon(50.0, -5.0),
    LatLon(70.0, 20.0),
    LatLon(-70.0, -60.0),
    LatLon(-33.9, 151.2),
    LatLon(0.0, 179.9),
]

centres = st.sampled_from(CENTRES)
azimuths = st.floats(-180.0, 180.0, allow_nan=False)
distances = st.floats(0.0, 1_500_000.0, allow_nan=False)


def _point(centre: LatLon, az_deg: float, dist_m: float) -> tuple[float, float]:
    lon, lat, _ = GEOD.fwd(centre.lon_deg, centre.lat_deg, az_deg, dist_m)
    return lat, (lon + 180.0) % 360.0 - 180.0


def _geodetic_gap_m(lat1, lon1, lat2, lon2) -> float:
    return abs(GEOD.inv(lon1, lat1, lon2, lat2)[2])


@settings(max_examples=50, deadline=None)
@given(centres, azimuths, distances)
def test_geodetic_local_geodetic_round_trip_within_1_mm(centre, az, dist):
    frame = local_frame(centre)
    lat, lon = _point(centre, az, dist)
    x, y = frame.to_local(lat, lon)
    lat2, lon2 = frame.to_geodetic(x, y)
    assert -180.0 <= lon2 < 180.0
    assert _geodetic_gap_m(lat, lon, lat2, lon2) < 1e-3


@settings(max_examples=50, deadline=None)
@given(centres, st.floats(-1.5e6, 1.5e6), st.floats(-1.5e6, 1.5e6))
def test_local_geodetic_local_round_trip_within_1_mm(centre, x, y):
    if math.hypot(x, y) > 1.5e6:
        x, y = x / 2, y / 2
    frame = local_frame(centre)
    lat, lon = frame.to_geodetic(x, y)
    x2, y2 = frame.to_local(lat, lon)
    assert math.hypot(x2 - x, y2 - y) < 1e-3


@settings(max_examples=50, deadline=None)
@given(centres, azimuths, distances)
def test_distance_from_centre_is_true(centre, az, dist):
    frame = local_frame(centre)
    lat, lon = _point(centre, az, dist)
    x, y = frame.to_local(lat, lon)
    true_m = _geodetic_gap_m(centre.lat_deg, centre.lon_deg, lat, lon)
    assert math.hypot(x, y) == pytest.approx(true_m, rel=1e-6, abs=1e-3)  # 1 mm, as the round trip


@settings(max_examples=50, deadline=None)
@given(centres, azimuths, distances)
def test_azimuth_from_centre_is_true(centre, az, dist):
    # AEQD keeps azimuths from the centre too: x east, y north.
    if dist < 1.0:
        return
    frame = local_frame(centre)
    lat, lon = _point(centre, az, dist)
    x, y = frame.to_local(lat, lon)
    got = math.degrees(math.atan2(x, y))
    assert (got - az + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-6)


def test_origin_maps_to_zero():
    for c in CENTRES:
        x, y = local_frame(c).point(c)
        assert abs(x) < 1e-6 and abs(y) < 1e-6


def test_x_is_continuous_across_the_antimeridian():
    centre = LatLon(-16.0, 179.9)
    frame = local_frame(centre)
    lons = np.array([179.0, 179.5, 179.8, 179.9, 179.99, -179.99, -179.9, -179.5, -179.0])
    x, y = frame.to_local(np.full(lons.shape, -16.0), lons)
    assert np.all(np.diff(x) > 0)  # monotone east, no jump of an Earth's width
    step = np.diff(x) / np.diff(np.unwrap(np.radians(lons)))
    assert np.ptp(step) / step.mean() < 1e-3  # metres per radian of longitude stays put
    assert np.abs(x).max() < 200_000.0
    lat2, lon2 = frame.to_geodetic(x, y)
    assert np.allclose(lat2, -16.0, atol=1e-9)
    assert np.allclose(((lon2 - lons) + 180) % 360 - 180, 0.0, atol=1e-9)
    assert np.all((lon2 >= -180.0) & (lon2 < 180.0))


@pytest.mark.parametrize("lat0", [70.0, -70.0, 85.0])
def test_high_latitude(lat0):
    centre = LatLon(lat0, 20.0)
    frame = local_frame(centre)
    # A 400 km square around the centre comes back a square: true distances
    # from the centre and round trips within a millimetre.
    for az in range(0, 360, 45):
        for dist in (50_000.0, 200_000.0, 280_000.0):
            lat, lon = _point(centre, az, dist)
            x, y = frame.to_local(lat, lon)
            assert math.hypot(x, y) == pytest.approx(dist, rel=1e-6)
            lat2, lon2 = frame.to_geodetic(x, y)
            assert _geodetic_gap_m(lat, lon, lat2, lon2) < 1e-3
    # East of the centre is +x, north +y.
    x, y = frame.to_local(lat0, 21.0)
    assert x > 0 and abs(y) < abs(x) * 0.02 + 1000.0
    x, y = frame.to_local(lat0 + 0.5, 20.0)
    assert abs(x) < 1e-6 and y > 0


def test_arrays_and_scalars():
    frame = local_frame(LatLon(13.0, 116.5))
    lat, lon = frame.to_geodetic(1000.0, 2000.0)
    assert isinstance(lat, float) and isinstance(lon, float)
    lats, lons = frame.to_geodetic(np.array([0.0, 1000.0]), np.array([0.0, 2000.0]))
    assert lats.shape == (2,) and lons.shape == (2,)
    p = frame.latlon(1000.0, 2000.0)
    assert frame.point(p) == pytest.approx((1000.0, 2000.0), abs=1e-6)
