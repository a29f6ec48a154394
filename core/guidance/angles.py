"""Angle helper shared by every guidance module (NED: angles from north towards east)."""

from __future__ import annotations

from core import angles
from core.guidance._checks import finite


def wrap_pi(a: float) -> float:
    """:func:`core.angles.wrap_pi` that refuses a non-finite angle (guidance inputs come from outside)."""
    return angles.wrap_pi(finite("angle", a))
