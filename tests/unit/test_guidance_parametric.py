"""§3.3.2 PCHIP and cubic-spline paths: through the waypoints, arc length, nearest point, frame."""

import math

import numpy as np
import pytest

from core.errors import ValidationError
from core.guidance.parametric import build_parametric_path

W316 = [(0, 0), (50, 50), (100, 60), (100, 90), (50, 90), (30, 130), (70, 170), (0, 200)]  # (3.16)
W45 = [(0, 0), (0, 30), (4, 30), (4, 0), (8, 0), (8, 30)]
METHODS = ["pchip", "spline"]


def dense(path, n=50_001):
    """Brute-force reference: the curve at n parameters, evaluated independently of locate()."""
    t = np.linspace(0.0, path.breaks[-1], n)
    k = np.clip(np.searchsorted(path.breaks, t, side="right") - 1, 0, len(path.coef_n) - 1)
    u = t - np.asarray(path.breaks)[k]
    out = []
    for coef in (np.asarray(path.coef_n), np.asarray(path.coef_e)):
        c = coef[k]
        out.append(((c[:, 0] * u + c[:, 1]) * u + c[:, 2]) * u + c[:, 3])
    pts = np.column_stack(out)
    assert pts[::5000] == pytest.approx(np.array([path.point_at_parameter(float(v)) for v in t[::5000]]))
    return t, pts


@pytest.mark.parametrize("method", METHODS)
def test_passes_through_every_waypoint(method):
    path = build_parametric_path(W316, method)
    for (n, e), t in zip(W316, path.breaks):
        assert path.point_at_parameter(t) == pytest.approx((n, e), abs=1e-9)
    assert path.breaks[1] == pytest.approx(math.hypot(50, 50))  # chord-length parameter


@pytest.mark.parametrize("method", METHODS)
def test_arc_length_matches_a_dense_polyline(method):
    path = build_parametric_path(W316, method)
    _, pts = dense(path)
    poly = float(np.hypot(*np.diff(pts, axis=0).T).sum())
    assert path.total_length == pytest.approx(poly, rel=1e-6)
    assert path.arc_length_at(path.breaks[-1]) == pytest.approx(path.total_length)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    for i in (3_000, 17_777, 31_234, 44_444):
        t = path.breaks[-1] * i / (len(pts) - 1)
        assert path.arc_length_at(t) == pytest.approx(cum[i], abs=1e-4)


def test_spline_is_smoother_and_longer_than_pchip_on_3_16():
    # Fig. 3.11: the Hermite curve stays tighter to the straight legs.
    assert build_parametric_path(W316, "spline").total_length > build_parametric_path(W316, "pchip").total_length


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("offset", [0.5, -0.5])
def test_offset_along_the_normal_gives_e_and_s(method, offset):
    path = build_parametric_path(W316, method)
    hint, checked = 0, 0
    for t in np.linspace(5.0, path.breaks[-1] - 5.0, 60):
        if min(abs(t - b) for b in path.breaks) < 3.0:
            continue  # keep clear of corners, where the nearest point is not the foot of the normal
        n, e = path.point_at_parameter(float(t))
        p0 = path.locate(n, e, hint)
        assert abs(p0.curvature) * abs(offset) < 0.5  # offset well inside the radius of curvature
        a = p0.path_angle
        p = path.locate(n - offset * math.sin(a), e + offset * math.cos(a), p0.index)  # to starboard
        hint = p.index
        assert p.cross_track_error == pytest.approx(offset, abs=1e-6)
        assert p.s_total == pytest.approx(path.arc_length_at(float(t)), abs=1e-6)
        assert p0.cross_track_error == pytest.approx(0.0, abs=1e-9)
        checked += 1
    assert checked > 30


@pytest.mark.parametrize("method", METHODS)
def test_nearest_point_within_1cm_of_brute_force(method):
    path = build_parametric_path(W316, method)
    t_dense, pts = dense(path)
    rng = np.random.default_rng(7)
    hint, worst = 0, 0.0
    for t0 in np.linspace(1.0, path.breaks[-1] - 1.0, 400):
        q = np.array(path.point_at_parameter(float(t0))) + rng.normal(0.0, 1.0, 2)
        t = path.nearest_parameter(float(q[0]), float(q[1]), hint)
        hint = path.locate(float(q[0]), float(q[1]), hint).index
        brute = float(np.min(np.hypot(*(pts - q).T)))
        worst = max(worst, math.dist(path.point_at_parameter(t), q) - brute)
    assert worst < 0.01


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("corner", [2, 3])
def test_nearest_point_around_a_corner(method, corner):
    # Around W_2 (sharp bend) and W_3 (PCHIP corner: both slopes vanish), where the distance
    # along the curve can rise, fall and rise again inside one sample gap.
    path = build_parametric_path(W316, method)
    _, pts = dense(path)
    cn, ce = W316[corner]
    worst = 0.0
    for dn in np.linspace(-3.0, 3.0, 13):
        for de in np.linspace(-3.0, 3.0, 13):
            q = np.array([cn + dn, ce + de])
            brute = float(np.min(np.hypot(*(pts - q).T)))
            for hint in (corner - 1, corner):
                t = path.nearest_parameter(float(q[0]), float(q[1]), hint)
                worst = max(worst, math.dist(path.point_at_parameter(t), q) - brute)
    assert worst < 0.01


@pytest.mark.parametrize("method", METHODS)
def test_nearest_point_between_two_branches(method):
    # A 3 m hairpin: midway between the legs both branches are candidates, and the nearest
    # coarse sample can sit on the farther branch; every sampled minimum must be refined.
    wps = [(0, 0), (0, 20), (3, 20), (3, 3)]  # unequal legs: the two sample rows do not line up
    path = build_parametric_path(wps, method)
    _, pts = dense(path)
    worst = 0.0
    for n in np.linspace(1.2, 1.8, 7):
        for e in np.linspace(4.0, 16.0, 25):
            q = np.array([n, e])
            brute = float(np.min(np.hypot(*(pts - q).T)))
            t = path.nearest_parameter(float(n), float(e), 0, lookahead=2)
            worst = max(worst, math.dist(path.point_at_parameter(t), q) - brute)
    assert worst < 0.01


def test_curvature_sign_starboard_positive():
    path = build_parametric_path([(0, 0), (10, 10), (0, 20)], "spline")  # NE then SE: a starboard turn
    p = path.locate(*path.point_at_parameter(path.breaks[1]), 0)
    assert p.curvature > 0
    assert p.path_angle == pytest.approx(math.pi / 2, abs=1e-9)
    port = build_parametric_path([(0, 0), (10, -10), (0, -20)], "spline")
    assert port.locate(*port.point_at_parameter(port.breaks[1]), 0).curvature < 0


def test_pchip_through_a_lawnmower_is_the_polyline():
    # Both coordinates have an extremum at every corner, so PCHIP's slopes vanish there.
    path = build_parametric_path(W45, "pchip")
    assert path.total_length == pytest.approx(98.0, rel=1e-9)
    p = path.locate(0.3, 12.0, 0)
    assert p.cross_track_error == pytest.approx(-0.3)  # north of an eastbound line: port
    assert p.path_angle == pytest.approx(math.pi / 2)
    assert p.s_total == pytest.approx(12.0)
    corner = path.locate(0.0, 30.0, 0)  # exactly on a corner: a defined tangent, no crash
    assert math.isfinite(corner.path_angle)


def test_beyond_the_ends_along_track_extends():
    path = build_parametric_path([(0, 0), (0, 10), (0, 20)], "spline")
    assert path.locate(0.0, -2.0, 0).s_total == pytest.approx(-2.0)
    end = path.locate(1.0, 23.0, 1)
    assert end.s_total == pytest.approx(23.0)
    assert end.cross_track_error == pytest.approx(-1.0)
    assert end.distance_left == 0.0


def test_depth_per_leg():
    path = build_parametric_path([(0, 0, 5.0), (0, 10, 7.0), (0, 20, 9.0)], "pchip")
    assert path.locate(0.0, 5.0, 0).down == 5.0
    assert path.locate(0.0, 15.0, 1).down == 7.0


@pytest.mark.parametrize(
    "args, field",
    [((W316, "akima"), "method"), (([(0, 0), (0, 0), (1, 1)], "pchip"), "waypoints[1]"),
     (([(0, 0)], "spline"), "waypoints"), (([(0, 0), (float("nan"), 1)], "spline"), "waypoints[1].north")],
)
def test_build_rejections(args, field):
    with pytest.raises(ValidationError) as exc:
        build_parametric_path(*args)
    assert exc.value.field == field


def test_locate_rejections():
    path = build_parametric_path(W316, "spline")
    with pytest.raises(ValidationError) as exc:
        path.locate(0.0, 0.0, 7)
    assert exc.value.field == "hint_index"
    with pytest.raises(ValidationError) as exc:
        path.locate(float("inf"), 0.0, 0)
    assert exc.value.field == "north"
    with pytest.raises(ValidationError) as exc:
        build_parametric_path(W316, "pchip", samples_per_leg=1)
    assert exc.value.field == "samples_per_leg"
    with pytest.raises(ValidationError) as exc:
        build_parametric_path(W316, "spline", bc_type="bogus")
    assert exc.value.field == "bc_type"
