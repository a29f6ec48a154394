"""§3.3.1 lines and circular arcs: corner geometry (3.13)–(3.15), lengths, joins, locate, rejections."""

import math

import pytest

from core.errors import ValidationError
from core.guidance.angles import wrap_pi
from core.guidance.paths import Arc, Line, Path, Waypoint, build_path

W45 = [(0, 0), (0, 30), (4, 30), (4, 0), (8, 0), (8, 30)]  # (4.5), (north, east)


def corner_path(interior_deg, radius=2.0, starboard=True):
    """North 10 m, then a corner whose interior angle is ``interior_deg``, then 10 m more."""
    delta = math.radians(180.0 - interior_deg) * (1 if starboard else -1)
    nxt = (10.0 + 10.0 * math.cos(delta), 10.0 * math.sin(delta))
    wps = [Waypoint(0.0, 0.0), Waypoint(10.0, 0.0, radius=radius), Waypoint(*nxt)]
    return wps, build_path(wps)


@pytest.mark.parametrize("starboard", [True, False])
@pytest.mark.parametrize("interior, expected_r", [(90, 2.0), (60, 2.0 * math.tan(math.radians(30))),
                                                   (120, 2.0 * math.tan(math.radians(60)))])
def test_corner_turning_radius_3_13(interior, expected_r, starboard):
    wps, path = corner_path(interior, starboard=starboard)
    arcs = [s for s in path.segments if s.is_arc]
    assert len(arcs) == 1
    arc = arcs[0]
    assert arc.turn_radius == pytest.approx(expected_r)
    # Cross-check with α_i from the law of cosines (3.14) on the triangle prev-W-next.
    p, w, n = ((q.north, q.east) for q in wps)
    a, b, c = math.dist(p, n), math.dist(w, p), math.dist(w, n)
    alpha = 0.5 * math.acos((b * b + c * c - a * a) / (2 * b * c))
    assert arc.turn_radius == pytest.approx(2.0 * math.tan(alpha))  # (3.13)
    assert (arc.sweep > 0) == starboard
    assert abs(arc.sweep) == pytest.approx(math.radians(180 - interior))


@pytest.mark.parametrize("starboard", [True, False])
@pytest.mark.parametrize("interior", [60, 90, 120, 150])
def test_corner_tangent_points_and_tangency(interior, starboard):
    wps, path = corner_path(interior, radius=2.0, starboard=starboard)
    l0, arc, l1 = path.segments
    w = (wps[1].north, wps[1].east)
    # Tangent points lie on the circle of acceptance: distance R_i from the waypoint.
    assert math.dist(arc.start_point, w) == pytest.approx(2.0)
    assert math.dist(arc.end_point, w) == pytest.approx(2.0)
    assert l0.end_point == pytest.approx(arc.start_point)
    assert l1.start_point == pytest.approx(arc.end_point)
    # Tangent to both lines: heading continuous, centre one turning radius from each line.
    assert wrap_pi(arc.tangent_angle_at(0.0) - l0.angle) == pytest.approx(0.0, abs=1e-12)
    assert wrap_pi(arc.tangent_angle_at(arc.length) - l1.angle) == pytest.approx(0.0, abs=1e-12)
    for line in (l0, l1):
        _, e, _ = line.frame(*arc.center)
        assert abs(e) == pytest.approx(arc.turn_radius)
        assert (e > 0) == starboard  # centre to starboard on a starboard turn


def test_lawnmower_4_5_with_R2_is_lines_and_half_circles():
    path = build_path(W45, radius=2.0)
    kinds = ["arc" if s.is_arc else "line" for s in path.segments]
    assert kinds == ["line", "arc", "arc", "line", "arc", "arc", "line"]
    lines = [s.length for s in path.segments if not s.is_arc]
    assert lines == pytest.approx([28.0, 26.0, 28.0])  # 30 − 2, 30 − 2 − 2, 30 − 2
    arcs = [s for s in path.segments if s.is_arc]
    assert all(a.turn_radius == pytest.approx(2.0) for a in arcs)
    # each pair of quarter circles on the 4 m connecting leg is a half circle, π·2 m
    assert arcs[0].length + arcs[1].length == pytest.approx(2 * math.pi)
    assert arcs[0].center == pytest.approx(arcs[1].center)
    assert path.total_length == pytest.approx(82.0 + 4 * math.pi)  # 94.566 m
    assert path.is_arc == (False, True, True, False, True, True, False)
    assert path.cumulative[3] == pytest.approx(28.0 + 2 * math.pi)


def test_lawnmower_4_5_with_R1_keeps_short_connecting_lines():
    path = build_path(W45, radius=1.0)
    assert [round(s.length, 9) for s in path.segments if not s.is_arc] == [29.0, 2.0, 28.0, 2.0, 29.0]
    assert path.total_length == pytest.approx(90.0 + 2 * math.pi)


def test_zero_radius_is_the_polyline():
    path = build_path(W45)
    assert not any(path.is_arc)
    assert path.total_length == pytest.approx(98.0)


def test_heading_and_position_continuous_at_every_join():
    path = build_path(W45, radius=2.0)
    for a, b in zip(path.segments, path.segments[1:]):
        assert a.end_point == pytest.approx(b.start_point, abs=1e-12)
        assert wrap_pi(a.tangent_angle_at(a.length) - b.tangent_angle_at(0.0)) == pytest.approx(0.0, abs=1e-12)


def test_arc_directions_in_the_4_5_pattern():
    # East then north is a port turn; west then north a starboard turn.
    arcs = [s for s in build_path(W45, radius=2.0).segments if s.is_arc]
    assert [a.sweep > 0 for a in arcs] == [False, False, True, True]
    assert arcs[0].curvature == pytest.approx(-0.5)
    assert arcs[2].curvature == pytest.approx(0.5)


def test_depth_per_leg_and_arcs_keep_the_incoming_depth():
    wps = [Waypoint(0, 0, 10.0), Waypoint(0, 30, 12.0, 2.0), Waypoint(4, 30, 14.0, 2.0), Waypoint(4, 0, 16.0)]
    path = build_path(wps)
    assert [s.down for s in path.segments] == [10.0, 10.0, 12.0, 14.0]  # line, arc, arc, line


def test_collinear_waypoint_gets_no_arc():
    path = build_path([(0, 0), (5, 0, 0, 1.0), (10, 0)])
    assert not any(path.is_arc)
    assert path.total_length == pytest.approx(10.0)


def test_waypoint_radius_used_when_no_override():
    path = build_path([(0, 0), (0, 10, 0, 3.0), (10, 10)])
    assert path.segments[1].turn_radius == pytest.approx(3.0)
    assert path.segments[0].length == pytest.approx(7.0)


def test_point_at_follows_the_path():
    path = build_path(W45, radius=2.0)
    assert path.point_at(0.0) == pytest.approx((0.0, 0.0, 0.0))
    assert path.point_at(28.0 + math.pi) == pytest.approx((2.0, 30.0, 0.0))  # apex of the first half circle
    assert path.point_at(path.total_length) == pytest.approx((8.0, 30.0, 0.0))


# --- locate -----------------------------------------------------------------------------------

def test_locate_on_line_sign_and_fields():
    path = build_path(W45, radius=2.0)
    p = path.locate(-0.5, 10.0)  # 0.5 m south of an eastbound line: starboard side
    assert (p.index, p.is_arc) == (0, False)
    assert p.s_along_segment == pytest.approx(10.0)
    assert p.cross_track_error == pytest.approx(0.5)
    assert p.path_angle == pytest.approx(math.pi / 2)
    assert p.curvature == 0.0
    assert p.distance_left == pytest.approx(path.total_length - 10.0)
    assert path.locate(0.5, 10.0).cross_track_error == pytest.approx(-0.5)


@pytest.mark.parametrize("radius_factor, sign", [(1.25, +1), (0.75, -1)])
def test_locate_on_port_arc_outside_is_right(radius_factor, sign):
    # First turn (east → north) is counter-clockwise about (2, 28): outside is starboard.
    path = build_path(W45, radius=2.0)
    polar = 0.75 * math.pi
    x, y = 2 + 2 * radius_factor * math.cos(polar), 28 + 2 * radius_factor * math.sin(polar)
    p = path.locate(x, y, hint_index=1)
    assert p.index == 1 and p.is_arc
    assert p.cross_track_error == pytest.approx(sign * 0.5)
    assert p.path_angle == pytest.approx(math.pi / 4)  # heading NE halfway round
    assert p.s_along_segment == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("radius_factor, sign", [(1.25, -1), (0.75, +1)])
def test_locate_on_starboard_arc_inside_is_right(radius_factor, sign):
    # Second turn (west → north) is clockwise about (6, 2): inside is starboard.
    path = build_path(W45, radius=2.0)
    polar = -0.75 * math.pi
    x, y = 6 + 2 * radius_factor * math.cos(polar), 2 + 2 * radius_factor * math.sin(polar)
    p = path.locate(x, y, hint_index=4)
    assert p.index == 4 and p.is_arc
    assert p.cross_track_error == pytest.approx(sign * 0.5)
    assert p.path_angle == pytest.approx(-0.25 * math.pi)  # halfway from west (−π/2) to north (0)


def test_locate_switches_at_the_tangent_point_and_never_goes_back():
    path = build_path(W45, radius=2.0)
    assert path.locate(0.0, 27.99).index == 0
    assert path.locate(0.0, 28.01).index == 1
    # From the arc, a position back on the first line stays on the arc (negative s), no jump back.
    p = path.locate(0.0, 27.0, hint_index=1)
    assert p.index == 1 and p.s_along_segment < 0


def test_locate_lookahead_limits_how_far_one_call_moves():
    path = build_path(W45, radius=2.0)
    # Well past the first half circle in along-track terms: needs two switches from segment 0.
    assert path.locate(8.0, 31.0, hint_index=0, lookahead=1).index == 1
    assert path.locate(8.0, 31.0, hint_index=0, lookahead=2).index == 2
    # Along-track, not nearest-point: the last line is nearer, but the vehicle has not
    # progressed past segment 0, so it stays there (the lines 4 m apart cannot capture it).
    assert path.locate(8.0, 10.0, hint_index=0, lookahead=10).index == 0


def test_walking_the_path_reproduces_along_track_distance():
    path = build_path(W45, radius=2.0)
    hint, s = 0, 0.0
    while s < path.total_length:
        n, e, _ = path.point_at(s)
        p = path.locate(n, e, hint)
        hint = p.index
        assert p.s_total == pytest.approx(s, abs=1e-9)
        assert p.cross_track_error == pytest.approx(0.0, abs=1e-9)
        s += 0.37
    assert hint == len(path.segments) - 1


def test_locate_rejects_bad_input():
    path = build_path(W45, radius=2.0)
    for kwargs, field in (({"north": float("nan"), "east": 0.0}, "north"),
                          ({"north": 0.0, "east": 0.0, "hint_index": 7}, "hint_index"),
                          ({"north": 0.0, "east": 0.0, "hint_index": -1}, "hint_index")):
        with pytest.raises(ValidationError) as exc:
            path.locate(**kwargs)
        assert exc.value.field == field


# --- rejections -------------------------------------------------------------------------------

@pytest.mark.parametrize(
    "waypoints, radius, field, words",
    [
        ([(0, 0)], None, "waypoints", "at least two"),
        ([], None, "waypoints", "at least two"),
        ([(0, 0), (0, 10), (0, 10), (5, 5)], None, "waypoints[2]", "repeats"),
        ([(0, 0), (0, 10), (float("nan"), 5)], None, "waypoints[2].north", "finite"),
        ([(0, 0), (0, 10, float("inf")), (5, 5)], None, "waypoints[1].down", "finite"),
        ([(0, 0), (0, 10, 0, -1.0), (5, 5)], None, "waypoints[1].radius", ">= 0"),
        ([(0, 0, 0, 1.0), (0, 10), (5, 5)], None, "waypoints[0].radius", "first and last"),
        ([(0, 0), (0, 10), (5, 5, 0, 1.0)], None, "waypoints[2].radius", "first and last"),
        ([(0, 0), (0, 10, 0, 1.5), (2, 10, 0, 1.5), (2, 0)], None, "waypoints[2].radius", "does not fit"),
        ([(0, 0), (0, 10, 0, 3.0), (2, 10, 0, 0.0), (2, 0)], None, "waypoints[1].radius", "does not fit"),
        (W45, 2.5, "waypoints[2].radius", "does not fit"),
        ([(0, 0), (0, 10, 0, 11.0), (9, 10)], None, "waypoints[1].radius", "does not fit"),
        ([(0, 0), (0, 10, 0, 1.0), (0, 5)], None, "waypoints[1].radius", "reverses"),
        ([(0, 0), "ab", (0, 5)], None, "waypoints[1]", "Waypoint"),
        ([(0, 0), (1, 2, 3, 4, 5), (0, 5)], None, "waypoints[1]", "Waypoint"),
        ([(0, 0), (0, "x"), (0, 5)], None, "waypoints[1].east", "number"),
        ("not a list", None, "waypoints", "list"),
        (W45, -1.0, "radius", ">= 0"),
    ],
)
def test_build_path_rejections_name_the_waypoint(waypoints, radius, field, words):
    with pytest.raises(ValidationError) as exc:
        build_path(waypoints, radius=radius)
    assert exc.value.field == field
    assert words in exc.value.reason


def test_reversal_without_arc_is_allowed():
    path = build_path([(0, 0), (0, 10), (0, 5)])
    assert path.total_length == pytest.approx(15.0)
    assert path.segments[1].angle == pytest.approx(-math.pi / 2)


def test_radius_that_exactly_fits_drops_the_empty_line():
    path = build_path([(0, 0), (0, 10, 0, 2.0), (4, 10, 0, 2.0), (4, 0)])
    assert len(path.segments) == 4  # line, arc, arc, line: the 4 m leg is all arc


def test_path_from_segments_checks_continuity_and_types():
    a = Line((0.0, 0.0), (0.0, 10.0))
    with pytest.raises(ValidationError) as exc:
        Path((a, Line((1.0, 10.0), (5.0, 10.0))))
    assert exc.value.field == "segments[1]"
    with pytest.raises(ValidationError) as exc:
        Path((a, "arc"))
    assert exc.value.field == "segments[1]"
    with pytest.raises(ValidationError):
        Path(())


def test_segment_constructors_validate():
    with pytest.raises(ValidationError) as exc:
        Line((0.0, 0.0), (0.0, 0.0))
    assert exc.value.field == "end"
    with pytest.raises(ValidationError) as exc:
        Arc((0.0, 0.0), -1.0, 0.0, 1.0)
    assert exc.value.field == "turn_radius"
    with pytest.raises(ValidationError) as exc:
        Arc((0.0, 0.0), 1.0, 0.0, 7.0)
    assert exc.value.field == "sweep"
    with pytest.raises(ValidationError) as exc:
        Line((0.0, float("nan")), (1.0, 0.0))
    assert exc.value.field == "start.east"
