"""Lookahead-based line-of-sight path following, §3.4.3 and §4.1.2.

Works on lines and arcs alike: feed it the path angle α and cross-track error e of the
active segment (``Path.locate``), α_k of (3.18) on a line, α(t) of (3.24)/(3.25) on an arc.
With e > 0 to the right of the path, χ_r = atan(−e/Δ) (3.30) steers left, back to the path.
"""

from __future__ import annotations

import math

from core.guidance._checks import finite, non_negative, positive
from core.guidance.angles import wrap_pi


def los_course(path_angle: float, e: float, lookahead: float) -> float:
    """Desired course χ_d = χ_p + χ_r(e) (3.28) with χ_p = α (3.29), χ_r = atan(−e/Δ) (3.30), wrapped to (−π, π]."""
    finite("path_angle", path_angle)
    finite("e", e)
    positive("lookahead", lookahead)
    return wrap_pi(path_angle + math.atan(-e / lookahead))


def los_heading(path_angle: float, e: float, lookahead: float, beta: float = 0.0) -> float:
    """Desired heading ψ_d = χ_d − β (3.32); with no current estimate β = 0 and ψ_d = χ_d (4.3)."""
    finite("beta", beta)
    return wrap_pi(los_course(path_angle, e, lookahead) - beta)


def switch_by_along_track(s_leg_total: float, s: float, acceptance: float) -> bool:
    """Along-track switching (3.34): True once s_{k+1} − s(t) ≤ R_{k+1}.

    ``s_leg_total`` is the along-track length of the active leg, ``s`` the vehicle's along-track
    distance on it (3.22), ``acceptance`` the distance of acceptance (1 m in §4.1.2). Puts no
    limit on the cross-track error, unlike (3.33).
    """
    finite("s_leg_total", s_leg_total)
    finite("s", s)
    non_negative("acceptance", acceptance)
    return s_leg_total - s <= acceptance


def inside_acceptance_circle(x: float, y: float, xk1: float, yk1: float, radius: float) -> bool:
    """Circle of acceptance (3.33): True when (x_{k+1} − x)² + (y_{k+1} − y)² ≤ R_{k+1}²."""
    for name, v in (("x", x), ("y", y), ("xk1", xk1), ("yk1", yk1)):
        finite(name, v)
    non_negative("radius", radius)
    dx = xk1 - x
    dy = yk1 - y
    return dx * dx + dy * dy <= radius * radius
