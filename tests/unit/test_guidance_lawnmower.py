"""Lawnmower generator (Figs 3.7–3.9, eq. 4.5) and the four corner strategies of §3.6.1."""

import math

import pytest

from core.errors import ValidationError
from core.guidance.angles import wrap_pi
from core.guidance.lawnmower import ARC, CONNECT, OUTSIDE, SURVEY, lawnmower_waypoints, strategy_path

W45 = [(0, 0), (0, 30), (4, 30), (4, 0), (8, 0), (8, 30)]


def xy(wps):
    return [(w.north, w.east) for w in wps]


def test_generator_reproduces_W_of_4_5_exactly():
    wps = lawnmower_waypoints(0.0, 0.0, math.pi / 2, 30.0, 4.0, 3, "left")
    assert xy(wps) == [(0.0, 0.0), (0.0, 30.0), (4.0, 30.0), (4.0, 0.0), (8.0, 0.0), (8.0, 30.0)]
    assert all(w.radius == 0.0 and w.down == 0.0 for w in wps)


def test_first_turn_right_mirrors_the_pattern():
    wps = lawnmower_waypoints(0.0, 0.0, math.pi / 2, 30.0, 4.0, 3, "right")
    assert xy(wps) == [(0.0, 0.0), (0.0, 30.0), (-4.0, 30.0), (-4.0, 0.0), (-8.0, 0.0), (-8.0, 30.0)]


def test_generator_general_heading_and_depth():
    h = math.radians(30)
    wps = lawnmower_waypoints(100.0, -50.0, h, 20.0, 5.0, 4, "left", down=12.0)
    assert len(wps) == 8
    pts = xy(wps)
    for k in range(0, 8, 2):  # survey lines: 20 m long, alternating direction
        (n0, e0), (n1, e1) = pts[k], pts[k + 1]
        assert math.hypot(n1 - n0, e1 - e0) == pytest.approx(20.0)
        angle = math.atan2(e1 - e0, n1 - n0)
        assert wrap_pi(angle - (h if k % 4 == 0 else h + math.pi)) == pytest.approx(0.0, abs=1e-12)
    for k in range(1, 7, 2):  # connecting legs: 5 m towards port of the first line
        (n0, e0), (n1, e1) = pts[k], pts[k + 1]
        assert math.atan2(e1 - e0, n1 - n0) == pytest.approx(h - math.pi / 2)
        assert math.hypot(n1 - n0, e1 - e0) == pytest.approx(5.0)
    assert all(w.down == 12.0 for w in wps)


@pytest.mark.parametrize(
    "kwargs, field",
    [({"line_length": 0.0}, "line_length"), ({"spacing": -4.0}, "spacing"), ({"n_lines": 0}, "n_lines"),
     ({"n_lines": 2.5}, "n_lines"), ({"first_turn": "port"}, "first_turn"), ({"heading": float("nan")}, "heading")],
)
def test_generator_rejections(kwargs, field):
    args = {"start_north": 0.0, "start_east": 0.0, "heading": 0.0, "line_length": 30.0, "spacing": 4.0,
            "n_lines": 3, "first_turn": "left"} | kwargs
    with pytest.raises(ValidationError) as exc:
        lawnmower_waypoints(**args)
    assert exc.value.field == field


def test_strategy_1_stops_at_every_waypoint():
    sp = strategy_path(W45, "1", radius=2.0)  # radius ignored
    assert not any(sp.path.is_arc)
    assert sp.path.total_length == pytest.approx(98.0)
    assert sp.roles == (SURVEY, CONNECT, SURVEY, CONNECT, SURVEY)
    assert sp.stop_at_end == (True,) * 5


def test_strategy_2_cuts_the_corners_with_arcs():
    sp = strategy_path(W45, 2, radius=2.0)
    assert sp.strategy == "2"
    assert sp.path.total_length == pytest.approx(82.0 + 4 * math.pi)
    assert sp.roles == (SURVEY, ARC, ARC, SURVEY, ARC, ARC, SURVEY)
    assert sp.stop_at_end == (False,) * 6 + (True,)


def test_strategy_3_zero_radius_no_stops():
    sp = strategy_path(W45, "3")
    assert not any(sp.path.is_arc)
    assert sp.path.total_length == pytest.approx(98.0)
    assert sp.stop_at_end == (False,) * 4 + (True,)


@pytest.mark.parametrize("r", [1.0, 2.0, 3.0])
def test_strategy_4_extra_length_per_right_angle_corner(r):
    sp = strategy_path(W45, "4", radius=r)
    extra_per_corner = 1.5 * math.pi * r + 2 * r
    assert sp.path.total_length == pytest.approx(98.0 + 4 * extra_per_corner)
    if r == 2.0:
        assert extra_per_corner == pytest.approx(13.42, abs=0.01)  # "≈ 13 metres", §4.3.4


def test_strategy_4_covers_every_line_and_is_tangent_everywhere():
    sp = strategy_path(W45, "4", radius=2.0)
    segs = sp.path.segments
    legs = [s for s, role in zip(segs, sp.roles) if role in (SURVEY, CONNECT)]
    assert [(s.start, s.end) for s in legs] == [(a, b) for a, b in zip(
        [tuple(map(float, p)) for p in W45], [tuple(map(float, p)) for p in W45[1:]])]
    assert [s.length for s in legs] == pytest.approx([30.0, 4.0, 30.0, 4.0, 30.0])
    for a, b in zip(segs, segs[1:]):
        assert a.end_point == pytest.approx(b.start_point, abs=1e-12)
        assert wrap_pi(a.tangent_angle_at(a.length) - b.tangent_angle_at(0.0)) == pytest.approx(0.0, abs=1e-12)
    assert sp.roles.count(ARC) == 4 and sp.roles.count(OUTSIDE) == 8


def test_strategy_4_loops_turn_the_other_way_and_stay_outside_the_pattern():
    sp = strategy_path(W45, "4", radius=2.0)
    arcs = [s for s in sp.path.segments if s.is_arc]
    # corners turn port, port, starboard, starboard; the loops the opposite way, 270° each
    assert [a.sweep > 0 for a in arcs] == [True, True, False, False]
    assert all(abs(a.sweep) == pytest.approx(1.5 * math.pi) for a in arcs)
    for a in arcs:
        for k in range(101):
            n, e = a.point_at(a.length * k / 100)
            assert not (1e-9 < n < 8 - 1e-9 and 1e-9 < e < 30 - 1e-9)


def test_strategy_4_general_corner_angle():
    # A 60° deflection: run-out/run-in r·tan(30°), loop of 300° the other way.
    d = math.radians(60)
    wps = [(0, 0), (10, 0), (10 + 10 * math.cos(d), 10 * math.sin(d))]
    r = 1.5
    sp = strategy_path(wps, "4", radius=r)
    extra = (2 * math.pi - d) * r + 2 * r * math.tan(d / 2)
    assert sp.path.total_length == pytest.approx(20.0 + extra)
    segs = sp.path.segments
    for a, b in zip(segs, segs[1:]):
        assert wrap_pi(a.tangent_angle_at(a.length) - b.tangent_angle_at(0.0)) == pytest.approx(0.0, abs=1e-12)


def test_walking_the_strategy_4_path_with_locate():
    # The path visits each corner twice; forward-only locate must follow it in order.
    path = strategy_path(W45, "4", radius=2.0).path
    hint, s = 0, 0.0
    while s <= path.total_length:
        n, e, _ = path.point_at(s)
        p = path.locate(n, e, hint)
        assert p.s_total == pytest.approx(s, abs=1e-9)
        hint = p.index
        s += 0.25
    assert hint == len(path.segments) - 1


def test_survey_legs_override():
    sp = strategy_path(W45, "3", survey_legs=[0, 1, 2, 3, 4])
    assert sp.roles == (SURVEY,) * 5


@pytest.mark.parametrize(
    "args, field",
    [((W45, "5"), "strategy"), ((W45, True), "strategy"), ((W45, None), "strategy"),
     ((W45, "2", 0.0), "radius"), ((W45, "4", -1.0), "radius"), ((W45, "3", -1.0), "radius"),
     ((W45, "2", 2.5), "waypoints[2].radius"),
     (([(0, 0), (0, 10), (0, 5)], "4", 1.0), "waypoints[1]"),
     (([(0, 0), (0, 10), (0, 10)], "1"), "waypoints[2]")],
)
def test_strategy_rejections(args, field):
    with pytest.raises(ValidationError) as exc:
        strategy_path(*args)
    assert exc.value.field == field
