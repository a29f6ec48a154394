"""Telemetry history for the graphs: the last 10 minutes of every plotted channel, in a ring buffer.

Each state message becomes one row (time, pose and its desired value, velocities, thruster speeds,
forces, energy, cross-track error). ``window`` returns the rows of the last N seconds decimated to at
most ``max_points`` by taking min and max in each bucket, so a spike (a saturated thruster for one
step) survives decimation while the plot stays light.
"""

from __future__ import annotations

import math
import threading

import numpy as np

MAX_WINDOW_S = 600.0


def channel_names(thrusters: list[str]) -> list[str]:
    names = ["t", "north", "east", "down", "heading", "north_d", "east_d", "down_d", "heading_d",
             "u", "v", "w", "r", "u_d", "v_d", "w_d", "r_d",
             "tau_X", "tau_Y", "tau_Z", "tau_N", "tau_d_X", "tau_d_Y", "tau_d_Z", "tau_d_N",
             "energy_total", "cross_track"]
    for t in thrusters:
        names += [f"rpm_{t}", f"rpm_cmd_{t}", f"energy_{t}"]
    return names


def state_row(s: dict) -> list[float]:
    eta, eta_d, nu, nu_d = s["eta"], s["eta_d"], s["nu"], s["nu_d"]
    tau, tau_d = s["tau"], s["tau_desired"]
    ct = s.get("guidance", {}).get("cross_track_error")
    row = [s["t"], eta[0], eta[1], eta[2], math.degrees(eta[5]),
           eta_d[0], eta_d[1], eta_d[2], math.degrees(eta_d[3]),
           nu[0], nu[1], nu[2], math.degrees(nu[5]), nu_d[0], nu_d[1], nu_d[2], math.degrees(nu_d[3]),
           tau[0], tau[1], tau[2], tau[5], tau_d[0], tau_d[1], tau_d[2], tau_d[4],
           s["energy_total_wh"], math.nan if ct is None else float(ct)]
    for rpm, cmd, e in zip(s["rpm"], s["rpm_cmd"], s["energy_wh"]):
        row += [rpm, cmd, e]
    return row


class TelemetryStore:
    def __init__(self, rate_hz: float = 50.0, seconds: float = MAX_WINDOW_S):
        self.capacity = int(rate_hz * seconds * 1.2) + 16
        self.names: list[str] = []
        self.index: dict[str, int] = {}
        self._buf: np.ndarray | None = None
        self._n = 0            # rows written in total
        self._lock = threading.Lock()

    def _init(self, thrusters: list[str]) -> None:
        self.names = channel_names(thrusters)
        self.index = {n: i for i, n in enumerate(self.names)}
        # every row is written twice, at i and i + capacity, so the newest ``capacity`` rows are always
        # one contiguous slice ending at (n mod capacity) + capacity: windows need no copy
        # channel-major: the min/max decimation reduces along contiguous memory (6× faster)
        self._buf = np.full((len(self.names), 2 * self.capacity), np.nan)
        self._n = 0

    def append(self, state: dict) -> None:
        with self._lock:
            if self._buf is None or len(state["thrusters"]) * 3 + 27 != len(self.names):
                self._init(list(state["thrusters"]))
            elif self._n and state["t"] < self._buf[0, (self._n - 1) % self.capacity]:
                self._init(list(state["thrusters"]))          # core restarted: its clock began again
            i = self._n % self.capacity
            row = state_row(state)
            self._buf[:, i] = row
            self._buf[:, i + self.capacity] = row
            self._n += 1

    def __len__(self) -> int:
        return min(self._n, self.capacity)

    def latest_time(self) -> float | None:
        with self._lock:
            return None if not self._n else float(self._buf[0, (self._n - 1) % self.capacity])

    def window(self, seconds: float, max_points: int = 600) -> dict[str, np.ndarray]:
        """Columns of the last ``seconds`` (oldest first), min/max-decimated to ≤ ``max_points``."""
        with self._lock:
            n = min(self._n, self.capacity)
            if n == 0:
                return {name: np.zeros(0) for name in self.names}
            end = (self._n - 1) % self.capacity + 1 + (self.capacity if self._n > self.capacity else 0)
            cols = self._buf[:, end - n:end]
            t = cols[0]
            first = int(np.searchsorted(t, t[-1] - seconds, side="left"))
            cols = _decimate(cols[:, first:], max_points).copy()
        return {name: cols[i] for i, name in enumerate(self.names)}


def _decimate(cols: np.ndarray, max_points: int) -> np.ndarray:
    """(channels × samples) → at most ``max_points`` samples: min and max of each bucket."""
    n = cols.shape[1]
    if n <= max_points:
        return cols
    buckets = max(1, max_points // 2)
    starts = np.linspace(0, n, buckets + 1).astype(int)[:-1]
    # fmin/fmax skip NaN (a channel a mode does not fill); time (channel 0) ascends, so its min and
    # max are the bucket's first and last sample and the x axis stays ordered
    out = np.empty((cols.shape[0], 2 * buckets))
    out[:, 0::2] = np.fmin.reduceat(cols, starts, axis=1)
    out[:, 1::2] = np.fmax.reduceat(cols, starts, axis=1)
    return out
