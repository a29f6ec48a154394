"""Who may command the vehicle: one browser at a time holds control, the others watch.

The HMI refuses commands from observers itself (their widgets are disabled too, but viser does not
enforce ``disabled`` — a raw websocket client can still press a button). E-STOP is the one
exception: every browser can always stop the vehicle. Core still validates every command again.
"""

from __future__ import annotations

import threading
from typing import Callable


class ControlArbiter:
    def __init__(self) -> None:
        self._holder: int | None = None
        self._names: dict[int, str] = {}
        self._lock = threading.Lock()
        self.listeners: list[Callable[[int | None, int | None], None]] = []   # (old, new)

    @property
    def holder(self) -> int | None:
        return self._holder

    def name_of(self, client_id: int | None) -> str:
        if client_id is None:
            return "nobody"
        return self._names.get(client_id, f"browser {client_id}")

    def register(self, client_id: int, name: str) -> None:
        with self._lock:
            self._names[client_id] = name

    def take(self, client_id: int) -> int | None:
        """Give control to ``client_id``; returns who had it (they are told through the listeners)."""
        with self._lock:
            old, self._holder = self._holder, client_id
        if old != client_id:
            for listener in self.listeners:
                listener(old, client_id)
        return old

    def release(self, client_id: int) -> None:
        with self._lock:
            if self._holder != client_id:
                return
            self._holder = None
        for listener in self.listeners:
            listener(client_id, None)

    def forget(self, client_id: int) -> None:
        """A browser went away: it no longer holds control."""
        self.release(client_id)
        with self._lock:
            self._names.pop(client_id, None)

    def may_command(self, client_id: int) -> bool:
        return self._holder == client_id
