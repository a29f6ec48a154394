"""Waypoints (3.12)/(3.15) and their validation, shared by every path builder."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from core.errors import ValidationError, require_finite

# Below this horizontal separation two waypoints are the same point: no leg direction exists.
MIN_LEG = 1e-6


@dataclass(frozen=True, slots=True)
class Waypoint:
    """One entry of W (3.15): position in NED metres and R_i.

    ``radius`` is R_i of (3.13)–(3.15): the distance from the waypoint to the tangent points on
    both legs, i.e. the circle of acceptance. It is NOT the turning radius; that is
    R̲_i = R_i·tan(α_i) with 2α_i the interior angle at the waypoint (3.14).
    """

    north: float
    east: float
    down: float = 0.0
    radius: float = 0.0


def coerce_waypoints(waypoints: object, field: str = "waypoints") -> tuple[Waypoint, ...]:
    """Validate a waypoint list and return it as ``Waypoint`` objects.

    Accepts ``Waypoint`` or (north, east[, down[, radius]]) sequences. Rejects, naming the
    index: fewer than two points, non-numbers, NaN/inf, negative radius, and a point at the
    same horizontal position as its predecessor (a pure depth change has no path direction).
    """
    if isinstance(waypoints, (str, bytes)) or not isinstance(waypoints, Sequence):
        raise ValidationError(field, "must be a list of waypoints", "type")
    if len(waypoints) < 2:
        raise ValidationError(field, f"need at least two waypoints, got {len(waypoints)}", "too_short")
    out: list[Waypoint] = []
    for i, w in enumerate(waypoints):
        name = f"{field}[{i}]"
        if isinstance(w, Waypoint):
            values = (w.north, w.east, w.down, w.radius)
        elif isinstance(w, Sequence) and not isinstance(w, (str, bytes)) and 2 <= len(w) <= 4:
            values = tuple(w) + (0.0, 0.0)[: 4 - len(w)]
        else:
            raise ValidationError(name, "must be a Waypoint or (north, east[, down[, radius]])", "type")
        n, e, d, r = (require_finite(f"{name}.{k}", v) for k, v in zip(("north", "east", "down", "radius"), values))
        if r < 0.0:
            raise ValidationError(f"{name}.radius", f"must be >= 0, got {r!r}", "out_of_range")
        if out and math.hypot(n - out[-1].north, e - out[-1].east) < MIN_LEG:
            raise ValidationError(name, f"repeats {field}[{i - 1}] (same north/east); "
                                  "a leg needs two distinct horizontal positions", "repeated")
        out.append(Waypoint(n, e, d, r))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class Leg:
    """Leg k from wps[k] to wps[k+1]: angle α_k of (3.18), length and unit direction.

    The unit vector is taken from the coordinate differences, not from cos/sin of α_k, so a
    leg along a grid axis has exact components and points built along it stay exact.
    """

    angle: float
    length: float
    un: float
    ue: float


def legs_of(wps: Sequence[Waypoint]) -> tuple[Leg, ...]:
    out = []
    for a, b in zip(wps, wps[1:]):
        dn, de = b.north - a.north, b.east - a.east
        length = math.hypot(dn, de)
        out.append(Leg(math.atan2(de, dn), length, dn / length, de / length))
    return tuple(out)


def deflection(a: Leg, b: Leg) -> tuple[float, float, float]:
    """Signed turn δ from leg a to leg b (> 0 to starboard) with its cos and sin."""
    c = a.un * b.un + a.ue * b.ue
    s = a.un * b.ue - a.ue * b.un
    return math.atan2(s, c), c, s
