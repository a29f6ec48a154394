"""DP tab (thesis §4.1.1): set-point, "hold here", jog buttons, reference-model and waiting parameters."""

from __future__ import annotations

import math

import viser

from core.errors import ValidationError
from hmi.tabs.paramform import ParamForm

TITLE = "DP"
ICON = viser.Icon.ANCHOR
JOGS = (  # label, icon, payload factory (step in m or deg)
    ("Forward", viser.Icon.ARROW_UP, lambda s: {"north": s, "frame": "body", "relative": True}),
    ("Back", viser.Icon.ARROW_DOWN, lambda s: {"north": -s, "frame": "body", "relative": True}),
    ("Port", viser.Icon.ARROW_LEFT, lambda s: {"east": -s, "frame": "body", "relative": True}),
    ("Starboard", viser.Icon.ARROW_RIGHT, lambda s: {"east": s, "frame": "body", "relative": True}),
    ("Up", viser.Icon.ARROW_BAR_UP, lambda s: {"down": -s, "relative": True}),
    ("Down", viser.Icon.ARROW_BAR_DOWN, lambda s: {"down": s, "relative": True}),
    ("Yaw port", viser.Icon.ROTATE, lambda s: {"heading_deg": -10.0 * s, "relative": True}),
    ("Yaw stbd", viser.Icon.ROTATE_CLOCKWISE, lambda s: {"heading_deg": 10.0 * s, "relative": True}),
)


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValidationError(name, f"must be a finite number, got {value!r}")
    return float(value)


class DPTab:
    def __init__(self, session, gui):
        self.session = session
        gui.add_markdown("**Dynamic positioning** — the set-point goes through the 3rd-order reference model; "
                         "the vehicle waits for itself when it lags (§4.1.1).")
        with gui.add_folder("Set-point"):
            self.north = gui.add_number("North [m]", 0.0, step=0.1)
            self.east = gui.add_number("East [m]", 0.0, step=0.1)
            self.down = gui.add_number("Down [m]", 0.0, step=0.1)          # limits: core says why, no silent clamp
            self.heading = gui.add_number("Heading [deg]", 0.0, step=1.0)
            self.send = gui.add_button("Go to set-point", color="blue", icon=viser.Icon.TARGET)
            self.copy = gui.add_button("Copy vehicle position", icon=viser.Icon.COPY)
        with gui.add_folder("Mode"):
            self.dp = gui.add_button("Switch to DP (hold here)", icon=viser.Icon.ANCHOR)
            self.hold = gui.add_button("Hold here", icon=viser.Icon.HAND_STOP)
            self.idle = gui.add_button("Idle (thrusters off)", icon=viser.Icon.PLAYER_PAUSE)
        with gui.add_folder("Jog (body frame)"):
            self.jog_step = gui.add_number("Jog step [m]", 1.0, step=0.1)
            self.jogs = [gui.add_button(label, icon=icon) for label, icon, _ in JOGS]
        self.form = None
        self._gui = gui
        self._params_folder = gui.add_folder("Reference model and waiting", expand_by_default=False)
        for w in (self.north, self.east, self.down, self.heading, self.send, self.dp, self.hold, self.idle,
                  self.jog_step, *self.jogs):
            session.command_widget(w)
        self.send.on_click(lambda ev: self._send(ev.client_id))
        self.copy.on_click(lambda _: self._copy())
        self.dp.on_click(lambda ev: session.command("mode", {"mode": "dp"}, from_client=ev.client_id))
        self.hold.on_click(lambda ev: session.command("hold", {}, from_client=ev.client_id))
        self.idle.on_click(lambda ev: session.command("mode", {"mode": "idle"}, from_client=ev.client_id))
        for button, (_, _, make) in zip(self.jogs, JOGS):
            button.on_click(lambda ev, make=make: self._jog(ev.client_id, make))

    def _send(self, client_id) -> None:
        try:
            payload = {"north": _finite("north", self.north.value), "east": _finite("east", self.east.value),
                       "down": _finite("down", self.down.value), "heading_deg": _finite("heading_deg", self.heading.value)}
        except ValidationError as exc:
            self.session.notify("Not sent", f"{exc.field}: {exc.reason}", ok=False)
            return
        self.session.command("setpoint", payload, from_client=client_id)

    def _jog(self, client_id, make) -> None:
        step = self.jog_step.value
        if not isinstance(step, (int, float)) or not 0.1 <= step <= 10.0:
            self.session.notify("Not sent", "jog step must be 0.1…10 m", ok=False)
            return
        self.session.command("setpoint", make(float(step)), from_client=client_id)

    def _copy(self) -> None:
        s = self.session.app.latest
        if s is None:
            return
        self.north.value, self.east.value = round(s["eta"][0], 2), round(s["eta"][1], 2)
        self.down.value, self.heading.value = round(max(0.0, s["eta"][2]), 2), round(math.degrees(s["eta"][5]), 1)

    def on_params(self, params: list[dict]) -> None:
        if self.form is None:
            with self._params_folder:
                self.form = ParamForm(self.session, self._gui, params, prefixes=("dp.",), label="Apply DP parameters",
                                      fold_by=2, expand_first=False)
        else:
            self.form.refresh(params)


def build(session, gui) -> DPTab:
    return DPTab(session, gui)
