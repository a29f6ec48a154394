"""Segment switching of the mission mode, with numbers: LOS along-track switching (3.34) with R = 1 m,
cross-track regulation at the tangent point, strategy ① only by stopping; cross-track sign on the way."""

import json
import math

import pytest

from core.scenarios.harness import START_DEPTH_M, Harness

D = START_DEPTH_M
L_PATH = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]      # north 10 m, then east 10 m (a starboard turn)


def loaded(**fields):
    """A core with the vehicle at rest on the first point, heading north, and the mission loaded."""
    h = Harness(eta0=(0.0, 0.0, D, 0.0, 0.0, 0.0))
    out = []
    h.core.submit("arm", "{}")
    radius = fields.pop("radius", 0.0)
    wps = [{"north": n, "east": e, "down": D, "radius": radius if i == 1 else 0.0} for i, (n, e) in enumerate(L_PATH)]
    h.core.submit("mission", json.dumps({"waypoints": wps, **fields}), reply=lambda m, ok: out.append(m))
    h.step()
    assert out[0]["ok"], out
    mm = h.core.supervisor.modes["mission"]
    assert mm.phase == "running"
    return mm


def at(mm, n, e, index=0):
    mm.index = index
    return mm._locate(n, e)


def test_los_switches_one_metre_before_the_corner():
    mm = loaded(guidance="los")
    assert mm.plan.switch_distance == 1.0                   # §4.1.2: R = 1 m
    pp = at(mm, 8.9, 0.3)
    assert pp.index == 0 and pp.s_along_segment == pytest.approx(8.9) and pp.cross_track_error == pytest.approx(0.3)
    pp = at(mm, 9.0, 0.0)                                  # s_k+1 − s = 1.0 ≤ R  (3.34)
    assert pp.index == 1
    # now measured from the next leg (east from (10, 0)): 1 m to its right (south), 0 m along it
    assert pp.cross_track_error == pytest.approx(1.0) and pp.s_along_segment == pytest.approx(0.0)
    pp = at(mm, 9.0, 5.0, index=0)                          # cross-track plays no part in (3.34)
    assert pp.index == 1


def test_los_acceptance_from_the_mission():
    mm = loaded(guidance="los", acceptance=2.5)
    assert at(mm, 7.4, 0.0).index == 0
    assert at(mm, 7.6, 0.0).index == 1


def test_crosstrack_switches_at_the_corner_without_arcs():
    mm = loaded()
    assert mm.plan.switch_distance == 0.0
    assert at(mm, 9.99, 0.0).index == 0
    pp = at(mm, 10.01, 0.0)
    assert pp.index == 1 and pp.cross_track_error == pytest.approx(-0.01)     # past the corner: left of east


def test_crosstrack_switches_onto_the_arc_at_the_tangent_point():
    mm = loaded(radius=2.0)                               # tangent points 2 m before and after the corner
    assert [s.is_arc for s in mm.plan.geometry.segments] == [False, True, False]
    assert at(mm, 7.99, 0.0).index == 0
    pp = at(mm, 8.01, 0.0)
    assert pp.index == 1 and pp.is_arc
    # on the starboard arc (centre (8, 2), turning radius 2 by 3.13 at 90°): inside = right = e > 0
    pp = at(mm, 8.5, 0.5, index=1)
    assert pp.cross_track_error == pytest.approx(2.0 - math.hypot(0.5, 1.5))
    assert pp.curvature == pytest.approx(0.5)


def test_strategy_1_leaves_a_line_only_by_stopping():
    mm = loaded(strategy="1")
    pp = at(mm, 10.5, 0.0)                                 # beyond the end: still the first line
    assert pp.index == 0 and pp.s_along_segment == pytest.approx(10.5)


def test_cross_track_sign_is_starboard_positive():
    mm = loaded()
    assert at(mm, 5.0, 0.4).cross_track_error == pytest.approx(0.4)    # heading north, east is starboard
    assert at(mm, 5.0, -0.4).cross_track_error == pytest.approx(-0.4)
    assert at(mm, 10.0, 5.0, index=1).cross_track_error == pytest.approx(0.0)
    assert at(mm, 9.7, 5.0, index=1).cross_track_error == pytest.approx(0.3)   # heading east, south = starboard
