"""Core's liveliness token ``rov/<id>/alive/core``: seen by clients when core dies or comes back."""

from __future__ import annotations

import queue
import signal
import time

import pytest

from conftest import endpoint_of, free_port, unique_vehicle_id, wait_for

pytestmark = pytest.mark.zenoh

VANISH_LIMIT_S = 1.0


class AliveWatch:
    """Client.watch_core callbacks as (monotonic time, alive) in a queue."""

    def __init__(self, client):
        self.q: queue.Queue = queue.Queue()
        client.watch_core(lambda alive: self.q.put((time.monotonic(), alive)))

    def next(self, alive: bool, timeout: float) -> float:
        """Time at which the token was next seen ``alive`` (AssertionError after ``timeout`` s)."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"core's token not seen {'alive' if alive else 'gone'} within {timeout} s")
            try:
                t, a = self.q.get(timeout=left)
            except queue.Empty:
                continue
            if a is alive:
                return t


def _alive_soon(client, timeout: float = 2.0) -> None:
    """core_alive() turns true. Not asserted at once: right after a history liveliness subscriber
    is declared, zenoh 1.10 may answer a liveliness get with no token for ~0.1 s (and call the
    watch callback twice with True)."""
    wait_for(lambda: client.core_alive(timeout=0.5), timeout, what="core_alive() true")


def test_sigkill_token_vanishes_within_1s(core_factory, client_factory):
    cp = core_factory()
    client = client_factory(cp)
    watch = AliveWatch(client)
    watch.next(True, timeout=5.0)                 # history=True: the token that is already there
    _alive_soon(client)

    t_kill = time.monotonic()
    cp.proc.kill()
    t_gone = watch.next(False, timeout=5.0)
    vanish = t_gone - t_kill
    print(f"\nliveliness token vanished {vanish * 1e3:.1f} ms after SIGKILL")
    assert cp.proc.wait(5) == -9
    assert vanish < VANISH_LIMIT_S
    assert client.core_alive(timeout=0.5) is False


def test_hung_core_token_vanishes_within_lease_and_returns(core_factory, client_factory):
    """A core that hangs (SIGSTOP: TCP stays open) is seen gone after the 1 s lease; back on SIGCONT."""
    from core.zconfig import LEASE_MS

    cp = core_factory()
    client = client_factory(cp)
    watch = AliveWatch(client)
    watch.next(True, timeout=5.0)
    t0 = time.monotonic()
    cp.proc.send_signal(signal.SIGSTOP)
    try:
        gone = watch.next(False, timeout=5.0) - t0
    finally:
        cp.proc.send_signal(signal.SIGCONT)
    print(f"\nhung core (SIGSTOP): token gone after {gone * 1e3:.0f} ms (lease {LEASE_MS} ms)")
    assert gone < 1.5 * LEASE_MS / 1e3
    watch.next(True, timeout=5.0)
    step = client.state()["step"]
    wait_for(lambda: client.state()["step"] > step + 10, 5.0, what="core stepping again")


def test_sigint_stops_core_cleanly_and_token_vanishes(core_factory, client_factory):
    cp = core_factory()
    client = client_factory(cp)
    watch = AliveWatch(client)
    watch.next(True, timeout=5.0)
    t0 = time.monotonic()
    rc = cp.stop(grace=5.0)
    t_gone = watch.next(False, timeout=5.0)
    print(f"\nSIGINT: core exited with {rc}, token gone after {(t_gone - t0) * 1e3:.0f} ms")
    assert rc == 0, cp.log()
    assert t_gone - t0 < 5.0


def test_client_sees_core_restart(core_factory, client_factory):
    """A client that stays open across a core crash sees core come back on the same endpoint,
    and talks to the new core."""
    port, vid = free_port(), unique_vehicle_id("restart")
    first = core_factory(port=port, vehicle_id=vid)
    client = client_factory(first)
    watch = AliveWatch(client)
    watch.next(True, timeout=5.0)
    first.proc.kill()
    watch.next(False, timeout=5.0)

    t0 = time.monotonic()
    core_factory(port=port, vehicle_id=vid)
    t_back = watch.next(True, timeout=15.0)
    print(f"\ncore back (start-up included) after {t_back - t0:.2f} s")
    _alive_soon(client)
    st = wait_for(lambda: client.state(), 5.0, what="state from the new core")
    assert st["vehicle_id"] == vid and st["armed"] is False and st["mode"] == "idle"
    assert client.command("arm")["ok"] is True


def test_fresh_client_while_core_down_then_sees_core(core_factory):
    """A client started while core is down: open() fails fast with CoreUnavailable (a Zenoh client
    cannot exist without its router; the HMI's link retries it); once core is up a new open()
    works, sees core's token and talks to it."""
    from core.client import Client, CoreUnavailable

    port, vid = free_port(), unique_vehicle_id("late")
    t0 = time.monotonic()
    with pytest.raises(CoreUnavailable):
        Client(endpoint_of(port), vid, timeout=1.0).open()
    failed_after = time.monotonic() - t0
    print(f"\nopen() with core down failed after {failed_after * 1e3:.0f} ms")
    assert failed_after < 2.0

    core_factory(port=port, vehicle_id=vid)
    with Client(endpoint_of(port), vid, timeout=1.0) as client:
        watch = AliveWatch(client)
        watch.next(True, timeout=5.0)
        _alive_soon(client)
        assert client.command("arm")["ok"] is True
