"""Global planner (§5.4, Fig. 5.8): inflation, A*, line-of-sight pruning, no-path reasons."""

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from core.avoidance.grid import CertaintyGrid
from core.avoidance.planner import astar, inflate, line_clear, plan_path, prune
from core.errors import ValidationError

SERPENT = [          # rows listed north (top) to south; S start, G goal; 1 m cells
    "G....",
    "####.",
    ".....",
    ".####",
    "S....",
]


def grid_from(rows, cell_size=1.0):
    cells = np.array([[10 if ch == "#" else 0 for ch in row] for row in reversed(rows)], np.uint8)
    return CertaintyGrid(cells, cell_size=cell_size)


def test_inflation_blocks_cells_within_the_radius():
    g = CertaintyGrid.empty(11, 11).set_cells([(5, 5)])
    assert inflate(g, 0.0).sum() == 1
    assert inflate(g, 1.0).sum() == 13          # 0.5 m cells: centres within 2 cells, i² + j² ≤ 4
    assert inflate(g, 0.74).sum() == 9          # i² + j² ≤ 2.19
    b = inflate(g, 1.0)
    assert b[5, 7] and b[7, 5] and not b[7, 6] and not b[5, 8]
    with pytest.raises(ValidationError) as e:
        inflate(g, -1.0)
    assert e.value.field == "safety_radius"


def test_serpentine_maze_has_the_known_shortest_length():
    g = grid_from(SERPENT)
    res = plan_path(g, (0.5, 0.5), (4.5, 0.5), 0.0)
    assert res.found and res.reason == ""
    # no diagonal can cut a wall corner, so it is 12 orthogonal steps of 1 m
    assert res.length == pytest.approx(12.0)
    assert res.cells[0] == (0, 0) and res.cells[-1] == (4, 0) and len(res.cells) == 13
    assert res.waypoints[0] == (0.5, 0.5) and res.waypoints[-1] == (4.5, 0.5)
    assert grid_from(SERPENT, 0.5).cell_size == 0.5
    assert plan_path(grid_from(SERPENT, 0.5), (0.25, 0.25), (2.25, 0.25), 0.0).length == pytest.approx(6.0)


def test_open_field_diagonal_and_pruning_to_two_waypoints():
    g = CertaintyGrid.empty(5, 5, cell_size=1.0)
    res = plan_path(g, (0.5, 0.5), (4.5, 4.5), 0.0)
    assert res.length == pytest.approx(4 * math.sqrt(2))
    assert res.waypoints == ((0.5, 0.5), (4.5, 4.5))
    res = plan_path(g, (0.5, 0.5), (4.5, 2.5), 0.0)
    assert res.length == pytest.approx(2 * math.sqrt(2) + 2)
    assert res.waypoints == ((0.5, 0.5), (4.5, 2.5))
    assert res.waypoint_length == pytest.approx(math.hypot(4, 2))


def test_pruned_waypoints_go_round_a_block():
    g = grid_from([
        "......",
        "......",
        "..##..",
        "..##..",
        "......",
        "......",
    ])
    res = plan_path(g, (0.5, 2.5), (5.5, 2.5), 0.0)     # straight north is blocked by the square
    assert res.found and len(res.waypoints) >= 3
    assert res.waypoint_length <= res.length + 1e-9
    blocked = inflate(g, 0.0)
    for a, b in zip(res.waypoints, res.waypoints[1:]):
        assert line_clear(blocked, g.world_to_cell(*a), g.world_to_cell(*b))


def graph_length(blocked, start, goal):
    """Independent check: Dijkstra over the same 8-connected, no-corner-cutting graph."""
    rows, cols = blocked.shape
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            if blocked[r, c]:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if (dr or dc) and 0 <= rr < rows and 0 <= cc < cols and not blocked[rr, cc]:
                        if dr and dc and (blocked[r + dr, c] or blocked[r, c + dc]):
                            continue
                        src.append(r * cols + c)
                        dst.append(rr * cols + cc)
                        w.append(math.hypot(dr, dc))
    m = coo_matrix((w, (src, dst)), shape=(rows * cols, rows * cols)).tocsr()
    return dijkstra(m, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]]


@pytest.mark.parametrize("seed", range(6))
def test_astar_length_equals_dijkstra_and_path_avoids_inflated_cells(seed):
    rng = np.random.default_rng(seed)
    cells = (rng.random((30, 30)) < 0.06).astype(np.uint8) * 10
    cells[0:3, 0:3] = 0
    cells[-3:, -3:] = 0
    g = CertaintyGrid(cells)
    blocked = inflate(g, 0.5)
    blocked[0, 0] = blocked[-1, -1] = False
    path, length = astar(blocked, (0, 0), (29, 29), 0.5)
    expected = graph_length(blocked, (0, 0), (29, 29)) * 0.5
    if math.isinf(expected):
        assert path is None
        return
    assert length == pytest.approx(expected)
    for (r0, c0), (r1, c1) in zip(path, path[1:]):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1
    assert not any(blocked[r, c] for r, c in path)
    kept = prune(blocked, path)
    for a, b in zip(kept, kept[1:]):
        # sample the segment densely: every point must lie in a free cell
        for t in np.linspace(0.0, 1.0, 400):
            rr = a[0] + 0.5 + t * (b[0] - a[0])
            cc = a[1] + 0.5 + t * (b[1] - a[1])
            assert not blocked[int(math.floor(rr)), int(math.floor(cc))]


def test_plan_path_keeps_the_safety_radius():
    rng = np.random.default_rng(42)
    cells = (rng.random((60, 60)) < 0.02).astype(np.uint8) * 10
    g = CertaintyGrid(cells)
    blocked = inflate(g, 1.0)
    free = np.argwhere(~blocked)
    start, goal = free[0], free[-1]
    res = plan_path(g, g.cell_centre(*start), g.cell_centre(*goal), 1.0)
    assert res.found
    assert not any(blocked[r, c] for r, c in res.cells)
    occ = np.argwhere(g.occupied())
    for n, e in res.waypoints:
        centres = np.column_stack([(occ[:, 0] + 0.5) * 0.5, (occ[:, 1] + 0.5) * 0.5])
        assert np.hypot(centres[:, 0] - n, centres[:, 1] - e).min() > 1.0


def test_line_of_sight_through_a_corner_counts_both_side_cells():
    blocked = np.zeros((3, 3), bool)
    blocked[1, 0] = True
    assert not line_clear(blocked, (0, 0), (1, 1))      # the diagonal would cut the corner of (1, 0)
    assert not line_clear(blocked, (0, 0), (2, 2))      # ... and so does the longer one through (1, 1)
    assert line_clear(blocked, (0, 1), (2, 2))
    assert line_clear(np.zeros((3, 3), bool), (0, 0), (2, 2))
    blocked = np.zeros((5, 5), bool)
    blocked[2, 3] = True
    assert line_clear(blocked, (0, 0), (4, 2))                   # passes west of the block
    assert not line_clear(blocked, (0, 1), (4, 4))


def test_no_path_cases_return_a_reason():
    g = grid_from(["..#..", "..#..", "..#..", "..#..", "..#.."])
    res = plan_path(g, (0.5, 0.5), (0.5, 4.5), 0.0)
    assert not res.found and res.cells is None and res.waypoints is None
    assert "cannot be reached" in res.reason
    res = plan_path(g, (2.5, 2.5), (0.5, 4.5), 0.0)
    assert not res.found and res.reason.startswith("start cell (2, 2) is inside an obstacle")
    res = plan_path(g, (0.5, 0.5), (0.5, 3.5), 1.0)
    assert not res.found and res.reason.startswith("goal cell (0, 3)") and "1 m safety margin" in res.reason


def test_bad_planner_input_is_rejected():
    g = CertaintyGrid.empty(4, 4)
    for start, field in (((10.0, 0.5), "start"), ((0.5,), "start"), ((float("nan"), 0.5), "start[0]")):
        with pytest.raises(ValidationError) as e:
            plan_path(g, start, (1.0, 1.0), 0.0)
        assert e.value.field == field
    with pytest.raises(ValidationError) as e:
        plan_path(g, (0.5, 0.5), (1.0, -1.0), 0.0)
    assert e.value.field == "goal"
    with pytest.raises(ValidationError) as e:
        plan_path(g, (0.5, 0.5), (1.0, 1.0), 0.0, blocked=np.zeros((3, 3), bool))
    assert e.value.field == "blocked"
    with pytest.raises(ValidationError) as e:
        plan_path("map", (0.5, 0.5), (1.0, 1.0), 0.0)
    assert e.value.field == "grid"
