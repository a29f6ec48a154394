"""One avoidance system per core: the map, the navigator and the settings the mode and filter share.

The registry makes modes and filters separately (``make(vehicle)``, ``make_filter(vehicle)``), but
the ``avoid`` mode and the Fig. 6.1 filter must see the *same* map. Core builds both from one
:class:`~twin.vehicle.Vehicle` object, so they are paired through it: whichever is made first
creates the system and leaves it for the other role; a second mode (another core built on the
same vehicle object) gets a fresh one. Entries go when their vehicle is garbage-collected.

(The clean alternative is a per-core object handed to ``make``; this keeps the registry as it is.)
"""

from __future__ import annotations

import weakref

from core.modes.avoid.maps import MapCmd, MapHolder
from core.modes.avoid.navigator import Navigator
from core.modes.avoid.params import Settings, SettingsCache

_waiting: dict[str, dict[int, tuple[weakref.ref, "Avoidance"]]] = {"mode": {}, "filter": {}}


class Avoidance:
    def __init__(self) -> None:
        self.maps = MapHolder()
        self.nav = Navigator(self.maps)
        self._settings = SettingsCache()
        self.filter_intervening = False
        self.supervisor = None           # core's, once the mode is bound: DP holds at the end

    def dp_mode(self):
        return None if self.supervisor is None else self.supervisor.modes.get("dp")

    def settings(self, ctx) -> Settings:
        s = self._settings.get(ctx.params)
        self.nav.configure(s, ctx.h)
        return s

    # the ``map`` command and document, offered by both the mode and the filter
    def cmd_map(self, ctx, cmd: MapCmd, m) -> dict:
        return self.maps.command(cmd, self.settings(ctx).occupancy_threshold)

    def document(self) -> dict:
        return self.maps.document()

    def commands(self) -> dict:
        return {"map": (MapCmd, self.cmd_map)}

    def documents(self) -> dict:
        return {"map": self.document}


def shared(vehicle, role: str) -> Avoidance:
    """The system for ``role`` ("mode" or "filter") of the core being built on ``vehicle``."""
    other = "filter" if role == "mode" else "mode"
    key = id(vehicle)
    entry = _waiting[other].pop(key, None)
    if entry is not None and entry[0]() is vehicle:
        return entry[1]
    system = Avoidance()
    try:
        ref = weakref.ref(vehicle)
    except TypeError:                # not weak-referenceable: no pairing, each role on its own
        return system
    _waiting[role][key] = (ref, system)
    weakref.finalize(vehicle, _waiting[role].pop, key, None)
    return system
