"""Errors that carry the field at fault and the reason, so every rejection can say both."""

from __future__ import annotations


class ValidationError(ValueError):
    """Bad input: names the offending ``field`` (dotted path, e.g. ``waypoints[3].radius``) and why.

    Raised by every validator in the project; core turns it into a ``reply_err`` with
    ``{"error": ..., "field": ..., "reason": ...}`` and changes nothing.
    """

    def __init__(self, field: str, reason: str, error: str = "invalid"):
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
        self.error = error

    def as_dict(self) -> dict[str, str]:
        return {"error": self.error, "field": self.field, "reason": self.reason}


def require_finite(field: str, value: float) -> float:
    """Return ``value`` as float, or raise naming ``field`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValidationError(field, f"must be a number, got {type(value).__name__}", "type")
    v = float(value)
    if v != v or v in (float("inf"), float("-inf")):
        raise ValidationError(field, f"must be finite, got {value!r}", "not_finite")
    return v
