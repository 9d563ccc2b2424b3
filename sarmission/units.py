"""Units a scenario file may use, as field-name suffixes, and their SI factors.

A quantity in a scenario file is written ``<base>_<unit>`` (``radius_km``,
``search_speed_kn``); the value times the factor below gives SI (metres,
metres per second, seconds, degrees for angles).
"""

from __future__ import annotations

import math

G0_MPS2 = 9.80665  # standard gravity
KNOT_MPS = 1852.0 / 3600.0
KMH_MPS = 1000.0 / 3600.0
FOOT_M = 0.3048
NAUTICAL_MILE_M = 1852.0

# kind -> {suffix: factor to SI}; the first suffix is the canonical one.
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "km": 1000.0, "nmi": NAUTICAL_MILE_M, "ft": FOOT_M},
    "speed": {"mps": 1.0, "kmh": KMH_MPS, "kn": KNOT_MPS},
    "time": {"s": 1.0, "min": 60.0, "h": 3600.0},
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi},  # SI here means degrees
}


def suffixes(kind: str) -> tuple[str, ...]:
    """The unit suffixes a quantity of ``kind`` accepts, canonical first."""
    return tuple(UNITS[kind])


def turn_radius_m(speed_mps: float, bank_deg: float) -> float:
    """Radius of a level coordinated turn: r = v^2 / (g tan(bank))."""
    return speed_mps**2 / (G0_MPS2 * math.tan(math.radians(bank_deg)))
