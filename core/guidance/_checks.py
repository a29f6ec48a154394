"""Cheap argument checks for functions that run every control step.

``core.errors.require_finite`` does an ``isinstance`` dance that is right for configuration
but needlessly slow at 50 Hz; here the common case (a finite float) costs one
``math.isfinite`` call and the try/except only matters when the input is wrong.
"""

from __future__ import annotations

import math

from core.errors import ValidationError


def finite(field: str, value: float) -> float:
    """Return ``value`` unchanged if it is a finite number, else raise naming ``field``."""
    try:
        if math.isfinite(value):
            return value
    except TypeError:
        raise ValidationError(field, f"must be a number, got {type(value).__name__}", "type") from None
    raise ValidationError(field, f"must be finite, got {value!r}", "not_finite")


def positive(field: str, value: float) -> float:
    """Return ``value`` if it is a finite number > 0 (the comparison also rejects NaN)."""
    finite(field, value)
    if not value > 0.0:
        raise ValidationError(field, f"must be > 0, got {value!r}", "out_of_range")
    return value


def non_negative(field: str, value: float) -> float:
    """Return ``value`` if it is a finite number >= 0."""
    finite(field, value)
    if not value >= 0.0:
        raise ValidationError(field, f"must be >= 0, got {value!r}", "out_of_range")
    return value
