"""Angles, one definition for the whole project: NED, from north towards east, radians."""

from __future__ import annotations

import math

_TAU = 2.0 * math.pi


def wrap_pi(a: float) -> float:
    """``a`` wrapped to (−π, π]: −π folds to +π so every direction has one representation."""
    r = math.remainder(a, _TAU)
    return math.pi if r <= -math.pi else r
