"""The local metric frame all planning happens in.

An azimuthal equidistant projection (pyproj) centred on the search area: distances
from the centre are true, and across a few hundred kilometres the scale error
stays well below the turn-radius and sensor-radius figures planning works with.
It is continuous across the antimeridian and valid at high latitude, where
UTM zones are not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pyproj import CRS, Transformer

from sarmission.types import LatLon


@dataclass(frozen=True, eq=False)
class LocalFrame:
    """Geodetic (WGS84) <-> local east/north metres around ``origin``."""

    origin: LatLon
    crs: CRS
    _fwd: Transformer
    _inv: Transformer

    def to_local(self, lat_deg, lon_deg):
        """lat/lon in degrees (scalars or arrays) -> x_m, y_m."""
        x, y = self._fwd.transform(lon_deg, lat_deg)
        return x, y

    def to_geodetic(self, x_m, y_m):
        """x_m, y_m -> lat_deg, lon_deg, longitudes wrapped to [-180, 180)."""
        lon, lat = self._inv.transform(x_m, y_m)
        lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0
        return (lat, lon) if np.ndim(lat) else (float(lat), float(lon))

    def point(self, p: LatLon) -> tuple[float, float]:
        x, y = self.to_local(p.lat_deg, p.lon_deg)
        return float(x), float(y)

    def latlon(self, x_m: float, y_m: float) -> LatLon:
        lat, lon = self.to_geodetic(x_m, y_m)
        return LatLon(float(lat), float(lon))


def local_frame(origin: LatLon) -> LocalFrame:
    """An azimuthal equidistant frame centred on ``origin`` (WGS84 ellipsoid)."""
    crs = CRS.from_proj4(
        f"+proj=aeqd +lat_0={origin.lat_deg!r} +lon_0={origin.lon_deg!r} "
        "+x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
    )
    geo = CRS.from_epsg(4326)
    return LocalFrame(
        origin=origin,
        crs=crs,
        _fwd=Transformer.from_crs(geo, crs, always_xy=True),
        _inv=Transformer.from_crs(crs, geo, always_xy=True),
    )
