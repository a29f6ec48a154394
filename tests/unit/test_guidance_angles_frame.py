"""wrap_pi and the path-fixed frames (3.18)–(3.27), with the project's e > 0 = right convention."""

import math

import pytest

from core.errors import ValidationError
from core.guidance.angles import wrap_pi
from core.guidance.frame import arc_frame, line_frame


@pytest.mark.parametrize(
    "a, expected",
    [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi), (-3 * math.pi, math.pi),
     (2 * math.pi, 0.0), (7.0, 7.0 - 2 * math.pi), (-7.0, -7.0 + 2 * math.pi), (math.pi + 0.1, -math.pi + 0.1)],
)
def test_wrap_pi_range_and_values(a, expected):
    w = wrap_pi(a)
    assert -math.pi < w <= math.pi
    assert w == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "1.0", None])
def test_wrap_pi_rejects_non_finite(bad):
    with pytest.raises(ValidationError) as exc:
        wrap_pi(bad)
    assert exc.value.field == "angle"


def test_line_frame_north_heading_east_offset_is_right():
    # Path heading north (α = 0); a vehicle 2 m east of it is on the starboard side.
    s, e = line_frame(5.0, 2.0, 0.0, 0.0, 0.0)
    assert (s, e) == pytest.approx((5.0, 2.0))


def test_line_frame_east_heading_north_offset_is_left():
    # Path heading east (α = π/2): north of the path is port, so e < 0.
    s, e = line_frame(1.0, 7.0, 0.0, 3.0, math.pi / 2)
    assert s == pytest.approx(4.0)
    assert e == pytest.approx(-1.0)


@pytest.mark.parametrize("alpha", [0.3, 1.9, -2.5, math.pi])
def test_line_frame_matches_rotation_3_20(alpha):
    # A point built as p_k + s·t + e·n_right must come back as (s, e).
    xk, yk, s0, e0 = 3.0, -4.0, 7.5, -1.25
    x = xk + s0 * math.cos(alpha) - e0 * math.sin(alpha)
    y = yk + s0 * math.sin(alpha) + e0 * math.cos(alpha)
    assert line_frame(x, y, xk, yk, alpha) == pytest.approx((s0, e0))


def test_arc_frame_clockwise_inside_is_right():
    # Centre at the origin, entry due north of it, clockwise: travelling east at the entry,
    # the centre (inside) is to starboard.
    s, e, alpha = arc_frame(9.0, 0.0, 0.0, 0.0, 10.0, 0.0, math.pi / 2)
    assert s == pytest.approx(0.0)
    assert e == pytest.approx(1.0)
    assert alpha == pytest.approx(math.pi / 2)  # (3.24)
    s, e, _ = arc_frame(11.0, 0.0, 0.0, 0.0, 10.0, 0.0, math.pi / 2)
    assert e == pytest.approx(-1.0)


def test_arc_frame_counter_clockwise_outside_is_right():
    # Same circle and entry, counter-clockwise: travelling west, starboard is north = outside.
    s, e, alpha = arc_frame(11.0, 0.0, 0.0, 0.0, 10.0, 0.0, -math.pi / 2)
    assert e == pytest.approx(1.0)
    assert alpha == pytest.approx(-math.pi / 2)  # (3.25)
    _, e, _ = arc_frame(9.0, 0.0, 0.0, 0.0, 10.0, 0.0, -math.pi / 2)
    assert e == pytest.approx(-1.0)


@pytest.mark.parametrize("sweep", [math.pi / 2, -math.pi / 2])
def test_arc_frame_agrees_with_tangent_line_at_entry(sweep):
    # On the radial line through the entry, the arc's e equals the tangent line's e (3.23).
    xc, yc, r, start = 2.0, -1.0, 4.0, 0.7
    tn, te = xc + r * math.cos(start), yc + r * math.sin(start)
    _, _, alpha = arc_frame(tn, te, xc, yc, r, start, sweep)
    for k in (0.8, 1.3):  # inside and outside
        x, y = xc + k * r * math.cos(start), yc + k * r * math.sin(start)
        s_arc, e_arc, _ = arc_frame(x, y, xc, yc, r, start, sweep)
        s_line, e_line = line_frame(x, y, tn, te, alpha)
        assert s_arc == pytest.approx(0.0, abs=1e-12)
        assert e_arc == pytest.approx(e_line)


def test_arc_frame_along_track_progress_and_wrap():
    r = 2.0
    # 270° clockwise loop from polar angle 0.
    def s_at(polar):
        return arc_frame(r * math.cos(polar), r * math.sin(polar), 0.0, 0.0, r, 0.0, 1.5 * math.pi)[0]
    assert s_at(math.pi / 4) == pytest.approx(r * math.pi / 4)
    assert s_at(math.pi) == pytest.approx(r * math.pi)  # past the half-turn: no wrap to negative
    assert s_at(1.4 * math.pi) == pytest.approx(r * 1.4 * math.pi)
    assert s_at(-0.1) == pytest.approx(-0.1 * r)  # just before the entry
    assert s_at(1.6 * math.pi) == pytest.approx(1.6 * math.pi * r)  # just after the exit


@pytest.mark.parametrize(
    "kwargs, field",
    [({"radius": 0.0}, "radius"), ({"radius": -1.0}, "radius"), ({"sweep": 0.0}, "sweep"),
     ({"sweep": 2 * math.pi}, "sweep"), ({"xc": float("nan")}, "xc")],
)
def test_arc_frame_rejections(kwargs, field):
    args = {"x": 1.0, "y": 1.0, "xc": 0.0, "yc": 0.0, "radius": 1.0, "start_angle": 0.0, "sweep": 1.0} | kwargs
    with pytest.raises(ValidationError) as exc:
        arc_frame(**args)
    assert exc.value.field == field


def test_line_frame_rejects_nan():
    with pytest.raises(ValidationError) as exc:
        line_frame(0.0, float("nan"), 0.0, 0.0, 0.0)
    assert exc.value.field == "y"
