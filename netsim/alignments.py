"""Generated vertical alignments: the parabolic level / convex / concave profiles of
Kim & Chien (``000_…`` Eq. 28-29, Fig. 3).

Between stations A (x = 0) and B (x = S) the elevation is three parabolas joined at S/6 and
5S/6 with a continuous gradient; d > 0 dips by d at the middle ("convex" in the paper:
downhill first), d < 0 rises by |d| ("concave"), d = 0 is level. The line file carries a
piecewise-constant gradient, so the profile is cut into pieces of ``step_m`` whose grade is
the exact elevation change over the piece (elevations at the piece ends are exact).
"""

from __future__ import annotations

import math
from typing import Any


def parabolic_elevation_m(x: float, spacing_m: float, dip_m: float) -> float:
    """y(x) of 000 Eq. 28 [m] (the paper's ft form is unit-free)."""
    s, d = spacing_m, dip_m
    if x <= s / 6:
        return -12 * d / s ** 2 * x ** 2
    if x <= 5 * s / 6:
        return 6 * d / s ** 2 * x ** 2 - 6 * d / s * x + d / 2
    return -12 * d / s ** 2 * x ** 2 + 24 * d / s * x - 12 * d


def parabolic_grade(x: float, spacing_m: float, dip_m: float) -> float:
    """G(x) = dy/dx of 000 Eq. 29 [-]."""
    s, d = spacing_m, dip_m
    if x <= s / 6:
        return -24 * d / s ** 2 * x
    if x <= 5 * s / 6:
        return 12 * d / s ** 2 * x - 6 * d / s
    return -24 * d / s ** 2 * x + 24 * d / s


def parabolic_line_spec(spacing_m: float, dip_m: float, *, step_m: float = 10.0,
                        limit_kmh: float = 105.0, name: str | None = None) -> dict[str, Any]:
    """A line-file mapping (schema_version 1) for the parabolic alignment."""
    if not spacing_m > 0 or not step_m > 0:
        raise ValueError("spacing and step must be positive")
    n = max(1, math.ceil(spacing_m / step_m))
    grades = []
    for i in range(n):
        x0, x1 = spacing_m * i / n, spacing_m * (i + 1) / n
        rise = parabolic_elevation_m(x1, spacing_m, dip_m) - parabolic_elevation_m(x0, spacing_m, dip_m)
        g = rise / (x1 - x0)
        # piece grade as tan(theta) whose sin(theta) x length gives the exact rise
        sin_t = max(-0.999, min(0.999, g))
        grades.append({"start_m": round(x0, 6), "grade_permille": 1000.0 * sin_t / math.sqrt(1 - sin_t ** 2)})
    kind = "level" if dip_m == 0 else ("convex (dip)" if dip_m > 0 else "concave (hump)")
    return {
        "schema_version": 1,
        "name": name or f"Kim & Chien parabolic alignment, {kind}, S={spacing_m:g} m, d={dip_m:g} m",
        "source": "Kim & Chien (2010) Eq. 28-29",
        "tracks": 1,
        "stations": [{"code": "A", "name": "Station A", "chainage_m": 0.0},
                     {"code": "B", "name": "Station B", "chainage_m": float(spacing_m)}],
        "gradients": grades,
        "speed_limits": [{"start_m": 0.0, "limit_kmh": limit_kmh}],
    }
