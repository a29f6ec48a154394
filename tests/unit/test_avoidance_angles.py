"""Angle conventions: NED, directions from north towards east, wrapped to (−π, π]."""

import math

import pytest

from core.avoidance.angles import (angle_diff, direction_to, sector_centre, sector_count, sector_distance,
                                   sector_of, wrap_angle)
from core.errors import ValidationError


def test_wrap_angle_range_is_half_open_at_minus_pi():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(1.5 * math.pi) == pytest.approx(-0.5 * math.pi)
    assert wrap_angle(-2.5 * math.pi) == pytest.approx(-0.5 * math.pi)
    assert wrap_angle(0.3 + 8 * math.pi) == pytest.approx(0.3)


def test_direction_to_is_atan2_east_north():
    assert direction_to(0, 0, 1, 0) == pytest.approx(0.0)              # north
    assert direction_to(0, 0, 0, 1) == pytest.approx(math.pi / 2)      # east
    assert direction_to(0, 0, -1, 0) == pytest.approx(math.pi)         # south
    assert direction_to(0, 0, 0, -1) == pytest.approx(-math.pi / 2)    # west
    assert direction_to(2, 3, 3, 4) == pytest.approx(math.pi / 4)


def test_direction_to_rejects_coincident_and_nan():
    with pytest.raises(ValidationError) as e:
        direction_to(1, 1, 1, 1)
    assert e.value.field == "target"
    with pytest.raises(ValidationError) as e:
        direction_to(float("nan"), 0, 1, 1)
    assert e.value.field == "north"


def test_angle_diff_sign_is_clockwise_positive():
    assert angle_diff(math.radians(10), math.radians(350)) == pytest.approx(math.radians(20))
    assert angle_diff(math.radians(350), math.radians(10)) == pytest.approx(math.radians(-20))


def test_sectors_count_clockwise_from_north():
    assert sector_count(math.radians(5)) == 72
    assert sector_of(0.0, 72) == 0
    assert sector_of(math.radians(4.99), 72) == 0
    assert sector_of(math.radians(5.0), 72) == 1          # a border belongs to the sector it starts
    assert sector_of(math.radians(90.0), 72) == 18        # due east
    assert sector_of(math.radians(-0.1), 72) == 71        # just west of north
    assert sector_of(math.radians(-90.0), 72) == 54       # due west
    assert sector_centre(0, 72) == pytest.approx(math.radians(2.5))
    assert sector_centre(71, 72) == pytest.approx(math.radians(-2.5))
    assert sector_distance(1, 70, 72) == 3


def test_sector_count_rejects_alpha_that_does_not_divide_the_circle():
    with pytest.raises(ValidationError) as e:
        sector_count(math.radians(7))
    assert e.value.field == "alpha"
    with pytest.raises(ValidationError):
        sector_count(0.0)
