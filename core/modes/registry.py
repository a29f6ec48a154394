"""Which guidance modes core has. A mode module provides ``declare(reg, vehicle)`` for its
parameters and ``make(vehicle) -> Mode``; adding a mode is one line in ``MODE_MODULES``."""

from __future__ import annotations

import importlib

from core.modes.base import Mode
from core.params import Registry
from twin.vehicle import Vehicle

MODE_MODULES = (
    "core.modes.dp",
)


def _modules():
    return [importlib.import_module(name) for name in MODE_MODULES]


def declare_all(reg: Registry, vehicle: Vehicle) -> None:
    for module in _modules():
        module.declare(reg, vehicle)


def make_all(vehicle: Vehicle) -> list[Mode]:
    return [module.make(vehicle) for module in _modules()]
