"""Polar histogram (5.24, 5.27, 6.9) and smoothing (5.28)."""

import math

import numpy as np
import pytest

from core.avoidance.grid import CertaintyGrid
from core.avoidance.histogram import polar_histogram, smooth_histogram, smoothing_weights
from core.avoidance.vfh import VfhParams, vfh_step
from core.avoidance.window import window_geometry
from core.errors import ValidationError

ALPHA = math.radians(5.0)
D_MAX = math.sqrt(50.0)


def vehicle_grid(cells_at):
    """A 40 × 40 grid (20 × 20 m) with the vehicle at the vertex (10, 10): window rows/cols 10..29."""
    cells = np.zeros((40, 40), np.uint8)
    for (r, c), v in cells_at.items():
        cells[r, c] = v
    return CertaintyGrid(cells)


@pytest.mark.parametrize("cell, certainty, m_c", [((26, 23), 7, 100.0), ((15, 10), 10, 1.0), ((29, 29), 1, 100.0)])
def test_single_cell_lands_in_its_sector_with_eq_6_9_weight(cell, certainty, m_c):
    r, c = cell
    dn, de = (r - 20 + 0.5) * 0.5, (c - 20 + 0.5) * 0.5     # offset of the cell centre from (10, 10)
    beta = math.atan2(de, dn) % (2 * math.pi)
    d = math.hypot(dn, de)
    expected = m_c * certainty ** 2 * (10.0 - 10.0 / D_MAX * d)
    res = vfh_step(vehicle_grid({cell: certainty}), 10.0, 10.0, 0.0, VfhParams(m_c=m_c))
    k = int(math.floor(math.degrees(beta) / 5.0))
    assert res.raw_histogram[k] == pytest.approx(expected)
    assert res.raw_histogram.sum() == pytest.approx(expected)
    assert res.active


def test_the_known_offsets_give_the_sectors_by_hand():
    # (26, 23): 3.25 m N, 1.75 m E → 28.3° → sector 5; (15, 10): 2.25 m S, 4.75 m W → 244.7° → sector 48
    res = vfh_step(vehicle_grid({(26, 23): 7, (15, 10): 10}), 10.0, 10.0, 0.0)
    assert np.flatnonzero(res.raw_histogram).tolist() == [5, 48]


def test_smoothing_weights_are_the_triangle_of_5_28():
    assert smoothing_weights(2).tolist() == pytest.approx([1 / 5, 2 / 5, 3 / 5, 2 / 5, 1 / 5])
    assert smoothing_weights(1).tolist() == pytest.approx([1 / 3, 2 / 3, 1 / 3])
    assert smoothing_weights(0).tolist() == [1.0]
    with pytest.raises(ValidationError) as e:
        smoothing_weights(-1)
    assert e.value.field == "l"


def test_smoothing_an_impulse_wraps_round_the_circle():
    h = np.zeros(72)
    h[0] = 5.0
    s = smooth_histogram(h, 2)
    assert s[[70, 71, 0, 1, 2]].tolist() == pytest.approx([1.0, 2.0, 3.0, 2.0, 1.0])
    assert s.sum() == pytest.approx(5.0 * 9 / 5)
    assert np.count_nonzero(s) == 5
    h = np.zeros(72)
    h[40] = 3.0
    assert smooth_histogram(h, 1)[[39, 40, 41]].tolist() == pytest.approx([1.0, 2.0, 1.0])


def test_rotating_the_map_by_90_degrees_shifts_the_histogram_by_18_sectors():
    rng = np.random.default_rng(11)
    cells = np.where(rng.random((40, 40)) < 0.15, rng.integers(1, 11, (40, 40)), 0).astype(np.uint8)
    # np.rot90 maps the cell at offset (n, e) from the array centre to (−e, n): β → β + 90°.
    a = vfh_step(CertaintyGrid(cells), 10.0, 10.0, 0.0)
    b = vfh_step(CertaintyGrid(np.rot90(cells)), 10.0, 10.0, 0.0)
    assert a.raw_histogram.sum() > 0
    np.testing.assert_allclose(b.raw_histogram, np.roll(a.raw_histogram, 18), rtol=1e-12)
    np.testing.assert_allclose(b.histogram, np.roll(a.histogram, 18), rtol=1e-12)


def test_polar_histogram_direct_call_matches_bincount_by_hand():
    geo = window_geometry(20, 0.5, ALPHA, 10.0)
    win = np.zeros((20, 20), np.uint8)
    win[16, 13] = 2
    win[16, 14] = 3            # 3.25 N, 2.25 E → 34.7° → sector 6
    h = polar_histogram(win, geo, 10.0)
    f1 = 10 - 10 / D_MAX * math.hypot(3.25, 1.75)
    f2 = 10 - 10 / D_MAX * math.hypot(3.25, 2.25)
    assert h[5] == pytest.approx(10 * 4 * f1) and h[6] == pytest.approx(10 * 9 * f2)
    assert h.sum() == pytest.approx(10 * (4 * f1 + 9 * f2))
