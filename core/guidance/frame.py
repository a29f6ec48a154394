"""Path-fixed reference frames of §3.4: along-track s, cross-track e and path angle α.

Sign convention (project-wide): e > 0 means the vehicle is to the RIGHT (starboard) of the
direction of travel. That is (3.23) as printed for lines. (3.27), e = r − ‖p − p_c‖, is
positive INSIDE the circle, which is the right-hand side only for a clockwise (starboard)
turn; for a counter-clockwise arc the sign is flipped so e keeps the same meaning on every
segment and a single cross-track regulator works on the whole path.

The ``_line`` / ``_arc`` functions skip argument checks; they are what the segments call
from ``Path.locate`` after it has validated the position once.
"""

from __future__ import annotations

import math

from core.guidance._checks import finite, positive
from core.guidance.angles import wrap_pi
from core.errors import ValidationError

_TAU = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi


def _line(x: float, y: float, xk: float, yk: float, cos_a: float, sin_a: float) -> tuple[float, float]:
    dx = x - xk
    dy = y - yk
    return cos_a * dx + sin_a * dy, -sin_a * dx + cos_a * dy


def line_frame(x: float, y: float, xk: float, yk: float, alpha: float) -> tuple[float, float]:
    """Along-track s (3.22) and cross-track e (3.23) relative to a line through (xk, yk) at angle α (3.18).

    x = north, y = east. e > 0 when the vehicle is right of the line's direction.
    """
    for name, v in (("x", x), ("y", y), ("xk", xk), ("yk", yk), ("alpha", alpha)):
        finite(name, v)
    return _line(x, y, xk, yk, math.cos(alpha), math.sin(alpha))


def _arc(
    x: float, y: float, xc: float, yc: float, radius: float, start_angle: float, sweep: float
) -> tuple[float, float, float]:
    dx = x - xc
    dy = y - yc
    chi_c = math.atan2(dy, dx)  # (3.26), quadrant-correct; 0 at the centre itself
    d = math.hypot(dx, dy)
    if sweep > 0.0:
        alpha = chi_c + _HALF_PI  # (3.24) clockwise
        e = radius - d  # (3.27): inside = right of travel on a starboard turn
        phi = (chi_c - start_angle) % _TAU
    else:
        alpha = chi_c - _HALF_PI  # (3.25) counter-clockwise
        e = d - radius  # (3.27) negated: inside = left on a port turn
        phi = (start_angle - chi_c) % _TAU
    span = abs(sweep)
    # Progress is only defined modulo 2π: split the unused part of the circle in half, so a
    # vehicle just short of the entry reads a small negative s rather than almost a full turn.
    if phi > span + 0.5 * (_TAU - span):
        phi -= _TAU
    return radius * phi, e, wrap_pi(alpha)


def arc_frame(
    x: float, y: float, xc: float, yc: float, radius: float, start_angle: float, sweep: float
) -> tuple[float, float, float]:
    """(s, e, α) on a circular arc, from (3.24)–(3.27).

    ``start_angle`` is χ_c (3.26) of the arc's entry point seen from the centre, measured from
    north towards east; ``sweep`` is the signed turn, > 0 clockwise seen from above (starboard
    turn, (3.24)), < 0 counter-clockwise ((3.25)), 0 < |sweep| < 2π. s is the distance along the
    arc (at the arc's radius) from the entry, negative just before it and > r·|sweep| after
    the exit. e > 0 right of the direction of travel whichever way the arc turns.
    """
    for name, v in (("x", x), ("y", y), ("xc", xc), ("yc", yc), ("start_angle", start_angle)):
        finite(name, v)
    positive("radius", radius)
    finite("sweep", sweep)
    if not 0.0 < abs(sweep) < _TAU:
        raise ValidationError("sweep", f"must satisfy 0 < |sweep| < 2π, got {sweep!r}", "out_of_range")
    return _arc(x, y, xc, yc, radius, start_angle, sweep)
