"""PNG maps with matplotlib's Agg canvas (no display, no pyplot global state).

:func:`write_png` draws one plan: area, zones (keep-outs dashed), grid cells
(searchable ones shaded), the swept coverage, what is flown coloured by phase
(the written missions' legs, every sortie's, when they are given; else the
planned path), the airport, and the metrics given as ``label -> text`` in the
legend.
:func:`comparison_png` draws several methods side by side, each titled with
its J.

Axes are local kilometres east/north of the scenario's frame origin.
"""

from __future__ import annotations

import io
import math
import os
import textwrap
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from sarmission.text import clean_text
from sarmission.types import FlightPath, Grid, LocalScenario, Mission, Phase
from sarmission.writers.atomic import write_bytes_atomic
from sarmission.writers.geojson import flown_runs

PHASE_COLOURS = {
    Phase.TRANSIT_OUT.value: "tab:blue",
    Phase.SEARCH.value: "tab:green",
    Phase.TRANSIT_HOME.value: "tab:purple",
}


@dataclass(frozen=True, eq=False)
class MapPanel:
    """One method in a comparison: its name, its J, what it flies and sweeps."""

    label: str
    j: float | None  # None: no grid J (a path planner)
    path: FlightPath | None = None
    swept: object | None = None  # shapely geometry, local metres
    flown_j: float | None = None  # J measured on the flown mission (sarmission.flown)
    missions: Sequence[Mission] = ()  # the written missions, drawn instead of the path


def _km(xy) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(xy, dtype=float).reshape(-1, 2) / 1000.0
    return a[:, 0], a[:, 1]


def _fill(ax, geom, **kw) -> None:
    if geom is None or geom.is_empty:
        return
    for poly in getattr(geom, "geoms", [geom]):
        if poly.geom_type != "Polygon":
            continue
        x, y = _km(poly.exterior.coords)
        ax.fill(x, y, **kw)


def _outline(ax, geom, **kw) -> None:
    if geom is None or geom.is_empty:
        return
    for poly in getattr(geom, "geoms", [geom]):
        if poly.geom_type != "Polygon":
            continue
        for ring in [poly.exterior, *poly.interiors]:
            x, y = _km(ring.coords)
            ax.plot(x, y, **kw)


def _draw(
    ax,
    site: LocalScenario,
    grid: Grid | None,
    path: FlightPath | None,
    swept,
    pod=None,
    missions: Sequence[Mission] = (),
) -> None:
    if grid is not None:
        s = grid.cell_size_m / 1000.0
        x0, y0 = grid.origin_x_m / 1000.0, grid.origin_y_m / 1000.0
        extent = (x0, x0 + grid.nx * s, y0, y0 + grid.ny * s)
        shade = np.where(grid.searchable.T, 1.0, np.nan)
        style = {"cmap": "Greys", "vmin": 0.0, "vmax": 6.0}
        if pod is not None:  # POD per cell, 0..1, darker blue = likelier found
            shade = np.asarray(pod, dtype=float).T
            style = {"cmap": "Blues", "vmin": 0.0, "vmax": 1.6}
        ax.imshow(shade, origin="lower", extent=extent, interpolation="nearest", zorder=0, **style)
    _fill(ax, swept, color="tab:green", alpha=0.18, lw=0, zorder=1)
    _outline(ax, site.area, color="tab:orange", lw=1.5, zorder=2)
    for z in site.zones:
        _fill(ax, z.shape, color="tab:red", alpha=0.35, lw=0, zorder=3)
        _outline(ax, z.keep_out, color="tab:red", lw=1.0, ls="--", zorder=3)
    for phase, xy in flown_runs(site, path, missions):
        x, y = _km(xy)
        ax.plot(x, y, color=PHASE_COLOURS[phase], lw=1.2, zorder=4)
    ax.plot(
        site.airport_xy[0] / 1000.0,
        site.airport_xy[1] / 1000.0,
        marker="^",
        color="black",
        ms=8,
        zorder=5,
    )
    ax.set_aspect("equal")
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    ax.grid(True, lw=0.3, alpha=0.5)


def _legend_handles(metrics: Mapping[str, str], pod: bool = False) -> list:
    handles: list = [
        Patch(facecolor="none", edgecolor="tab:orange", label="search area"),
        Patch(facecolor="tab:red", alpha=0.35, label="no-fly zone"),
        Line2D([], [], color="tab:red", ls="--", label="keep-out (margin)"),
        Patch(facecolor="0.8", label="searchable cell"),
        Patch(facecolor="tab:green", alpha=0.18, label="swept coverage"),
    ]
    if pod:
        handles[3] = Patch(facecolor="tab:blue", alpha=0.6, label="cell POD (darker: higher)")
    handles += [
        Line2D([], [], color=c, label=f"path: {p.replace('_', ' ')}")
        for p, c in PHASE_COLOURS.items()
    ]
    handles.append(Line2D([], [], color="black", marker="^", ls="", label="airport"))
    handles += [Line2D([], [], ls="", label=f"{k}: {v}") for k, v in metrics.items()]
    return handles


def _png_bytes(fig: Figure, dpi: int) -> bytes:
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        # a name in a script the font lacks: drawn as boxes, not a warning on stderr
        warnings.filterwarnings("ignore", message="Glyph .* missing from")
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


TITLE_LINE_CHARS = 40  # a title wraps at this width, so the image keeps the map's width
TITLE_MAX_LINES = 2  # and is cut (with an ellipsis) beyond this many lines


def map_title(name: str) -> str:
    """A name as a plot title: at most two lines of 40 characters, ``$`` kept literal."""
    lines = textwrap.wrap(clean_text(name), TITLE_LINE_CHARS, break_long_words=True) or [""]
    if len(lines) > TITLE_MAX_LINES:
        lines = lines[:TITLE_MAX_LINES]
        lines[-1] = lines[-1][: TITLE_LINE_CHARS - 1] + "\u2026"
    return "\n".join(lines).replace("$", r"\$")


def map_png(
    site: LocalScenario,
    grid: Grid | None,
    path: FlightPath | None,
    swept=None,
    metrics: Mapping[str, str] | None = None,
    title: str = "",
    dpi: int = 120,
    pod=None,
    missions: Sequence[Mission] = (),
) -> bytes:
    """The map as PNG bytes; ``pod`` ([nx, ny], 0..1) shades the cells by POD;
    ``missions`` (the written ones) are drawn instead of ``path``."""
    fig = Figure(figsize=(11, 7))
    ax = fig.add_subplot(1, 1, 1)
    _draw(ax, site, grid, path, swept, pod, missions)
    ax.set_title(map_title(title or site.scenario.name))
    ax.legend(
        handles=_legend_handles(metrics or {}, pod is not None),
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
        frameon=False,
    )
    return _png_bytes(fig, dpi)


def write_png(
    out: str | os.PathLike,
    site: LocalScenario,
    grid: Grid | None,
    path: FlightPath | None,
    swept=None,
    metrics: Mapping[str, str] | None = None,
    title: str = "",
    dpi: int = 120,
    pod=None,
    missions: Sequence[Mission] = (),
) -> Path:
    """Render first, then write atomically: a failed render leaves no file."""
    png = map_png(site, grid, path, swept, metrics, title, dpi, pod, missions)
    return write_bytes_atomic(out, png)


def comparison_png(
    out: str | os.PathLike,
    site: LocalScenario,
    panels: Sequence[MapPanel],
    grid: Grid | None = None,
    ncols: int = 3,
    dpi: int = 100,
) -> Path:
    """Small multiples: one panel per method, titled ``label  J = ...``."""
    if not panels:
        raise ValueError("comparison_png needs at least one panel")
    ncols = max(1, min(ncols, len(panels)))
    nrows = math.ceil(len(panels) / ncols)
    x0, y0, x1, y1 = site.area.bounds
    ax_, ay_ = site.airport_xy
    aspect = (max(y1, ay_) - min(y0, ay_)) / max(max(x1, ax_) - min(x0, ax_), 1.0)
    panel_w = 4.2
    panel_h = min(max(panel_w * aspect, 1.5), 8.0) + 0.9  # room for title and labels
    fig = Figure(figsize=(panel_w * ncols, panel_h * nrows + 0.4))
    axes = []
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(
            nrows, ncols, k + 1, sharex=axes[0] if axes else None, sharey=axes[0] if axes else None
        )
        axes.append(ax)
        _draw(ax, site, grid, panel.path, panel.swept, missions=panel.missions)
        grid_j = "" if panel.j is None else f" (grid J {panel.j:.4g})"
        if panel.flown_j is not None:
            title = f"{panel.label}  flown J = {panel.flown_j:.4g}{grid_j}"
        else:
            title = panel.label if panel.j is None else f"{panel.label}  J = {panel.j:.4g}"
        ax.set_title(title, fontsize=10)
    fig.suptitle(map_title(site.scenario.name))
    fig.tight_layout()
    return write_bytes_atomic(out, _png_bytes(fig, dpi))
