"""JSON text with fixed-decimal coordinates and no NaN/Infinity.

:mod:`json` prints floats in their shortest form (47.1 stays ``47.1``) and
offers no hook per value, so coordinates wrapped in :class:`Coord` are printed
here with a fixed number of decimals. Everything else is standard JSON;
non-finite numbers raise ``ValueError`` (callers turn the NaNs a format
allows into ``None`` first).
"""

from __future__ import annotations

import json
import math


class Coord(float):
    """A latitude or longitude in degrees, printed with ``DECIMALS`` decimals."""

    DECIMALS = 10


def dumps(value: object, indent: int = 4) -> str:
    """``value`` as JSON text, indented like QGroundControl's files, LF endings."""
    out: list[str] = []
    _emit(value, out, 0, indent)
    out.append("\n")
    return "".join(out)


def number(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"non-finite number {x!r} has no JSON form")
    if isinstance(x, Coord):
        return f"{x:.{Coord.DECIMALS}f}"
    return repr(float(x))


def _emit(value: object, out: list[str], level: int, indent: int) -> None:
    pad = " " * (indent * (level + 1))
    end = " " * (indent * level)
    if value is None or isinstance(value, (bool, str)):
        out.append(json.dumps(value))
    elif isinstance(value, int):
        out.append(str(int(value)))
    elif isinstance(value, float):
        out.append(number(value))
    elif isinstance(value, dict):
        if not value:
            out.append("{}")
            return
        out.append("{\n")
        for k, (key, item) in enumerate(value.items()):
            out.append(f"{pad}{json.dumps(str(key))}: ")
            _emit(item, out, level + 1, indent)
            out.append(",\n" if k < len(value) - 1 else "\n")
        out.append(end + "}")
    elif isinstance(value, (list, tuple)):
        if not value:
            out.append("[]")
            return
        if all(v is None or isinstance(v, (int, float)) for v in value):
            # Short numeric arrays (coordinates, params) on one line keep files readable.
            out.append("[" + ", ".join("null" if v is None else _scalar(v) for v in value) + "]")
            return
        out.append("[\n")
        for k, item in enumerate(value):
            out.append(pad)
            _emit(item, out, level + 1, indent)
            out.append(",\n" if k < len(value) - 1 else "\n")
        out.append(end + "]")
    else:
        raise TypeError(f"cannot write {type(value).__name__} as JSON")


def _scalar(v: int | float) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return number(v)
