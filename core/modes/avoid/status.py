"""What the avoidance system tells telemetry (``state.guidance.avoidance``) and the HMI, per step.

Built from the navigator's last (immutable) VFH result and supervisor status, only when asked:
lock-step scenarios that never publish pay nothing. Angles for operators in degrees (``_deg``),
from north towards east; the histogram is per sector, sector k = [k·α, (k+1)·α).
"""

from __future__ import annotations

import math

import numpy as np

from core.modes.avoid.navigator import Navigator


def _deg(x: float | None) -> float | None:
    return None if x is None else round(math.degrees(x), 2)


def _pair(p) -> list[float] | None:
    return None if p is None else [round(float(p[0]), 3), round(float(p[1]), 3)]


def status(nav: Navigator, intervening: bool) -> dict:
    res, sup, s = nav.result, nav.supervision, nav.settings
    filter_enabled = bool(s is not None and s.filter_enabled)
    out = {
        "active": bool(intervening or (nav.running and res is not None and res.active)),
        "running": nav.running, "by": nav.owner if nav.running else None,
        "filter_enabled": filter_enabled, "filter_intervening": intervening,
        "map_version": nav.maps.version,
        "trap": bool(sup is not None and sup.trapped), "trap_events": nav.trap_events,
        "last_trap_reason": nav.last_trap_reason,
        "canyon": bool(sup is not None and sup.canyon), "too_narrow": bool(sup is not None and sup.too_narrow),
        "no_path": bool(nav.no_path), "no_path_reason": nav.no_path,
        "goal": _pair(nav.goal), "target": _pair(nav.sub_target),
        "plan": None if nav.plan is None else [_pair(p) for p in nav.plan.waypoints],
        "plan_index": nav.plan_index if nav.plan is not None else None,
        "plan_clearance_m": None if nav.plan is None else nav.plan.clearance,
        "replans": nav.replans,
        "heading_ref_deg": _deg(nav.heading.psi), "speed_ref_m_s": round(nav.surge.u, 4),
    }
    if res is None or s is None:
        return out
    out.update(_vfh_part(nav, res, sup, s))
    return out


def _vfh_part(nav: Navigator, res, sup, s) -> dict:
    cached = nav.status_cache            # the mode and the filter both ask, every published step
    if cached is not None and cached[0] is res:
        return cached[1]
    n = len(res.histogram)
    alpha = 360.0 / n
    w, cell = s.vfh.window_cells, nav.maps.grid.cell_size
    cn, ce = res.window_centre
    half = w * cell / 2.0
    v = res.chosen_valley
    part = {
        "vfh_status": res.status, "state": sup.state if sup is not None else None,
        "reason": sup.reason if sup is not None else "",
        "opening_m": None if sup is None or sup.opening is None else round(sup.opening, 3),
        "direction_deg": _deg(res.direction), "target_direction_deg": _deg(res.target_direction),
        "speed_factor": round(res.speed_factor, 4),
        "sector_deg": alpha, "threshold": s.vfh.threshold,
        "histogram": np.round(res.histogram, 3).tolist(),
        # each candidate valley as [first sector, width]; its directions run clockwise from the first
        "valleys": [[vv.start, vv.width] for vv in res.valleys],
        "chosen_valley": None if v is None else [v.start, v.width],
        "window": {"centre": [round(cn, 3), round(ce, 3)], "size_m": w * cell,
                   "corners": [[cn - half, ce - half], [cn + half, ce - half], [cn + half, ce + half],
                               [cn - half, ce + half]]},
    }
    nav.status_cache = (res, part)
    return part
