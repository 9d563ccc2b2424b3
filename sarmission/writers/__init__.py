"""File writers: QGroundControl .plan, QGC WPL .waypoints, GeoJSON, KML, PNG,
the autopilot parameters (.parm, .params) and the fence for Mission Planner.

Every writer is atomic (:mod:`sarmission.writers.atomic`): a file is complete
or absent. :func:`write_outputs` writes the whole set for one plan, and the
set is one unit (:mod:`sarmission.writers.outset`): it is staged beside the
folder and swapped in whole, replacing the previous set. The PNG
maps live in :mod:`sarmission.writers.png` (imported on use: matplotlib is slow
to load).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from sarmission.errors import ScenarioError
from sarmission.parameters import FlightParameters, flight_parameters
from sarmission.text import clean_text
from sarmission.types import CellRoute, FlightPath, Grid, LocalScenario, Mission
from sarmission.writers.geojson import geojson_dict, write_geojson
from sarmission.writers.kml import kml_tree, write_kml
from sarmission.writers.outset import check_out_dir, output_set
from sarmission.writers.params import write_parm, write_qgc_params
from sarmission.writers.plan import plan_json, write_plan
from sarmission.writers.waypoints import (
    fence_waypoints_text,
    waypoints_text,
    write_fence_waypoints,
    write_waypoints,
)

__all__ = [
    "check_out_dir",
    "fence_waypoints_text",
    "write_fence_waypoints",
    "write_parm",
    "write_qgc_params",
    "geojson_dict",
    "kml_tree",
    "output_set",
    "plan_json",
    "prepare_out_dir",
    "swept_coverage",
    "waypoints_text",
    "write_geojson",
    "write_kml",
    "write_outputs",
    "write_plan",
    "write_waypoints",
]


def prepare_out_dir(out_dir: str | os.PathLike) -> Path:
    """Create ``out_dir`` if needed; ScenarioError (field ``--out``) if it cannot hold files."""
    if str(out_dir).strip() == "":
        raise ScenarioError("--out", "is empty", "give a directory path, e.g. --out out")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ScenarioError(
            "--out", f"{out} exists and is not a directory", "give a directory path"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(
            "--out", f"cannot create {out}: {exc.strerror or exc}", "give a writable directory"
        ) from exc
    if not os.access(out, os.W_OK | os.X_OK):
        raise ScenarioError("--out", f"{out} is not writable", "give a writable directory")
    return out


def swept_coverage(site: LocalScenario, path: FlightPath):
    """The area the sensor sweeps along ``path``'s search part, for the map
    (:func:`sarmission.coverage.swept_region`: one buffer, no re-search)."""
    from sarmission.coverage import swept_region
    from sarmission.path import search_polyline

    line = search_polyline(path)
    return swept_region(site, [] if line is None else [line])


def write_outputs(
    out_dir: str | os.PathLike,
    stem: str,
    site: LocalScenario,
    grid: Grid | None,
    route: CellRoute | None,
    path: FlightPath,
    missions: Sequence[Mission],
    metrics: Mapping[str, str],
    swept=None,
    parameters: FlightParameters | None = None,
    pod=None,
) -> list[Path]:
    """Write stem.plan/.waypoints (stem_1, stem_2, ... when split), the fence
    for Mission Planner (stem.fence.waypoints), the parameters (stem.parm,
    stem.params), .geojson, .kml, .png.

    ``parameters`` defaults to :func:`sarmission.parameters.flight_parameters`
    of the missions. The set replaces whatever set ``out_dir`` held (see
    :mod:`~sarmission.writers.outset`). Returns the paths written, in that
    order, where they are once the set is in.
    """
    with output_set(out_dir) as target:
        written = _write_set(
            target.dir, stem, site, grid, route, path, missions, metrics, swept, parameters, pod
        )
    return [target.final_path(p) for p in written]


def _write_set(
    out, stem, site, grid, route, path, missions, metrics, swept, parameters, pod
) -> list[Path]:
    written: list[Path] = []
    if parameters is None:
        parameters = flight_parameters(site, missions)
    try:
        if len(missions) == 1:
            written.append(write_plan(out / f"{stem}.plan", missions[0]))
            written.append(write_waypoints(out / f"{stem}.waypoints", missions[0]))
        else:
            for k, m in enumerate(missions, start=1):
                written.append(write_plan(out / f"{stem}_{k}.plan", m))
                written.append(write_waypoints(out / f"{stem}_{k}.waypoints", m))
        if missions and missions[0].fence:
            written.append(write_fence_waypoints(out / f"{stem}.fence.waypoints", missions[0]))
        title = clean_text(site.scenario.name)  # a comment line: no control characters
        written.append(write_parm(out / f"{stem}.parm", parameters, title))
        written.append(write_qgc_params(out / f"{stem}.params", parameters, title))
        written.append(write_geojson(out / f"{stem}.geojson", site, grid, route, path, missions))
        written.append(write_kml(out / f"{stem}.kml", site, path, missions))
        from sarmission.writers.png import write_png  # matplotlib only when drawing

        if swept is None:
            swept = swept_coverage(site, path)
        written.append(
            write_png(
                out / f"{stem}.png", site, grid, path, swept, metrics, pod=pod, missions=missions
            )
        )
    except PermissionError as exc:
        raise ScenarioError(
            "--out", f"cannot write in {out}: {exc.strerror}", "give a writable directory"
        ) from exc
    return written
