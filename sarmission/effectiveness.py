"""Search effectiveness as a search planner judges it: coverage, POD, POS.

For each grid cell (side 2 r_s, area A) the search effort is the sweep width W
times the length L of SEARCH path flown inside it, and its coverage factor is
C = W L / A (with lanes S apart through the cells, C = W / S; with W = 2 r_s,
C is k1 times the flight length over the cell). Passes add: a cell flown
through twice at C = 1 each has C = 2. The exponential detection function
gives

    POD = 1 - exp(-C)        per cell,
    POS = sum over cells of POC x POD.

POC is the scenario's ``[search] poc_map`` (:mod:`sarmission.poc`) put onto
the grid, or, by default, uniform over the searchable water (each cell's
share of it). Over time, POS(t) is the same sum with the effort flown up to
t (transits at transit speed, search at search speed, as
:func:`sarmission.mission.flight_time_s` times them): ``time_to_pos50_s`` is
the first time POS reaches half of the path's final POS, ``time_to_pos90_s``
90 % of it.

The path is measured by sampling it at steps of at most r_s / 20, each
sample's length charged to the cell holding its midpoint (cells are half-open,
so a lane on a cell border counts once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from sarmission.coverage import searchable_region
from sarmission.errors import ScenarioError
from sarmission.types import FlightPath, Grid, LocalScenario, Phase

SAMPLES_PER_RS = 20


@dataclass(frozen=True, eq=False)
class Effectiveness:
    """One path's search effectiveness on one grid (arrays are [nx, ny])."""

    poc: np.ndarray  # probability of containment per cell (sums to <= 1)
    coverage: np.ndarray  # C per cell
    pod: np.ndarray  # 1 - exp(-C)
    pos: float  # sum of POC x POD
    pod_mean: float  # POD averaged over the searchable water (area-weighted)
    times_s: np.ndarray  # flight times at which POS is sampled, ascending
    pos_curve: np.ndarray  # POS at those times
    time_to_pos50_s: float | None  # None: nothing found at all
    time_to_pos90_s: float | None

    def time_to_pos_s(self, pos: float) -> float | None:
        """First flight time at which POS reaches ``pos`` (absolute), or None."""
        hit = np.nonzero(self.pos_curve >= pos - 1e-12)[0]
        return float(self.times_s[hit[0]]) if len(hit) and pos > 0 else None


def coverage_factor(sweep_width_m: float, track_spacing_m: float) -> float:
    """C = W / S."""
    return sweep_width_m / track_spacing_m


def pod(coverage: np.ndarray | float) -> np.ndarray | float:
    """Exponential detection function: POD = 1 - exp(-C)."""
    return (
        -np.expm1(-np.asarray(coverage, dtype=float))
        if np.ndim(coverage)
        else -math.expm1(-float(coverage))
    )


def _cell_boxes(grid: Grid) -> np.ndarray:
    ix, iy = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny), indexing="ij")
    x0 = grid.origin_x_m + ix * grid.cell_size_m
    y0 = grid.origin_y_m + iy * grid.cell_size_m
    return shapely.box(x0, y0, x0 + grid.cell_size_m, y0 + grid.cell_size_m)


def cell_poc(site: LocalScenario, grid: Grid) -> np.ndarray:
    """POC per cell, [nx, ny]: the scenario's POC map divided by its total
    (what lies off the searchable water is lost), or uniform over the water.
    ScenarioError when the map puts nothing on any cell."""
    water = grid.cell_area_m2  # each cell's searchable water (build_grid)
    poc_map = site.scenario.search.poc
    if poc_map is None:
        total = water.sum()
        return water / total if total > 0 else np.zeros_like(water)
    out = np.zeros((grid.nx, grid.ny))
    total = sum(a.poc for a in poc_map.areas) + sum(p.poc for p in poc_map.points)
    if poc_map.areas:
        cells = shapely.intersection(_cell_boxes(grid), searchable_region(site))
        for a in poc_map.areas:
            poly = Polygon([site.frame.point(v) for v in a.vertices])
            if not poly.is_valid:
                poly = poly.buffer(0)
            if poly.area <= 0 or a.poc == 0:
                continue
            out += a.poc * shapely.area(shapely.intersection(cells, poly)) / poly.area
    if poc_map.points:
        xy = np.array([site.frame.point(p.at) for p in poc_map.points])
        w = np.array([p.poc for p in poc_map.points])
        ix = np.floor((xy[:, 0] - grid.origin_x_m) / grid.cell_size_m).astype(int)
        iy = np.floor((xy[:, 1] - grid.origin_y_m) / grid.cell_size_m).astype(int)
        inside = (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
        inside &= shapely.contains_xy(searchable_region(site), xy[:, 0], xy[:, 1])
        np.add.at(out, (ix[inside], iy[inside]), w[inside])
    if not out.sum() > 0.0:
        raise ScenarioError(
            "search.poc_map",
            f"{poc_map.source}: no positive POC falls on the searchable water of any cell",
            "give POC where the search area is (check [lon, lat] order in GeoJSON)",
        )
    return out / total


def _samples(site: LocalScenario, path: FlightPath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(midpoints (n, 2), SEARCH length (n,), flight time at each sample's end (n,))."""
    aircraft = site.scenario.aircraft
    step = aircraft.sensor_radius_m / SAMPLES_PER_RS
    xy = path.xy()
    search = np.array(
        [
            a.phase is Phase.SEARCH and b.phase is Phase.SEARCH
            for a, b in zip(path.points, path.points[1:], strict=False)
        ],
        dtype=bool,
    )
    if len(xy) < 2:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0)
    seg = np.diff(xy, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    speed = np.where(search, aircraft.search_speed_mps, aircraft.transit_speed_mps)
    n = np.maximum(1, np.ceil(length / step).astype(int))
    # millions of samples on a large area: each temporary dropped once used,
    # the arithmetic as it was
    k = np.repeat(np.arange(len(length)), n)  # segment of each sample
    f_mid = np.arange(len(k)) - np.repeat(np.cumsum(n) - n, n)  # index within its segment
    n_k = n[k]
    f_mid = (f_mid + 0.5) / n_k
    mid = seg[k]
    mid *= f_mid[:, None]
    del f_mid
    mid += xy[k]  # xy[k] + f_mid * seg[k]
    dl = length[k] / n_k
    del n_k
    t_end = np.cumsum(dl / speed[k])
    dl[~search[k]] = 0.0
    return mid, dl, t_end


def effectiveness(
    site: LocalScenario, grid: Grid, path: FlightPath, poc: np.ndarray | None = None
) -> Effectiveness:
    """Coverage, POD and POS of ``path`` (see the module docstring); ``poc``
    defaults to :func:`cell_poc` (pass it in to reuse it across methods)."""
    if poc is None:
        poc = cell_poc(site, grid)
    search = site.scenario.search
    sweep_width = search.sweep_width_m or 2.0 * site.scenario.aircraft.sensor_radius_m
    cell_area = grid.cell_size_m**2
    mid, dl, t_end = _samples(site, path)
    ix = np.floor((mid[:, 0] - grid.origin_x_m) / grid.cell_size_m).astype(int)
    iy = np.floor((mid[:, 1] - grid.origin_y_m) / grid.cell_size_m).astype(int)
    del mid
    use = (dl > 0) & (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
    ix, iy, dc, t = ix[use], iy[use], dl[use] * sweep_width / cell_area, t_end[use]
    del use, dl, t_end
    coverage = np.zeros((grid.nx, grid.ny))
    np.add.at(coverage, (ix, iy), dc)
    pod_cells = pod(coverage)
    water = grid.cell_area_m2
    # POS(t): each sample raises its cell's POD from 1 - exp(-C_before) to 1 - exp(-C_after)
    flat = ix * grid.ny + iy
    order = np.argsort(flat, kind="stable")
    c_sorted = dc[order]
    cum = np.cumsum(c_sorted)
    starts = np.r_[True, flat[order][1:] != flat[order][:-1]]
    group_start = np.maximum.accumulate(np.where(starts, np.arange(len(cum)), 0))
    base = np.where(group_start > 0, cum[group_start - 1], 0.0) if len(cum) else cum
    after = np.empty_like(cum)
    after[order] = cum - base
    before = after - dc
    gain = poc.ravel()[flat] * (np.exp(-before) - np.exp(-after))
    pos_curve = np.cumsum(gain)
    pos = float((poc * pod_cells).sum())
    total_water = water.sum()
    pod_mean = float((water * pod_cells).sum() / total_water) if total_water > 0 else 0.0

    def first_time(fraction: float) -> float | None:
        if pos <= 0:
            return None
        hit = np.nonzero(pos_curve >= fraction * pos - 1e-12)[0]
        return float(t[hit[0]]) if len(hit) else None

    return Effectiveness(
        poc=poc,
        coverage=coverage,
        pod=pod_cells,
        pos=pos,
        pod_mean=pod_mean,
        times_s=t,
        pos_curve=pos_curve,
        time_to_pos50_s=first_time(0.5),
        time_to_pos90_s=first_time(0.9),
    )
