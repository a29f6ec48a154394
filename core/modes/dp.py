"""Dynamic positioning (thesis §4.1.1): hold or move to a set-point in north, east, down, heading.

The set-point goes through the 3rd-order reference model (3.7) per DOF, optionally with nonlinear
damping (3.8–3.9). Velocity and acceleration are saturated at the vehicle's limits: north/east as a
pair in the body frame at the reference heading (forward and backward surge limits differ, Table
4.1), down and heading on their own; heading always goes the short way round.

Weathervaning (ours, after a lost lateral thruster: ``ctx.weathervane``): the longitudinal pair cannot give
sway without yaw, so the bow is turned to the load. The heading set-point is the bearing from the vehicle
to an aim point ``dp.weathervane.lead_m`` upstream of the set-point (along the observer's current estimate;
the set-point itself in still water): like a vane on a tether, the bow faces into the current, and a vehicle
pushed off to one side points back across — the surge thrust that holds it against the current then has a
component that brings it back (a stiffness of about the current's drag over the lead). The current is the
estimate when weathervaning begins, followed only slowly after (``dp.weathervane.current_tau_s``): at a
constant heading the filter cannot tell a current across the bow from a force bias, and an aim point that
wandered with that guess would lead the vehicle off to the side.

Waiting ("feedback") algorithm (4.1–4.2), per DOF: when the vehicle trails its reference by more
than t_stop along the direction of motion, that reference freezes (velocity and acceleration to
zero) and the DOF's integrator is held at zero, until the lag is back under t_start; the reference
then restarts from the vehicle's own velocity (the thesis's suggested alternative to restarting
from rest). While frozen the reference is also kept within t_stop of the vehicle, so a vehicle that
is pushed back (a current it cannot hold) never sees a position error — nor a force demand — that
grows without bound; when it can move again it resumes from there.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from core.errors import ValidationError
from core.model.jit import BufferViews
from core.modes.base import POSITION, Mode, Reference
from core.params import Param, Registry
from core.modes import dp_kernel as K
from core.angles import wrap_pi
from core.reference import third_order_matrices
from core.schemas import Empty, Setpoint

DOFS = ("north", "east", "down", "heading")
# dp_step_to's inputs into S and its outputs out of it, each one ``struct`` call on the array's buffer
_INPUTS = struct.Struct(f"{K.IN_SIZE}d")
_AT_INPUTS = 8 * K.IN_ROW * K.COLS
_OUTPUTS = struct.Struct(f"{K.OUT_SIZE}d")
_AT_OUTPUTS = 8 * K.OUT_ROW * K.COLS
_ALL_POSITION = (POSITION, POSITION, POSITION, POSITION)
_STILL = (0.0, 0.0, 0.0, 0.0)
_UNITS = {"north": "m", "east": "m", "down": "m", "heading": "deg"}


def declare(reg: Registry, vehicle) -> None:
    for dof in DOFS:
        # chosen: below the control loops (control.py, 0.5/0.8 rad/s), thesis §3.1.2
        omega = 0.3 if dof == "heading" else 0.2
        reg.declare(
            Param(f"dp.ref.omega.{dof}", omega, "rad/s", f"natural frequency of the {dof} reference model (3.7)", 0.01, 5.0),
            Param(f"dp.ref.zeta.{dof}", 1.0, "", f"relative damping of the {dof} reference model (3.7)", 0.1, 5.0),
            Param(f"dp.ref.delta.{dof}", 0.0, "", f"nonlinear damping δ of the {dof} reference (3.9); 0 = linear", 0.0, 100.0),
        )
        u = _UNITS[dof]
        # chosen: t_stop about one acceptance distance (1 m, thesis §4.1.2), t_start < t_stop as (4.2) needs
        stop, start = (10.0, 5.0) if dof == "heading" else (1.0, 0.3)
        reg.declare(
            Param(f"dp.wait.t_stop.{dof}", stop, u, f"{dof} lag behind the reference that freezes it (4.1)", 0.01, 90.0 if u == "deg" else 50.0),
            Param(f"dp.wait.t_start.{dof}", start, u, f"{dof} lag under which a frozen reference restarts (4.2)", 0.0, 90.0 if u == "deg" else 50.0),
        )
    reg.declare(
        Param("dp.ref.power", 1.0, "", "exponent p of the nonlinear damping δ|η̇_d|^p η̇_d (3.9)", 0.1, 4.0),
        Param("dp.wait.enabled", True, "", "waiting algorithm (4.1–4.2) on"),
        Param("dp.max_setpoint_distance", 200.0, "m", "largest horizontal distance of a new set-point from the vehicle (typo guard)", 1.0, 10000.0),
        Param("dp.weathervane.lead_m", 2.0, "m", "weathervaning (sway lost): the heading aims at a point this far "
              "upstream of the set-point (shorter: stiffer across the bow, but a steeper turn for a small offset)",
              0.5, 100.0),
        Param("dp.weathervane.min_current", 0.03, "m/s", "weathervaning: below this estimated current the aim point is "
              "the set-point itself", 0.0, 1.0),
        Param("dp.weathervane.current_tau_s", 600.0, "s", "weathervaning: the current the aim point uses follows the "
              "estimate this slowly after the start (a tide turning, not the estimate's noise)", 1.0, 36000.0),
        Param("dp.weathervane.hold_m", 0.5, "m", "weathervaning: closer than this to the aim point the heading holds",
              0.0, 10.0),
    )

    def stop_above_start(values):
        for dof in DOFS:
            if values[f"dp.wait.t_start.{dof}"] >= values[f"dp.wait.t_stop.{dof}"]:
                return (f"dp.wait.t_start.{dof}", f"t_start ({values[f'dp.wait.t_start.{dof}']:g}) must be below "
                        f"t_stop ({values[f'dp.wait.t_stop.{dof}']:g}), thesis (4.2)")
        return None

    reg.constrain(stop_above_start)


@dataclass
class DPMode(Mode, BufferViews):
    name: str = "dp"
    doc: str = "dynamic positioning: hold or move to a north/east/down/heading set-point"
    setpoint: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])
    wait_events: int = 0
    S: np.ndarray = field(default_factory=lambda: np.zeros((K.DP_ROWS, K.COLS)))   # see core.modes.dp_kernel
    _wait_on: bool = True
    _configured: tuple = ()
    _depth_ramp: tuple[float, float] | None = None    # (target depth, m/s): the set-point's depth moves there
    _vane: tuple | None = None           # the aim point (north, east) while weathervaning
    _vane_current: tuple | None = None   # the slow current it is placed from

    def __post_init__(self) -> None:
        self.commands = {"setpoint": (Setpoint, self._cmd_setpoint), "hold": (Empty, self._cmd_hold)}
        self._views()               # dp_step_to's inputs go in and its outputs come out through S's buffer

    _VIEWS = ("_buf",)

    def _views(self) -> None:
        self._buf = self.S.data

    # --- life cycle ---------------------------------------------------------------------------
    def enter(self, ctx, m) -> None:
        self._depth_ramp = None
        self.hold_at(m)

    def hold_at(self, m, setpoint=None) -> None:
        """Start from the vehicle's present state; hold ``setpoint`` (default: where it is)."""
        n, e, d, psi = m.eta[0], m.eta[1], m.eta[2], m.eta[5]
        c, s = math.cos(psi), math.sin(psi)
        S = self.S
        S[:4, K.C_X] = (n, e, d, psi)
        S[:4, K.C_X + 1] = (c * m.nu[0] - s * m.nu[1], s * m.nu[0] + c * m.nu[1], m.nu[2], m.nu[5])
        S[:4, K.C_X + 2] = 0.0
        S[:4, K.C_WAITING] = 0.0
        # at the surface the depth sensor may read a little negative: hold the surface, not the air
        self.setpoint = list(setpoint) if setpoint is not None else [n, e, max(d, 0.0), psi]

    def hold(self, m, setpoint, depth_rate=None) -> None:
        if depth_rate is None:
            self.hold_at(m, setpoint)
            self._depth_ramp = None
            return
        self.hold_at(m, (setpoint[0], setpoint[1], max(m.eta[2], 0.0), setpoint[3]))
        self._depth_ramp = (float(setpoint[2]), float(depth_rate))

    def rejoin(self, ctx, m) -> bool:
        """Back from the avoidance filter: the reference model restarts at the vehicle's position and
        velocity and goes on to the same set-point (its waiting state no longer means anything)."""
        self.hold_at(m, self.setpoint)
        return True

    # --- commands -----------------------------------------------------------------------------
    def _cmd_hold(self, ctx, cmd: Empty, m) -> dict:
        self._depth_ramp = None
        self.setpoint = [m.eta[0], m.eta[1], max(m.eta[2], 0.0), m.eta[5]]
        return {"setpoint": self._setpoint_out()}

    def _cmd_setpoint(self, ctx, cmd: Setpoint, m) -> dict:
        if all(x is None for x in (cmd.north, cmd.east, cmd.down, cmd.heading_deg)):
            raise ValidationError("$", "give at least one of north, east, down, heading_deg", "missing_field")
        sp = list(self.setpoint)
        psi = m.eta[5]
        if cmd.frame == "body":
            if not cmd.relative:
                raise ValidationError("frame", "a body-frame set-point must be relative (a jog from the set-point)")
            fwd, stb = cmd.north or 0.0, cmd.east or 0.0
            sp[0] += fwd * math.cos(psi) - stb * math.sin(psi)
            sp[1] += fwd * math.sin(psi) + stb * math.cos(psi)
        else:
            if cmd.north is not None:
                sp[0] = sp[0] + cmd.north if cmd.relative else cmd.north
            if cmd.east is not None:
                sp[1] = sp[1] + cmd.east if cmd.relative else cmd.east
        if cmd.down is not None:
            sp[2] = sp[2] + cmd.down if cmd.relative else cmd.down
        if cmd.heading_deg is not None:
            h = math.radians(cmd.heading_deg)
            sp[3] = wrap_pi(sp[3] + h if cmd.relative else h)
        max_depth = ctx.vehicle.max_depth
        if sp[2] < 0.0:
            raise ValidationError("down", f"{sp[2]:.2f} m is above the surface (down must be ≥ 0)", "out_of_range")
        if sp[2] > max_depth:
            raise ValidationError("down", f"{sp[2]:.1f} m is deeper than the vehicle's {max_depth:g} m", "out_of_range")
        limit = ctx.params["dp.max_setpoint_distance"]
        dist = math.hypot(sp[0] - m.eta[0], sp[1] - m.eta[1])
        if dist > limit:
            f = "north" if cmd.north is not None else "east"
            raise ValidationError(f, f"set-point is {dist:.1f} m from the vehicle, more than dp.max_setpoint_distance "
                                     f"= {limit:g} m", "out_of_range")
        self.setpoint = sp
        self._depth_ramp = None
        return {"setpoint": self._setpoint_out()}

    def _setpoint_out(self) -> dict:
        n, e, d, psi = self.setpoint
        return {"north": n, "east": e, "down": d, "heading_deg": math.degrees(psi)}

    # --- step -----------------------------------------------------------------------------------
    def _configure(self, ctx) -> None:
        p, h, S = ctx.params.values, ctx.h, self.S
        for i, dof in enumerate(DOFS):
            phi, gamma = third_order_matrices(p[f"dp.ref.omega.{dof}"], p[f"dp.ref.zeta.{dof}"], h)
            S[i, K.C_PHI:K.C_PHI + 9] = phi.ravel()
            S[i, K.C_GAMMA:K.C_GAMMA + 3] = gamma
            S[i, K.C_DELTA] = p[f"dp.ref.delta.{dof}"]
            scale = math.radians(1.0) if dof == "heading" else 1.0
            S[i, K.C_T_STOP] = p[f"dp.wait.t_stop.{dof}"] * scale
            S[i, K.C_T_START] = p[f"dp.wait.t_start.{dof}"] * scale
        lim = ctx.limits
        S[K.LIM_ROW, 0:9] = (lim.forward, lim.backward, lim.lateral, lim.vertical, lim.turn_rate,
                             lim.accel_surge, lim.accel_sway, lim.accel_heave, lim.accel_yaw)
        S[K.LIM_ROW, K.C_POWER] = p["dp.ref.power"]
        S[K.LIM_ROW, K.C_H] = h
        self._wait_on = p["dp.wait.enabled"]
        if not self._wait_on:
            S[:4, K.C_WAITING] = 0.0
        self._configured = (ctx.params.version, h)

    def step(self, ctx, m) -> Reference:
        if self._configured != (ctx.params.version, ctx.h):
            self._configure(ctx)
        S, sp = self.S, self.setpoint
        if self._depth_ramp is not None:
            target, rate = self._depth_ramp
            step = rate * ctx.h
            sp[2] = target if abs(target - sp[2]) <= step else sp[2] + math.copysign(step, target - sp[2])
            if sp[2] == target:
                self._depth_ramp = None
        if ctx.weathervane:
            self._weathervane(ctx, m)
        elif self._vane is not None:              # sway is back: the heading stays where the vane left it
            self._vane = self._vane_current = None
        buf = self._buf
        _INPUTS.pack_into(buf, _AT_INPUTS, self._wait_on, *m.eta, *m.nu, *sp)
        K.dp_step_to(S)
        o = _OUTPUTS.unpack_from(buf, _AT_OUTPUTS)
        w0, w1, w2, w3 = o[12] != 0.0, o[13] != 0.0, o[14] != 0.0, o[15] != 0.0
        if o[16] or o[17] or o[18] or o[19]:
            self._report(ctx, o[16:20])
        # positionally, in the field order of Reference: η_d, η̇_d, η̈_d, ν_d, ν̇_d, waiting, moving, reset, target
        return Reference(_ALL_POSITION, o[0:4], o[4:8], o[8:12], _STILL, _STILL, (w0, w1, w2, w3), o[20] != 0.0,
                         (w0 or w1, w0 or w1, w2, w3), (sp[0], sp[1]))

    def _weathervane(self, ctx, m) -> None:
        p, sp = ctx.params.values, self.setpoint
        an, ae = sp[0], sp[1]
        c = ctx.current_estimate
        if c is not None:
            if self._vane_current is None:
                self._vane_current = c
            else:
                a = min(1.0, ctx.h / p["dp.weathervane.current_tau_s"])
                v0 = self._vane_current
                self._vane_current = (v0[0] + a * (c[0] - v0[0]), v0[1] + a * (c[1] - v0[1]))
            c = self._vane_current
            speed = math.hypot(c[0], c[1])
            if speed > p["dp.weathervane.min_current"]:
                lead = p["dp.weathervane.lead_m"] / speed
                an, ae = an - lead * c[0], ae - lead * c[1]
        self._vane = (an, ae)
        dn, de = an - m.eta[0], ae - m.eta[1]
        if math.hypot(dn, de) > p["dp.weathervane.hold_m"]:
            sp[3] = math.atan2(de, dn)

    @property
    def waiting(self) -> list[bool]:
        return [bool(w) for w in self.S[:4, K.C_WAITING]]

    def lag(self) -> list[float]:
        """Last measured lag per DOF (m, m, m, rad): the vehicle behind its reference."""
        return self.S[:4, K.C_LAG].tolist()

    def _report(self, ctx, transitions) -> None:
        for i, tr in enumerate(transitions):
            dof = DOFS[i]
            if tr == K.FROZE:
                self.wait_events += 1
                lag = float(self.S[i, K.C_LAG])
                shown = math.degrees(lag) if dof == "heading" else lag
                ctx.emit("info", f"waiting: {dof} reference frozen, vehicle {shown:.2f} {_UNITS[dof]} behind")
            elif tr == K.RESTARTED:
                ctx.emit("info", f"waiting: {dof} reference restarted")

    def status(self) -> dict:
        return {"setpoint": self._setpoint_out(), "waiting": self.waiting, "wait_events": self.wait_events,
                "weathervane_aim": None if self._vane is None else [round(x, 3) for x in self._vane]}


def make(vehicle, shared: dict) -> DPMode:
    return DPMode()
