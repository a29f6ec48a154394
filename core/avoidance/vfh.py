"""One step of the Vector Field Histogram as implemented for Minerva (thesis §5.3.3, §6.1.2).

``vfh_step`` is pure: grid + position + target direction in, steering direction and speed
factor out, with everything needed to draw the histogram and explain the choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from core.avoidance.angles import sector_count, sector_of, wrap_angle
from core.avoidance.grid import CertaintyGrid
from core.avoidance.histogram import polar_histogram, smooth_histogram
from core.avoidance.valleys import Valley, find_valleys, free_sectors, sector_direction, steer, target_clear
from core.avoidance.window import (MAX_WINDOW_CELLS, WindowGeometry, extract_window, window_centre,
                                   window_geometry, window_origin)
from core.errors import ValidationError, require_finite

# Status of a step, in the order vfh_step tests them.
CLEAR_WINDOW = "clear_window"  # extension 1: no obstacle in the window → straight at the target
TARGET_CLEAR = "target_clear"  # extension 2: s_max free sectors each side of the target
VALLEY = "valley"              # ordinary VFH: steer through the chosen valley (5.29)
BLOCKED = "blocked"            # no candidate valley at all: hold course, speed 0


def _positive(name: str, value: float) -> float:
    v = require_finite(name, value)
    if v <= 0.0:
        raise ValidationError(name, f"must be > 0, got {value!r}")
    return v


def _count(name: str, value: int, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValidationError(name, f"must be an integer {low}..{high}, got {value!r}")
    return value


@dataclass(frozen=True)
class VfhParams:
    """VFH tuning, defaults from §6.1.2 (eqs. 6.1–6.9).

    ``threshold`` is not given in the thesis. It defaults to h_m: a sector whose smoothed
    density would stop the vehicle under the speed law (5.30–5.31) must not be a candidate for
    travel, and with threshold = h_m every candidate direction keeps a non-zero speed, which is
    what §5.3.3 claims for the law. With M_c = 100 any cell of certainty ≥ 2 anywhere in the
    window (and certainty 1 within ≈ 5.9 m) then blocks its sector; with M_c = 1 (§6.2.5, dense
    maps) distant or uncertain cells fall below it, so valleys open up as the thesis describes.
    """

    alpha: float = math.radians(5.0)  # (6.1) sector width, rad → 72 sectors
    window_cells: int = 20            # §6.1.1: 20 × 20 cells = 10 × 10 m at 0.5 m
    a: float = 10.0                   # (6.3)
    b: float | None = None            # (6.4): None → a/d_max, so a − b·d_max = 0 (5.25)
    s_max: int = 12                   # (6.5); the thesis uses 18 from §6.2.2 on
    l: int = 2                        # (6.6) smoothing half-width
    h_m: float = 100.0                # (6.7) density that stops the vehicle (5.30–5.31)
    m_c: float = 100.0                # (6.9) certainty gain; 1 for dense maps (§6.2.5)
    threshold: float = 100.0          # candidate-valley threshold (see class docstring)
    hysteresis_sectors: int = 0       # not in the thesis: see valleys.steer; 0 = thesis behaviour

    def __post_init__(self) -> None:
        n = sector_count(self.alpha)
        _count("window_cells", self.window_cells, 1, MAX_WINDOW_CELLS)
        _positive("a", self.a)
        if self.b is not None:
            _positive("b", self.b)
        _count("s_max", self.s_max, 1, n)
        _count("l", self.l, 0, (n - 1) // 2)
        _positive("h_m", self.h_m)
        _positive("m_c", self.m_c)
        _positive("threshold", self.threshold)
        _count("hysteresis_sectors", self.hysteresis_sectors, 0, n)

    @property
    def n_sectors(self) -> int:
        return round(2.0 * math.pi / self.alpha)

    def geometry(self, cell_size: float) -> WindowGeometry:
        """The cached window geometry for these parameters and a grid's cell size."""
        return _geometry_for(self, cell_size)


@lru_cache(maxsize=32)
def _geometry_for(params: VfhParams, cell_size: float) -> WindowGeometry:
    # Keyed on the (hashable, frozen) params so a step skips window_geometry's validation.
    return window_geometry(params.window_cells, cell_size, params.alpha, params.a, params.b)


DEFAULT_PARAMS = VfhParams()


@dataclass(frozen=True, eq=False)
class VfhResult:
    """Outcome of one VFH update; histograms are per sector, sector 0 = [0, α) from north."""

    direction: float              # desired course χ_d, rad in (−π, π]
    speed_factor: float           # U'/U_max of (5.30), in [0, 1]
    status: str                   # CLEAR_WINDOW | TARGET_CLEAR | VALLEY | BLOCKED
    active: bool                  # the window holds at least one cell with certainty > 0
    target_direction: float       # the target direction given, wrapped to (−π, π]
    target_sector: int            # k_targ
    histogram: np.ndarray         # smoothed h*_k (5.28)
    raw_histogram: np.ndarray     # h_k (5.27)
    free: bytes                   # per sector 1 if h* < threshold (a candidate), else 0
    chosen_valley: Valley | None  # the valley steered through (None unless status is VALLEY)
    window: np.ndarray            # w × w certainties of the active window (rows south → north)
    window_origin: tuple[int, int]      # grid (row, col) of the window's south-west cell
    window_centre: tuple[float, float]  # reference point (snapped vehicle position), m

    @cached_property
    def valleys(self) -> tuple[Valley, ...]:
        """All candidate valleys; found on demand since the steering needs only the chosen one."""
        return find_valleys(self.free)


def _finite(name: str, value: float) -> float:
    # Fast path for the plain floats a control loop passes; anything else gets the full check.
    if type(value) is float and math.isfinite(value):
        return value
    return require_finite(name, value)


def speed_factor(h_smoothed: np.ndarray, direction: float, h_m: float) -> float:
    """U'/U_max = 1 − h''_c/h_m with h''_c = min(h'_c, h_m), eqs. (5.30)–(5.31).

    h'_c is the smoothed density of the sector containing ``direction``. The law gives 0 once
    h'_c ≥ h_m: the min only keeps the speed from going negative.
    """
    h_c = float(h_smoothed[sector_of(direction, h_smoothed.shape[0])])
    return 1.0 - min(h_c, h_m) / h_m


def vfh_step(grid: CertaintyGrid, north: float, east: float, target_direction: float,
             params: VfhParams = DEFAULT_PARAMS, geometry: WindowGeometry | None = None,
             heading: float | None = None, previous_direction: float | None = None) -> VfhResult:
    """Steering direction and speed factor for a vehicle at (north, east) aiming at
    ``target_direction`` (rad from north towards east, eq. 5.32).

    ``heading`` is the current direction of travel used for the speed law (h'_c in 5.30);
    when None the new steering direction is used. ``previous_direction`` (the last step's
    direction) only matters with ``params.hysteresis_sectors`` > 0. Order of decisions:
    1. no obstacle in the window → straight at the target (thesis extension 1, §6.1.2);
    2. s_max sectors free on both sides of the target → straight at the target (extension 2);
    3. otherwise the valley nearest the target, steered by (5.29) with the s_max rule;
    4. no candidate valley → BLOCKED: hold ``heading`` (or the target direction), speed 0.
    """
    if not isinstance(grid, CertaintyGrid):
        raise ValidationError("grid", f"must be a CertaintyGrid, got {type(grid).__name__}")
    north = _finite("north", north)
    east = _finite("east", east)
    target_direction = wrap_angle(_finite("target_direction", target_direction))
    if heading is not None:
        heading = wrap_angle(_finite("heading", heading))
    if previous_direction is not None:
        previous_direction = _finite("previous_direction", previous_direction)
    if geometry is None:
        geometry = params.geometry(grid.cell_size)
    elif (geometry.window_cells != params.window_cells or geometry.cell_size != grid.cell_size
          or geometry.n_sectors != params.n_sectors or geometry.a != params.a
          or (params.b is not None and geometry.b != params.b)):
        raise ValidationError("geometry", f"was built for a {geometry.window_cells}-cell window of "
                              f"{geometry.cell_size} m cells, {geometry.n_sectors} sectors, a = {geometry.a:g}, "
                              f"b = {geometry.b:g}; it does not match these params and this grid")
    n = geometry.n_sectors
    w = geometry.window_cells
    row0, col0 = window_origin(grid, north, east, w)
    window = extract_window(grid, row0, col0, w)
    centre = window_centre(grid, row0, col0, w)
    k_targ = sector_of(target_direction, n)

    if not np.count_nonzero(window):  # cheaper than .any() on a strided view
        zeros = np.zeros(n)
        return VfhResult(target_direction, 1.0, CLEAR_WINDOW, False, target_direction, k_targ,
                         zeros, zeros, b"\x01" * n, None, window, (row0, col0), centre)

    raw = polar_histogram(window, geometry, params.m_c)
    smoothed = smooth_histogram(raw, params.l)
    free = free_sectors(smoothed, params.threshold)
    chosen = None
    if target_clear(free, k_targ, params.s_max):
        status, direction = TARGET_CLEAR, target_direction
    else:
        choice = steer(free, k_targ, params.s_max, params.hysteresis_sectors, previous_direction)
        if choice is None:
            status = BLOCKED
            direction = heading if heading is not None else target_direction
        else:
            status, chosen = VALLEY, choice.valley
            direction = sector_direction(choice.sector, n)
    if status == BLOCKED:
        factor = 0.0
    else:
        factor = speed_factor(smoothed, direction if heading is None else heading, params.h_m)
    return VfhResult(direction, factor, status, True, target_direction, k_targ,
                     smoothed, raw, free, chosen, window, (row0, col0), centre)
