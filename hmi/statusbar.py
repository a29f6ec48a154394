"""The status bar at the top of the control panel, visible whatever tab is open.

Vehicle id, link state with the age of the last telemetry (a stale link never shows "OK"), mode,
armed/disarmed, e-stop, and yellow LEDs for the functions that are on (thesis Fig. 4.3); the big
E-STOP button (one click, no confirmation, works from every browser), arm/disarm with confirmation,
reset, and "Take control".
"""

from __future__ import annotations

import html

import viser

from hmi.link import LOST, OK, STALE, WAITING

LINK_COLOURS = {OK: "#2e7d32", STALE: "#f9a825", LOST: "#c62828", WAITING: "#757575"}
LEDS = (  # (label, how to read it from a state message)
    ("reference model", lambda s: s["flags"]["reference_moving"]),
    ("waiting", lambda s: any(s["flags"]["waiting"])),
    ("thruster saturation", lambda s: any(s["flags"]["saturated"])),
    ("avoidance", lambda s: s["flags"].get("avoidance_active", False)),
    ("sensor fault", lambda s: s["flags"].get("sensor_fault", False)),
)


def led(label: str, on: bool, colour: str = "#fbc02d") -> str:
    fill = colour if on else "#cfd8dc"
    return (f'<span style="display:inline-block;margin:2px 8px 2px 0;white-space:nowrap">'
            f'<span aria-label="{label} {"on" if on else "off"}" style="display:inline-block;width:11px;height:11px;'
            f'border-radius:6px;background:{fill};border:1px solid #78909c;margin-right:4px;vertical-align:-1px"></span>'
            f'{html.escape(label)}</span>')


def badge(text: str, colour: str, test_id: str) -> str:
    return (f'<span data-testid="{test_id}" style="display:inline-block;padding:1px 7px;margin:2px 6px 2px 0;'
            f'border-radius:4px;background:{colour};color:white;font-weight:600">{html.escape(text)}</span>')


class StatusBar:
    def __init__(self, session, gui):
        self.session = session
        self.status = gui.add_html(self._render(None, WAITING, None, None))
        self.clock = gui.add_html('<span data-testid="telemetry-clock" data-wall="0">no telemetry</span>')
        self.estop = gui.add_button("E-STOP", color="red", icon=viser.Icon.HAND_STOP,
                                    hint="Stop all thrusters now and latch until Reset (any browser, no confirmation)")
        with gui.add_folder(None):
            self.arm = gui.add_button("Arm", color="green", icon=viser.Icon.PLAYER_PLAY, hint="Arm the thrusters (asks first)")
            self.disarm = gui.add_button("Disarm", icon=viser.Icon.PLAYER_STOP, hint="Thrusters off, mode idle (asks first)")
            self.reset = gui.add_button("Reset e-stop", icon=viser.Icon.REFRESH, hint="Clear a latched e-stop (stays disarmed)")
            self.take = gui.add_button("Take control", color="blue", icon=viser.Icon.STEERING_WHEEL,
                                       hint="Become the one browser that commands the vehicle")
        self.estop.on_click(lambda ev: session.command("estop", {}, from_client=ev.client_id, any_browser=True))
        self.arm.on_click(lambda ev: session.confirm("Arm the thrusters?", "The thrusters may start turning.",
                                                     lambda: session.command("arm", {}, from_client=ev.client_id),
                                                     command="arm", from_client=ev.client_id))
        self.disarm.on_click(lambda ev: session.confirm("Disarm?", "Thrusters stop; the vehicle drifts in idle mode.",
                                                        lambda: session.command("disarm", {}, from_client=ev.client_id),
                                                        command="disarm", from_client=ev.client_id))
        self.reset.on_click(lambda ev: session.command("reset", {}, from_client=ev.client_id))
        self.take.on_click(lambda ev: session.take_control(ev.client_id))
        for w in (self.arm, self.disarm, self.reset):
            session.command_widget(w)

    def update(self, state: dict | None, link: str, age: float | None, holder: str | None) -> None:
        self.status.content = self._render(state, link, age, holder)

    def tick_clock(self, state: dict | None, age: float | None) -> None:
        if state is None:
            return
        age_ms = "—" if age is None else f"{age * 1e3:.0f} ms"
        self.clock.content = (f'<span data-testid="telemetry-clock" data-wall="{state["wall"]:.6f}" '
                              f'data-step="{state["step"]}" style="font-family:monospace;font-size:12px;color:#455a64">'
                              f't {state["t"]:.1f} s · step {state["step"]} · age {age_ms}</span>')

    def _render(self, s: dict | None, link: str, age: float | None, holder: str | None) -> str:
        vid = html.escape(self.session.vehicle_id)
        age_text = "no telemetry yet" if age is None else f"{age:.1f} s ago" if age >= 1.0 else f"{age * 1e3:.0f} ms ago"
        link_text = {OK: "LINK OK", STALE: "LINK STALE", LOST: "LINK LOST", WAITING: "CONNECTING"}[link]
        parts = [f'<div data-testid="status-bar" data-link="{link}" style="font-size:13px;line-height:1.6">',
                 f'<b style="font-size:15px">{vid}</b> ', badge(link_text, LINK_COLOURS[link], "link"),
                 f'<span style="color:#546e7a">{age_text}</span><br/>']
        if s is not None:
            stale = link != OK
            dim = "opacity:0.55;" if stale else ""
            parts.append(f'<div style="{dim}">')
            parts.append(badge(f"mode {s['mode']}", "#37474f", "mode"))
            parts.append(badge("ARMED" if s["armed"] else "DISARMED", "#c62828" if s["armed"] else "#546e7a", "armed"))
            if s["estop"]:
                parts.append(badge("E-STOP LATCHED", "#b71c1c", "estop"))
            parts.append("<br/>" + "".join(led(label, bool(get(s))) for label, get in LEDS))
            for alarm in s.get("alarms", []):
                parts.append(f'<div style="color:#b71c1c;font-weight:600">⚠ {html.escape(alarm)}</div>')
            if stale:
                parts.append('<div style="color:#e65100;font-weight:600">values below are the last received</div>')
            parts.append("</div>")
        who = "nobody has control" if holder is None else f"control: {html.escape(holder)}"
        parts.append(f'<div data-testid="control" style="color:#37474f">{who}</div></div>')
        return "".join(parts)
