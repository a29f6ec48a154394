"""Valley search and steering rule on hand-made free/blocked flags (sectors of 5°, n = 72)."""

import math

from core.avoidance.valleys import Valley, find_valleys, steer, target_clear, valley_at

N = 72


def flags(free_ranges):
    """Flags with the given inclusive (start, end) ranges free; ranges may wrap past 71."""
    f = [False] * N
    for a, b in free_ranges:
        k = a
        while True:
            f[k % N] = True
            if k % N == b:
                break
            k += 1
    return f


def test_valleys_wrap_round_north():
    f = flags([(70, 1), (10, 20)])
    assert find_valleys(f) == (Valley(10, 11, N), Valley(70, 4, N))
    v = valley_at(f, 0)
    assert v == Valley(70, 4, N) and v.end == 1 and v.contains(71) and not v.contains(2)
    assert valley_at(f, 5) is None
    assert v.gap_to(5) == 4 and v.gap_to(66) == 4 and v.gap_to(0) == 0


def test_all_free_and_none_free():
    assert find_valleys([True] * N) == (Valley(0, N, N),)
    assert find_valleys([True] * N)[0].full_circle
    assert find_valleys([False] * N) == ()
    assert steer([False] * N, 0, 12) is None


def test_single_blocked_sector_leaves_one_valley():
    f = [True] * N
    f[30] = False
    assert find_valleys(f) == (Valley(31, 71, N),)


def test_target_clear_needs_s_max_free_each_side_including_across_north():
    f = flags([(60, 12)])                         # 60..71, 0..12 free: 25 sectors
    assert target_clear(f, 0, 12)                 # needs 60..12 exactly
    assert not target_clear(f, 1, 12)             # needs 61..13
    assert not target_clear(f, 71, 12)            # needs 59..11
    assert target_clear(f, 71, 11)
    assert target_clear([True] * N, 5, 40)        # 2·s_max + 1 > n: only an all-free circle is clear
    assert not target_clear(flags([(0, 70)]), 35, 40)


def test_steer_wide_valley_outside_target():
    f = flags([(20, 50)])
    s = steer(f, 10, 12)                          # nearest border 20, 10 sectors away
    assert s.valley == Valley(20, 31, N) and s.gap == 10 and s.sector == 26.0
    s = steer(f, 60, 12)                          # nearest border 50, steer back into the valley
    assert s.sector == 44.0


def test_steer_narrow_valley_goes_through_the_middle():
    f = flags([(20, 27), (40, 70)])
    s = steer(f, 10, 12)                          # 8-sector valley: middle of 20..27
    assert s.valley == Valley(20, 8, N) and s.sector == 23.5
    f = flags([(20, 32)])                         # 13 sectors > s_max: wide
    assert steer(f, 10, 12).sector == 26.0
    f = flags([(20, 31)])                         # exactly s_max: narrow
    assert steer(f, 10, 12).sector == 25.5


def test_nearest_valley_wins_and_ties_go_clockwise():
    f = flags([(5, 30), (40, 70)])                # target 2: valley 5.. is 3 away, ..70 is 4 away
    assert steer(f, 2, 12).valley == Valley(5, 26, N)
    f = flags([(6, 30), (40, 70)])                # 4 and 4: clockwise (starboard) wins
    assert steer(f, 2, 12).valley == Valley(6, 25, N)
    assert steer(f, 2, 12).sector == 12.0


def test_target_inside_wide_valley_uses_its_nearest_border():
    f = flags([(10, 60)])
    assert steer(f, 14, 12).sector == 16.0        # 4 from border 10 → 10 + 6
    assert steer(f, 20, 12).sector == 16.0        # 10 from border 10 → still 10 + 6 (outline following)
    assert steer(f, 57, 12).sector == 54.0        # border 60 nearer → 60 − 6


def test_hysteresis_uses_previous_course_only_on_near_ties():
    f = flags([(5, 30), (40, 69)])                # from target 1: 4 clockwise, 4 counter-clockwise
    prev_port = math.radians(63 * 5 + 2.5)
    assert steer(f, 1, 12).sector == 11.0
    assert steer(f, 1, 12, hysteresis=1, previous=prev_port).sector == 63.0
    f = flags([(8, 30), (40, 69)])                # 7 vs 4: outside a hysteresis of 2
    assert steer(f, 1, 12, hysteresis=2, previous=math.radians(60.0)).sector == 63.0
    assert steer(f, 1, 12, hysteresis=2, previous=math.radians(70.0)).sector == 63.0
    assert steer(f, 1, 12, hysteresis=3, previous=math.radians(70.0)).sector == 14.0


def test_flags_may_be_bytes_lists_or_arrays():
    import numpy as np
    f = flags([(3, 9)])
    assert find_valleys(bytes(f)) == find_valleys(f) == find_valleys(np.array(f)) == (Valley(3, 7, N),)
