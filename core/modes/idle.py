"""Idle: thrusters off. The mode core starts in, and the one disarming or an e-stop falls back to."""

from __future__ import annotations

from dataclasses import dataclass

from core.modes.base import OFF_REFERENCE, Mode, Reference


@dataclass
class IdleMode(Mode):
    name: str = "idle"
    doc: str = "thrusters off; the vehicle drifts with its buoyancy and the current"
    requires_armed: bool = False

    def step(self, ctx, m) -> Reference:
        return OFF_REFERENCE
