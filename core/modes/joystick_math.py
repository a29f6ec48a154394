"""Joystick mode mathematics (thesis §4.1, Fig. 4.2): pure functions, no state, radians inside.

Stick shaping (deadband, expo), scaling to the Table 4.1 limits, the three reference frames of the
joystick mode — body, NED and cylinder coordinates around a centre — and the conversion of a frame
velocity reference into the body-frame ν_d, ν̇_d the velocity controller tracks.

Every frame is described by one angle φ_f: its first axis points along (cos φ_f, sin φ_f) in NED,
its second axis 90° to starboard of that. Body: φ_f = ψ. NED: φ_f = 0. Cylinder: φ_f = θ + π, where
θ is the bearing of the vehicle seen from the centre — the first axis points *at* the centre (stick
surge forward = closer), the second along the circle to starboard of a vehicle facing the centre.
"""

from __future__ import annotations

import math

from core.angles import wrap_pi


# --- sticks ---------------------------------------------------------------------------------------
def shape_axis(x: float, deadband: float, expo: float) -> float:
    """A normalised stick value → command fraction in −1…1.

    Inside the deadband: exactly 0 (a stick at rest never drives, and the axis counts as released).
    Outside, rescaled so the command starts at 0 on the deadband's edge (no jump), then the expo
    curve (1 − e)·s + e·s³ gives fine control near the centre with full authority at the end.
    """
    a = abs(x)
    if a <= deadband:
        return 0.0
    s = min(1.0, (a - deadband) / (1.0 - deadband))
    s = (1.0 - expo) * s + expo * s * s * s
    return s if x > 0.0 else -s


def stick_for(fraction: float, deadband: float, expo: float) -> float:
    """The stick deflection that :func:`shape_axis` turns into ``fraction`` (its inverse).

    For scripts that want a speed rather than a deflection: stick_for(v / v_max / gain, …).
    """
    f = min(1.0, abs(fraction))
    if f == 0.0:
        return 0.0
    # solve (1 − e) s + e s³ = f for s in [0, 1] (monotonic): Newton from s = f converges in a few steps
    s = f
    for _ in range(30):
        g = (1.0 - expo) * s + expo * s ** 3 - f
        dg = (1.0 - expo) + 3.0 * expo * s * s
        s_next = min(1.0, max(0.0, s - g / dg))
        if abs(s_next - s) < 1e-13:
            s = s_next
            break
        s = s_next
    x = deadband + s * (1.0 - deadband)
    return x if fraction > 0.0 else -x


def signed_limit(s: float, positive: float, negative: float) -> float:
    """A command fraction times the limit of its direction (Table 4.1: forward ≠ backward)."""
    return s * (positive if s >= 0.0 else negative)


def horizontal_envelope(beta: float, forward: float, backward: float, lateral: float) -> float:
    """Largest horizontal speed in the body direction β (0 = ahead, π/2 = starboard).

    An ellipse through the forward (or backward) and lateral limits: a NED stick is scaled by the
    speed the vehicle can make in that direction at its present heading, so full stick is always
    feasible and the Table 4.1 limits are respected whatever the heading.
    """
    c, s = math.cos(beta), math.sin(beta)
    along = forward if c >= 0.0 else backward
    return 1.0 / math.sqrt((c / along) ** 2 + (s / lateral) ** 2)


# --- frames -----------------------------------------------------------------------------------------
def rotate(x: float, y: float, angle: float) -> tuple[float, float]:
    """(x, y) rotated by ``angle`` (NED plane: from north towards east)."""
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


def frame_to_body(v0: float, v1: float, a0: float, a1: float, phi_f: float, phi_f_dot: float,
                  psi: float, r: float) -> tuple[float, float, float, float]:
    """Frame velocity/acceleration reference → body (u_d, v_d, u̇_d, v̇_d).

    ν = Rot(φ_f − ψ)·v;  ν̇ = Rot(φ_f − ψ)·a + (φ̇_f − r)·J·ν with J = [[0, −1], [1, 0]]: the
    frame and the body rotate at different rates (NED frame: φ̇_f = 0, so ν̇ picks up the −r·J·ν of a
    turning body, as in the controller's u̇ = c n̈ + s ë + r v; body frame: φ̇_f = r, the term vanishes).
    """
    delta = phi_f - psi
    u, v = rotate(v0, v1, delta)
    du, dv = rotate(a0, a1, delta)
    w = phi_f_dot - r
    return u, v, du - w * v, dv + w * u


def clamp_body(u: float, v: float, forward: float, backward: float, lateral: float) -> tuple[float, float]:
    """Body velocities clamped to Table 4.1 (surge −backward…forward, sway ±lateral)."""
    return min(forward, max(-backward, u)), min(lateral, max(-lateral, v))


# --- cylinder coordinates ------------------------------------------------------------------------------
def cylinder_coordinates(n: float, e: float, cn: float, ce: float) -> tuple[float, float]:
    """(R, θ): distance from the centre and bearing of the vehicle as seen from it."""
    dn, de = n - cn, e - ce
    return math.hypot(dn, de), math.atan2(de, dn)


def heading_to_centre(n: float, e: float, cn: float, ce: float) -> float:
    """ψ that points the bow at the centre: θ + π."""
    return math.atan2(ce - e, cn - n)


def cylinder_point(cn: float, ce: float, radius: float, theta: float) -> tuple[float, float]:
    """The NED point at (R, θ) around the centre."""
    return cn + radius * math.cos(theta), ce + radius * math.sin(theta)


def cylinder_rates(radius: float, v_in: float, v_t: float, a_t: float) -> tuple[float, float]:
    """ψ̇ and ψ̈ that keep the bow on the centre while moving (v_in towards it, v_t along the circle).

    θ̇ = −v_t / R (moving to starboard of a vehicle facing the centre decreases θ), Ṙ = −v_in and
    ψ = θ + π, so ψ̇ = −v_t / R and ψ̈ = −a_t / R + v_t Ṙ / R² = −a_t / R − v_t v_in / R².
    """
    if radius < 1e-6:
        return 0.0, 0.0
    return -v_t / radius, -a_t / radius - v_t * v_in / (radius * radius)


def look_at_point(n: float, e: float, psi: float, distance: float) -> tuple[float, float]:
    """The point ``distance`` ahead of the bow: the default centre of the cylinder frame."""
    return n + distance * math.cos(psi), e + distance * math.sin(psi)


def frame_angle(frame: str, psi: float, theta: float) -> float:
    """φ_f of a frame (see the module docstring)."""
    if frame == "body":
        return psi
    if frame == "ned":
        return 0.0
    return wrap_pi(theta + math.pi)
