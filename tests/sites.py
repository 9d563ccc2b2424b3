"""Hand-built sites for the grid, model and planner tests (local metres, no file)."""

from __future__ import annotations

from shapely.geometry import Polygon, box

from sarmission.frame import local_frame
from sarmission.types import Aircraft, LatLon, LocalScenario, LocalZone, PolygonZone, Scenario

FRAME = local_frame(LatLon(13.0, 116.5))
KM = 1000.0
V_SEARCH = 350 / 3.6
V_TRANSIT = 450 / 3.6


def make_site(area: Polygon, airport, keep_outs=(), r_s_m: float = 40 * KM) -> LocalScenario:
    """A site in the paper's units: r_min 2 km, 350/450 km/h, 400 m; keep-outs as given."""
    ac = Aircraft(r_s_m, 2 * KM, V_SEARCH, V_TRANSIT, 400.0, 400.0)
    zones = tuple(
        LocalZone(f"z{i}", PolygonZone(f"z{i}", (LatLon(0, 0),) * 3), p, p)
        for i, p in enumerate(keep_outs)
    )
    sc = Scenario(
        "test",
        tuple(FRAME.latlon(x, y) for x, y in area.exterior.coords[:-1]),
        FRAME.latlon(*airport),
        tuple(z.source for z in zones),
        ac,
    )
    return LocalScenario(sc, FRAME, area, tuple(airport), zones)


def km_box(x0, y0, x1, y1):
    return box(x0 * KM, y0 * KM, x1 * KM, y1 * KM)


def turns_by_speed(site: LocalScenario, mission) -> tuple:
    """Each interior waypoint's fillet radius (sarmission.path.corner_fillet_radii)
    and whether both legs at it are flown at transit speed
    (sarmission.trackplan.mission_legs)."""
    import numpy as np

    from sarmission.path import corner_fillet_radii
    from sarmission.trackplan import mission_legs

    xy, speeds = mission_legs(site, mission)
    # DO_LAND_START repeats the approach fix: one point, one leg
    keep = np.r_[True, np.hypot(*np.diff(xy, axis=0).T) > 1e-6]
    xy, speeds = xy[keep], speeds[keep[1:]]
    fast = speeds > site.scenario.aircraft.search_speed_mps + 1e-9
    return corner_fillet_radii(xy), fast[:-1] & fast[1:]
