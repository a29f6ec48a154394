"""Browser-test fixtures: core and the HMI as subprocesses on loopback, Debian's chromium driven by
Playwright, and a small page object for the HMI.

- fixture ``stack`` (module scope) — a real ``rov core`` (from ``tests/conftest.py``'s
  :func:`start_core`) and a real ``rov hmi`` pointing at it, each on its own free port of 127.0.0.1,
  plus an opened :class:`core.client.Client` for asserting core's side of every action.
  ``stack.kill_core()`` SIGKILLs core, ``stack.restart_core()`` starts it again on the same endpoint
  and vehicle id. Everything is stopped in teardown (SIGINT, wait, SIGKILL).
- fixture ``open_browser`` (module scope) — ``open_browser()`` launches ``/usr/bin/chromium``
  headless with the project's flags and a fresh ``--user-data-dir`` and returns an :class:`HmiPage`
  on the HMI, already showing LINK OK. Every browser is closed in teardown.
- :data:`SCREENSHOTS` — where the tests save their PNGs (``test-artifacts/screenshots/``, git-ignored).

Tests here never sleep for long: every wait polls a condition with a deadline.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

from core.up import stop_process
from hmi.bench import http_ok

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1600, "height": 1000}
SCREENSHOTS = REPO / "test-artifacts" / "screenshots"
PAGE_TIMEOUT_MS = 60_000          # first load compiles SwiftShader shaders: 8–25 s on 2 cores
ACTION_TIMEOUT_MS = 30_000        # one click or query; generous: the CI machine may be busy


def _load_shared():
    """tests/conftest.py's helpers (free ports, start_core, wait_for): the module pytest loaded as
    ``conftest`` (this package's conftest is ``browser.conftest``, so it does not shadow it), or the
    file loaded on its own if pytest has not loaded it."""
    path = REPO / "tests" / "conftest.py"
    mod = sys.modules.get("conftest")
    if mod is not None and Path(getattr(mod, "__file__", "")).resolve() == path:
        return mod
    spec = importlib.util.spec_from_file_location("rov_tests_shared", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


shared = _load_shared()
free_port, wait_for, start_core, unique_vehicle_id = (shared.free_port, shared.wait_for, shared.start_core,
                                                      shared.unique_vehicle_id)
LOOPBACK = shared.LOOPBACK


report: dict[str, object] = {}      # figures the tests measured, printed at the end of the run


def settle_gui() -> None:
    """viser's client sends GUI updates through one sender throttled to 50 ms: a second update within
    50 ms replaces the first. A test waits it out between two."""
    time.sleep(0.12)


def pytest_terminal_summary(terminalreporter) -> None:
    # the figures travel on the tests' reports (user_properties), so they reach this summary from a
    # pytest-xdist worker as well
    merged: dict = {}
    for reports in terminalreporter.stats.values():
        for rep in reports:
            for name, value in getattr(rep, "user_properties", ()):
                if name == "hmi-report":
                    merged.update(value)
    if merged:
        terminalreporter.section("HMI browser tests")
        for key, value in merged.items():
            terminalreporter.write_line(f"{key}: {value}")


_open_pages: list["HmiPage"] = []
_stacks: list["Stack"] = []


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """On a failure, a screenshot of every open browser (failed-<test>-<browser>.png); the figures of
    :data:`report` so far on every test's report."""
    outcome = yield
    rep = outcome.get_result()
    if call.when == "call" and report:
        rep.user_properties.append(("hmi-report", dict(report)))
    if rep.failed and call.when == "call":
        for hp in list(_open_pages):
            with contextlib.suppress(Exception):
                if not hp.page.is_closed():
                    hp.screenshot(f"failed-{item.name}-{hp.name}")
        if _stacks:
            rep.sections.append(("hmi log", _stacks[-1].hmi.log()[-4000:]))
            rep.sections.append(("core log", _stacks[-1].core.log()[-4000:]))


def pytest_collection_modifyitems(config, items) -> None:
    """Everything under tests/browser/ carries the ``browser`` marker (``-m 'not browser'`` skips it)."""
    here = Path(__file__).resolve().parent
    for item in items:
        if here in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.browser)


BROWSER_NICE = 10


@pytest.fixture(scope="session", autouse=True)
def browsers_yield_the_cpu() -> None:
    """In a pytest-xdist worker the browser tests (and the core and HMI they start, which inherit it) run at
    niceness 10: the other worker's tests hold real-time deadlines (a liveliness lease, a link's timeout), the
    browser tests' waits are generous. Chromium's own UI and GPU threads do not keep it: run as root, chromium
    gives them display priority (nice −8) whatever it inherits."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        with contextlib.suppress(OSError):
            os.nice(BROWSER_NICE)


# --- the HMI process --------------------------------------------------------------------------------
@dataclass
class HmiProcess:
    port: int
    proc: subprocess.Popen
    log_path: Path

    @property
    def url(self) -> str:
        """The page without a token (refused: 403)."""
        return f"http://{LOOPBACK}:{self.port}/"

    def printed_url(self, role: str) -> str | None:
        """The operator or observer URL the HMI printed when it started (``hmi: operator URL …``)."""
        for line in self.log().splitlines():
            if line.startswith(f"hmi: {role} URL "):
                return line.split(" URL ", 1)[1].strip()
        return None

    @property
    def operator_url(self) -> str:
        return self.printed_url("operator")

    @property
    def observer_url(self) -> str:
        return self.printed_url("observer")

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, grace: float = 5.0) -> int | None:
        return stop_process(self.proc, grace)


@contextlib.contextmanager
def start_hmi(endpoint: str, vehicle_id: str, port: int | None = None,
              startup_timeout: float = 60.0, extra_args: tuple[str, ...] = ()) -> Iterator[HmiProcess]:
    """``python -m core.cli hmi --endpoint ENDPOINT --id ID --port PORT [EXTRA_ARGS]`` until the block
    ends; ready when its HTTP server answers."""
    port = port or free_port()
    log_fd, log_name = tempfile.mkstemp(prefix=f"hmi-{vehicle_id}-", suffix=".log")
    proc = subprocess.Popen([sys.executable, "-m", "core.cli", "hmi", "--endpoint", endpoint, "--id", vehicle_id,
                             "--host", LOOPBACK, "--port", str(port), *extra_args],
                            cwd=REPO, stdout=log_fd, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    os.close(log_fd)
    hp = HmiProcess(port, proc, Path(log_name))
    try:
        deadline = time.monotonic() + startup_timeout
        while hp.printed_url("operator") is None or not http_ok(hp.operator_url):
            if proc.poll() is not None:
                raise RuntimeError(f"hmi exited with {proc.returncode}:\n{hp.log()}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"hmi not serving within {startup_timeout} s:\n{hp.log()}")
            time.sleep(0.1)
        yield hp
    finally:
        hp.stop()
        with contextlib.suppress(OSError):
            os.unlink(log_name)


@dataclass
class Stack:
    """core + hmi + a client of core. ``core`` is replaced by :meth:`restart_core`."""

    core: Any
    hmi: HmiProcess
    client: Any
    _stack: contextlib.ExitStack
    _killed: list = field(default_factory=list)

    @property
    def url(self) -> str:
        """The operator URL the HMI printed (with its token)."""
        return self.hmi.operator_url + "&fixedDpr=0.5"

    @property
    def observer_url(self) -> str:
        return self.hmi.observer_url + "&fixedDpr=0.5"

    def state(self) -> dict:
        return self.client.state(timeout=1.0)

    def param(self, name: str) -> Any:
        return next(p["value"] for p in self.client.params(timeout=2.0) if p["name"] == name)

    def kill_core(self) -> None:
        """SIGKILL core (no goodbye: its liveliness token and TCP link just vanish)."""
        self.core.proc.kill()
        self.core.proc.wait(5)
        self._killed.append(self.core)

    def restart_core(self, startup_timeout: float = 30.0):
        """Start core again on the same endpoint and vehicle id (stopped at the end of the module)."""
        old = self.core
        self.core = self._stack.enter_context(start_core(vehicle_id=old.vehicle_id, port=old.port,
                                                         startup_timeout=startup_timeout))
        return self.core


@pytest.fixture(scope="module")
def stack() -> Iterator[Stack]:
    with contextlib.ExitStack() as es:
        core = es.enter_context(start_core(vehicle_id=unique_vehicle_id("b")))
        hmi = es.enter_context(start_hmi(core.endpoint, core.vehicle_id))
        # the client must close before core stops (ExitStack unwinds in reverse)
        client = shared.open_client(core.endpoint, core.vehicle_id, timeout=2.0)
        es.callback(client.close)
        s = Stack(core, hmi, client, es)
        _stacks.append(s)
        yield s
        _stacks.remove(s)
        if s.hmi.proc.poll() is not None:
            pytest.fail(f"the HMI died during the tests:\n{s.hmi.log()}")


# --- browsers -----------------------------------------------------------------------------------------
# Keeps a handle on the page's websocket worker (viser talks to the server from a Web Worker; the main
# thread posts {type: "send", message} to it), so a test can send a raw GUI message exactly as a
# modified client would — bypassing React and every disabled/min/max the page enforces.
NAME_HOOK = """try { const k = "viser-user:rov.hmi.operator";
  if (localStorage.getItem(k) === null) localStorage.setItem(k, %s); } catch (e) {}"""
WORKER_HOOK = """
(() => {
  const orig = Worker.prototype.postMessage;
  window.__viserWorkers = [];
  Worker.prototype.postMessage = function (data, ...rest) {
    if (data && (data.type === "set_server" || data.type === "zstd_wasm" || data.type === "send")
        && !window.__viserWorkers.includes(this)) window.__viserWorkers.push(this);
    return orig.call(this, data, ...rest);
  };
})();
"""


class HmiPage:
    """One browser on the HMI, with the few actions and readings the tests need."""

    def __init__(self, page, stack: Stack, name: str):
        self.page = page
        self.stack = stack
        self.name = name

    # --- reading ----------------------------------------------------------------------------------
    def link(self) -> str | None:
        return self.page.get_by_test_id("status-bar").get_attribute("data-link", timeout=5_000)

    def link_text(self) -> str:
        return self.page.get_by_test_id("link").inner_text(timeout=5_000)

    def clock_step(self) -> int | None:
        step = self.page.get_by_test_id("telemetry-clock").get_attribute("data-step", timeout=5_000)
        return None if step is None else int(step)

    def alerts(self) -> list[str]:
        """The text of every notification on screen (read at once: they close by themselves)."""
        return self.page.evaluate("() => [...document.querySelectorAll('[role=alert]')].map(e => e.innerText)")

    def wait_alert(self, *fragments: str, timeout: float = 10.0) -> str:
        """The text of a notification containing every fragment (polled)."""
        def found():
            for text in self.alerts():
                if all(f in text for f in fragments):
                    return text
            return None
        return wait_for(found, timeout, interval=0.1, what=f"a notification with {fragments!r} on {self.name}")

    def button(self, name: str):
        return self.page.get_by_role("button", name=name, exact=True)

    def number(self, label: str):
        return self.page.get_by_label(label, exact=True)

    def charts(self) -> dict[str, dict]:
        """Every mounted uPlot chart, by title, as the page holds it (viser's e2e testpoint
        ``window.__viserTestpoints.uplots``): points, the last x, the x-axis end shown, and the last
        value of each series."""
        return self.page.evaluate("""() => {
            const reg = (window.__viserTestpoints || {}).uplots || {};
            const out = {};
            for (const {chart} of Object.values(reg)) {
              const title = chart.root.querySelector('.u-title');
              const x = chart.data[0];
              out[title ? title.innerText : '?'] = {
                n: x.length, x_last: x[x.length - 1], x_shown_max: chart.scales.x.max,
                last: chart.data.slice(1).map(s => s[s.length - 1]),
                width: chart.width, height: chart.height};
            }
            return out;
          }""")

    def clock_time(self) -> float | None:
        """Core's time ``t`` shown by the telemetry clock."""
        text = self.page.get_by_test_id("telemetry-clock").inner_text()
        return float(text.split()[1]) if text.startswith("t ") else None

    def legend_value(self, chart: str, series: str) -> float | None:
        """The latest value the legend under chart ``chart`` shows for ``series`` (no hovering: the HMI's
        legends show it all the time); None while it shows "–"."""
        loc = self.page.locator(f'[data-testid="legend"][data-chart="{chart}"] [data-series="{series}"]').first
        text = loc.get_attribute("data-value", timeout=5_000)
        return float(text) if text else None

    # --- waiting ------------------------------------------------------------------------------------
    def wait_link(self, link: str = "OK", timeout: float = 30.0) -> None:
        wait_for(lambda: self.link() == link, timeout, interval=0.05, what=f"data-link={link} on {self.name}")

    def wait_ready(self, timeout: float = 30.0) -> None:
        """Status bar showing LINK OK and the telemetry clock advancing (the session exists server-side:
        the HMI builds the status bar only once viser has registered this browser)."""
        self.page.get_by_test_id("status-bar").wait_for(timeout=PAGE_TIMEOUT_MS)
        self.wait_link("OK", timeout=timeout)
        first = wait_for(self.clock_step, timeout, interval=0.05, what="a telemetry clock")
        wait_for(lambda: (self.clock_step() or 0) > first, timeout, interval=0.05, what="the telemetry clock to advance")
        self.button("Go to set-point").wait_for(state="visible", timeout=PAGE_TIMEOUT_MS)   # the DP tab is built too

    def layout(self) -> str | None:
        # the page's own timeout: a second browser on a busy 2-core machine may not answer for 15 s and more
        # (the element is there; the page's main thread is not free to look)
        return self.page.get_by_test_id("layout").get_attribute("data-layout", timeout=PAGE_TIMEOUT_MS)

    def estop(self):
        """The E-STOP button, whether latched ("E-STOP LATCHED") or not."""
        return self.page.get_by_role("button", name="E-STOP").first

    # --- acting -------------------------------------------------------------------------------------
    def core_session_id(self) -> str:
        """Core's session id for this browser (what the HMI sends with its commands), from the browser's
        stored id and the credentials file's HMI secret — as the HMI makes it."""
        from core.security import load
        from hmi.control import BROWSER_KEY, browser_client_id

        browser_id = self.page.evaluate("(k) => localStorage.getItem('viser-user:' + k)", BROWSER_KEY)
        assert browser_id, f"{self.name} has not stored its id yet"
        return browser_client_id(load().secret, browser_id)

    def command(self, name: str, payload: dict | None = None, timeout: float | None = None) -> dict:
        """A command from the test's script as this browser's operator (core's control authority lets only
        the holder command, and this browser may hold control)."""
        return self.stack.client.command(name, {**(payload or {}), "client": self.core_session_id()},
                                         timeout=timeout)

    def ensure_control(self) -> None:
        take = self.button("Take control")
        if take.count():              # the label is "You have control" while this browser holds it
            wait_for(lambda: take.is_enabled(), 30.0, interval=0.1, what=f"Take control enabled on {self.name}")
            take.click(force=True)
            self.confirm_modal("Take control?")
            self.wait_alert("You have control", timeout=30.0)
        wait_for(lambda: self.button("You have control").count() == 1, 30.0, interval=0.05,
                 what=f"control on {self.name}")

    def set_layout(self, name: str, timeout: float = 60.0) -> None:
        """Choose "pilot" or "engineer" in the Layout dropdown (remembered by this browser)."""
        if self.layout() == name:
            return
        box = self.page.get_by_role("combobox", name="Layout")
        # generous: right after a page load the browser is still busy with the 3D scene (30 s seen)
        box.click(force=True, timeout=PAGE_TIMEOUT_MS)
        self.page.get_by_role("option", name=name.capitalize(), exact=True).click(force=True, timeout=PAGE_TIMEOUT_MS)
        wait_for(lambda: self.layout() == name, timeout, interval=0.1, what=f"the {name} layout on {self.name}")

    def confirm_modal(self, title: str) -> None:
        dialog = self.page.get_by_role("dialog", name=title)
        dialog.wait_for(timeout=ACTION_TIMEOUT_MS)
        dialog.get_by_role("button", name="Confirm").click()
        dialog.wait_for(state="detached", timeout=10_000)

    def close(self) -> None:
        """Close this browser (the HMI forgets it; if it held control, nobody has it)."""
        self.page.context.close()

    def close_webgl_warning(self) -> None:
        """viser's 'Software WebGL rendering detected' toast covers part of the 3D view."""
        warning = self.page.get_by_role("alert").filter(has_text="Software WebGL")
        if warning.count():
            warning.get_by_role("button").first.click()
            warning.wait_for(state="detached", timeout=5_000)

    def raw_gui_update(self, element_id: str, updates: dict) -> int:
        """Send ``GuiUpdateMessage(uuid, updates)`` through this page's websocket, like a modified
        client would (no React, no disabled/min/max). Returns how many websocket workers got it."""
        return self.page.evaluate(
            """([uuid, updates]) => {
                 for (const w of window.__viserWorkers)
                   w.postMessage({type: "send", message: {type: "GuiUpdateMessage", uuid, updates}});
                 return window.__viserWorkers.length;
               }""", [element_id, updates])

    def screenshot(self, name: str) -> Path:
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        path = SCREENSHOTS / f"{name}.png"
        t0 = time.monotonic()
        self.page.screenshot(path=str(path))
        report["time in page.screenshot (s)"] = round(float(report.get("time in page.screenshot (s)", 0))
                                                      + time.monotonic() - t0, 1)
        return path


@pytest.fixture(scope="session")
def playwright_instance():
    sync_api = pytest.importorskip("playwright.sync_api")
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    pw = sync_api.sync_playwright().start()
    try:
        yield pw
    finally:
        pw.stop()


def launch_browser(playwright_instance, user_dir: str, viewport: dict | None = None):
    """Debian's chromium on a fresh profile ``user_dir``, with the flags CI asks for and the page's
    websocket worker within reach of :meth:`HmiPage.raw_gui_update`."""
    ctx = playwright_instance.chromium.launch_persistent_context(
        user_dir, executable_path=CHROMIUM, args=CHROMIUM_FLAGS, headless=True, viewport=viewport or VIEWPORT)
    ctx.set_default_timeout(ACTION_TIMEOUT_MS)
    ctx.add_init_script(WORKER_HOOK)
    return ctx


@pytest.fixture(scope="module")
def open_browser(playwright_instance, stack) -> Iterator[Callable[..., HmiPage]]:
    """``open_browser(name, viewport=None)`` → an :class:`HmiPage` on the HMI (LINK OK, telemetry
    flowing). A smaller viewport makes a browser cheaper (SwiftShader renders fewer pixels)."""
    contexts: list = []
    dirs: list[str] = []

    def make(name: str = "browser", viewport: dict | None = None, url: str | None = None,
             operator: str | None = "") -> HmiPage:
        """``url``: another page than the operator URL (the observer's); ``operator``: the name this
        browser has stored already (default: ``name``; None: none, the HMI asks for it)."""
        user_dir = tempfile.mkdtemp(prefix=f"chromium-{name}-")
        dirs.append(user_dir)
        ctx = launch_browser(playwright_instance, user_dir, viewport)
        contexts.append(ctx)
        if operator is not None:          # as if this browser's operator had given their name before
            ctx.add_init_script(NAME_HOOK % json.dumps(operator or name))
        page = ctx.pages[0] if ctx.pages else ctx.new_page()
        page.goto(url or stack.url, timeout=PAGE_TIMEOUT_MS)
        hp = HmiPage(page, stack, name)
        _open_pages.append(hp)
        hp.wait_ready()
        return hp

    try:
        yield make
    finally:
        _open_pages.clear()
        for ctx in reversed(contexts):
            with contextlib.suppress(Exception):
                ctx.close()
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)
