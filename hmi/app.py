"""The HMI process: a viser server for the browsers and a Zenoh client of core, nothing more.

One update thread pushes everything on a fixed schedule (design.md: never update in an unthrottled
loop): poses and the telemetry clock at 30 Hz inside ``server.atomic()``, the camera following the
vehicle at 10 Hz, instruments at 7.5 Hz, graphs at 2.5 Hz, status, events and parameters at 4 Hz,
trail and track at 2 Hz. Every state message also goes through the mission tracker, so a mission
that ends between two display ticks still ends on screen. The vehicle — mesh, thrusters, limits — is
core's description (``rov/<id>/vehicle``, fetched in a thread by ``hmi.vehicle_watch``): pages are
served before it arrives, and the scene and every page's vehicle-dependent parts are built when it
does, and again when a restarted core describes another vehicle. Safety defaults: bound to 127.0.0.1
unless told otherwise; the page and its websocket only with the operator's or the observer's token and
the websocket only from the page's own origin (``hmi.viser_guard``); viser's share tunnel removed;
every GUI update checked against its field before viser applies it, and every command checked here
(role, control) and again by core. Core holds control; the HMI sends the holder browser's heartbeat.
"""

from __future__ import annotations

import collections
import logging
import signal
import threading
import time

import numpy as np
import viser

from hmi.control import OBSERVER, ControlView
from hmi.instruments import TrackDrawing
from hmi.link import OK, Link
from hmi.missionstatus import MissionTracker
from hmi.scene import VehicleScene, camera_preset
from hmi.seastate import CurrentArrow
from hmi.session import ClientSession
from hmi.store import TelemetryStore
from hmi.viser_guard import Access, connection_of, guard_access, guard_gui_updates, remove_share_tunnel
from hmi.vehicle_watch import VehicleWatch

log = logging.getLogger("rov.hmi")
FAST_HZ = 30.0
# in fast ticks: graphs 2.5 Hz, status 3.75 Hz, trail and track ~2 Hz, instruments and the telemetry clock
# 7.5 Hz; the 3D view (the vehicle's pose, the chase camera, the free camera's follow) at 15 Hz. Every page
# change falls on the same ticks (multiples of 2 and 4): a browser without a GPU redraws and composites its
# whole window after each, and changes spread over more ticks a second cost it accordingly (at 30 Hz the
# clock's text alone cost a page ≈ 15 % of a core; each 3D frame keeps a page's main thread waiting on its
# software WebGL — measured, a page's main thread idle 63 % with the vehicle still, ~0 % with it moving and
# its pose sent at 30 Hz). 15 Hz is smooth for a vehicle that moves at most a metre a second.
EVERY_GRAPHS, EVERY_STATUS, EVERY_SLOW, EVERY_VIEW, EVERY_INSTRUMENTS, EVERY_CLOCK = 12, 8, 16, 2, 4, 4
HEARTBEAT_S = 1.0          # core's operator-loss failsafe wants ≥ 1 Hz from the holder


class HmiApp:
    session_class = ClientSession           # hmi.replayview.ReplaySession in a replay view

    def __init__(self, endpoint: str, vehicle_id: str, host: str = "127.0.0.1", port: int = 8080,
                 access: Access | None = None, secret: str | None = None):
        """``access``: the tokens a browser must bring (None: any browser of an allowed origin, as an
        operator — ``--no-auth``); ``secret``: what each browser's session id for core is made from."""
        self.vehicle_id = vehicle_id
        self.access = access or Access(None, None)
        import secrets

        self.secret = secret or secrets.token_urlsafe(24)
        self.link = Link(endpoint, vehicle_id)
        self.vehicles = VehicleWatch(self.link)
        self.store = TelemetryStore()
        self.mission = MissionTracker()
        self.mission_doc: dict | None = None      # core's rov/<id>/mission of the latest mission
        # steps of this HMI's own preview dry runs: core logs each as a "mission" event, not worth listing
        self.dry_run_steps: collections.deque = collections.deque(maxlen=64)
        self._doc_fetching = False
        self.latest: dict | None = None
        self.sessions: dict[int, ClientSession] = {}
        self._sessions_lock = threading.Lock()
        self._stop = threading.Event()
        guard_access(self.access)
        guard_gui_updates()                 # before the server: viser binds its handlers when it is made
        self.server = viser.ViserServer(host=host, port=port, label=f"ROV {vehicle_id}", verbose=False)
        guard_gui_updates(self._refused, self.server)      # this server's refusals (replay views are others)
        remove_share_tunnel(self.server)
        self.scene = VehicleScene(self.server)
        self.current_arrow = CurrentArrow(self.server)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._thread = threading.Thread(target=self._run, name="hmi-update", daemon=True)
        self._heartbeats = threading.Thread(target=self._heartbeat, name="hmi-heartbeat", daemon=True)
        self.ticks = 0
        self.replays = None                 # hmi.replaymenu.ReplayManager: the live HMI's replays (main sets it)
        self._last_link = None
        self._posed = None                 # the state the 3D view last showed
        self._last_holder_tag: str | None = None

    @property
    def vehicle(self):
        """Core's vehicle (``hmi.vehicle.Vehicle``), None until core has described it."""
        return self.vehicles.vehicle

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}/"

    def urls(self) -> dict[str, str]:
        """The operator and observer URLs (with their tokens; the page itself without auth)."""
        return self.access.urls(self.url)

    @property
    def stopping(self) -> threading.Event:
        return self._stop

    # --- browsers -----------------------------------------------------------------------------------
    def _connect(self, client: viser.ClientHandle) -> None:
        role = self.access.role(connection_of(self.server, client.client_id)["token"])
        if role is None:             # cannot happen past the handshake check; refuse to build anything
            log.warning("browser %s connected without a valid token: closed", client.client_id)
            return
        session = self.session_class(self, client, role)
        session.restore_identity(self.secret)
        if self.latest is not None:
            camera_preset(client, "free", self.latest["eta"])
        params = self.link.params()
        if params:
            session.on_params(params)
            session.params_seen = id(params)
        if self.mission_doc is not None:        # a fresh browser shows core's mission, not the tab's example
            session.on_mission(self.mission_doc)
        session.layout.restore()
        with self._sessions_lock:
            self.sessions[client.client_id] = session

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._sessions_lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.closed = True

    def _refused(self, client_id: int, label: str, why: str) -> None:
        """A browser sent a GUI update its field cannot take (a raw websocket message): say so there."""
        session = self.sessions.get(client_id)
        if session is not None:
            session.notify("Input refused", f"{label}: {why}", ok=False)

    def _control_changed(self, state: dict, sessions: list[ClientSession]) -> None:
        """Tell the browsers that gained or lost control (core decided) — once, when the holder changes."""
        view = ControlView.of(state)
        old, self._last_holder_tag = self._last_holder_tag, view.holder_tag
        if old == view.holder_tag:
            return
        for sess in sessions:
            tag = sess.identity.tag
            if tag is None:
                continue
            if tag == old:
                sess.notify("Control taken", f"{view.holder or 'nobody'} now commands the vehicle; this browser "
                                             "only watches", ok=None)
            elif tag == view.holder_tag and sess.identity.role != OBSERVER:
                sess.notify("You have control", "commands from this browser go to the vehicle", ok=True)

    def _heartbeat(self) -> None:
        """While a browser of this HMI holds control and stays connected, core hears from it: when it
        goes (closed tab, dead laptop, this HMI killed), core's operator-loss failsafe starts."""
        while not self._stop.wait(HEARTBEAT_S):
            view = ControlView.of(self.latest)
            if view.holder_tag is None or not self.link.connected.is_set():
                continue
            with self._sessions_lock:
                holders = [s for s in self.sessions.values() if not s.closed and view.held_by(s.identity)]
            for sess in holders[:1]:
                try:
                    self.link.client.put_command("heartbeat", {"client": sess.identity.client_id})
                except Exception:               # a session closing while the HMI stops
                    log.debug("heartbeat not sent", exc_info=True)

    # --- the update thread ---------------------------------------------------------------------------
    def _run(self) -> None:
        period = 1.0 / FAST_HZ
        next_tick = time.monotonic()
        while not self._stop.is_set():
            try:
                self._tick()
            except Exception:               # a display glitch must never stop the HMI
                log.exception("HMI update failed")
            self.ticks += 1
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay < 0:
                next_tick = time.monotonic()
                delay = 0
            self._stop.wait(delay)

    def _tick(self) -> None:
        self.vehicles.poll()
        vehicle = self.vehicles.take()
        if vehicle is not None:
            self.scene.set_vehicle(vehicle)
        new_states = self.link.drain_states()
        for s in new_states:
            self.store.append(s)
            self.mission.update(s)
        if new_states:
            self.latest = new_states[-1]
            self._watch_mission()
        link, age = self.link.status()
        link_changed, self._last_link = link != self._last_link, link     # a lost link shows at once
        with self._sessions_lock:
            sessions = [s for s in self.sessions.values() if not s.closed]
        latest = self.latest
        k = self.ticks
        view_now = k % EVERY_VIEW == 0
        with self.server.atomic():
            if view_now and latest is not None and latest is not self._posed:     # a new state since the last
                self.scene.update_pose(latest)
                self._posed = latest
            for sess in sessions:
                with sess.quiet():
                    sess.tick_fast(latest, age, view_now, k % EVERY_CLOCK == 0 or link_changed)
        if k % EVERY_INSTRUMENTS == 0 or link_changed:
            for sess in sessions:
                with sess.quiet():
                    sess.tick_instruments(latest, link != OK)
        if k % EVERY_GRAPHS == 0:
            for sess in sessions:
                with sess.quiet():
                    sess.graphs.update()
        if vehicle is not None or k % EVERY_STATUS == 0:
            self._vehicle_to_pages(sessions)
        if k % EVERY_STATUS == 0 or link_changed:
            holder_name = ControlView.of(latest).holder
            if latest is not None:
                self._control_changed(latest, sessions)
            events = self.link.drain_events()
            params = self.link.params() if self.link.params_changed() and link == OK else None
            for sess in sessions:
                with sess.quiet():
                    for ev in events:
                        sess.on_event(ev)
                    if params is not None and sess.params_seen != id(params):
                        sess.on_params(params)
                        sess.params_seen = id(params)
                    sess.tick_status(latest, link, age, holder_name)
        if k % EVERY_STATUS == 0 and latest is not None:
            self._update_avoidance(latest)
        if k % EVERY_SLOW == 0 and latest is not None:
            self.scene.update_slow(latest)
            self.current_arrow.update(latest)
            setpoint = latest.get("guidance", {}).get("setpoint")
            doc = self.mission_doc
            path = None if doc is None or not doc.get("points") else np.asarray(doc["points"], dtype=float)
            track = TrackDrawing(self.store, setpoint, path)
            for sess in sessions:
                with sess.quiet():
                    sess.instruments.update_track(track)

    # --- core's vehicle ------------------------------------------------------------------------------
    def _vehicle_to_pages(self, sessions) -> None:
        """Pages built for no vehicle, or another, get core's (a page that connected while a description
        arrived is caught at the next status tick)."""
        vehicle = self.vehicle
        if vehicle is None:
            return
        for sess in sessions:
            if sess.vehicle is not vehicle:
                with sess.quiet():
                    sess.set_vehicle(vehicle)

    # --- core's mission document ----------------------------------------------------------------------
    def _watch_mission(self) -> None:
        """Fetch core's mission document when a new mission appears, and again when one ends (its
        progress says how: done, aborted, interrupted) — a query in a thread, never in the tick."""
        known = None if self.mission_doc is None else self.mission_doc.get("mission_id")
        wanted = self.mission.mission_id and self.mission.mission_id != known
        if (wanted or self.mission.ended is not None) and not self._doc_fetching:
            self._doc_fetching = True
            threading.Thread(target=self._fetch_mission, name="hmi-mission-doc", daemon=True).start()

    def _fetch_mission(self) -> None:
        try:
            ended, self.mission.ended = self.mission.ended, None
            try:
                doc = self.link.client.document("mission", timeout=1.0)
            except Exception:                   # core busy or gone: the next state message asks again
                return
            if not doc or not doc.get("mission_id"):
                return
            if ended is not None and doc["mission_id"] == ended:
                self.mission.set_outcome(ended, (doc.get("progress") or {}).get("state"))
            if self.mission_doc is None or doc["mission_id"] != self.mission_doc.get("mission_id"):
                self.mission_doc = doc
                with self._sessions_lock:
                    sessions = [s for s in self.sessions.values() if not s.closed]
                for sess in sessions:
                    with sess.quiet():
                        sess.on_mission(doc)
        finally:
            self._doc_fetching = False

    def _update_avoidance(self, s: dict) -> None:
        """Fetch core's map when its version moves (a query, not every tick) and outline the window."""
        av = s.get("guidance", {}).get("avoidance")
        depth = s["eta"][2]
        self.scene.update_window(av, depth)
        version = None if av is None else av.get("map_version")
        if version is not None and version != self.scene.map_version:
            try:
                doc = self.link.client.document("map", timeout=1.0)
            except Exception:           # core busy or gone: try again on the next status tick
                return
            self.scene.set_obstacles(doc, depth)

    # --- life cycle ---------------------------------------------------------------------------------
    def start(self) -> "HmiApp":
        self.link.open()
        self._thread.start()
        self._heartbeats.start()
        return self

    def stop(self) -> None:
        if self.replays is not None:
            self.replays.stop()
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._heartbeats.join(timeout=2.0)
        self.link.close()
        self.server.stop()


def main(args, access: Access | None = None, secret: str | None = None) -> int:
    """``rov hmi``: ``access`` and ``secret`` come from the composition root (``core/cli.py`` reads the
    credentials file; the HMI never does)."""
    from hmi.replay import client_options
    from hmi.replaymenu import ReplayManager

    app = HmiApp(args.endpoint, args.vehicle_id, args.host, args.port, access=access, secret=secret)
    app.replays = ReplayManager(app, client_options(args), getattr(args, "log_dir", None)).start()
    app.start()
    print(f"hmi: vehicle {args.vehicle_id} (the vehicle is core's), core at {args.endpoint}", flush=True)
    for role, url in app.urls().items():
        print(f"hmi: {role} URL {url}", flush=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        while not stop.is_set():
            stop.wait(0.5)
    finally:
        app.stop()
    return 0
