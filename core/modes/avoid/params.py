"""Every tunable of the avoidance system, declared once (group ``avoid``), and a typed snapshot.

Defaults are the thesis's (§6.1.2, eqs. 6.1–6.9; §6.1.3; §6.2.2) where it gives one; the others
say in their doc why they have the value they have. Both the mode and the filter module call
:func:`declare`, so either works without the other (the second call is a no-op).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.avoidance.supervisor import TrapDetector
from core.avoidance.vfh import VfhParams
from core.params import Param, Registry

P = "avoid."


def declare(reg: Registry, vehicle) -> None:
    if P + "vfh.s_max" in reg.params:
        return
    reg.declare(
        # --- VFH (§5.3.3, §6.1.2) -----------------------------------------------------------
        Param(P + "vfh.alpha_deg", 5.0, "deg", "sector width α (6.1): 5° gives 72 sectors", 1.0, 45.0),
        Param(P + "vfh.window_cells", 20, "cells", "side of the active window C* (§6.1.1: 20 × 20 cells = 10 × "
                                                   "10 m)", 3, 400),
        Param(P + "vfh.a", 10.0, "", "a of the cell magnitude M_c·c²·(a − b·d) (6.3, 6.9)", 0.001, 1e6),
        Param(P + "vfh.b", 0.0, "1/m", "b of (6.4); 0 = a/d_max, so the farthest window point weighs 0 "
                                       "(5.25)", 0.0, 1e6),
        Param(P + "vfh.s_max", 18, "sectors", "widest part of a valley steered into (6.5): 12 in §6.1.2, 18 from "
                                              "§6.2.2 on", 1, 72),
        Param(P + "vfh.l", 2, "sectors", "half-width l of the histogram smoothing (5.28, 6.6)", 0, 35),
        Param(P + "vfh.h_m", 100.0, "", "density that stops the vehicle in the speed law (5.30–5.31, 6.7)", 1e-6, 1e12),
        Param(P + "vfh.m_c", 100.0, "", "certainty gain M_c (6.9): 100 (§6.1.2), 1 in dense maps (§6.2.5)", 1e-6, 1e6),
        Param(P + "vfh.threshold", 100.0, "", "smoothed density below which a sector is a candidate (not in the "
                                              "thesis: = h_m, so every candidate direction keeps a speed)", 1e-6, 1e12),
        Param(P + "vfh.hysteresis_sectors", 2, "sectors", "not in the thesis: near-tie sides (gaps within this) keep "
                                                          "the side of the last course; 0 = thesis rule (stalls before "
                                                          "a symmetric wall)", 0, 36),
        # --- speed, waypoints, reference models (§6.1.2 way-points, §6.1.3) --------------------
        Param(P + "speed_m_s", 0.3, "m/s", "surge speed U_max (§6.3: 0.3 m/s in every full-scale run)", 0.01, 1.0),
        Param(P + "acceptance_m", 0.5, "m", "circle of acceptance for switching waypoints (3.33), R = 0.5 m in "
                                            "§6.1.2", 0.05, 20.0),
        Param(P + "max_waypoint_distance_m", 500.0, "m", "largest distance of a waypoint from the vehicle (typo "
                                                         "guard)", 1.0, 10000.0),
        Param(P + "ref.heading.enabled", True, "", "heading through the 3rd-order reference model (§6.1.3); off = the "
                                                   "step inputs of the full-scale runs (§6.2.1)"),
        Param(P + "ref.heading.omega", 0.8, "rad/s", "natural frequency ω_ψ of the heading reference model "
                                                     "(§6.1.3)", 0.01, 10.0),
        Param(P + "ref.heading.zeta", 1.0, "", "relative damping ζ_ψ of the heading reference model "
                                               "(§6.1.3)", 0.1, 5.0),
        Param(P + "ref.surge.enabled", True, "", "surge speed through the 2nd-order reference model (§6.1.3); off = "
                                                 "steps"),
        Param(P + "ref.surge.omega", 0.8, "rad/s", "natural frequency ω_u of the surge reference model "
                                                   "(§6.1.3)", 0.01, 10.0),
        Param(P + "ref.surge.zeta", 1.0, "", "relative damping ζ_u of the surge reference model (§6.1.3)", 0.1, 5.0),
        # --- end of the run: slow down for the hand-over to DP ----------------------------------------
        Param(P + "arrive.slow_radius_m", 2.0, "m", "surge speed tapers linearly to the last waypoint inside this "
                                                    "radius, so DP takes over a slow vehicle (0 = full speed into the "
                                                    "circle)", 0.0, 50.0),
        # --- supervisor (§5.2.2, §6.2.3, §6.2.5) ---------------------------------------------------
        Param(P + "supervisor.replan", True, "", "on a trap or a dead end, plan globally (A*) and follow that path "
                                                 "(Fig. 5.8); off = plain VFH that only reports the trap"),
        Param(P + "supervisor.away_angle_deg", 90.0, "deg", "trap test 1: |χ_t − χ| beyond this (Borenstein & Koren "
                                                            "1989) ...", 1.0, 180.0),
        Param(P + "supervisor.away_time_s", 10.0, "s", "... for longer than this", 0.0, 600.0),
        Param(P + "supervisor.deadband_deg", 30.0, "deg", "trap test 2: deviations within ±this have no side (30°, not "
                                                          "the 10° of core.avoidance: rounding a wall corner swings "
                                                          "±10–20° legitimately)", 0.0, 90.0),
        Param(P + "supervisor.reversal_window_s", 60.0, "s", "trap test 2: left/right reversals counted over this "
                                                             "window", 1.0, 3600.0),
        Param(P + "supervisor.max_reversals", 2, "", "trap test 2: this many reversals in the window flag a trap "
                                                     "(1 = the thesis's literal watchdog)", 1, 100),
        Param(P + "supervisor.blocked_time_s", 3.0, "s", "no candidate valley for this long is a dead end "
                                                         "(replan)", 0.0, 600.0),
        Param(P + "supervisor.turn_radius_m", 2.0, "m", "canyon flag when an opening is under twice this (§5.2.2; "
                                                        "§6.2.5: \"at least 2 metres to each side\")", 0.0, 50.0),
        Param(P + "supervisor.safety_radius_m", 3.0, "m", "too-narrow flag when an opening is under twice this "
                                                          "(§6.2.5: \"should probably be higher than 3 "
                                                          "metres\")", 0.0, 50.0),
        # --- global planner (§5.4, Fig. 5.8) -----------------------------------------------------------
        Param(P + "planner.clearance_m", 3.0, "m", "clearance the planner asks for first (the safety radius of "
                                                   "§6.2.5)", 0.0, 50.0),
        Param(P + "planner.min_clearance_m", 1.0, "m", "smallest clearance it falls back to, in cell steps, before "
                                                       "\"no path\" (Minerva is 1.44 × 0.82 m)", 0.0, 50.0),
        Param(P + "planner.max_replans", 5, "", "replans allowed per waypoint before giving up (hold and "
                                                "alarm)", 1, 100),
        # --- map and filter ---------------------------------------------------------------------------
        Param(P + "map.occupancy_threshold", 5, "", "certainty from which a cell is an obstacle: for the planner, the "
                                                    "waypoint check and the collision metric", 1, 10),
        Param(P + "filter.enabled", True, "", "the Fig. 6.1 filter on every other mode's reference (steers only while "
                                              "obstacles are in the window; an empty map costs nothing)"),
        Param(P + "filter.min_speed_m_s", 0.05, "m/s", "a mode's reference slower than this is holding station: the "
                                                       "filter does not take over (DP knocked off its set-point near a "
                                                       "wall)", 0.0, 1.0),
        Param(P + "filter.release_s", 1.0, "s", "the window must stay clear this long before the filter hands "
                                                "back", 0.0, 60.0),
        Param(P + "filter.handback_error_m", 0.5, "m", "a position-tracking mode (DP) gets the vehicle back only this "
                                                       "close to its own reference (else a position step)", 0.05, 20.0),
        Param(P + "filter.handback_heading_deg", 5.0, "deg", "... and this close to its heading reference (the filter "
                                                             "turns to it once the window is clear)", 0.5, 180.0),
    )

    def clearances(values):
        if values[P + "planner.min_clearance_m"] > values[P + "planner.clearance_m"]:
            return (P + "planner.min_clearance_m", "must not exceed avoid.planner.clearance_m")
        try:
            VfhParams(alpha=math.radians(values[P + "vfh.alpha_deg"]), l=values[P + "vfh.l"],
                      s_max=values[P + "vfh.s_max"], hysteresis_sectors=values[P + "vfh.hysteresis_sectors"])
        except ValueError as exc:
            field = getattr(exc, "field", "alpha")
            return (P + ("vfh.alpha_deg" if field == "alpha" else f"vfh.{field}"), getattr(exc, "reason", str(exc)))
        return None

    reg.constrain(clearances)


@dataclass(frozen=True)
class Settings:
    """SI snapshot of the ``avoid.*`` parameters, rebuilt when the registry's version changes."""

    vfh: VfhParams
    speed: float
    acceptance: float
    max_waypoint_distance: float
    heading_model: bool
    heading_omega: float
    heading_zeta: float
    surge_model: bool
    surge_omega: float
    surge_zeta: float
    slow_radius: float
    replan: bool
    blocked_time: float
    turn_radius: float
    safety_radius: float
    clearance: float
    min_clearance: float
    max_replans: int
    occupancy_threshold: int
    filter_enabled: bool
    filter_min_speed: float
    filter_release: float
    filter_handback_error: float
    filter_handback_heading: float
    trap: dict

    @classmethod
    def from_values(cls, v: dict) -> "Settings":
        g = lambda k: v[P + k]  # noqa: E731
        vfh = VfhParams(alpha=math.radians(g("vfh.alpha_deg")), window_cells=g("vfh.window_cells"), a=g("vfh.a"),
                        b=g("vfh.b") or None, s_max=g("vfh.s_max"), l=g("vfh.l"), h_m=g("vfh.h_m"),
                        m_c=g("vfh.m_c"), threshold=g("vfh.threshold"),
                        hysteresis_sectors=g("vfh.hysteresis_sectors"))
        trap = dict(away_angle=math.radians(g("supervisor.away_angle_deg")), away_time=g("supervisor.away_time_s"),
                    deadband=math.radians(g("supervisor.deadband_deg")),
                    reversal_window=g("supervisor.reversal_window_s"), max_reversals=g("supervisor.max_reversals"))
        return cls(vfh=vfh, speed=g("speed_m_s"), acceptance=g("acceptance_m"),
                   max_waypoint_distance=g("max_waypoint_distance_m"),
                   heading_model=g("ref.heading.enabled"), heading_omega=g("ref.heading.omega"),
                   heading_zeta=g("ref.heading.zeta"), surge_model=g("ref.surge.enabled"),
                   surge_omega=g("ref.surge.omega"), surge_zeta=g("ref.surge.zeta"),
                   slow_radius=g("arrive.slow_radius_m"),
                   replan=g("supervisor.replan"), blocked_time=g("supervisor.blocked_time_s"),
                   turn_radius=g("supervisor.turn_radius_m"), safety_radius=g("supervisor.safety_radius_m"),
                   clearance=g("planner.clearance_m"), min_clearance=g("planner.min_clearance_m"),
                   max_replans=g("planner.max_replans"), occupancy_threshold=g("map.occupancy_threshold"),
                   filter_enabled=g("filter.enabled"), filter_min_speed=g("filter.min_speed_m_s"),
                   filter_release=g("filter.release_s"),
                   filter_handback_error=g("filter.handback_error_m"),
                   filter_handback_heading=math.radians(g("filter.handback_heading_deg")), trap=trap)

    def trap_detector(self) -> TrapDetector:
        return TrapDetector(**self.trap)


class SettingsCache:
    """``get(ctx)`` → the Settings for the registry's current version (built once per change)."""

    def __init__(self) -> None:
        self._params: Registry | None = None
        self._version = -1
        self._settings: Settings | None = None

    def get(self, params: Registry) -> Settings:
        settings = self._settings
        # asked every step by the filter: the cheapest test first (the registry itself, then its version)
        if params is not self._params or params.version != self._version or settings is None:
            settings = self._settings = Settings.from_values(params.values)
            self._params, self._version = params, params.version
        return settings
