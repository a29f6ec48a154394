"""The safety strip: fixed at the top of the control panel, whatever tab is open or how far it scrolls.

Link (with the age of the last telemetry: a stale link never shows "OK"), mode, armed, the e-stop
latch (a red banner while latched, and the E-STOP button itself striped), alarms with Acknowledge,
who holds control with Take control; the E-STOP button — big, red, alone on its row, one click, no
confirmation, from every browser — and Arm · Disarm · Reset below it, enabled only when they can
work, with the reason on hover when they cannot (:func:`availability`).

Who holds control is core's (``control`` in state; ``hmi.control``); the strip shows the holder, this
browser's operator name and role, and Take control (a confirmation first; the holder may refuse).
"""

from __future__ import annotations

import html
import time

import viser

from hmi.badges import LINK_COLOURS, badge
from hmi.link import LOST, OK, STALE, WAITING
from hmi.pagestyle import element_id

LINK_TEXT = {OK: "LINK OK", STALE: "LINK STALE", LOST: "LINK LOST", WAITING: "CONNECTING"}


def availability(s: dict | None, link: str, has_control: bool, role: str = "operator") -> dict[str, str | None]:
    """For each strip command, None if it can work now, else the reason it cannot (shown on hover)."""
    out: dict[str, str | None] = {}
    observer_url = "opened with the observer URL: this browser can press only E-STOP"
    observer = (observer_url if role == "observer" else
                None if has_control else "this browser only watches: press Take control first")
    no_link = None if link == OK else "no live link to core"
    unacked = [] if s is None else [a for a in s.get("alarms", []) if a not in s.get("alarms_acknowledged", [])]
    armed, estop = bool(s and s["armed"]), bool(s and s["estop"])
    out["arm"] = observer or no_link or (
        "e-stop latched: press Reset first, then Arm" if estop else "already armed" if armed else None)
    out["disarm"] = observer or no_link or (None if armed else "not armed")
    out["reset"] = observer or no_link or (
        None if estop or (s and s.get("alarms")) else "nothing to reset: no e-stop latched, no alarm")
    out["ack"] = observer or no_link or (None if unacked else "no unacknowledged alarm")
    out["take"] = (observer_url if role == "observer" else "this browser has control" if has_control
                   else None if link == OK else "no live link to core")
    return out


def alarm_text(alarm: str) -> str:
    return "E-STOP pressed" if alarm == "estop" else alarm


class SafetyStrip:
    def __init__(self, session, gui):
        self.session = session
        self._form = gui.add_form(None)
        with self._form:
            self.style = gui.add_html("<style></style>")
            self.status = gui.add_html(self._render(None, WAITING, None, None, False))
            self.estop = gui.add_button("E-STOP", color="red", icon=viser.Icon.HAND_STOP,
                                        hint="Stops the thrusters at the next step; latched until Reset")
            self.arm = gui.add_button("Arm", color="green", icon=viser.Icon.PLAYER_PLAY)
            self.disarm = gui.add_button("Disarm", icon=viser.Icon.PLAYER_STOP)
            self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.ack = gui.add_button("Acknowledge", icon=viser.Icon.BELL_CHECK)
            self.take = gui.add_button("Take control", color="blue", icon=viser.Icon.HAND_GRAB)
            self.clock = gui.add_html('<span data-testid="telemetry-clock"></span>')
        self.buttons = {"arm": self.arm, "disarm": self.disarm, "reset": self.reset, "ack": self.ack,
                        "take": self.take}
        self.ids = {"estop": element_id(self.estop), **{k: element_id(b) for k, b in self.buttons.items()}}
        self.reasons: dict[str, str | None] = {}
        self.estop.on_click(lambda ev: session.command("estop", {}, from_client=ev.client_id, any_browser=True))
        self.arm.on_click(lambda ev: self._confirm_arm(ev.client_id))
        self.disarm.on_click(lambda ev: session.confirm("Disarm?", "The thrusters stop; the vehicle drifts.",
                                                        lambda: session.command("disarm", {}), "disarm",
                                                        from_client=ev.client_id))
        self.reset.on_click(lambda ev: session.command("reset", {}, from_client=ev.client_id))
        self.ack.on_click(lambda ev: session.command("acknowledge", {}, from_client=ev.client_id))
        self.take.on_click(lambda ev: session.take_control(ev.client_id))

    def _confirm_arm(self, client_id) -> None:
        self.session.confirm("Arm the thrusters?", "The thrusters will be allowed to turn. Check that nobody is near "
                             "the vehicle.", lambda: self.session.command("arm", {}), "arm", from_client=client_id)

    # --- updates (HMI update thread) -------------------------------------------------------------
    def update(self, s: dict | None, link: str, age: float | None, holder: str | None, has_control: bool) -> None:
        self.reasons = availability(s, link, has_control, self.session.identity.role)
        for name, button in self.buttons.items():
            button.disabled = self.reasons[name] is not None
        self.take.label = "You have control" if has_control else "Take control"
        latched = bool(s and s["estop"])
        self.estop.label = "E-STOP LATCHED" if latched else "E-STOP"
        self.status.content = self._render(s, link, age, holder, has_control)

    def disabled_reasons(self) -> dict[str, str]:
        """Element id → reason, for the disabled buttons (the page's hover tooltips)."""
        return {self.ids[k]: r for k, r in self.reasons.items() if r is not None}

    def tick_clock(self, state: dict | None, age: float | None) -> None:
        if state is None:
            return
        age_ms = "—" if age is None else f"{age * 1e3:.0f} ms"
        # data-wall: core's Unix time when it built the state; data-sent: the HMI's, when it sent the text (the
        # HMI benchmark splits the telemetry's latency into core → HMI and HMI → page with them)
        self.clock.content = (f'<span data-testid="telemetry-clock" data-wall="{state["wall"]:.6f}" '
                              f'data-sent="{time.time():.6f}" data-step="{state["step"]}" '
                              f'style="font-family:monospace;font-size:11px;color:#607d8b;'
                              f'padding:0 10px">t {state["t"]:.1f} s · step {state["step"]} · age {age_ms}</span>')

    def _render(self, s: dict | None, link: str, age: float | None, holder: str | None, has_control: bool) -> str:
        vid = html.escape(self.session.vehicle_id)
        age_text = "no telemetry yet" if age is None else f"{age:.1f} s ago" if age >= 1.0 else f"{age * 1e3:.0f} ms ago"
        parts = [f'<div data-testid="safety-strip"><div data-testid="status-bar" data-link="{link}" '
                 f'data-estop="{int(bool(s and s["estop"]))}" style="font-size:13px;line-height:1.55;padding:4px 8px 2px">',
                 f'<b style="font-size:15px">{vid}</b> ', badge(LINK_TEXT[link], LINK_COLOURS[link], "link"),
                 f'<span style="color:#546e7a;font-size:12px">{age_text}</span><br/>']
        if s is not None:
            stale = link != OK
            parts.append(f'<div style="{"opacity:0.55;" if stale else ""}">')
            parts.append(badge(f"mode {s['mode']}", "#37474f", "mode"))
            parts.append(badge("ARMED" if s["armed"] else "DISARMED", "#c62828" if s["armed"] else "#546e7a", "armed"))
            if s["estop"]:
                parts.append(badge("E-STOP LATCHED", "#b71c1c", "estop", "outline:2px solid #ffab00"))
                parts.append('<div data-testid="estop-banner" style="margin:3px 0;padding:5px 8px;border-radius:4px;'
                             'font-weight:800;color:#fff;background:repeating-linear-gradient(135deg,#c62828 0 12px,'
                             '#8e0000 12px 24px)">E-STOP LATCHED — thrusters stopped. Reset, then Arm.</div>')
            parts.append(self._alarms(s))
            if stale:
                parts.append('<div style="color:#e65100;font-weight:600">values below are the last received</div>')
            parts.append("</div>")
        who = ("nobody has control" if holder is None else
               f"control: {html.escape(holder)}{' (this browser)' if has_control else ''}")
        pending = ((s or {}).get("control") or {}).get("pending")
        if pending:
            who += f" · {html.escape(str(pending.get('requester')))} asks for it"
        ident = self.session.identity
        me = ("observer (E-STOP only)" if ident.role == "observer" else
              f"you: {html.escape(ident.name)}" if ident.name else "you: (no name yet)")
        parts.append(f'<div data-testid="control" data-role="{ident.role}" data-has-control="{int(has_control)}" '
                     f'data-pending="{int(bool(pending))}" style="color:#37474f;font-size:12px">{who} · {me}</div>'
                     '</div></div>')
        return "".join(parts)

    @staticmethod
    def _alarms(s: dict) -> str:
        alarms, acked = s.get("alarms", []), set(s.get("alarms_acknowledged", []))
        if not alarms:
            return '<div data-testid="alarms" data-count="0" data-unacknowledged="0" style="color:#607d8b;font-size:12px">no alarms</div>'
        new = [a for a in alarms if a not in acked]
        rows = []
        for a in alarms:
            style = ("color:#fff;background:#c62828;font-weight:700" if a not in acked
                     else "color:#8d6e63;background:#fff8e1")
            state = "NEW" if a not in acked else "acknowledged"
            rows.append(f'<div data-alarm="{html.escape(a)}" data-acknowledged="{int(a in acked)}" '
                        f'style="{style};padding:1px 6px;margin:1px 0;border-radius:3px;font-size:12px">'
                        f'⚠ {html.escape(alarm_text(a))} <span style="opacity:.8;font-weight:400">({state})</span></div>')
        return (f'<div data-testid="alarms" data-count="{len(alarms)}" data-unacknowledged="{len(new)}">'
                + "".join(rows) + "</div>")
