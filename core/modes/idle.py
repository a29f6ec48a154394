"""Idle: thrusters off. The mode core starts in, and the one disarming or an e-stop falls back to."""

from __future__ import annotations

from dataclasses import dataclass

from core.modes.base import OFF, Mode, Reference


@dataclass
class IdleMode(Mode):
    name: str = "idle"
    doc: str = "thrusters off; the vehicle drifts with its buoyancy and the current"
    requires_armed: bool = False

    def step(self, ctx, m) -> Reference:
        # nothing is desired: report the vehicle's own pose, so graphs show no error rather than zeros
        return Reference((OFF, OFF, OFF, OFF), (m.eta[0], m.eta[1], m.eta[2], m.eta[5]))
