"""Joystick mathematics: stick shaping, Table 4.1 scaling, frames, cylinder coordinates (pure functions)."""

import math

import pytest

from core.modes import joystick_math as jm


# --- sticks ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("x", [0.0, 0.03, -0.05, 0.05])
def test_inside_deadband_is_exactly_zero(x):
    assert jm.shape_axis(x, 0.05, 0.3) == 0.0


def test_shape_is_continuous_at_the_deadband_edge_and_full_at_the_end():
    assert jm.shape_axis(0.0500001, 0.05, 0.3) == pytest.approx(0.0, abs=1e-5)
    assert jm.shape_axis(1.0, 0.05, 0.3) == pytest.approx(1.0)
    assert jm.shape_axis(-1.0, 0.05, 0.3) == pytest.approx(-1.0)


def test_shape_is_odd_monotonic_and_expo_softens_the_centre():
    xs = [i / 100 for i in range(-100, 101)]
    ys = [jm.shape_axis(x, 0.05, 0.3) for x in xs]
    assert all(b >= a for a, b in zip(ys, ys[1:]))
    assert all(jm.shape_axis(-x, 0.05, 0.3) == -jm.shape_axis(x, 0.05, 0.3) for x in xs)
    assert jm.shape_axis(0.5, 0.0, 0.6) < jm.shape_axis(0.5, 0.0, 0.0) == pytest.approx(0.5)


@pytest.mark.parametrize("fraction", [-1.0, -0.4, 0.0, 0.01, 0.368, 0.8, 1.0])
@pytest.mark.parametrize("deadband,expo", [(0.05, 0.3), (0.0, 0.0), (0.2, 1.0)])
def test_stick_for_inverts_shape(fraction, deadband, expo):
    assert jm.shape_axis(jm.stick_for(fraction, deadband, expo), deadband, expo) == pytest.approx(fraction, abs=1e-9)


def test_signed_limit_uses_forward_and_backward_limits():
    assert jm.signed_limit(1.0, 1.03, 0.55) == 1.03
    assert jm.signed_limit(-1.0, 1.03, 0.55) == -0.55
    assert jm.signed_limit(-0.5, 1.03, 0.55) == pytest.approx(-0.275)


@pytest.mark.parametrize("beta,expected", [(0.0, 1.03), (math.pi, 0.55), (math.pi / 2, 0.5), (-math.pi / 2, 0.5)])
def test_horizontal_envelope_hits_table_4_1_on_the_axes(beta, expected):
    assert jm.horizontal_envelope(beta, 1.03, 0.55, 0.5) == pytest.approx(expected)


def test_horizontal_envelope_keeps_body_components_within_limits():
    for k in range(72):
        beta = k * math.pi / 36
        sp = jm.horizontal_envelope(beta, 1.03, 0.55, 0.5)
        u, v = sp * math.cos(beta), sp * math.sin(beta)
        assert -0.55 - 1e-12 <= u <= 1.03 + 1e-12 and abs(v) <= 0.5 + 1e-12


# --- frames ----------------------------------------------------------------------------------------
def test_frame_to_body_identity_in_the_body_frame():
    psi, r = 0.7, 0.2
    assert jm.frame_to_body(0.3, -0.1, 0.05, 0.02, psi, r, psi, r) == pytest.approx((0.3, -0.1, 0.05, 0.02))


def test_frame_to_body_from_ned_rotates_and_adds_the_turning_term():
    psi, r = math.radians(90.0), 0.1
    u, v, du, dv = jm.frame_to_body(0.4, 0.0, 0.0, 0.0, 0.0, 0.0, psi, r)      # 0.4 m/s north, heading east
    assert (u, v) == pytest.approx((0.0, -0.4), abs=1e-12)                      # north is to port
    assert (du, dv) == pytest.approx((r * v, -r * u), abs=1e-12)                # u̇ = c n̈ + s ë + r v


def test_frame_to_body_derivative_matches_finite_differences():
    # a NED velocity reference changing while the vehicle turns: ν(t) = Rot(−ψ(t)) v(t)
    def nu(t):
        v0, v1, psi = 0.3 + 0.1 * t, -0.2 * t, 0.4 + 0.5 * t
        return jm.frame_to_body(v0, v1, 0.1, -0.2, 0.0, 0.0, psi, 0.5)

    dt = 1e-6
    (u0, v0, du, dv), (u1, v1, _, _) = nu(1.0), nu(1.0 + dt)
    assert ((u1 - u0) / dt, (v1 - v0) / dt) == pytest.approx((du, dv), abs=1e-5)


def test_clamp_body():
    assert jm.clamp_body(2.0, -2.0, 1.03, 0.55, 0.5) == (1.03, -0.5)
    assert jm.clamp_body(-2.0, 0.1, 1.03, 0.55, 0.5) == (-0.55, 0.1)


# --- cylinder --------------------------------------------------------------------------------------
def test_cylinder_coordinates_and_heading_to_centre():
    R, theta = jm.cylinder_coordinates(3.0, 4.0, 0.0, 0.0)
    assert R == pytest.approx(5.0) and theta == pytest.approx(math.atan2(4.0, 3.0))
    assert jm.heading_to_centre(3.0, 4.0, 0.0, 0.0) == pytest.approx(theta - math.pi)
    assert jm.cylinder_point(0.0, 0.0, R, theta) == pytest.approx((3.0, 4.0))


def test_cylinder_frame_axes_point_at_the_centre_and_to_starboard():
    # vehicle north of the centre, facing it (heading south): axis 0 = south, axis 1 = starboard = west
    phi = jm.frame_angle("cylinder", 0.0, 0.0)
    assert jm.rotate(1.0, 0.0, phi) == pytest.approx((-1.0, 0.0), abs=1e-12)
    assert jm.rotate(0.0, 1.0, phi) == pytest.approx((0.0, -1.0), abs=1e-12)
    assert jm.frame_angle("ned", 1.0, 2.0) == 0.0 and jm.frame_angle("body", 1.0, 2.0) == 1.0


def test_cylinder_rates_match_finite_differences_along_a_moving_circle():
    # v_in towards the centre and v_t along the circle, both accelerating: integrate, compare ψ̇, ψ̈
    cn, ce, R, theta = 1.0, -2.0, 5.0, 0.3
    v_in, v_t, a_in, a_t, dt = 0.05, 0.2, 0.0, 0.01, 1e-4
    psis, rates = [], []
    for _ in range(3):
        n, e = jm.cylinder_point(cn, ce, R, theta)
        psis.append(jm.heading_to_centre(n, e, cn, ce))
        rates.append(jm.cylinder_rates(R, v_in, v_t, a_t))
        theta += -v_t / R * dt
        R -= v_in * dt
        v_in += a_in * dt
        v_t += a_t * dt
    psi_dot = (psis[2] - psis[0]) / (2 * dt)
    psi_ddot = (psis[2] - 2 * psis[1] + psis[0]) / dt ** 2
    assert psi_dot == pytest.approx(rates[1][0], rel=1e-3)
    assert psi_ddot == pytest.approx(rates[1][1], rel=2e-2)


def test_look_at_point():
    assert jm.look_at_point(1.0, 2.0, math.radians(90.0), 5.0) == pytest.approx((1.0, 7.0))
