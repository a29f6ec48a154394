"""One browser's view: status bar, camera preset, mode tabs and graphs, built when it connects.

Every command from this browser goes through :meth:`ClientSession.command`, which refuses it unless
this browser holds control (E-STOP excepted), sends it through the Zenoh contract and shows core's
verdict — with core's reason on a rejection — as a notification.
"""

from __future__ import annotations

import importlib
import threading

import viser

from hmi.graphs import GraphPanel
from hmi.scene import camera_preset
from hmi.statusbar import StatusBar
from hmi.tabs import TAB_MODULES

PRESETS = {"Free": "free", "Top-down (north up)": "top", "Chase": "chase"}


class ClientSession:
    def __init__(self, app, client: viser.ClientHandle):
        self.app = app
        self.client = client
        self.vehicle_id = app.vehicle_id
        self._command_widgets: list = []
        self._lock = threading.Lock()
        self.preset = "free"
        gui = client.gui
        gui.main_panel.dock_left()
        gui.main_panel.set_width(360)
        self.status = StatusBar(self, gui)
        self.view = gui.add_dropdown("View", tuple(PRESETS), initial_value="Free",
                                     hint="Camera preset for this browser")
        self.view.on_update(lambda _: self._set_view())
        self.tabs = []
        group = gui.add_tab_group()
        for name in TAB_MODULES:
            module = importlib.import_module(name)
            with group.add_tab(module.TITLE, module.ICON):
                self.tabs.append(module.build(self, gui))
        self.graphs = GraphPanel(client, app.store, app.vehicle.thruster_names, app.vehicle.max_rpm)
        self.params_seen = None
        self.set_control(app.arbiter.may_command(client.client_id))

    # --- control --------------------------------------------------------------------------------
    def command_widget(self, widget) -> None:
        """Register a widget that commands the vehicle: disabled while this browser only watches."""
        self._command_widgets.append(widget)
        widget.disabled = not self.app.arbiter.may_command(self.client.client_id)

    def set_control(self, has_control: bool) -> None:
        for w in self._command_widgets:
            w.disabled = not has_control
        self.status.take.disabled = has_control
        self.status.take.label = "You have control" if has_control else "Take control"

    def take_control(self, client_id) -> None:
        if client_id != self.client.client_id:
            return
        self.app.arbiter.take(client_id)

    # --- commands -------------------------------------------------------------------------------
    def command(self, name: str, payload: dict, from_client=None, any_browser: bool = False) -> dict | None:
        cid = self.client.client_id if from_client is None else from_client
        if cid != self.client.client_id:
            return None
        if not any_browser and not self.app.arbiter.may_command(cid):
            holder = self.app.arbiter.name_of(self.app.arbiter.holder)
            self.notify(f"{name} refused", f"this browser is an observer ({holder} has control): "
                                           "press Take control first", ok=False)
            return None
        reply = self.app.link.command(name, payload)
        if reply.get("ok"):
            self.notify(f"{name} accepted", f"applied at step {reply.get('step')}", ok=True)
        else:
            self.notify(f"{name} rejected", f"{reply.get('field')}: {reply.get('reason')}", ok=False)
        return reply

    def notify(self, title: str, body: str, ok: bool | None) -> None:
        colour = {True: "green", False: "red", None: "yellow"}[ok]
        self.client.add_notification(title, body, color=colour, auto_close_seconds=4.0 if ok else 8.0)

    def confirm(self, title: str, body: str, action, command: str = "", from_client=None) -> None:
        if from_client is not None and not self.app.arbiter.may_command(from_client):
            self.notify(f"{command} refused", "this browser is an observer: press Take control first", ok=False)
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

    def tick_fast(self, state: dict | None, age: float | None) -> None:
        self.status.tick_clock(state, age)
        if self.preset == "chase" and state is not None:
            camera_preset(self.client, "chase", state["eta"])

    def tick_status(self, state: dict | None, link: str, age: float | None, holder: str | None) -> None:
        self.status.update(state, link, age, holder)
        for tab in self.tabs:
            update = getattr(tab, "update", None)
            if update is not None:
                update(state)

    def on_params(self, params: list[dict]) -> None:
        for tab in self.tabs:
            handler = getattr(tab, "on_params", None)
            if handler is not None:
                handler(params)

    def on_event(self, ev: dict) -> None:
        for tab in self.tabs:
            handler = getattr(tab, "on_event", None)
            if handler is not None:
                handler(ev)
