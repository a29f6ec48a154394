"""Shared test fixtures: free ports, a real core process on loopback, and Zenoh clients of it.

Everything here is generic so any test file can reuse it:

- :func:`free_port` — a TCP port on 127.0.0.1 nobody listens on right now.
- :func:`start_core` — context manager: ``python -m core.cli core`` as a subprocess on its own
  port and vehicle id, waited for (liveliness token and a first state) with a deadline, stopped
  with SIGINT (then SIGKILL) on exit. Yields a :class:`CoreProcess`.
- fixture ``core_factory`` — ``core_factory(**kw)`` starts a core that is stopped at the end of
  the test (function scope); ``module_core_factory`` is the same with module scope.
- fixture ``core`` — one fresh core for the test.
- :func:`open_client` / fixture ``client_factory`` — opened :class:`core.client.Client` s,
  always closed afterwards.
- :func:`wait_for` — poll a predicate until a deadline instead of sleeping.
- :func:`state_after` — the first state message of a step at or after a given step (what core
  published once a command replied at that step had been applied).
- :class:`StateRecorder` — every state message a client receives, for "the next messages show …".
- :func:`run_rov` — the ``rov`` CLI as a subprocess, with a timeout.
- ``$ROV_LOG_DIR`` — set to a temporary directory of the test run (unless already set), so the cores
  tests start record there (core records by default) and not in the user's data directory.

Rules kept by every helper: servers bind 127.0.0.1 only, every core has its own free port (never
7447, so a developer's running core is not touched), and every Zenoh config comes from
``core.zconfig`` (multicast and gossip scouting off). Zenoh is imported lazily, so unit tests that
never ask for these fixtures do not pay for it.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

REPO = Path(__file__).resolve().parent.parent
LOOPBACK = "127.0.0.1"
_ids = itertools.count(1)


# --- pytest configuration ---------------------------------------------------------------------
_log_dir: tempfile.TemporaryDirectory | None = None


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "zenoh: opens Zenoh sessions on loopback")
    # every core, HMI and client of the test run shares one throw-away credentials file (made here, mode
    # 0600), never the developer's own; subprocesses inherit it through the environment
    if "ROV_CREDENTIALS" not in os.environ or os.environ.get("ROV_TEST_CREDENTIALS") != "1":
        directory = tempfile.mkdtemp(prefix="rov-test-auth-")
        os.environ["ROV_CREDENTIALS"] = os.path.join(directory, "credentials.toml")
        os.environ["ROV_TEST_CREDENTIALS"] = "1"
    from core.security import ensure

    ensure()
    # every core a test starts records (the default) into a directory of this run, not the user's
    global _log_dir
    if "ROV_LOG_DIR" not in os.environ:
        _log_dir = tempfile.TemporaryDirectory(prefix="rov-test-logs-")
        os.environ["ROV_LOG_DIR"] = _log_dir.name


def pytest_unconfigure(config) -> None:
    global _log_dir
    if _log_dir is not None:
        os.environ.pop("ROV_LOG_DIR", None)
        _log_dir.cleanup()
        _log_dir = None


def pytest_collection_modifyitems(config, items) -> None:
    """Everything under tests/zenoh/ carries the ``zenoh`` marker (``-m 'not zenoh'`` skips it).

    Under pytest-xdist (``-n 2 --dist loadgroup --no-loadscope-reorder``) each module is one unit of work (an
    ``xdist_group``), so its module-scoped fixtures (a core, a stack) start once, and all of tests/browser/ is
    one unit: two pages of software WebGL at once would only share the same two cores, so the browser
    modules run one after another in one worker while the other worker runs the rest, most of which waits
    on real time (cores, links, recorders) rather than computing."""
    here = Path(__file__).resolve().parent
    zenoh_dir, browser_dir = here / "zenoh", here / "browser"
    xdist = config.pluginmanager.hasplugin("xdist")
    for item in items:
        path = Path(item.path).resolve()
        if zenoh_dir in path.parents:
            item.add_marker(pytest.mark.zenoh)
        if xdist:
            group = ("browser" if browser_dir in path.parents else
                     str(path.relative_to(here)) if here in path.parents else str(path))
            item.add_marker(pytest.mark.xdist_group(group))


# --- small helpers ------------------------------------------------------------------------------
def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (bind to port 0, read it, close)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def endpoint_of(port: int) -> str:
    return f"tcp/{LOOPBACK}:{port}"


def unique_vehicle_id(prefix: str = "t") -> str:
    """A vehicle id no other test (or developer) uses: keys are rov/<id>/…"""
    return f"{prefix}{os.getpid()}x{next(_ids)}"


def wait_for(predicate: Callable[[], Any], timeout: float, interval: float = 0.02, what: str = "condition") -> Any:
    """Call ``predicate`` until it returns something truthy (returned) or ``timeout`` s pass (AssertionError)."""
    deadline = time.monotonic() + timeout
    last_exc: Exception | None = None
    while True:
        try:
            value = predicate()
            if value:
                return value
        except Exception as exc:          # a predicate that raises counts as "not yet"
            last_exc = exc
        if time.monotonic() >= deadline:
            extra = f" (last error: {last_exc!r})" if last_exc else ""
            raise AssertionError(f"{what} not reached within {timeout} s{extra}")
        time.sleep(interval)


def open_client(endpoint: str, vehicle_id: str, timeout: float = 2.0, deadline: float = 10.0):
    """An opened ``core.client.Client``; retries ``open()`` until ``deadline`` s (core may still be
    starting: a Zenoh client session cannot open while nothing listens on the endpoint)."""
    end = time.monotonic() + deadline
    while True:
        client = _new_client(endpoint, vehicle_id, timeout)
        try:
            return client.open()
        except _open_errors():
            if time.monotonic() >= end:
                raise
            time.sleep(0.05)


def state_after(client, step: int, timeout: float = 5.0) -> dict:
    """The latest state once core has published step ``step`` or a later one (polls the
    latest-state query). A command's reply carries the step that applied it; its effect is in
    that step's state message."""
    return wait_for(lambda: (lambda s: s if s["step"] >= step else None)(client.state()),
                    timeout, what=f"a state of step >= {step}")


class StateRecorder:
    """Collects every state message (decoded) a client receives, from now on (thread-safe enough:
    list.append is atomic). ``recorder.since(step)`` is the messages of that step and later.
    State is published with congestion control DROP: under load a message may be missing (never
    reordered), so do not insist on one particular step's message."""

    def __init__(self, client):
        import msgspec

        self.messages: list[dict] = []
        decode = msgspec.json.decode
        client.subscribe_state(lambda raw: self.messages.append(decode(raw)))

    def since(self, step: int) -> list[dict]:
        return [m for m in list(self.messages) if m["step"] >= step]

    def wait_count(self, step: int, n: int, timeout: float = 5.0) -> list[dict]:
        """At least ``n`` messages of step ``step`` or later (AssertionError on timeout)."""
        wait_for(lambda: len(self.since(step)) >= n, timeout, what=f"{n} state messages from step {step}")
        return self.since(step)


def run_rov(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    """``rov ARGS…`` (as ``python -m core.cli``, so the checkout under test runs); text output."""
    return subprocess.run([sys.executable, "-m", "core.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def _new_client(endpoint: str, vehicle_id: str, timeout: float, no_auth: bool = False):
    from core.client import Client
    from core.security import ClientAuth

    return Client(endpoint, vehicle_id, timeout=timeout, auth=ClientAuth.none() if no_auth else "default")


def _open_errors() -> tuple[type[BaseException], ...]:
    """What ``Client.open()`` raises when nothing listens (CoreUnavailable; older cores let
    zenoh.ZError through)."""
    import zenoh

    from core.client import CoreUnavailable

    return (CoreUnavailable, zenoh.ZError)


# --- a core process -------------------------------------------------------------------------------
@dataclass
class CoreProcess:
    """A running ``rov core``: where it listens, its vehicle id, the process and its output file."""

    endpoint: str
    port: int
    vehicle_id: str
    vehicle: str
    proc: subprocess.Popen
    log_path: Path
    _clients: list = field(default_factory=list)

    def client(self, timeout: float = 2.0):
        """An opened Client of this core, closed when the core is stopped (or close it yourself)."""
        c = open_client(self.endpoint, self.vehicle_id, timeout=timeout)
        self._clients.append(c)
        return c

    def log(self) -> str:
        """Everything core printed so far (stdout and stderr)."""
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def cli_args(self) -> list[str]:
        """``--endpoint … --id …`` for ``rov`` subcommands aimed at this core."""
        return ["--endpoint", self.endpoint, "--id", self.vehicle_id]

    def stop(self, grace: float = 5.0) -> int | None:
        """SIGINT, wait up to ``grace`` s, then SIGKILL. Returns the exit code. Idempotent."""
        for c in self._clients:
            with contextlib.suppress(Exception):
                c.close()
        self._clients.clear()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(grace)
            except subprocess.TimeoutExpired:
                warnings.warn(f"core {self.vehicle_id} ignored SIGINT for {grace} s; killed")
                self.proc.kill()
                self.proc.wait(5)
        return self.proc.returncode


@contextlib.contextmanager
def start_core(vehicle: str = "minerva-thesis", vehicle_id: str | None = None, port: int | None = None,
               rate: float | None = None, startup_timeout: float = 30.0,
               extra_args: tuple[str, ...] = ()) -> Iterator[CoreProcess]:
    """Run ``python -m core.cli core`` on 127.0.0.1:``port`` (default: a free one) until the block ends.

    Ready means: a client sees core's liveliness token and the latest-state query answers. If core
    exits or is not ready within ``startup_timeout`` s the block fails with core's output.
    """
    port = port or free_port()
    vehicle_id = vehicle_id or unique_vehicle_id()
    endpoint = endpoint_of(port)
    log_fd, log_name = tempfile.mkstemp(prefix=f"core-{vehicle_id}-", suffix=".log")
    args = [sys.executable, "-m", "core.cli", "core", "--endpoint", endpoint, "--id", vehicle_id,
            "--vehicle", vehicle, *extra_args]
    if rate is not None:
        args += ["--rate", str(rate)]
    proc = subprocess.Popen(args, cwd=REPO, stdout=log_fd, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    os.close(log_fd)
    cp = CoreProcess(endpoint, port, vehicle_id, vehicle, proc, Path(log_name))
    try:
        _wait_ready(cp, startup_timeout)
        yield cp
    finally:
        cp.stop()
        with contextlib.suppress(OSError):
            os.unlink(log_name)


def _wait_ready(cp: CoreProcess, timeout: float) -> None:
    from core.client import CoreUnavailable

    deadline = time.monotonic() + timeout
    client = None
    try:
        while time.monotonic() < deadline:
            if not cp.alive:
                raise RuntimeError(f"core exited with {cp.proc.returncode} before it was ready:\n{cp.log()}")
            if client is None:
                try:
                    client = _new_client(cp.endpoint, cp.vehicle_id, 0.5, "--no-auth" in cp.proc.args).open()
                except _open_errors():
                    time.sleep(0.05)
                    continue
            try:
                if client.core_alive(timeout=0.5) and client.state(timeout=0.5):
                    return
            except CoreUnavailable:
                pass
            time.sleep(0.02)
        raise RuntimeError(f"core not ready within {timeout} s:\n{cp.log()}")
    finally:
        if client is not None:
            client.close()


# --- fixtures -------------------------------------------------------------------------------------
def _factory() -> tuple[Callable[..., CoreProcess], contextlib.ExitStack]:
    stack = contextlib.ExitStack()

    def make(**kwargs) -> CoreProcess:
        return stack.enter_context(start_core(**kwargs))

    return make, stack


@pytest.fixture
def core_factory() -> Iterator[Callable[..., CoreProcess]]:
    """``core_factory(vehicle=..., vehicle_id=..., port=..., rate=...)`` → a started CoreProcess,
    stopped when the test ends (all of them, in reverse order)."""
    make, stack = _factory()
    with stack:
        yield make


@pytest.fixture(scope="module")
def module_core_factory() -> Iterator[Callable[..., CoreProcess]]:
    """Like ``core_factory`` but the cores live until the test module ends (share them to save
    start-up time; tests using one must not depend on each other's order)."""
    make, stack = _factory()
    with stack:
        yield make


@pytest.fixture
def core(core_factory) -> CoreProcess:
    """A fresh core (twin minerva-thesis, idle, disarmed) for one test."""
    return core_factory()


@pytest.fixture
def client_factory() -> Iterator[Callable[..., Any]]:
    """``client_factory(endpoint_or_core, vehicle_id=None, timeout=2.0)`` → an opened Client,
    closed when the test ends. Pass a CoreProcess, or an endpoint and a vehicle id."""
    clients: list = []

    def make(target, vehicle_id: str | None = None, timeout: float = 2.0, deadline: float = 10.0):
        if isinstance(target, CoreProcess):
            endpoint, vehicle_id = target.endpoint, vehicle_id or target.vehicle_id
        else:
            endpoint = target
        if vehicle_id is None:
            raise TypeError("give a vehicle id with an endpoint")
        c = open_client(endpoint, vehicle_id, timeout=timeout, deadline=deadline)
        clients.append(c)
        return c

    try:
        yield make
    finally:
        for c in reversed(clients):
            with contextlib.suppress(Exception):
                c.close()


@pytest.fixture
def client(core, client_factory):
    """An opened Client of the ``core`` fixture's core."""
    return client_factory(core)


def reject(fn, field, reason_part):
    """Call ``fn``; it must raise ValidationError naming ``field`` with ``reason_part`` in the reason."""
    from core.errors import ValidationError

    with pytest.raises(ValidationError) as e:
        fn()
    assert e.value.field == field, e.value
    assert reason_part in e.value.reason, e.value
    return e.value
