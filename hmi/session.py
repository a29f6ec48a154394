"""One browser's view, built when it connects: the safety strip, the layout switch, the camera, the mode
tabs, the instruments panel and (engineer layout) the engineer panel.

Every command from this browser goes through :meth:`ClientSession.command`, which refuses it unless
this browser holds control (E-STOP excepted), sends it through the Zenoh contract and shows core's
verdict — with core's reason on a rejection — as a notification; a rejection also reverts and marks
the field it names (``hmi.fields``). A command widget is enabled only while this browser holds control
and, if the widget says so, core's state allows it; a disabled button says why on hover.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import threading
from typing import Callable

import viser

from core.errors import ValidationError
from hmi.control import BROWSER_KEY, NAME_KEY, OBSERVER as OBSERVER_ROLE, ControlView, Identity, \
    browser_client_id, check_name, new_browser_id, valid_browser_id
from hmi.engineer import EngineerPanel
from hmi.instruments import InstrumentPanel
from hmi.layout import Layout
from hmi.overlay import MissionOverlay
from hmi.pagestyle import element_id, page_css
from hmi.scene import camera_preset, follow
from hmi.strip import SafetyStrip
from hmi.tabs import TAB_MODULES
from hmi.viser_guard import dead_writes_expected
from hmi.vehicle import summary_html

log = logging.getLogger("rov.hmi")
PRESETS = {"Free": "free", "Top-down (north up)": "top", "Chase": "chase"}
OBSERVER = "this browser only watches: press Take control first"
STORAGE_TIMEOUT_S = 120.0   # a closed browser ends the wait at once (viser raises)
OBSERVER_URL = "opened with the observer URL: this browser watches and can press only E-STOP"
Availability = Callable[[dict | None], str | None]     # state → None (it can work) or why not


class ClientSession:
    def __init__(self, app, client: viser.ClientHandle, role: str = "operator"):
        self.app = app
        self.client = client
        self.identity = Identity(role=role)
        self.identified = threading.Event()     # set once the browser has said who it is
        self._request_modal = None
        self._request_key: tuple | None = None
        self.vehicle_id = app.vehicle_id
        self._command_widgets: list[tuple[object, Availability | None]] = []
        self._fields: list = []
        self._style = ""
        self._lock = threading.Lock()
        self.preset = "free"
        self.closed = False
        gui = client.gui
        gui.main_panel.dock_left()
        gui.main_panel.set_width(360)
        self.strip = SafetyStrip(self, gui)
        self.vehicle = None                # the hmi.vehicle.Vehicle this page is built for (None: waiting for core)
        self.vehicle_line = gui.add_html(summary_html(None))
        self.layout = Layout(self, gui)
        with gui.add_folder("3D view"):
            self.view = gui.add_dropdown("View", tuple(PRESETS), initial_value="Free",
                                         hint="Camera preset for this browser")
            self.follow = gui.add_checkbox("Follow the vehicle", True,
                                           hint="Free and top-down views: the camera moves with the vehicle, keeping "
                                                "the angle and distance you orbit to. Off: it stays where you put it.")
            self.scene_legend = gui.add_html(self._scene_legend())
        self.view.on_update(lambda _: self._set_view())
        self.follow.on_update(lambda _: self._follow_changed())
        self.overlay = MissionOverlay(self)
        self.tabs = []
        group = gui.add_tab_group()
        for name in TAB_MODULES:
            module = importlib.import_module(name)
            with group.add_tab(module.TITLE, module.ICON):
                self.tabs.append(module.build(self, gui))
        self.name_button = gui.add_button("Operator name…", icon=viser.Icon.USER,
                                          visible=role != OBSERVER_ROLE,
                                          hint="Your name, as other operators and the dive log see it when you hold "
                                               "control. This browser remembers it.")
        self.name_button.on_click(lambda ev: self.ask_name() if ev.client_id == client.client_id else None)
        if app.replays is not None:             # the live HMI's way into replays (hmi.replaymenu), under the
            from hmi.replaymenu import ReplayMenu   # mode tabs: a pilot's mission table stays above the fold

            self.replay_menu = ReplayMenu(self, gui, app.replays)
        self.instruments = InstrumentPanel(self, gui, app.store)
        self.engineer = EngineerPanel(self, gui, app.store, None, self.instruments.panel)
        self.tabs.extend(self.engineer.tabs)
        self.graphs = self.engineer.graphs
        if app.vehicle is not None:        # core has described it already: no "waiting" on this page
            self.set_vehicle(app.vehicle)
        self.layout.listeners += [self.instruments.set_layout, self.engineer.set_layout]
        self.params_seen = None
        self.set_control(False)

    # --- writing to a browser that may have just gone ------------------------------------------------
    @contextlib.contextmanager
    def quiet(self):
        """Updates from the update thread may reach a browser in the instant after it closed: expected, so
        viser's "Queued a … on a closed connection" warning is not printed for them (only there)."""
        with dead_writes_expected(self.client):
            yield

    # --- control --------------------------------------------------------------------------------
    def command_widget(self, widget, when: Availability | None = None) -> None:
        """Register a widget that commands the vehicle: disabled while this browser only watches, and while
        ``when(state)`` gives a reason (shown on hover for buttons)."""
        self._command_widgets.append((widget, when))
        widget.disabled = self._reason(widget, when, self.app.latest) is not None

    def core_fields(self, fields) -> None:
        """Register a tab's ``CoreFields`` so their marks are drawn."""
        self._fields.append(fields)
        fields.on_change = self.restyle

    @property
    def has_control(self) -> bool:
        """Core says this browser holds control (its tag is the holder's)."""
        return ControlView.of(self.app.latest).held_by(self.identity)

    def _reason(self, widget, when: Availability | None, state: dict | None, held: bool | None = None) -> str | None:
        """Why ``widget`` cannot command now (None: it can); ``held``: whether this browser holds control,
        if the caller knows already (it asks for every widget of the page)."""
        if self.identity.role == OBSERVER_ROLE:
            return OBSERVER_URL
        if not (ControlView.of(state).held_by(self.identity) if held is None else held):
            return OBSERVER
        return None if when is None else when(state)

    def refresh_commands(self, state: dict | None) -> None:
        held = ControlView.of(state).held_by(self.identity)
        for w, when in self._command_widgets:
            disabled = self._reason(w, when, state, held) is not None
            if w.disabled != disabled:
                w.disabled = disabled

    def disabled_reasons(self, state: dict | None) -> dict[str, str]:
        out = {}
        held = ControlView.of(state).held_by(self.identity)
        for w, when in self._command_widgets:
            if isinstance(w, viser.GuiButtonHandle):
                reason = self._reason(w, when, state, held)
                if reason is not None:
                    out[element_id(w)] = reason
        return out

    def restyle(self) -> None:
        """The page's stylesheet from the strip, the disabled buttons' reasons and the marked fields."""
        state = self.app.latest
        marks = {}
        for f in self._fields:
            marks.update(f.marks())
        css = page_css(self.strip.ids, {**self.disabled_reasons(state), **self.strip.disabled_reasons()}, marks,
                       bool(state and state["estop"]))
        with self._lock:
            if css == self._style:
                return
            self._style = css
        self.strip.style.content = css

    def set_control(self, has_control: bool) -> None:
        self.refresh_commands(self.app.latest)
        link, age = self.app.link.status()
        self.strip.update(self.app.latest, link, age, ControlView.of(self.app.latest).holder, has_control)
        self.restyle()

    # --- who this browser is --------------------------------------------------------------------------
    def restore_identity(self, secret: str) -> None:
        """Read (or make) this browser's stored id and its operator's name — in a thread: the browser
        answers over its websocket."""
        def read() -> None:
            storage = self.client.local_storage
            try:
                # a busy browser answers after it has built the whole page (SwiftShader: tens of seconds)
                browser_id = storage.get_item(BROWSER_KEY, timeout=STORAGE_TIMEOUT_S)
                if not valid_browser_id(browser_id):
                    browser_id = new_browser_id()
                    storage.set_item(BROWSER_KEY, browser_id)
                name = storage.get_item(NAME_KEY, timeout=STORAGE_TIMEOUT_S)
            except (RuntimeError, TimeoutError) as exc:       # gone, or storage blocked
                log.warning("browser %s did not say who it is: %s", self.client.client_id, exc)
                return
            try:
                self.identity.name = check_name(name) if name else None
            except ValidationError:
                self.identity.name = None
            self.identity.client_id = browser_client_id(secret, browser_id)
            self.identified.set()
            if self.identity.role != OBSERVER_ROLE and self.identity.name is None and not self.closed:
                self.ask_name()

        threading.Thread(target=read, name=f"identity-{self.client.client_id}", daemon=True).start()

    def ask_name(self, then: Callable[[], None] | None = None) -> None:
        gui = self.client.gui
        with gui.add_modal("Your name") as modal:
            gui.add_markdown("Other operators, and the dive log, see who holds control. This browser remembers it.")
            field = gui.add_text("Name", initial_value=self.identity.name or "")
            ok = gui.add_button("OK", color="blue")

        def done(ev) -> None:
            if ev.client_id != self.client.client_id:
                return
            try:
                name = check_name(field.value)
            except ValidationError as exc:
                self.notify("Name not taken", f"{exc.field}: {exc.reason}", ok=False)
                return
            self.identity.name = name
            self.client.local_storage.set_item(NAME_KEY, name)
            modal.close()
            self.set_control(self.has_control)
            if then is not None:
                then()

        ok.on_click(done)

    # --- taking and handing over control --------------------------------------------------------------
    def take_control(self, client_id) -> None:
        if client_id != self.client.client_id:
            return
        ident = self.identity
        if ident.role == OBSERVER_ROLE:
            self.notify("Take control refused", OBSERVER_URL + "; open the operator URL to command", ok=False)
            return
        if ident.client_id is None:             # its stored id is still on the way (a busy browser): wait for it
            def later() -> None:
                if self.identified.wait(15.0) and not self.closed:
                    self.take_control(client_id)
                elif not self.closed:
                    self.notify("Take control failed", "this browser did not tell the HMI who it is (is its "
                                                       "localStorage blocked?)", ok=False)

            threading.Thread(target=later, name=f"take-wait-{self.client.client_id}", daemon=True).start()
            return
        if ident.name is None:
            self.ask_name(then=lambda: self.take_control(client_id))
            return
        view = ControlView.of(self.app.latest)
        if view.holder is None:
            body = "Nobody holds control: you get it at once, and commands from this browser go to the vehicle."
        else:
            body = (f"**{view.holder}** holds control. If they have been active in the last 30 s they are asked "
                    "and may refuse within 10 s; no answer hands control to you.")
        self.confirm("Take control?", body, lambda: self._send_take(), needs_control=False)

    def _send_take(self) -> None:
        def send() -> None:
            reply = self.app.link.command("control", {"action": "take", "name": self.identity.name,
                                                      "client": self.identity.client_id})
            if not reply.get("ok"):
                self.notify("Take control rejected", f"{reply.get('field')}: {reply.get('reason')}", ok=False)
            elif (reply.get("detail") or {}).get("pending"):
                self.notify("Asked for control", f"{reply['detail'].get('holder')} is asked; control comes to you "
                                                 "in 10 s unless they refuse", ok=None)
            else:
                self.notify("You have control", "commands from this browser go to the vehicle", ok=True)

        threading.Thread(target=send, name=f"take-{self.client.client_id}", daemon=True).start()

    def _answer_request(self, state: dict | None) -> None:
        """The holder is asked, in a modal, whether another operator may take control."""
        view = ControlView.of(state)
        p = view.pending if view.held_by(self.identity) else None
        key = None if not p else (p.get("requester_tag"), p.get("decision_by"))
        if key == self._request_key:
            return
        if self._request_modal is not None:
            self._request_modal.close()
            self._request_modal = None
        self._request_key = key
        if p is None:
            return
        gui = self.client.gui
        with gui.add_modal("Control requested") as modal:
            left = max(0.0, p.get("decision_by", 0.0) - (state or {}).get("t", 0.0))
            gui.add_markdown(f"**{p.get('requester')}** asks for control of the vehicle. Refuse within "
                             f"{left:.0f} s to keep it; no answer hands control over.")
            allow = gui.add_button("Allow", color="green")
            refuse = gui.add_button("Refuse", color="red")
        self._request_modal = modal

        def answer(ev, action: str) -> None:
            if ev.client_id != self.client.client_id:
                return
            modal.close()
            self._request_modal = None
            self.command("control", {"action": action}, from_client=ev.client_id, any_browser=True)

        allow.on_click(lambda ev: answer(ev, "allow"))
        refuse.on_click(lambda ev: answer(ev, "refuse"))

    # --- commands -------------------------------------------------------------------------------
    def command(self, name: str, payload: dict, from_client=None, any_browser: bool = False,
                fields=None) -> dict | None:
        """Send ``name`` to core. ``fields`` (a CoreFields): the inputs the payload came from — a rejection
        naming one of them reverts and marks it; an acceptance unmarks them."""
        cid = self.client.client_id if from_client is None else from_client
        if cid != self.client.client_id:
            return None
        if not any_browser and self.identity.role == OBSERVER_ROLE:
            self.notify(f"{name} refused", OBSERVER_URL, ok=False)
            return None
        if not any_browser and not self.has_control:
            holder = ControlView.of(self.app.latest).holder or "nobody"
            self.notify(f"{name} refused", f"this browser is an observer ({holder} has control): "
                                           "press Take control first", ok=False)
            return None
        if self.identity.client_id is not None:      # core knows this browser by its own session id
            payload = {**payload, "client": self.identity.client_id}
        reply = self.app.link.command(name, payload)
        if reply.get("ok"):
            self.notify(f"{name} accepted", f"applied at step {reply.get('step')}", ok=True)
            if fields is not None:
                fields.clear()
        else:
            self.notify(f"{name} rejected", f"{reply.get('field')}: {reply.get('reason')}", ok=False)
            if fields is not None:
                fields.reject(reply.get("field"), reply.get("reason", ""))
        return reply

    def notify(self, title: str, body: str, ok: bool | None) -> None:
        colour = {True: "green", False: "red", None: "yellow"}[ok]
        self.client.add_notification(title, body, color=colour, auto_close_seconds=4.0 if ok else 8.0)

    def confirm(self, title: str, body: str, action, command: str = "", from_client=None,
                needs_control: bool = True) -> None:
        if from_client is not None and from_client != self.client.client_id:
            return
        if needs_control and not self.has_control:
            why = OBSERVER_URL if self.identity.role == OBSERVER_ROLE else "this browser is an observer: press Take control first"
            self.notify(f"{command} refused", why, ok=False)
            return
        with self.client.gui.add_modal(title) as modal:
            self.client.gui.add_markdown(body)
            yes = self.client.gui.add_button("Confirm", color="red")
            no = self.client.gui.add_button("Cancel")

        def do(_):
            modal.close()
            action()

        yes.on_click(do)
        no.on_click(lambda _: modal.close())

    # --- views ----------------------------------------------------------------------------------
    def _set_view(self) -> None:
        preset = PRESETS.get(self.view.value)
        if preset is None:
            return
        self.preset = preset
        if self.app.latest is not None:
            camera_preset(self.client, preset, self.app.latest["eta"])

    def _follow_changed(self) -> None:
        if self.follow.value and self.app.latest is not None and self.preset != "chase":
            camera_preset(self.client, self.preset, self.app.latest["eta"])      # back onto the vehicle

    def _follow(self, state: dict) -> None:
        if self.preset == "chase":
            camera_preset(self.client, "chase", state["eta"])
            return
        if not self.follow.value:
            return
        cam = self.client.camera
        try:
            moved = follow(cam.position, cam.look_at, state["eta"][:3])
        except AssertionError:                  # viser: the browser has not reported its camera yet
            return
        if moved is not None:
            with self.client.atomic():
                cam.position, cam.look_at = moved

    def _scene_legend(self) -> str:
        overlay = getattr(self, "overlay", None)
        scene = self.app.scene
        legs = 0 if overlay is None or overlay.doc is None else len(overlay.doc["segments"])
        active = None if overlay is None else overlay.active_leg
        follow_on = self.preset == "chase" or bool(getattr(self, "follow", None) and self.follow.value)
        try:                                     # what this browser's camera looks at, as it last reported it
            target = ",".join(f"{x:.2f}" for x in self.client.camera.look_at)
        except Exception:                        # no camera message from the browser yet
            target = ""
        parts = ['<span style="color:#f9a825">■</span> vehicle · <span style="color:#90a4ae">■</span> reference (ghost) '
                 '· axes: set-point']
        if legs:
            parts.append(f'<span style="color:#37474f">━</span> planned path, {legs} legs')
        if active is not None:
            parts.append(f'<span style="color:#00c853">━</span> active leg {active + 1} of {legs}')
        if scene.obstacle_cells:
            parts.append(f'<span style="color:#a1887f">■</span> {scene.obstacle_cells} obstacle cells')
        return (f'<div data-testid="scene-legend" data-follow="{int(follow_on)}" data-view="{self.preset}" '
                f'data-path-legs="{legs}" data-active-leg="{"" if active is None else active + 1}" '
                f'data-obstacles="{scene.obstacle_cells}" data-target="{target}" style="font-size:11px;color:#455a64;padding:0 10px 6px;'
                f'line-height:1.5">{" · ".join(parts)}</div>')

    # --- the update thread's ticks ------------------------------------------------------------------
    def tick_fast(self, state: dict | None, age: float | None, view_now: bool, clock_now: bool = True) -> None:
        """``view_now``: the 3D view's tick (the camera follows on the ticks the pose is sent)."""
        if clock_now:
            self.strip.tick_clock(state, age)
        if state is not None and view_now:
            self._follow(state)

    def tick_instruments(self, state: dict | None, stale: bool) -> None:
        self.instruments.update(state, self.app.mission.view, stale)

    def tick_status(self, state: dict | None, link: str, age: float | None, holder: str | None) -> None:
        has_control = ControlView.of(state).held_by(self.identity)
        self.strip.update(state, link, age, holder, has_control)
        self._answer_request(state)
        self.refresh_commands(state)
        self.overlay.update(self.app.mission_doc, self.app.mission.view)
        for tab in self.tabs:
            update = getattr(tab, "update", None)
            if update is not None:
                update(state)
        legend = self._scene_legend()
        if legend != self.scene_legend.content:
            self.scene_legend.content = legend
        self.restyle()

    def set_vehicle(self, vehicle) -> None:
        """Build this page's vehicle-dependent parts (the graphs, the vehicle line) for the vehicle core
        describes; the update thread calls it when a page was built for no vehicle or another one."""
        self.engineer.graphs.set_vehicle(vehicle)
        self.vehicle_line.content = summary_html(vehicle)
        self.vehicle = vehicle
        self._each("on_vehicle", vehicle)

    def on_params(self, params: list[dict]) -> None:
        self._each("on_params", params)

    def on_event(self, ev: dict) -> None:
        self._each("on_event", ev)

    def on_mission(self, doc: dict | None) -> None:
        self._each("on_mission", doc)

    def _each(self, method: str, arg) -> None:
        for tab in self.tabs:
            handler = getattr(tab, method, None)
            if handler is not None:
                handler(arg)
