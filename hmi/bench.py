"""HMI benchmark (``rov bench hmi [--browsers 3] [--duration 20] [--layout pilot] [--motion still|dp] [--json]``):
telemetry-to-browser latency, the HMI server's CPU share, and core's loop timing with browsers attached.
Needs the test extra (Playwright: ``pip install -e '.[test]'``) and Debian's ``/usr/bin/chromium``.

It starts ``rov core`` and ``rov hmi`` as subprocesses on free ports of 127.0.0.1, then:

1. samples core's loop statistics (``state.loop``) for ``--baseline`` s with the HMI up and no browser;
2. attaches one headless chromium (Debian's ``/usr/bin/chromium`` through Playwright, software WebGL)
   and, for ``--baseline`` s, records in the page — with a MutationObserver on the element
   ``data-testid=telemetry-clock`` — ``Date.now()/1000 - data-wall`` for every new telemetry step
   shown (``data-wall`` is core's Unix time when it built that state message, so this is core →
   Zenoh → HMI → websocket → DOM), and the HMI process's CPU time from ``/proc/<pid>/stat``;
3. attaches more browsers, up to ``--browsers``, and measures the same for ``--duration`` s, plus core's
   loop statistics again — the figures the targets are judged on: telemetry p95 < 100 ms, core's
   period error p99 < 2 ms and no overrun.

Core and browsers share the machine here, whereas in service the browsers run on the operators'
computers: by default they start at niceness 10 (``--browser-nice 0`` for equal priority, the worst
case) — chromium, run as root, still gives its UI and GPU threads display priority (nice −8). The 1-minute
load average is reported with each phase.

Core's state message has ``loop.period_error_ms`` and ``loop.step_time_ms`` of each step and a running
``overruns`` count; it does not publish periods core skipped after an overrun (those steps never
happen, so no sample shows them) — ``overruns`` is the only trace of them.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from core.up import stop_process     # hmi/bench.py is the HMI benchmark's composition root (see test_layers)


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1600, "height": 1000}
LOOPBACK = "127.0.0.1"
REPO = Path(__file__).resolve().parent.parent

# Installed in the page: one latency sample per new telemetry step shown.
LATENCY_PROBE = """() => {
  window.__latency = [];
  window.__latencySplit = [];      // [core → HMI, HMI → page] of each sample
  let lastStep = null;
  const read = () => {
    const el = document.querySelector('[data-testid=telemetry-clock]');
    if (!el) return;
    const step = el.getAttribute('data-step');
    if (step === null || step === lastStep) return;
    lastStep = step;
    const wall = parseFloat(el.getAttribute('data-wall'));
    const sent = parseFloat(el.getAttribute('data-sent'));
    const now = Date.now() / 1000;
    if (wall > 0) window.__latency.push(now - wall);
    if (wall > 0 && sent > 0) window.__latencySplit.push([sent - wall, now - sent]);
  };
  if (window.__latencyObserver) window.__latencyObserver.disconnect();
  window.__latencyObserver = new MutationObserver(read);
  window.__latencyObserver.observe(document.body, {subtree: true, childList: true, attributes: true,
                                                   attributeFilter: ['data-step', 'data-wall', 'data-sent']});
  read();
  // the page's main thread: time in tasks over 50 ms (the browser's "long tasks"), from now on
  window.__longTasksMs = 0;
  if (window.__longTaskObserver) window.__longTaskObserver.disconnect();
  try {
    window.__longTaskObserver = new PerformanceObserver((list) => {
      for (const e of list.getEntries()) window.__longTasksMs += e.duration; });
    window.__longTaskObserver.observe({type: 'longtask'});
  } catch (e) {}
  // frame intervals: viser applies its messages and the 3D view redraws once per animation frame
  window.__frames = [];
  let last = performance.now();
  const tick = (now) => { window.__frames.push(now - last); last = now;
                          if (window.__frames.length < 100000) requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
  return true;
}"""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def percentile(values: list[float], q: float) -> float:
    """Linear-interpolated percentile (q in 0…100) of a non-empty list."""
    xs = sorted(values)
    if len(xs) == 1:
        return xs[0]
    k = (len(xs) - 1) * q / 100.0
    lo = int(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (all its threads), in seconds."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Proc:
    """A subprocess with its output in a temp file; stopped with SIGINT, then SIGKILL."""

    def __init__(self, name: str, args: list[str]):
        fd, self.log_path = tempfile.mkstemp(prefix=f"bench-{name}-", suffix=".log")
        self.name = name
        self.proc = subprocess.Popen(args, cwd=REPO, stdout=fd, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        os.close(fd)

    def log(self) -> str:
        with contextlib.suppress(OSError):
            return Path(self.log_path).read_text(errors="replace")
        return ""

    def printed_url(self, role: str = "operator") -> str | None:
        """The URL an HMI printed when it started (``hmi: operator URL …``, with its token)."""
        for line in self.log().splitlines():
            if line.startswith(f"hmi: {role} URL "):
                return line.split(" URL ", 1)[1].strip()
        return None

    def check(self) -> None:
        if self.proc.poll() is not None:
            raise RuntimeError(f"{self.name} exited with {self.proc.returncode}:\n{self.log()}")

    def stop(self, grace: float = 5.0) -> None:
        stop_process(self.proc, grace)
        with contextlib.suppress(OSError):
            os.unlink(self.log_path)


def _wait(predicate, timeout: float, what: str, procs=(), interval: float = 0.1):
    deadline = time.monotonic() + timeout
    while True:
        for p in procs:
            p.check()
        with contextlib.suppress(Exception):
            value = predicate()
            if value:
                return value
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what} not reached within {timeout} s")
        time.sleep(interval)


def http_ok(url: str) -> bool:
    """The URL answers 200 (the HMI is serving)."""
    try:
        with urllib.request.urlopen(url, timeout=1.0) as r:
            return r.status == 200
    except OSError:
        return False


class StateSampler:
    """Every state message core publishes, with its arrival time (the callback only stores)."""

    def __init__(self, client):
        self.samples: list[tuple[float, bytes]] = []
        client.subscribe_state(lambda raw: self.samples.append((time.monotonic(), raw)))

    def between(self, t0: float, t1: float) -> dict:
        import msgspec

        msgs = [msgspec.json.decode(raw) for t, raw in list(self.samples) if t0 <= t <= t1]
        if not msgs:
            return {"samples": 0}
        err = [m["loop"]["period_error_ms"] for m in msgs]
        step = [m["loop"]["step_time_ms"] for m in msgs]
        steps = [m["step"] for m in msgs]
        return {
            "samples": len(msgs),
            "period_error_ms": {"mean": round(statistics.fmean(err), 3), "p99": round(percentile(err, 99), 3),
                                "max": round(max(err), 3)},
            "step_time_ms": {"mean": round(statistics.fmean(step), 3), "p99": round(percentile(step, 99), 3),
                             "max": round(max(step), 3)},
            "overruns": msgs[-1]["loop"]["overruns"] - msgs[0]["loop"]["overruns"],
            # steps core ran that never reached us (a gap in the step numbers); missed deadlines do
            # not show here: core skips them without counting a step
            "messages_lost": (steps[-1] - steps[0] + 1) - len(set(steps)),
            "rate_hz": msgs[-1]["loop"]["rate_hz"],
        }


# ``--motion dp``: the vehicle flies DP transits around a 4 m box at 5–7 m depth, a new set-point every
# MOTION_PERIOD_S (given while it is still moving), so the pages draw a moving vehicle as in a dive
MOTION_SETPOINTS = ({"north": 4.0, "east": 0.0, "down": 5.0, "heading_deg": 0.0},
                    {"north": 4.0, "east": 4.0, "down": 7.0, "heading_deg": 90.0},
                    {"north": 0.0, "east": 4.0, "down": 5.0, "heading_deg": 180.0},
                    {"north": 0.0, "east": 0.0, "down": 6.0, "heading_deg": -90.0})
MOTION_PERIOD_S = 8.0


class Motion:
    """Flies the vehicle through :data:`MOTION_SETPOINTS` from a thread, as a script client holding control."""

    def __init__(self, client):
        import threading

        self.client = client
        self._stop = threading.Event()
        for name, payload in (("control", {"action": "take", "name": "bench"}), ("arm", {}),
                              ("mode", {"mode": "dp"})):
            reply = client.command(name, payload)
            if not reply.get("ok"):
                raise RuntimeError(f"--motion dp: core refused {name}: {reply.get('reason')}")
        client.keep_alive()
        self._thread = threading.Thread(target=self._run, name="bench-motion", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        k = 0
        while not self._stop.is_set():
            with contextlib.suppress(Exception):            # a slow reply: the next set-point comes anyway
                self.client.command("setpoint", MOTION_SETPOINTS[k % len(MOTION_SETPOINTS)])
            k += 1
            self._stop.wait(MOTION_PERIOD_S)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


class Browsers:
    def __init__(self, url: str, layout: str = "pilot"):
        from playwright.sync_api import sync_playwright

        self.url = url
        self.layout = layout
        self._pw = sync_playwright().start()
        self.pages: list = []
        self._contexts: list = []
        self._dirs: list[str] = []
        self.websocket_counts: list[list[float]] = []

    def open(self) -> None:
        d = tempfile.mkdtemp(prefix="bench-chromium-")
        self._dirs.append(d)
        ctx = self._pw.chromium.launch_persistent_context(d, executable_path=CHROMIUM, args=CHROMIUM_FLAGS,
                                                          headless=True, viewport=VIEWPORT)
        self._contexts.append(ctx)
        ctx.set_default_timeout(60_000)
        # a named operator already (the HMI would ask a fresh browser for its name, covering the page)
        ctx.add_init_script('try { localStorage.setItem("viser-user:rov.hmi.operator", "bench %d"); } catch (e) {}'
                            % len(self._contexts))
        page = ctx.pages[0] if ctx.pages else ctx.new_page()
        # what the HMI server sends this page over viser's websocket (frames, bytes): the page's work follows
        # it — every scene or widget update is a re-render —, whatever the machine's load
        counts = [0.0, 0.0]
        self.websocket_counts.append(counts)

        def on_frame(payload, counts=counts):
            counts[0] += 1.0
            counts[1] += len(payload)

        page.on("websocket", lambda ws: ws.on("framereceived", on_frame))
        page.goto(self.url, timeout=90_000)
        bar = page.get_by_test_id("status-bar")
        bar.wait_for(timeout=90_000)
        _wait(lambda: bar.get_attribute("data-link") == "OK", 30.0, "LINK OK in the browser")
        clock = page.get_by_test_id("telemetry-clock")
        _wait(lambda: clock.get_attribute("data-step") is not None, 30.0, "telemetry in the browser")
        if self.layout != "pilot":
            choose_layout(page, self.layout)
        self.pages.append(page)

    def start_probes(self) -> None:
        for page in self.pages:
            page.evaluate(LATENCY_PROBE)

    def settle(self, timeout: float = 30.0, below_ms: float = 250.0) -> float | None:
        """After attaching, a browser first works through its backlog (scene, mesh, every widget):
        wait until every page shows telemetry less than ``below_ms`` old (median of its last 20
        updates), at most ``timeout`` s. Returns how long that took, None if it never got there."""
        t0 = time.monotonic()
        self.start_probes()
        while time.monotonic() - t0 < timeout:
            time.sleep(1.0)
            recent = [xs[-20:] for xs in self.latencies_ms()]
            if all(xs and statistics.median(xs) < below_ms for xs in recent):
                return round(time.monotonic() - t0, 1)
            self.start_probes()
        return None

    def latencies_ms(self) -> list[list[float]]:
        return [[x * 1e3 for x in page.evaluate("window.__latency")] for page in self.pages]

    def latency_split_ms(self) -> tuple[list[float], list[float]]:
        """Every sample's two parts, pooled over the pages: (core → HMI, HMI → page)."""
        pairs = [pair for page in self.pages for pair in page.evaluate("window.__latencySplit || []")]
        return [a * 1e3 for a, _ in pairs], [b * 1e3 for _, b in pairs]

    def websocket_totals(self) -> list[tuple[float, float]]:
        """(frames, bytes) each page has received over its websocket so far."""
        for page in self.pages:
            page.evaluate("1")            # Playwright hands its queued websocket events to on_frame here
        return [(c[0], c[1]) for c in self.websocket_counts[:len(self.pages)]]

    def long_tasks_ms(self) -> list[float]:
        """Each page's main-thread time in long tasks (> 50 ms) since the probes were installed."""
        return [float(page.evaluate("window.__longTasksMs || 0")) for page in self.pages]

    def frame_intervals_ms(self) -> list[float]:
        return [x for page in self.pages for x in page.evaluate("window.__frames || []")]

    def close(self) -> None:
        for ctx in self._contexts:
            with contextlib.suppress(Exception):
                ctx.close()
        with contextlib.suppress(Exception):
            self._pw.stop()
        for d in self._dirs:
            shutil.rmtree(d, ignore_errors=True)


def choose_layout(page, layout: str) -> None:
    """Pick ``layout`` ("pilot" or "engineer") in the page's Layout dropdown and wait for it."""
    name = layout.capitalize()
    box = page.get_by_role("combobox", name="Layout")
    if box.input_value() != name:
        box.click()
        page.get_by_role("option", name=name, exact=True).click()
    _wait(lambda: page.get_by_test_id("layout").get_attribute("data-layout") == layout, 30.0,
          f"the {layout} layout in the browser")


def _latency_stats(per_page: list[list[float]], frames: list[float],
                   split: tuple[list[float], list[float]] = ([], [])) -> dict:
    pooled = [x for xs in per_page for x in xs]
    if not pooled:
        return {"p50": None, "p95": None, "samples": 0}
    parts = {name: {"p50": round(percentile(xs, 50), 1), "p95": round(percentile(xs, 95), 1)}
             for name, xs in zip(("core_to_hmi", "hmi_to_page"), split) if xs}
    return {"p50": round(percentile(pooled, 50), 1), "p95": round(percentile(pooled, 95), 1), **parts,
            "max": round(max(pooled), 1), "samples": len(pooled),
            "per_browser_p95": [round(percentile(xs, 95), 1) if xs else None for xs in per_page],
            "frame_interval_ms": ({"p50": round(percentile(frames, 50), 1), "p95": round(percentile(frames, 95), 1)}
                                  if frames else None)}


def _measure(seconds: float, hmi_pid: int, browsers: Browsers | None):
    """Sample for ``seconds``: (t0, t1, HMI CPU %, latency stats or None, 1-min load average)."""
    ws0: list[tuple[float, float]] = []
    if browsers is not None:
        browsers.start_probes()
        ws0 = browsers.websocket_totals()
    c0, t0 = cpu_seconds(hmi_pid), time.monotonic()
    time.sleep(seconds)
    c1, t1 = cpu_seconds(hmi_pid), time.monotonic()
    latency = None
    if browsers is not None:
        latency = _latency_stats(browsers.latencies_ms(), browsers.frame_intervals_ms(), browsers.latency_split_ms())
        ws1 = browsers.websocket_totals()
        per_page = [((f1 - f0) / (t1 - t0), (b1 - b0) / (t1 - t0) / 1e3) for (f0, b0), (f1, b1) in zip(ws0, ws1)]
        latency["long_tasks_percent"] = round(statistics.fmean(browsers.long_tasks_ms()) / (t1 - t0) / 10.0, 1)
        latency["websocket_per_page"] = {"frames_per_s": round(statistics.fmean(f for f, _ in per_page), 1),
                                         "kb_per_s": round(statistics.fmean(b for _, b in per_page), 1)}
    return t0, t1, round((c1 - c0) / (t1 - t0) * 100.0, 1), latency, round(os.getloadavg()[0], 2)


def run(duration: float = 20.0, vehicle: str = "minerva-thesis", log=print, browser_nice: int = 10,
        browsers_n: int = 3, baseline: float = 20.0, layout: str = "pilot", motion: str = "still") -> dict:
    import zenoh

    from core.client import Client

    if not os.access(CHROMIUM, os.X_OK):
        raise RuntimeError(f"{CHROMIUM} is not installed (apt-get install chromium)")
    vid = f"bench{os.getpid()}"
    core_port, hmi_port = free_port(), free_port()
    endpoint = f"tcp/{LOOPBACK}:{core_port}"
    n = str(browsers_n)
    procs: list[Proc] = []
    client = None
    browsers = None
    mover = None
    try:
        core = Proc("core", [sys.executable, "-m", "core.cli", "core", "--endpoint", endpoint, "--id", vid,
                             "--vehicle", vehicle])
        procs.append(core)

        def open_client():
            nonlocal client
            if client is None:
                try:
                    client = Client(endpoint, vid, timeout=1.0).open()
                except zenoh.ZError:
                    return False
            return client.core_alive(timeout=0.5) and client.state(timeout=0.5)

        _wait(open_client, 60.0, "core ready", [core])
        sampler = StateSampler(client)
        if motion == "dp":
            mover = Motion(client)
        hmi = Proc("hmi", [sys.executable, "-m", "core.cli", "hmi", "--endpoint", endpoint, "--id", vid,
                           "--host", LOOPBACK, "--port", str(hmi_port)])          # the vehicle: core's
        procs.append(hmi)
        _wait(lambda: hmi.printed_url() is not None and http_ok(hmi.printed_url()), 60.0, "HMI serving", [core, hmi])
        url = hmi.printed_url() + ("&" if "?" in hmi.printed_url() else "?") + "fixedDpr=0.5"
        time.sleep(2.0)                # let the HMI settle (link open, first parameters fetched)
        log(f"core {endpoint} and HMI {url} up; {baseline:g} s with 0 and 1 browser, {duration:g} s with "
            f"{browsers_n} ({layout} layout)")

        result: dict = {"latency_ms": {}, "hmi_cpu_percent": {}, "core_period_error_ms": {},
                        "core_step_time_ms": {}, "core_loop": {}, "load_average_1min": {}, "seconds": duration,
                        "baseline_seconds": baseline, "browsers": browsers_n, "layout": layout,
                        "browser_nice": browser_nice, "cpus": os.cpu_count(), "motion": motion}

        t0, t1, cpu, _, load = _measure(baseline, hmi.proc.pid, None)
        core0 = sampler.between(t0, t1)
        result["hmi_cpu_percent"]["0"] = cpu
        result["load_average_1min"]["0"] = load
        log(f"0 browsers: HMI {cpu:.1f} % CPU, core period error {core0.get('period_error_ms')}")

        if browser_nice:
            # Playwright's driver and the browsers inherit this process's niceness (core and the
            # HMI were started before and keep theirs): as if the browsers ran on other computers
            os.nice(browser_nice)
        browsers = Browsers(url, layout)
        browsers.open()
        result["catch_up_s"] = {"1": browsers.settle()}
        log(f"1 browser attached (caught up after {result['catch_up_s']['1']} s; None: not within 30 s)")
        _, _, cpu, lat, load = _measure(baseline, hmi.proc.pid, browsers)
        result["latency_ms"]["1"], result["hmi_cpu_percent"]["1"] = lat, cpu
        result["load_average_1min"]["1"] = load
        log(f"1 browser: latency {lat}, HMI {cpu:.1f} % CPU")

        for _ in range(browsers_n - 1):
            browsers.open()
        result["catch_up_s"][n] = browsers.settle()
        log(f"{n} browsers attached (caught up after {result['catch_up_s'][n]} s; None: not within 30 s)")
        t0, t1, cpu, lat, load = _measure(duration, hmi.proc.pid, browsers)
        coren = sampler.between(t0, t1)
        result["latency_ms"][n], result["hmi_cpu_percent"][n] = lat, cpu
        result["load_average_1min"][n] = load
        log(f"{n} browsers: latency {lat}, HMI {cpu:.1f} % CPU, core period error {coren.get('period_error_ms')}")

        for key, stats in (("0", core0), (n, coren)):
            result["core_period_error_ms"][key] = stats.get("period_error_ms")
            result["core_step_time_ms"][key] = stats.get("step_time_ms")
            result["core_loop"][key] = {k: stats.get(k) for k in ("samples", "overruns", "messages_lost", "rate_hz")}
        result["targets"] = verdict(result)
        for p in procs:
            p.check()
        return result
    finally:
        if mover is not None:
            mover.stop()
        if browsers is not None:
            browsers.close()
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
        for p in reversed(procs):
            p.stop()


TARGETS = {"latency_p95_ms": 100.0, "period_error_p99_ms": 2.0, "overruns": 0}


def verdict(r: dict) -> dict:
    """The targets, judged on the phase with every browser attached."""
    n = str(r["browsers"])
    p95 = (r["latency_ms"].get(n) or {}).get("p95")
    p99 = (r["core_period_error_ms"].get(n) or {}).get("p99")
    overruns = (r["core_loop"].get(n) or {}).get("overruns")
    return {
        "latency_p95_ms": {"value": p95, "target": f"< {TARGETS['latency_p95_ms']:g}",
                           "met": p95 is not None and p95 < TARGETS["latency_p95_ms"]},
        "period_error_p99_ms": {"value": p99, "target": f"< {TARGETS['period_error_p99_ms']:g}",
                                "met": p99 is not None and p99 < TARGETS["period_error_p99_ms"]},
        "overruns": {"value": overruns, "target": "0", "met": overruns == 0},
    }


def format_table(r: dict) -> str:
    def lat(key, field):
        v = (r["latency_ms"].get(key) or {}).get(field)
        return "—" if v is None else f"{v:.1f}"

    def lat_f(key, field):
        v = ((r["latency_ms"].get(key) or {}).get("frame_interval_ms") or {}).get(field)
        return "—" if v is None else f"{v:.1f}"

    def part(key, name):
        v = (r["latency_ms"].get(key) or {}).get(name)
        return "—" if not v else f"{v['p50']:.0f} / {v['p95']:.0f}"

    def ws(key, field):
        v = ((r["latency_ms"].get(key) or {}).get("websocket_per_page") or {}).get(field)
        return "—" if v is None else f"{v:.1f}"

    def core(key, field, which="core_period_error_ms"):
        v = (r[which].get(key) or {}).get(field)
        return "—" if v is None else f"{v:.3f}"

    n = str(r["browsers"])
    keys = ("0", "1", n)
    rows = [
        ("browsers attached", *keys),
        ("phase length [s]", *(f"{r['baseline_seconds']:g}", f"{r['baseline_seconds']:g}", f"{r['seconds']:g}")),
        ("telemetry → browser p50 [ms]", "—", lat("1", "p50"), lat(n, "p50")),
        ("telemetry → browser p95 [ms]", "—", lat("1", "p95"), lat(n, "p95")),
        ("telemetry → browser max [ms]", "—", lat("1", "max"), lat(n, "max")),
        ("  of which core → HMI p50 / p95 [ms]", "—", part("1", "core_to_hmi"), part(n, "core_to_hmi")),
        ("  of which HMI → page p50 / p95 [ms]", "—", part("1", "hmi_to_page"), part(n, "hmi_to_page")),
        ("browser frame interval p50 [ms]", "—", lat_f("1", "p50"), lat_f(n, "p50")),
        ("page main thread in long tasks [%]", "—", *(("—" if (r["latency_ms"].get(k) or {}).get("long_tasks_percent")
                                                         is None else f"{r['latency_ms'][k]['long_tasks_percent']:.1f}")
                                                        for k in ("1", n))),
        ("websocket to each page [frames/s]", "—", ws("1", "frames_per_s"), ws(n, "frames_per_s")),
        ("websocket to each page [kB/s]", "—", ws("1", "kb_per_s"), ws(n, "kb_per_s")),
        ("latency samples", "—", str((r["latency_ms"].get("1") or {}).get("samples", "—")),
         str((r["latency_ms"].get(n) or {}).get("samples", "—"))),
        ("HMI server CPU [% of one core]", *(f"{r['hmi_cpu_percent'].get(k, float('nan')):.1f}" for k in keys)),
        ("core period error mean [ms]", core("0", "mean"), "—", core(n, "mean")),
        ("core period error p99 [ms]", core("0", "p99"), "—", core(n, "p99")),
        ("core period error max [ms]", core("0", "max"), "—", core(n, "max")),
        ("core step time mean [ms]", core("0", "mean", "core_step_time_ms"), "—", core(n, "mean", "core_step_time_ms")),
        ("core step time p99 [ms]", core("0", "p99", "core_step_time_ms"), "—", core(n, "p99", "core_step_time_ms")),
        ("core overruns in the phase", str(r["core_loop"]["0"]["overruns"]), "—", str(r["core_loop"][n]["overruns"])),
        ("catch-up after attaching [s]", "—", *(("> 30" if r.get("catch_up_s", {}).get(k) is None
                                                  else f"{r['catch_up_s'][k]:.1f}") for k in ("1", n))),
        ("machine load average (1 min)", *(f"{r['load_average_1min'].get(k, float('nan')):.2f}" for k in keys)),
    ]
    width = max(len(row[0]) for row in rows)
    lines = [f"HMI benchmark: {r['browsers']} browsers ({r['layout']} layout, vehicle {r.get('motion', 'still')}) "
             f"for {r['seconds']:g} s, headless "
             f"chromium (software WebGL, nice {r['browser_nice']}) on {r['cpus']} CPUs"]
    for i, row in enumerate(rows):
        lines.append(f"  {row[0]:<{width}}  {row[1]:>9}  {row[2]:>9}  {row[3]:>9}")
        if i == 0:
            lines.append("  " + "-" * (width + 33))
    names = {"latency_p95_ms": "telemetry p95 [ms]", "period_error_p99_ms": "core period error p99 [ms]",
             "overruns": "core overruns"}
    for key, t in (r.get("targets") or verdict(r)).items():
        lines.append(f"  target {names[key]} {t['target']}: {t['value']} — {'met' if t['met'] else 'NOT MET'}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="rov bench hmi", description="Telemetry-to-browser latency, the HMI's CPU share "
                                 "and core's loop timing with headless browsers attached. Needs the test extra "
                                 "(pip install -e '.[test]') and Debian's chromium.")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    ap.add_argument("--browsers", type=int, default=3, help="browsers in the measured phase (default 3)")
    ap.add_argument("--duration", "--seconds", type=float, default=20.0,
                    help="seconds of the phase with every browser attached (default 20)")
    ap.add_argument("--baseline", type=float, default=None,
                    help="seconds of the phases with no browser and with one (default: --duration, at most 20)")
    ap.add_argument("--layout", choices=("pilot", "engineer"), default="pilot",
                    help="the browsers' HMI layout (default pilot; engineer adds every graph)")
    ap.add_argument("--vehicle", default="minerva-thesis", help="vehicle description (default minerva-thesis)")
    ap.add_argument("--browser-nice", type=int, default=10,
                    help="niceness of the browsers (default 10: they yield the CPU to core and the HMI, as "
                         "they would on the operators' own computers; 0: equal priority, the worst case)")
    ap.add_argument("--motion", choices=("still", "dp"), default="still",
                    help="the vehicle during the run: still (at the surface, disarmed; default) or dp (the bench "
                         "takes control and flies DP transits around a 4 m box, a new set-point every 8 s)")
    args = ap.parse_args(argv)
    if args.browsers < 1 or args.duration <= 0 or (args.baseline is not None and args.baseline <= 0):
        print("rov bench hmi: --browsers must be at least 1, --duration and --baseline positive", file=sys.stderr)
        return 64
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        print("rov bench hmi needs the test extra (Playwright): pip install -e '.[test]', and Debian's chromium "
              "(apt-get install chromium)", file=sys.stderr)
        return 2
    if not os.access(CHROMIUM, os.X_OK):
        print(f"rov bench hmi needs Debian's chromium at {CHROMIUM}: apt-get install chromium", file=sys.stderr)
        return 2
    log = lambda *a: print(*a, file=sys.stderr, flush=True)      # progress; the figures go to stdout
    baseline = args.baseline if args.baseline is not None else min(args.duration, 20.0)
    result = run(args.duration, args.vehicle, log=log, browser_nice=args.browser_nice, browsers_n=args.browsers,
                 baseline=baseline, layout=args.layout, motion=args.motion)
    if args.json:
        print(json.dumps(result))
    else:
        print(format_table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
