"""Angle and sector conventions shared by the whole avoidance package.

NED plane: x = north, y = east (metres). A direction is measured from north towards east,
``atan2(east, north)``, and is reported wrapped to (−π, π]. Sectors of the polar histogram
are counted from north clockwise (seen from above): sector k covers directions
[k·α, (k+1)·α) in [0, 2π), so with α = 5° sector 0 is [0°, 5°) and sector 18 starts due east.
"""

from __future__ import annotations

import math

from core.angles import wrap_pi
from core.errors import ValidationError, require_finite

TWO_PI = 2.0 * math.pi
# Directions that land on a sector border up to rounding noise belong to the sector that
# starts there (the [kα, (k+1)α) convention); without this a cell at exactly 45° could fall
# in sector 8 on one map and 9 on the same map rotated by 90°.
SECTOR_EPS = 1e-9


def wrap_angle(angle: float) -> float:
    """Wrap ``angle`` (rad) to (−π, π] (:func:`core.angles.wrap_pi`)."""
    return wrap_pi(angle)


def angle_diff(a: float, b: float) -> float:
    """Signed ``a − b`` wrapped to (−π, π]; positive means ``a`` lies clockwise (east) of ``b``."""
    return wrap_angle(a - b)


def direction_to(north: float, east: float, target_north: float, target_east: float) -> float:
    """Direction from a point to a target, eq. (5.32): atan2(Δeast, Δnorth), in (−π, π]."""
    dn = require_finite("target_north", target_north) - require_finite("north", north)
    de = require_finite("target_east", target_east) - require_finite("east", east)
    if dn == 0.0 and de == 0.0:
        raise ValidationError("target", "coincides with the position, so its direction is undefined")
    return wrap_angle(math.atan2(de, dn))


def sector_count(alpha: float) -> int:
    """n = 2π/α, which must be a whole number of sectors (α = 5° → 72)."""
    alpha = require_finite("alpha", alpha)
    if alpha <= 0.0 or alpha > math.pi:
        raise ValidationError("alpha", f"must be in (0, π] rad, got {alpha!r}")
    n = round(TWO_PI / alpha)
    if abs(n * alpha - TWO_PI) > 1e-9:
        raise ValidationError("alpha", f"360° / {math.degrees(alpha):g}° is not a whole number of sectors")
    return n


def sector_of(direction: float, n_sectors: int) -> int:
    """Sector k = INT(β/α), eq. (5.26), for a direction in rad (any range)."""
    alpha = TWO_PI / n_sectors
    return int(math.floor((direction % TWO_PI) / alpha + SECTOR_EPS)) % n_sectors


def sector_centre(k: float, n_sectors: int) -> float:
    """Direction (rad, wrapped) of the middle of sector ``k``; fractional k is allowed."""
    return wrap_angle((k + 0.5) * TWO_PI / n_sectors)


def sector_distance(k1: int, k2: int, n_sectors: int) -> int:
    """Number of sector steps between two sectors going the short way round the circle."""
    d = (k1 - k2) % n_sectors
    return min(d, n_sectors - d)
