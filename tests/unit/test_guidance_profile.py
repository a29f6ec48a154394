"""§3.6.2 acceleration / cruise / deceleration profile from A to B, including the triangular case."""

import math

import pytest

from core.errors import ValidationError
from core.guidance.profile import ACCELERATE, ARRIVED, CRUISE, DECELERATE, VelocityProfile


def test_long_line_has_three_phases():
    p = VelocityProfile(length=30.0, cruise=0.3, accel=0.02, decel=0.03)
    assert not p.triangular
    assert p.s_accel_end == pytest.approx(0.09 / 0.04)  # 2.25 m
    assert p.s_decel_start == pytest.approx(30.0 - 0.09 / 0.06)  # 28.5 m
    a = p.at(1.0)
    assert (a.phase, a.u_d, a.du_d) == (ACCELERATE, pytest.approx(math.sqrt(0.04)), 0.02)
    c = p.at(15.0)
    assert (c.phase, c.u_d, c.du_d) == (CRUISE, 0.3, 0.0)
    d = p.at(29.0)
    assert (d.phase, d.u_d, d.du_d) == (DECELERATE, pytest.approx(math.sqrt(2 * 0.03 * 1.0)), -0.03)
    assert p.at(30.0).phase == ARRIVED
    assert p.at(30.0).u_d == 0.0


def test_speed_is_continuous_and_reaches_zero_at_b():
    p = VelocityProfile(30.0, 0.3, 0.02, 0.03)
    eps = 1e-9
    for s in (p.s_accel_end, p.s_decel_start):
        assert p.at(s - eps).u_d == pytest.approx(p.at(s + eps).u_d, abs=1e-6)
    assert p.at(30.0 - 1e-6).u_d == pytest.approx(0.0, abs=1e-3)
    assert p.at(0.0).u_d == 0.0 and p.at(0.0).du_d > 0  # feed-forward gets it moving
    assert p.at(-1.0).u_d == 0.0


def test_decelerate_flag_is_raised_where_braking_starts():
    p = VelocityProfile(30.0, 0.3, 0.02, 0.03)
    assert not p.decelerate_flag(28.49)
    assert p.decelerate_flag(28.5)


def test_short_line_is_triangular_and_never_reaches_cruise():
    # The 4 m connecting legs of (4.5) at 0.3 m/s (Fig. 4.6, strategy ①).
    p = VelocityProfile(4.0, 0.3, 0.02, 0.02)
    assert p.triangular
    assert p.peak == pytest.approx(math.sqrt(0.08))  # 0.283 m/s < 0.3
    assert p.s_accel_end == pytest.approx(2.0)
    assert p.s_decel_start == p.s_accel_end
    assert {p.at(s).phase for s in (0.5, 1.5, 2.5, 3.5)} == {ACCELERATE, DECELERATE}
    assert max(p.at(k * 0.01).u_d for k in range(400)) < 0.3
    assert p.at(4.0 - 1e-9).u_d == pytest.approx(0.0, abs=1e-4)


def test_asymmetric_triangle_meets_at_the_right_point():
    a, d, L = 0.02, 0.06, 2.0
    p = VelocityProfile(L, 1.0, a, d)
    # u² = 2a·s = 2d·(L − s) at the peak → s = d·L/(a + d)
    assert p.s_accel_end == pytest.approx(d * L / (a + d))
    assert p.peak ** 2 == pytest.approx(2 * a * p.s_accel_end)


def test_duration_trapezoid():
    p = VelocityProfile(30.0, 0.3, 0.02, 0.02)
    # 15 s up, 15 s down, (30 − 2·2.25)/0.3 = 85 s cruise
    assert p.duration() == pytest.approx(115.0)
    tri = VelocityProfile(4.0, 0.3, 0.02, 0.02)
    assert tri.duration() == pytest.approx(2 * math.sqrt(0.08) / 0.02)


def test_start_and_end_speeds():
    p = VelocityProfile(10.0, 0.3, 0.02, 0.02, u_start=0.1, u_end=0.12)
    assert p.at(0.0).u_d == pytest.approx(0.1)
    assert p.at(10.0 - 1e-9).u_d == pytest.approx(0.12, abs=1e-6)
    assert p.at(10.0).u_d == pytest.approx(0.12)


@pytest.mark.parametrize(
    "kwargs, field",
    [({"length": 0.0}, "length"), ({"cruise": -0.3}, "cruise"), ({"accel": 0.0}, "accel"),
     ({"decel": float("nan")}, "decel"), ({"u_end": 0.5}, "u_end"), ({"u_start": -0.1}, "u_start"),
     ({"length": 0.1, "u_start": 0.3, "u_end": 0.0}, "decel"),
     ({"length": 0.1, "u_start": 0.0, "u_end": 0.3}, "accel")],
)
def test_profile_rejections(kwargs, field):
    args = {"length": 30.0, "cruise": 0.3, "accel": 0.02, "decel": 0.02} | kwargs
    with pytest.raises(ValidationError) as exc:
        VelocityProfile(**args)
    assert exc.value.field == field


def test_profile_at_rejects_nan():
    with pytest.raises(ValidationError):
        VelocityProfile(30.0, 0.3, 0.02, 0.02).at(float("nan"))
