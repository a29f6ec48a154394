"""VFH steering and speed (§5.3.3, §6.1.2) on hand-made windows.

The vehicle sits at the grid vertex (10, 10) of a 40 × 40 map (0.5 m cells). Window cell
(r, c) of the map then lies (r − 19.5)·0.5 m north and (c − 19.5)·0.5 m east of it.
Sector k is [5k°, 5k + 5°) from north, its centre (5k + 2.5)°.
"""

import math

import numpy as np
import pytest

from core.avoidance.grid import CertaintyGrid
from core.avoidance.valleys import Valley
from core.avoidance.vfh import (BLOCKED, CLEAR_WINDOW, TARGET_CLEAR, VALLEY, VfhParams, speed_factor,
                                vfh_step)
from core.errors import ValidationError

AHEAD = (26, 20)   # 3.25 m N, 0.25 m E: β = 4.4°, sector 0; smoothing blocks sectors 70..2
NE = (25, 27)      # 2.75 m N, 3.75 m E: β = 53.7°, sector 10; smoothing blocks 8..12


def grid_with(*cells, certainty=10):
    cells_arr = np.zeros((40, 40), np.uint8)
    for r, c in cells:
        cells_arr[r, c] = certainty
    return CertaintyGrid(cells_arr)


def deg(x):
    return math.radians(x)


def step(grid, target_deg, **kw):
    heading = kw.pop("heading", None)
    prev = kw.pop("previous", None)
    return vfh_step(grid, 10.0, 10.0, deg(target_deg), VfhParams(**kw),
                    heading=None if heading is None else deg(heading),
                    previous_direction=None if prev is None else deg(prev))


def test_empty_window_steers_straight_at_the_target():
    far = grid_with((31, 20))          # 5.75 m north: just outside the 10 × 10 m window
    res = step(far, 33.3)
    assert res.status == CLEAR_WINDOW and not res.active
    assert res.direction == pytest.approx(deg(33.3))
    assert res.speed_factor == 1.0
    assert res.valleys == (Valley(0, 72, 72),)


def test_obstacle_dead_ahead_wide_valley_steers_s_max_half_off_the_near_border():
    res = step(grid_with(AHEAD), 0.0)
    assert res.status == VALLEY
    assert res.valleys == (Valley(3, 67, 72),)
    # borders 3 and 69 are both 3 sectors from k_targ = 0: the tie goes to starboard (sector 3);
    # course = sector 3 + s_max/2 = 9 → its centre 47.5°
    assert res.direction == pytest.approx(deg(47.5))
    assert res.chosen_valley == Valley(3, 67, 72)
    assert res.speed_factor == 1.0


def test_near_border_is_the_one_nearest_the_target():
    res = step(grid_with(AHEAD), -2.0)            # k_targ 71: border 69 is 2 away, border 3 is 4
    assert res.direction == pytest.approx(deg(63 * 5 + 2.5 - 360))   # sector 69 − 6 = 63 → −42.5°
    res = step(grid_with(AHEAD), 0.0, s_max=18)  # the §6.2.2 tuning: 9 sectors = 45° off the border
    assert res.direction == pytest.approx(deg(12 * 5 + 2.5))


def test_narrow_valley_is_steered_through_its_middle():
    res = step(grid_with(AHEAD, NE), 7.5)          # k_targ 1 (blocked); free 3..7 and 13..69
    assert set(res.valleys) == {Valley(3, 5, 72), Valley(13, 57, 72)}
    assert res.chosen_valley == Valley(3, 5, 72)   # 2 sectors away; the wide one is 4 away
    assert res.direction == pytest.approx(deg(5 * 5 + 2.5))   # middle sector 5 → 27.5°


def test_target_inside_a_narrow_valley_still_goes_through_the_middle():
    res = step(grid_with(AHEAD, NE), 17.5)         # k_targ 3 is free, but the valley is 5 wide
    assert res.status == VALLEY
    assert res.direction == pytest.approx(deg(27.5))


def test_target_clear_by_s_max_on_both_sides_is_steered_at_directly():
    res = step(grid_with(AHEAD), 180.0)            # 24..48 all free
    assert res.status == TARGET_CLEAR and res.active
    assert res.direction == pytest.approx(math.pi)
    res = step(grid_with(AHEAD), 77.0)             # k_targ 15: sectors 3..27 free, just enough
    assert res.status == TARGET_CLEAR
    assert res.direction == pytest.approx(deg(77.0))
    res = step(grid_with(AHEAD), 72.0)             # k_targ 14 would need sector 2, which is blocked
    assert res.status == VALLEY and res.direction == pytest.approx(deg(47.5))


def test_target_inside_a_wide_valley_but_not_clear_follows_the_obstacle_outline():
    # k_targ 8 and 12 are free but fewer than s_max sectors from the blocked 70..2: the course
    # is s_max/2 off the near border 3 (47.5°) — away from the target at 42.5°, towards it at 62.5°
    assert step(grid_with(AHEAD), 42.5).direction == pytest.approx(deg(47.5))
    res = step(grid_with(AHEAD), 62.5)
    assert res.status == VALLEY and res.direction == pytest.approx(deg(47.5))


def test_surrounded_is_blocked_with_zero_speed_and_held_heading():
    ring = [(r, c) for r in range(10, 30) for c in range(10, 30) if not (19 <= r <= 20 and 19 <= c <= 20)]
    res = step(grid_with(*ring), 0.0, heading=123.0)
    assert res.status == BLOCKED and res.chosen_valley is None and res.valleys == ()
    assert res.speed_factor == 0.0
    assert res.direction == pytest.approx(deg(123.0))
    assert step(grid_with(*ring), 10.0).direction == pytest.approx(deg(10.0))


def test_threshold_and_m_c_decide_whether_a_far_weak_obstacle_blocks():
    # 4.75 m N, 4.25 m E (41.8°, sector 8), d = 6.37 m: a − b·d = 0.986. With M_c = 1 its peak
    # smoothed density 100·0.986·3/5 ≈ 59 < threshold 100, so the target straight at it is clear;
    # with M_c = 100 it is 5916 and blocks sectors 6..10.
    g = grid_with((29, 28))
    soft = step(g, 41.8, m_c=1.0)
    assert soft.status == TARGET_CLEAR and soft.active
    assert soft.histogram.max() == pytest.approx(100 * (10 - 10 / math.sqrt(50) * math.hypot(4.75, 4.25)) * 3 / 5)
    hard = step(g, 41.8, m_c=100.0)
    assert hard.status == VALLEY
    assert hard.free[6:11] == b"\x00" * 5 and hard.free[5] == 1 and hard.free[11] == 1
    assert step(g, 41.8, m_c=1.0, threshold=50.0).status == VALLEY


def test_speed_factor_follows_5_30_and_5_31():
    h = np.zeros(72)
    h[18] = 25.0
    h[19] = 150.0
    assert speed_factor(h, deg(92.0), 100.0) == pytest.approx(0.75)
    assert speed_factor(h, deg(97.0), 100.0) == 0.0                 # h'' = min(h', h_m)
    assert speed_factor(h, deg(97.0), 300.0) == pytest.approx(0.5)
    assert speed_factor(h, deg(10.0), 100.0) == 1.0


def test_speed_factor_in_a_step_uses_the_smoothed_density_ahead():
    # a certainty-2 cell dead ahead with M_c = 1: h*_0 = 4·(a − b·d)·3/5, below the threshold
    g = grid_with(AHEAD, certainty=2)
    res = step(g, 0.0, m_c=1.0, heading=2.0)
    h0 = 4 * (10 - 10 / math.sqrt(50) * math.hypot(3.25, 0.25)) * 3 / 5
    assert res.status == TARGET_CLEAR
    assert res.histogram[0] == pytest.approx(h0)
    assert res.speed_factor == pytest.approx(1 - h0 / 100.0)
    assert step(g, 0.0, m_c=1.0, heading=2.0, h_m=10.0).speed_factor == 0.0


def test_hysteresis_keeps_the_previous_side_on_near_ties():
    g = grid_with(AHEAD)
    # k_targ 71: borders 69 (2 away) and 3 (4 away). Plain VFH takes 69; with hysteresis 2 and a
    # previous course to starboard it stays on the starboard side.
    assert step(g, -2.0).direction == pytest.approx(deg(-42.5))
    assert step(g, -2.0, hysteresis_sectors=2, previous=47.5).direction == pytest.approx(deg(47.5))
    assert step(g, -2.0, hysteresis_sectors=1, previous=47.5).direction == pytest.approx(deg(-42.5))
    assert step(g, -2.0, hysteresis_sectors=2).direction == pytest.approx(deg(-42.5))  # no previous


def test_result_reports_window_and_target():
    res = step(grid_with(AHEAD), 0.0)
    assert res.window.shape == (20, 20) and res.window.sum() == 10
    assert res.window_origin == (10, 10) and res.window_centre == (10.0, 10.0)
    assert res.target_sector == 0 and res.target_direction == 0.0


@pytest.mark.parametrize("kwargs, field", [
    ({"s_max": 0}, "s_max"), ({"s_max": 73}, "s_max"), ({"l": -1}, "l"), ({"l": 2.0}, "l"),
    ({"alpha": deg(7)}, "alpha"), ({"m_c": 0.0}, "m_c"), ({"h_m": -1.0}, "h_m"),
    ({"threshold": float("nan")}, "threshold"), ({"window_cells": 0}, "window_cells"),
    ({"a": 0}, "a"), ({"b": 0.0}, "b"), ({"hysteresis_sectors": -1}, "hysteresis_sectors"),
])
def test_bad_params_are_rejected(kwargs, field):
    with pytest.raises(ValidationError) as e:
        VfhParams(**kwargs)
    assert e.value.field == field


def test_bad_step_inputs_are_rejected():
    g = grid_with(AHEAD)
    for args, field in (((g, float("nan"), 10.0, 0.0), "north"), ((g, 10.0, math.inf, 0.0), "east"),
                        ((g, 10.0, 10.0, "north"), "target_direction"), (("grid", 10.0, 10.0, 0.0), "grid")):
        with pytest.raises(ValidationError) as e:
            vfh_step(*args)
        assert e.value.field == field
    with pytest.raises(ValidationError) as e:
        vfh_step(g, 10.0, 10.0, 0.0, VfhParams(), VfhParams(window_cells=30).geometry(0.5))
    assert e.value.field == "geometry"
    with pytest.raises(ValidationError) as e:
        vfh_step(g, 10.0, 10.0, 0.0, heading=float("nan"))
    assert e.value.field == "heading"


def fly(cells, start, target, params, dt=0.5, speed=0.3, tau=2.0, max_steps=3000):
    """Kinematic run: first-order heading lag standing in for the heading reference model."""
    grid = CertaintyGrid(cells)
    geo = params.geometry(grid.cell_size)
    n, e = start
    psi = math.atan2(target[1] - e, target[0] - n)
    prev, closest = None, math.inf
    for i in range(max_steps):
        if math.hypot(target[0] - n, target[1] - e) < 0.5:   # §6.1.2 acceptance radius
            return i * dt, closest
        chi_t = math.atan2(target[1] - e, target[0] - n)
        r = vfh_step(grid, n, e, chi_t, params, geo, heading=psi, previous_direction=prev)
        prev = r.direction
        psi += math.remainder(r.direction - psi, 2 * math.pi) * dt / tau
        u = speed * r.speed_factor
        n, e = n + u * dt * math.cos(psi), e + u * dt * math.sin(psi)
        closest = min(closest, grid.distance_to_occupied(n, e))
    return None, closest


def wall_map():
    cells = np.zeros((80, 80), np.uint8)
    cells[38:42, 30:50] = 10          # 2 m thick, 10 m wide wall across north 19..21, east 15..25
    return cells


def test_flying_round_a_wall_reaches_the_target_and_larger_s_max_keeps_more_distance():
    t12, d12 = fly(wall_map(), (5.0, 18.0), (35.0, 18.0), VfhParams(s_max=12))
    t18, d18 = fly(wall_map(), (5.0, 18.0), (35.0, 18.0), VfhParams(s_max=18))
    assert t12 is not None and t18 is not None
    assert d12 > 0.5 and d18 > d12 + 0.5         # §6.2.2: s_max 18 keeps the obstacle farther off


def test_head_on_symmetric_wall_needs_hysteresis():
    # Dead centre on a symmetric wall, k_targ wobbles between sectors 0 and 71 and plain VFH
    # flips side every step; two sectors of hysteresis commit to one side.
    t, d = fly(wall_map(), (5.0, 20.2), (35.0, 20.2), VfhParams(s_max=18, m_c=1.0, hysteresis_sectors=2))
    assert t is not None and d > 1.0
