"""Joystick mode parameters: declared once (unit, limits, doc) and read as one snapshot per change."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.params import Param, Registry

P = "joystick."
AXIS_GROUPS = ("horizontal", "heave", "yaw")


def declare(reg: Registry, vehicle) -> None:
    reg.declare(
        Param(P + "gain", 0.5, "", "fraction of the Table 4.1 limits a full stick asks for (a message may "
                                   "carry its own gain)", 0.05, 1.0),
        Param(P + "deadband", 0.05, "", "stick deflection below which an axis counts as released", 0.0, 0.5),
        Param(P + "expo", 0.3, "", "stick curve: command = (1 − expo)·s + expo·s³ (fine control near the centre)",
              0.0, 1.0),
        Param(P + "deadman_s", 1.0, "s", "no joystick message for this long: DP holds where the vehicle is, alarm",
              0.2, 10.0),
        Param(P + "stale_s", 0.3, "s", "no joystick message for this long: the sticks count as centred (the "
                                       "axes stop and hold) until the dead-man trips", 0.05, 5.0),
        Param(P + "hold.position", True, "", "a released horizontal axis holds its position (else it only stops)"),
        Param(P + "hold.depth", True, "", "a released heave axis holds the depth (else it only stops)"),
        Param(P + "hold.heading", True, "", "a released yaw axis holds the heading (else it only stops)"),
        Param(P + "hold.gain", 0.3, "1/s", "speed per metre of error that keeps a held horizontal axis in place "
                                           "while the other one moves", 0.01, 2.0),
        Param(P + "hold.max_speed", 0.25, "m/s", "fastest a held horizontal axis is brought back to its set-point",
              0.01, 1.0),
        Param(P + "cylinder.range_m", 5.0, "m", "distance ahead of the bow of the default centre (the look-at "
                                                "point) when the cylinder frame starts without one", 1.0, 100.0),
        Param(P + "cylinder.min_radius_m", 1.0, "m", "closest the stick may bring the vehicle to the centre",
              0.3, 20.0),
        Param(P + "cylinder.max_distance_m", 100.0, "m", "farthest a centre may be from the vehicle (typo guard)",
              1.0, 1000.0),
        Param(P + "cylinder.align_rate", 20.0, "deg/s", "fastest the bow is turned onto a new centre", 1.0, 60.0),
        Param(P + "min_depth_m", 0.5, "m", "shallowest depth the heave stick drives to", 0.0, 50.0),
    )
    for group in AXIS_GROUPS:
        omega = 1.5 if group == "yaw" else 1.0
        reg.declare(
            Param(f"{P}ref.omega.{group}", omega, "rad/s", f"natural frequency of the {group} velocity reference "
                                                           "model (3.10)", 0.05, 10.0),
            Param(f"{P}ref.zeta.{group}", 1.0, "", f"relative damping of the {group} velocity reference model (3.10)",
                  0.3, 3.0),
        )

    def stale_below_deadman(values):
        if values[P + "stale_s"] >= values[P + "deadman_s"]:
            return (P + "stale_s", f"stale_s ({values[P + 'stale_s']:g} s) must be below deadman_s "
                                   f"({values[P + 'deadman_s']:g} s): the sticks centre before the dead-man trips")
        if values[P + "cylinder.range_m"] < values[P + "cylinder.min_radius_m"]:
            return (P + "cylinder.range_m", "the look-at range must not be inside cylinder.min_radius_m")
        return None

    reg.constrain(stale_below_deadman)


@dataclass(frozen=True, slots=True)
class Settings:
    """SI snapshot of the parameters (rad, rad/s), rebuilt when the registry's version changes."""

    gain: float
    deadband: float
    expo: float
    deadman: float
    stale: float
    hold: tuple[bool, bool, bool]          # position, depth, heading
    hold_gain: float
    hold_max_speed: float
    cyl_range: float
    cyl_min_radius: float
    cyl_max_distance: float
    align_rate: float
    min_depth: float
    omega: tuple[float, float, float, float]  # per axis: horizontal ×2, heave, yaw
    zeta: tuple[float, float, float, float]

    @classmethod
    def from_registry(cls, reg: Registry) -> "Settings":
        v = reg.values
        om = [v[f"{P}ref.omega.{g}"] for g in AXIS_GROUPS]
        ze = [v[f"{P}ref.zeta.{g}"] for g in AXIS_GROUPS]
        return cls(
            gain=v[P + "gain"], deadband=v[P + "deadband"], expo=v[P + "expo"], deadman=v[P + "deadman_s"],
            stale=v[P + "stale_s"],
            hold=(v[P + "hold.position"], v[P + "hold.depth"], v[P + "hold.heading"]),
            hold_gain=v[P + "hold.gain"], hold_max_speed=v[P + "hold.max_speed"],
            cyl_range=v[P + "cylinder.range_m"], cyl_min_radius=v[P + "cylinder.min_radius_m"],
            cyl_max_distance=v[P + "cylinder.max_distance_m"],
            align_rate=math.radians(v[P + "cylinder.align_rate"]), min_depth=v[P + "min_depth_m"],
            omega=(om[0], om[0], om[1], om[2]), zeta=(ze[0], ze[0], ze[1], ze[2]),
        )
