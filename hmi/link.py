"""The HMI's link to core: a Zenoh client like any script (``core.client``), made safe for a UI.

Zenoh callbacks only store bytes and timestamps (they run on Zenoh's threads and must be tiny);
the HMI's update thread drains and decodes them. Link state combines core's liveliness token (a dead
core is seen within milliseconds) with the age of the last telemetry (a hung core or a stalled
network shows as STALE after ``STALE_AFTER_S``), so "OK" is never shown on old data.
"""

from __future__ import annotations

import collections
import threading
import time

import msgspec

from core.client import Client, CoreUnavailable

STALE_AFTER_S = 0.5
RETRY_S = 0.5              # while core's router cannot be reached at all
LOST, STALE, OK, WAITING = "LOST", "STALE", "OK", "WAITING"


class Link:
    def __init__(self, endpoint: str, vehicle_id: str, timeout: float = 2.0):
        self.client = Client(endpoint, vehicle_id, timeout=timeout)
        self.vehicle_id = vehicle_id
        self._states: collections.deque = collections.deque(maxlen=256)
        self._events: collections.deque = collections.deque(maxlen=256)
        self.core_alive: bool | None = None          # None until liveliness answered
        self.last_state_at: float | None = None      # monotonic time of the last telemetry
        self.alive_changes = 0
        self._params: list[dict] | None = None
        self._params_lock = threading.Lock()
        self._params_dirty = threading.Event()
        self._params_dirty.set()
        self._closing = threading.Event()
        self.connected = threading.Event()
        self._connector: threading.Thread | None = None

    def open(self) -> "Link":
        """Start connecting in the background: the HMI serves pages (showing CONNECTING / LINK LOST)
        whether or not core is up, and the Zenoh session reconnects by itself once open."""
        self._connector = threading.Thread(target=self._connect, name="hmi-link", daemon=True)
        self._connector.start()
        return self

    def _connect(self) -> None:
        while not self._closing.is_set():
            try:
                self.client.open()
            except CoreUnavailable:
                self._closing.wait(RETRY_S)
                continue
            self.client.subscribe_state(self._on_state)
            self.client.subscribe_events(self._on_event)
            self.client.watch_core(self._on_alive)
            self.connected.set()
            return

    def close(self) -> None:
        self._closing.set()
        if self._connector is not None:
            self._connector.join(timeout=2.0)
        if self.connected.is_set():
            self.client.close()

    # --- zenoh callbacks: store and return -------------------------------------------------------
    def _on_state(self, raw: bytes) -> None:
        self.last_state_at = time.monotonic()
        self._states.append(raw)

    def _on_event(self, ev: dict) -> None:
        self._events.append(ev)
        if ev.get("command") == "param" and ev.get("ok"):
            self._params_dirty.set()

    def _on_alive(self, alive: bool) -> None:
        if alive != self.core_alive:
            self.alive_changes += 1
        self.core_alive = alive
        if alive:
            self._params_dirty.set()       # a restarted core may have other values

    # --- update thread -------------------------------------------------------------------------
    def drain_states(self) -> list[dict]:
        out = []
        while self._states:
            out.append(msgspec.json.decode(self._states.popleft()))
        return out

    def drain_events(self) -> list[dict]:
        out = []
        while self._events:
            out.append(self._events.popleft())
        return out

    def status(self, now: float | None = None) -> tuple[str, float | None]:
        """(LOST | STALE | OK | WAITING, seconds since the last telemetry or None)."""
        now = time.monotonic() if now is None else now
        age = None if self.last_state_at is None else now - self.last_state_at
        if self.core_alive is False:
            return LOST, age
        if age is None:
            return (WAITING, None) if self.core_alive is None else (STALE, None)
        return (OK if age <= STALE_AFTER_S else STALE), age

    def params(self, refresh: bool = False) -> list[dict] | None:
        """Core's parameter list (fetched again after a change or a core restart)."""
        if not self.connected.is_set():
            return self._params
        if refresh or self._params_dirty.is_set():
            try:
                fresh = self.client.params(timeout=1.0)
            except (CoreUnavailable, msgspec.DecodeError):
                return self._params
            with self._params_lock:
                self._params = fresh
                self._params_dirty.clear()
        return self._params

    def params_changed(self) -> bool:
        return self._params_dirty.is_set()

    # --- commands ---------------------------------------------------------------------------------
    def command(self, name: str, payload: dict | None = None) -> dict:
        """Send a command and wait for core's verdict; a dead link is a rejection, not an exception."""
        if not self.connected.is_set():
            return {"ok": False, "command": name, "error": "unavailable", "field": "link",
                    "reason": "not connected to core yet"}
        try:
            return self.client.command(name, payload or {})
        except CoreUnavailable as exc:
            return {"ok": False, "command": name, "error": "unavailable", "field": "link", "reason": str(exc)}
