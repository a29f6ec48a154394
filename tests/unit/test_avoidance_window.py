"""Active window geometry (5.23–5.26) and placement around the vehicle."""

import math

import numpy as np
import pytest

from core.avoidance.grid import CertaintyGrid
from core.avoidance.window import default_d_max, extract_window, window_centre, window_geometry, window_origin
from core.errors import ValidationError

ALPHA = math.radians(5.0)


def test_thesis_window_d_max_and_b():
    g = window_geometry(20, 0.5, ALPHA, 10.0)
    assert g.d_max == pytest.approx(math.sqrt(5 ** 2 + 5 ** 2))     # 7.07 m, not the misprinted √2·50
    assert g.b == pytest.approx(10.0 / math.sqrt(50.0))
    assert g.n_sectors == 72
    # farthest cell centre is at 4.75·√2: a − b·d = 10·(1 − 0.95) = 0.5; nearest at 0.25·√2
    assert g.factor.min() == pytest.approx(0.5)
    assert g.factor.max() == pytest.approx(10.0 - 10.0 * 0.25 / 5.0)
    assert g.distance.min() == pytest.approx(0.25 * math.sqrt(2))


def test_cell_geometry_matches_eq_5_23():
    g = window_geometry(20, 0.5, ALPHA, 10.0)
    # window cell (row 16, col 13) sits (16 + ½ − 10)·0.5 = 3.25 m north, 1.75 m east of the vehicle
    beta = math.atan2(1.75, 3.25)
    d = math.hypot(3.25, 1.75)
    assert g.beta[16, 13] == pytest.approx(beta)
    assert g.distance[16, 13] == pytest.approx(d)
    assert g.sector[16 * 20 + 13] == int(math.degrees(beta) // 5) == 5
    assert g.factor[16 * 20 + 13] == pytest.approx(10.0 - 10.0 / math.sqrt(50) * d)
    # south-west of the vehicle: β is taken in [0, 2π)
    assert g.sector[0] == int(225 // 5) == 45


def test_geometry_is_cached_and_validated():
    assert window_geometry(20, 0.5, ALPHA, 10.0) is window_geometry(20, 0.5, ALPHA, 10.0)
    for kwargs, field in (({"window_cells": 0}, "window_cells"), ({"cell_size": -1.0}, "cell_size"),
                          ({"a": 0.0}, "a"), ({"b": -1.0}, "b"), ({"alpha": math.radians(7)}, "alpha")):
        args = {"window_cells": 20, "cell_size": 0.5, "alpha": ALPHA, "a": 10.0} | kwargs
        with pytest.raises(ValidationError) as e:
            window_geometry(**args)
        assert e.value.field == field


def test_user_b_clips_negative_weights():
    g = window_geometry(20, 0.5, ALPHA, 10.0, b=3.0)        # a − b·d < 0 beyond 3.33 m
    assert g.factor.min() == 0.0
    assert g.factor[g.distance.reshape(-1) > 10.0 / 3.0].max() == 0.0


def test_even_window_is_centred_on_the_nearest_grid_vertex():
    grid = CertaintyGrid.empty(40, 40)
    assert window_origin(grid, 10.1, 9.8, 20) == (10, 10)       # vertex (10, 10) → rows 10..29
    assert window_origin(grid, 10.3, 10.3, 20) == (11, 11)      # vertex (10.5, 10.5)
    assert window_centre(grid, 11, 11, 20) == (10.5, 10.5)


def test_odd_window_is_centred_on_the_vehicle_cell_which_gets_no_weight():
    grid = CertaintyGrid.empty(40, 40)
    r0, c0 = window_origin(grid, 10.1, 9.8, 21)
    assert (r0 + 10, c0 + 10) == grid.world_to_cell(10.1, 9.8)
    g = window_geometry(21, 0.5, ALPHA, 10.0)
    assert g.distance[10, 10] == 0.0 and g.factor[10 * 21 + 10] == 0.0
    assert g.d_max == pytest.approx(default_d_max(21, 0.5)) == pytest.approx(21 * 0.5 / math.sqrt(2))


def test_window_beyond_the_map_reads_free():
    cells = np.arange(25, dtype=np.uint8).reshape(5, 5) % 11
    grid = CertaintyGrid(cells)
    win = extract_window(grid, -2, 3, 4)
    assert win.shape == (4, 4)
    expected = np.zeros((4, 4), np.uint8)
    expected[2:4, 0:2] = cells[0:2, 3:5]
    assert (win == expected).all()
    assert extract_window(grid, 10, 10, 4).sum() == 0
    assert extract_window(grid, 1, 1, 3).base is not None          # inside: a view, no copy


def test_nearest_in_sector():
    g = window_geometry(20, 0.5, ALPHA, 10.0)
    win = np.zeros((20, 20), np.uint8)
    win[16, 13] = 4      # sector 5 at 3.69 m
    win[18, 14] = 9      # 4.25 m north, 2.25 m east: 27.9° → also sector 5, farther
    d, idx = g.nearest_in_sector(win, 5)
    assert idx == 16 * 20 + 13 and d == pytest.approx(math.hypot(3.25, 1.75))
    d, idx = g.nearest_in_sector(win, 5, min_certainty=5)
    assert idx == 18 * 20 + 14
    assert g.nearest_in_sector(win, 6) == (math.inf, -1)
