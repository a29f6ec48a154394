"""Surge velocity profile for a step in position from A to B, §3.6.2 (Fernandes et al., 2011).

Accelerate at ``accel`` until the cruise speed, cruise until the deceleration flag is raised,
then decelerate at ``decel`` so the speed reaches ``u_end`` (0: stop) exactly at B. When the
line is too short to reach cruise speed the profile is triangular (the short connecting
lines of Fig. 4.6: "not able to reach the maximum velocity of 0.3 m/s").

Kinematics along the line (constant acceleration, u² linear in s):
  accelerate  u² = u_start² + 2·accel·s
  decelerate  u² = u_end²  + 2·decel·(L − s)
The profile is a function of along-track distance s (3.22), not of time, so it stays
consistent with where the vehicle actually is. ``du_d`` is the time derivative du/dt (the
feed-forward acceleration), which is what gets a vehicle at rest at A moving even though
u_d(0) = u_start = 0; a loop that integrates only u_d should use u_start > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from core.errors import ValidationError, require_finite
from core.guidance._checks import finite

ACCELERATE = "accelerate"
CRUISE = "cruise"
DECELERATE = "decelerate"
ARRIVED = "arrived"


@dataclass(frozen=True, slots=True)
class ProfileSample:
    phase: str
    u_d: float  # m/s
    du_d: float  # m/s², time derivative


@dataclass(frozen=True)
class VelocityProfile:
    """Acceleration / cruise / deceleration profile on a line of ``length`` m (§3.6.2)."""

    length: float
    cruise: float
    accel: float
    decel: float
    u_start: float = 0.0
    u_end: float = 0.0
    peak: float = field(init=False)
    s_accel_end: float = field(init=False)
    s_decel_start: float = field(init=False)
    triangular: bool = field(init=False)

    def __post_init__(self) -> None:
        for name in ("length", "cruise", "accel", "decel"):
            if not require_finite(name, getattr(self, name)) > 0.0:
                raise ValidationError(name, f"must be > 0, got {getattr(self, name)!r}", "out_of_range")
        L, u_max, a, d = (float(getattr(self, k)) for k in ("length", "cruise", "accel", "decel"))
        u0, u1 = require_finite("u_start", self.u_start), require_finite("u_end", self.u_end)
        for name, v in (("u_start", u0), ("u_end", u1)):
            if not 0.0 <= v <= u_max:
                raise ValidationError(name, f"must be within [0, cruise = {u_max}], got {v!r}", "out_of_range")
        if u0 * u0 - 2.0 * d * L > u1 * u1 + 1e-12:
            raise ValidationError("decel", f"cannot slow from {u0} to {u1} m/s within {L} m", "infeasible")
        if u0 * u0 + 2.0 * a * L < u1 * u1 - 1e-12:
            raise ValidationError("accel", f"cannot reach {u1} m/s from {u0} m/s within {L} m", "infeasible")
        s_a = (u_max * u_max - u0 * u0) / (2.0 * a)
        s_d = (u_max * u_max - u1 * u1) / (2.0 * d)
        if s_a + s_d <= L:
            peak, s_acc, s_dec, tri = u_max, s_a, L - s_d, False
        else:
            # Triangular: the accel and decel parabolas in u² meet before cruise speed.
            peak2 = (2.0 * a * d * L + d * u0 * u0 + a * u1 * u1) / (a + d)
            s_acc = (peak2 - u0 * u0) / (2.0 * a)
            peak, s_dec, tri = math.sqrt(peak2), s_acc, True
        for k, v in (("length", L), ("cruise", u_max), ("accel", a), ("decel", d), ("u_start", u0),
                     ("u_end", u1), ("peak", peak), ("s_accel_end", s_acc), ("s_decel_start", s_dec),
                     ("triangular", tri)):
            object.__setattr__(self, k, v)

    def at(self, s: float) -> ProfileSample:
        """Phase, u_d and du_d/dt at along-track distance s from A (s < 0 reads as s = 0)."""
        finite("s", s)
        if s >= self.length:
            return ProfileSample(ARRIVED, self.u_end, 0.0)
        if s < self.s_accel_end:
            u2 = self.u_start * self.u_start + 2.0 * self.accel * (s if s > 0.0 else 0.0)
            return ProfileSample(ACCELERATE, math.sqrt(u2), self.accel)
        if s < self.s_decel_start:
            return ProfileSample(CRUISE, self.cruise, 0.0)
        u2 = self.u_end * self.u_end + 2.0 * self.decel * (self.length - s)
        return ProfileSample(DECELERATE, math.sqrt(u2), -self.decel)

    def decelerate_flag(self, s: float) -> bool:
        """The flag of §3.6.2: True from the point where braking must start to stop at B."""
        return finite("s", s) >= self.s_decel_start

    def duration(self) -> float:
        """Time from A to B if the vehicle follows the profile exactly (s)."""
        t_acc = (self.peak - self.u_start) / self.accel
        t_cruise = (self.s_decel_start - self.s_accel_end) / self.cruise
        t_dec = (self.peak - self.u_end) / self.decel
        return t_acc + t_cruise + t_dec
