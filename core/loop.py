"""One step of core (shared/design.md): measure → commands → mode → controller → allocation → write.

The same :meth:`Core.step` runs in real time and in lock-step; only the clock that gives ``t``
differs (``core.runner``). Core is the only writer of vehicle state, mode and parameters: other
threads only *submit* commands, which are checked and prepared before they are queued
(``core.intake``: a malformed one is answered at once, heavy work never runs in the step) and
applied here, at the start of the next step, in arrival order.

Core never falls over. A command that raises anything but a rejection becomes an ``internal``
rejection with an alarm and a logged traceback; a non-finite estimate, reference, force or shaft
speed (or an exception in guidance, control or allocation) zeroes the thrusters for that step, puts
the vehicle in DP hold at the last good estimate (idle if the estimate itself is bad, or if DP hold
faults too) and latches an alarm naming the signal. Every change of mode goes through the
supervisor (``ModeRequest``).
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import time
from typing import Callable, NamedTuple

from core import allocation as allocation_mod
from core import control as control_mod
from core import failsafe as failsafe_mod
from core import faults as faults_mod
from core import limits as limits_mod
from core import observer as observer_mod
from core.allocation import Allocator
from core.authority import Authority
from core.commands import CommandQueue, PendingCommand
from core.context import Context, ModeRequest
from core.control import Controller
from core.errors import ValidationError, fmt, require_finite
from core.failsafe import OperatorFailsafe
from core.health import first_non_finite, invalidate_non_finite
from core.intake import Intake, Snapshot, realtime_interpreter
from core.limits import Limits
from core.model.vehicle import Vehicle
from core.modes import registry as mode_registry
from core.modes.base import OFF, Mode, Reference
from core.observer import Actuation
from core.recorder import params as recorder_params
from core.params import Param, Registry
from core.schemas import CORE_COMMANDS, Accepted, Rejected
from core.supervisor import Supervisor
from core.vehicle_io import (DescribesSensors, LinkStatus, Measurement, SupportsCurrent, SupportsLink,
                             SupportsSensorFaults, SupportsThrusterFaults, VehicleIO)
from core.vehicle_link.guard import LinkGuard

log = logging.getLogger("rov.core")
J_PER_WH = 3600.0
_new = tuple.__new__
REPEAT_FAULT_S = 1.0      # a second numerical fault this soon after the first, in DP hold → idle


class StepRecord(NamedTuple):
    """Everything one step decided, cheap to build; ``core.telemetry`` turns it into a State."""

    t: float
    step: int
    m: Measurement
    ref: Reference
    nu_d: tuple[float, ...]
    nu_dot_d: tuple[float, ...]
    tau_desired: tuple[float, ...]
    tau: tuple[float, ...]
    rpm_cmd: tuple[float, ...]
    thrust: tuple[float, ...]
    power: tuple[float, ...]
    saturated: tuple[bool, ...]
    dof_saturated: tuple[bool, ...]
    mode: str
    armed: bool
    estop: bool


def build_registry(vehicle: Vehicle, extra: list[Callable[[Registry, Vehicle], None]] = ()) -> Registry:
    reg = Registry()
    reg.declare(Param("loop.rate_hz", 50.0, "Hz", "core loop rate (real time); the twin sub-steps under it", 5.0, 200.0))
    for declare in (limits_mod.declare, control_mod.declare, allocation_mod.declare, observer_mod.declare,
                    failsafe_mod.declare, faults_mod.declare, mode_registry.declare_all, *extra):
        declare(reg, vehicle)
    recorder_params.declare(reg, vehicle)      # log.*: core.recorder's
    return reg


def command_kinds(vehicle: Vehicle) -> dict[str, type]:
    """Every command core accepts and its payload type (core's own, the modes', the filters')."""
    shared: dict = {}
    kinds = dict(CORE_COMMANDS)
    for owner in [*mode_registry.make_all(vehicle, shared), *mode_registry.make_filters(vehicle, shared)]:
        for name, (kind, _) in {**owner.commands, **getattr(owner, "global_commands", {})}.items():
            kinds[name] = kind
    return kinds


class Core:
    def __init__(self, vehicle: Vehicle, io: VehicleIO, vehicle_id: str = "rov1",
                 modes: list[Mode] | None = None, registry: Registry | None = None, h: float | None = None,
                 sensors=None):
        self.vehicle = vehicle
        self.io = io
        self.vehicle_id = vehicle_id
        self.params = registry or build_registry(vehicle)
        self.controller = Controller(vehicle)
        # the observer is made from the vehicle and its sensors' profile (``observer.kind``: core.observer)
        self.sensor_profile = sensors if sensors is not None else (
            io.sensor_profile if isinstance(io, DescribesSensors) else None)
        self.observer = None
        self.allocator = Allocator(vehicle)
        self.faults = None                  # thruster-fault detection (core.faults), made with the parameters
        # one per core: modes and filters that share state use it; "offload" runs heavy document work
        # off the loop (``Intake.offload``: core's worker process in real time, a thread in lock-step)
        shared: dict = {"offload": lambda fn, *args: self.intake.offload(fn, *args)}
        all_modes = mode_registry.make_all(vehicle, shared) + list(modes or [])
        self.supervisor = Supervisor({m.name: m for m in all_modes})
        self.filters = mode_registry.make_filters(vehicle, shared)
        self.queue = CommandQueue()
        self.ctx = Context(vehicle=vehicle, params=self.params, limits=Limits.from_registry(self.params),
                           h=h or 1.0 / self.params["loop.rate_hz"], mode_gate=self.supervisor.gate)
        self.authority = Authority()
        self.failsafe = OperatorFailsafe()
        # a vehicle behind a link (a bridge, the twin in its own process): lost → alarm, disarm
        self.link = LinkGuard() if isinstance(io, SupportsLink) else None
        # core's own commands, registered like the modes' (name → handler(ctx, payload, m, cmd))
        self.handlers: dict[str, Callable] = {
            "mode": self._cmd_mode, "arm": self._cmd_arm, "disarm": self._cmd_disarm, "estop": self._cmd_estop,
            "reset": self._cmd_reset, "param": self._cmd_param, "current": self._cmd_current,
            "position_dropout": self._cmd_position_dropout, "control": self._cmd_control,
            "heartbeat": self._cmd_heartbeat, "thruster_health": self._cmd_thruster_health,
            "thruster_fault": self._cmd_thruster_fault, "acknowledge": self._cmd_acknowledge,
        }
        self.kinds = {**CORE_COMMANDS, **self.supervisor.command_kinds()}
        self._filter_commands: dict[str, Callable] = {}
        self.documents: dict[str, Callable] = {}
        prepare: dict[str, Callable] = {}
        remote: dict[str, Callable] = {}
        for owner in [*self.supervisor.modes.values(), *self.filters]:
            self.documents.update(owner.documents)
            prepare.update(owner.prepare)
            remote.update(owner.remote)
        for f in self.filters:
            for name, (kind, handler) in f.commands.items():
                self.kinds[name] = kind
                self._filter_commands[name] = handler
        self._vehicle_doc: bytes | None = None
        self.documents["vehicle"] = self._vehicle_document
        self.intake = Intake(self.kinds, prepare, remote, self.queue.put, self._reject_now, self.snapshot)
        self.step_count = 0
        self.t: float | None = None
        self.energy_j = [0.0] * len(vehicle.thrusters)
        self._zeros = (0.0,) * len(vehicle.thrusters)
        self.alarms: set[str] = set()
        self.alarms_acknowledged: set[str] = set()     # a subset of alarms; raised again → unacknowledged
        self.listeners_event: list[Callable[[dict], None]] = []
        # every command's outcome (the recorder's): (command, reply message); keep them tiny, any thread
        self.listeners_command: list[Callable[[PendingCommand, dict], None]] = []
        self.last_measurement: Measurement | None = None
        self.last_good: Measurement | None = None     # the last estimate that passed the health check
        self.last_raw: Measurement | None = None      # what the vehicle reported, before the observer
        self._actuation = Actuation((0.0,) * 6, self._zeros)
        self.fault_count = 0                          # numerical or internal faults handled so far
        self._last_fault_t = -1e9
        self._snapshot: Snapshot | None = None
        self._configure(set(self.params.values))

    # --- configuration ------------------------------------------------------------------------
    def _configure(self, changed: set[str]) -> None:
        if any(n.startswith("limits.") for n in changed):
            self.ctx.limits = Limits.from_registry(self.params)
        if any(n.startswith("control.") for n in changed):
            self.controller.configure(self.params)
        if any(n.startswith("observer.") for n in changed):
            v = self.params.values
            kind = observer_mod.resolve_kind(v["observer.kind"], self.sensor_profile)
            if self.observer is None or self.observer.kind != kind:
                self.observer = observer_mod.make(kind, self.vehicle, self.sensor_profile, v, self.ctx.h)
                if self.faults is not None:      # a new observer starts knowing the thrusters' health
                    self.observer.set_thruster_health(self.faults.efficiency, self.faults.stuck_rpm)
            elif kind == "kalman":
                self.observer.configure(v)
            else:
                self.observer.fix_gain = float(v["observer.fix_gain"])
        if any(n.startswith("faults.") for n in changed):
            if self.faults is None:
                self.faults = faults_mod.FaultDetector(self.vehicle, self.params.values, self.ctx.h)
            else:
                self.faults.configure(self.params.values)
        if any(n.startswith("allocation.") for n in changed):
            v = self.params.values
            self.allocator.configure(v["allocation.max_rpm"],
                                     {d: v[f"allocation.weight.{d}"] for d in allocation_mod.ROW_NAMES},
                                     v["allocation.weight.K_degraded"])

    @property
    def rate_hz(self) -> float:
        return float(self.params["loop.rate_hz"])

    def go_realtime(self) -> None:
        """A real-time core prepares commands in its own thread (and worker process), and the loop
        thread gets the interpreter back sooner; lock-step cores prepare synchronously."""
        self.intake.synchronous = False
        self.intake.start_workers()
        realtime_interpreter()
        gc.freeze()          # what exists now (code, vehicle, registry) is never scanned again by the collector

    def snapshot(self) -> Snapshot:
        """Parameters (a copy, by version), the last estimate and the observer's current estimate, for
        preparing commands off the loop."""
        snap = self._snapshot
        version = self.params.version
        m = self.last_measurement or Measurement(0.0, (0.0,) * 6, (0.0,) * 6, self._zeros)
        if snap is None or snap.params_version != version:
            reg = self.params.copy()
            ctx = Context(vehicle=self.vehicle, params=reg, limits=Limits.from_registry(reg), h=1.0 / reg["loop.rate_hz"],
                          mode_gate=self.supervisor.gate)
            snap = Snapshot(ctx, m)
            self._snapshot = snap
        ctx = dataclasses.replace(snap.ctx, current_estimate=self.ctx.current_estimate, events=[])
        return Snapshot(ctx, m)

    # --- commands (any thread) -------------------------------------------------------------------
    def submit(self, name: str, raw, source: str = "internal", reply: Callable[[dict, bool], None] | None = None) -> None:
        """Check, prepare and queue a command for the next step; a malformed one is answered (and
        logged) right away."""
        self.intake.submit(name, raw, source, reply)

    def _reject_now(self, cmd: PendingCommand, error: ValidationError) -> None:
        try:
            self._answer(cmd, None, error)
        except Exception:                      # a broken reply channel must not take the caller down
            log.exception("answering %s failed", cmd.name)

    def _answer(self, cmd: PendingCommand, detail: dict | None, error: ValidationError | None) -> dict:
        step = self.step_count
        t = self.t or 0.0
        if error is None:
            msg = Accepted(command=cmd.name, step=step, t=t, detail=detail or {}, id=cmd.request_id)
            text = f"{cmd.name} accepted"
        else:
            msg = Rejected(command=cmd.name, error=error.error, field=error.field, reason=error.reason,
                           step=step, id=cmd.request_id)
            text = f"{cmd.name} rejected: {error.field}: {error.reason}"
        out = {f: getattr(msg, f) for f in msg.__struct_fields__}
        if cmd.reply is not None:
            cmd.reply(out, error is None)
        for listener in self.listeners_command:
            listener(cmd, out)
        if error is None and getattr(cmd.payload, "quiet", False):
            return out          # a stream's acceptances (joystick samples at 10–50 Hz) are not events
        # the reply's step and t, read once: a command refused at decode is answered on a Zenoh thread
        # while the loop steps on, and its event must not name the next step
        self._event({"t": t, "step": step, "kind": "command", "text": text, "command": cmd.name, "ok": error is None,
                     "field": None if error is None else error.field,
                     "reason": None if error is None else error.reason, "source": cmd.source})
        return out

    def _event(self, ev: dict) -> None:
        ev.setdefault("t", self.t or 0.0)
        ev.setdefault("step", self.step_count)
        ev.setdefault("wall", time.time())
        for listener in self.listeners_event:
            try:
                listener(ev)
            except Exception:                  # a listener (publisher, recorder) must not stop the step
                log.exception("event listener failed")

    def _emit_control(self, kind: str, text: str, data: dict) -> None:
        self._event({"kind": kind, "text": text, "source": "internal", "data": data})

    def _apply(self, cmd: PendingCommand, m: Measurement) -> dict:
        name, p, ctx = cmd.name, cmd.payload, self.ctx
        if not getattr(p, "read_only", False):       # a dry run changes nothing: anyone may ask
            self.authority.check(name, cmd.client)
        handler = self.handlers.get(name)
        if handler is not None:
            detail = handler(ctx, p, m, cmd)
        elif name in self._filter_commands:
            detail = self._filter_commands[name](ctx, p, m)
        else:
            anywhere = self.supervisor.global_handler(name)
            if anywhere is not None:
                detail = anywhere(ctx, p, m)
            else:
                local = self.supervisor.current.commands.get(name)
                if local is None:
                    wanted = self.supervisor.modes_for(name)
                    raise ValidationError("mode", f"{name} needs mode {' or '.join(wanted)} (mode is "
                                                  f"{self.supervisor.mode})", "wrong_mode")
                detail = local[1](ctx, p, m)
        self.authority.heard(cmd.client, ctx.t)
        if ctx.mode_request is not None:      # the command asked for a mode: act now, so a refusal rejects it
            request, ctx.mode_request = ctx.mode_request, None
            self.supervisor.switch(ctx, request, m)
        return detail

    # core's own command handlers --------------------------------------------------------------------
    def _cmd_mode(self, ctx, p, m, cmd) -> dict:
        previous = self.supervisor.switch(ctx, ModeRequest(p.mode, why=f"operator ({cmd.source})"), m)
        return {"mode": self.supervisor.mode, "previous": previous}

    def _cmd_arm(self, ctx, p, m, cmd) -> dict:
        already = self.supervisor.armed
        if self.link is not None:
            self.link.check_arm()
        self.supervisor.arm()
        return {"armed": True, "already": already}

    def _cmd_disarm(self, ctx, p, m, cmd) -> dict:
        self.supervisor.disarm(ctx)
        return {"armed": False}

    def _cmd_estop(self, ctx, p, m, cmd) -> dict:
        self.supervisor.trip_estop(ctx)
        self._raise_alarm("estop")
        return {"estop": True}

    def _cmd_reset(self, ctx, p, m, cmd) -> dict:
        was, acknowledged = self.supervisor.estop, sorted(self.alarms)
        self.supervisor.reset()
        self.alarms.clear()          # reset is also the operator's acknowledgement of latched alarms
        self.alarms_acknowledged.clear()
        return {"estop": False, "was_latched": was, "acknowledged": acknowledged}

    def _cmd_acknowledge(self, ctx, p, m, cmd) -> dict:
        # the operator has seen them: they stay listed (latched) until reset, but no longer call for attention
        new = sorted(self.alarms - self.alarms_acknowledged)
        self.alarms_acknowledged |= self.alarms
        return {"acknowledged": new, "active": sorted(self.alarms)}

    def _cmd_param(self, ctx, p, m, cmd) -> dict:
        if p.values is not None and (p.name is not None or p.value is not None):
            raise ValidationError("values", "give either name and value, or values — not both")
        if p.values is not None:
            changes = p.values
        elif p.name is not None:
            if p.value is None:
                raise ValidationError("value", "missing: give the new value of " + p.name, "missing_field")
            changes = {p.name: p.value}
        else:
            raise ValidationError("name", "give name and value, or values", "missing_field")
        checked = self.params.validate(changes)
        changed = self.params.apply(checked)
        self._configure(changed)
        return {"changed": sorted(changed), "values": checked, "version": self.params.version}

    def _cmd_current(self, ctx, p, m, cmd) -> dict:
        if not isinstance(self.io, SupportsCurrent):
            raise ValidationError("command", f"{self.io.name} is not simulated: its current cannot be set",
                                  "not_supported")
        profile = None if p.profile is None else [(la.depth, la.speed, la.direction_deg) for la in p.profile]
        model = self.io.set_current(p.speed, p.direction_deg, p.down, speed_rate=p.speed_rate,    # the twin checks
                                    direction_rate_deg_s=p.direction_rate_deg_s, profile=profile)  # the ranges
        return {"current": list(self.io.current()), "model": model}

    def _cmd_thruster_health(self, ctx, p, m, cmd) -> dict:
        names = self.vehicle.thruster_names
        if p.name not in names:
            raise ValidationError("name", f"no thruster {p.name!r}; thrusters: {', '.join(names)}", "unknown")
        eff = require_finite("efficiency", p.efficiency)
        if not 0.0 <= eff <= 1.0:
            raise ValidationError("efficiency", f"must be within 0…1, got {fmt(eff)}", "out_of_range")
        i = names.index(p.name)
        self.faults.set_health(i, eff, None)
        self._reconfigure([{"index": i, "efficiency": eff, "operator": True}])
        return {"thruster": p.name, "efficiency": eff, "status": self.faults.status[i],
                "uncontrollable": self.allocator.uncontrollable()}

    def _cmd_thruster_fault(self, ctx, p, m, cmd) -> dict:
        if not isinstance(self.io, SupportsThrusterFaults):
            raise ValidationError("command", f"{self.io.name} is not simulated: its thrusters cannot be failed",
                                  "not_supported")
        return {"thruster_fault": self.io.set_thruster_fault(p.name, p.efficiency, p.stuck_rpm)}

    def _cmd_position_dropout(self, ctx, p, m, cmd) -> dict:
        if not isinstance(self.io, SupportsSensorFaults):
            raise ValidationError("command", f"{self.io.name} is not simulated: its sensors cannot be failed",
                                  "not_supported")
        if self.io.sensors_ideal:
            raise ValidationError("command", "the twin's sensors are ideal: start core with --sensors "
                                             "sea-compass or sea-mru", "not_supported")
        d = require_finite("duration_s", p.duration_s)
        if not 0.0 < d <= 600.0:
            raise ValidationError("duration_s", f"must be within (0, 600] s, got {fmt(d)}", "out_of_range")
        return {"position_dropout_s": d, "then_lagging_s": self.io.drop_position(d)}

    def _cmd_control(self, ctx, p, m, cmd) -> dict:
        return self.authority.command(p.action, p.name, cmd.client, ctx.t, self._emit_control)

    def _cmd_heartbeat(self, ctx, p, m, cmd) -> dict:
        return {"holder": self.authority.heartbeat(cmd.client, ctx.t)}

    def _vehicle_document(self) -> bytes:
        """``rov/<id>/vehicle`` (``core.model.describe``), encoded once."""
        if self._vehicle_doc is None:
            from core.model.describe import vehicle_document
            from core.schemas import encode

            self._vehicle_doc = encode(vehicle_document(self.vehicle))
        return self._vehicle_doc

    def document(self, name: str, timeout: float = 10.0) -> dict:
        """A served document as a dict, for in-process readers (scenarios, tests): what
        ``rov/<id>/<name>`` answers, whether its view gives a dict, JSON bytes or a future of them."""
        import concurrent.futures

        import msgspec

        doc = self.documents[name]()
        if isinstance(doc, concurrent.futures.Future):
            doc = doc.result(timeout)
        return msgspec.json.decode(doc) if isinstance(doc, (bytes, bytearray)) else doc

    # --- thruster faults ---------------------------------------------------------------------------
    def _reconfigure(self, found: list[dict]) -> None:
        """Detections (or the operator's ``thruster_health``): the allocation and the observer work with what
        the thrusters can still give, DP weathervanes if sway is lost, and the operator is told."""
        fd = self.faults
        self.allocator.set_health(fd.efficiency, fd.stuck_rpm)
        self.observer.set_thruster_health(fd.efficiency, fd.stuck_rpm, fd.current_before)
        lost = self.allocator.uncontrollable()
        self.ctx.weathervane = self.controller.ned_integrals = "sway" in lost and "surge" not in lost
        for kind, text in faults_mod.messages(found, self.vehicle.thruster_names, lost, self.ctx.weathervane):
            self.ctx.emit(kind, text)

    def _raise_alarm(self, text: str) -> None:
        self.alarms.add(text)
        self.alarms_acknowledged.discard(text)     # raised again: it calls for attention again

    @property
    def avoidance_active(self) -> bool:
        return any(f.active for f in self.filters)

    # --- safety ---------------------------------------------------------------------------------------
    def _fault(self, signal: str, m: Measurement, estimate_bad: bool = False) -> None:
        """A numerical or internal fault this step: thrusters zero (the caller), integrators cleared, DP
        hold at the last good estimate (idle if the estimate is bad or DP hold itself faulted), alarm."""
        ctx, sup = self.ctx, self.supervisor
        self.fault_count += 1
        self.controller.reset()
        repeated = ctx.t - self._last_fault_t < REPEAT_FAULT_S and sup.mode == "dp"
        self._last_fault_t = ctx.t
        good = self.last_good
        if estimate_bad or good is None or repeated or not sup.armed:
            action = "idle"
            sup.fall_back(ctx, f"numerical fault: {signal}")
        else:
            action = "DP hold at the last good estimate"
            here = (good.eta[0], good.eta[1], max(good.eta[2], 0.0), good.eta[5])
            try:
                sup.switch(ctx, ModeRequest("dp", here, why=f"numerical fault: {signal}"), good)
            except ValidationError:
                action = "idle"
                sup.fall_back(ctx, f"numerical fault: {signal}")
        ctx.emit("alarm", f"numerical fault: {signal} → {action}")

    def _handle_failsafe(self, m: Measurement) -> None:
        sup, ctx = self.supervisor, self.ctx
        trip = self.failsafe.step(ctx.t, sup.armed, sup.mode, self.authority, self.params)
        if trip is None:
            return
        text = f"operator lost: no heartbeat from {trip.holder} for {trip.silent_s:.1f} s → {trip.action}"
        here = (m.eta[0], m.eta[1], max(m.eta[2], 0.0), m.eta[5])
        try:
            if trip.action == "hold":
                sup.switch(ctx, ModeRequest("dp", here, why="operator-loss failsafe"), m)
            elif trip.action == "surface":
                rate = self.params.values["failsafe.operator.ascent_rate"]
                sup.switch(ctx, ModeRequest("dp", (here[0], here[1], 0.0, here[3]), why="operator-loss failsafe",
                                            depth_rate=rate), m)
            elif trip.action == "disarm":
                sup.disarm(ctx)
        except ValidationError as exc:
            text += f" (not possible: {exc.reason})"
        ctx.emit("alarm", text)
        self._event({"kind": "failsafe", "text": text, "source": "internal",
                     "data": {"action": trip.action, "holder": trip.holder, "silent_s": round(trip.silent_s, 3)}})

    # --- the step ---------------------------------------------------------------------------------
    def step(self, t: float) -> StepRecord:
        ctx = self.ctx
        # the nominal period, not the measured one: reference models and integrators are discretised
        # for it (a jittered h would also rebuild their matrices); the twin integrates the real time
        h = 1.0 / self.params.values["loop.rate_hz"]
        self.t = t
        ctx.h, ctx.t, ctx.step = h, t, self.step_count
        sup = self.supervisor
        fault = None
        raw = invalidate_non_finite(self.io.read(t))
        self.last_raw = raw
        m = self.observer.update(raw, ctx.emit, self._actuation)
        if m is raw:                              # the measurement itself: finite, as invalidate_non_finite made it
            bad = None
        else:
            total = sum(m.eta) + sum(m.nu)        # finite exactly when every term is (or one is huge: look)
            bad = None if total - total == 0.0 else first_non_finite((("eta", m.eta), ("nu", m.nu)))
        if bad is not None:
            fault = f"estimate {bad} is not finite"
            m = self.last_good or Measurement(t, (0.0,) * 6, (0.0,) * 6, m.rpm, False, False, False, False)
            self._fault(fault, m, estimate_bad=True)
        else:
            self.last_good = m
        self.last_measurement = m
        ctx.current_estimate = self.observer.current_estimate()
        found = self.faults.step(t, raw, m, self._actuation.rpm_cmd, ctx.current_estimate, self.observer.force_bias())
        if found:
            self._reconfigure(found)
            ctx.current_estimate = self.observer.current_estimate()     # as restored from before the fault
        if self.faults.events:
            ctx.events.extend(self.faults.events)
            self.faults.events.clear()
        if self.link is not None:
            self.link.step(ctx, sup, self._link_status(t))
        if self.authority.pending is not None:       # a hand-over waits for the holder's answer
            self.authority.step(t, self._emit_control)
        for cmd in self.queue.drain() if self.queue else ():
            ctx.mode_request = None
            try:
                detail = self._apply(cmd, m)
                self._answer(cmd, detail, None)
            except ValidationError as exc:
                ctx.mode_request = None
                self._answer(cmd, None, exc)
            except Exception as exc:             # a bug must not end the loop: reject, alarm, go on
                ctx.mode_request = None
                log.exception("applying %s failed", cmd.name)
                ctx.emit("alarm", f"internal error in {cmd.name}: {type(exc).__name__}")
                self._answer(cmd, None, ValidationError("$", f"{type(exc).__name__}: {exc}", "internal"))
        self._handle_failsafe(m)
        ctrl = self.controller
        bad = None
        try:
            ref = self._guidance(ctx, m)
            # controller, allocation and the finite check of every signal on the way to the thrusters: one
            # compiled call (core.control_kernel)
            tau_d, nu_d, nu_dot_d, alloc, bad = ctrl.step_allocate(ref, m.eta, m.nu, h, self.allocator)
        except Exception as exc:
            log.exception("step %d: guidance, control or allocation failed", self.step_count)
            fault = f"{type(exc).__name__} in mode {sup.mode}: {exc}"
            self._fault(fault, m)
        if fault is None and bad is not None:
            fault = f"{bad} is not finite (mode {sup.mode})"
            self._fault(fault, m)
        if fault is None:
            saturated, dof_saturated = alloc.saturated, alloc.dof_saturated
        else:
            ref = Reference((OFF,) * 4, (m.eta[0], m.eta[1], m.eta[2], m.eta[5]))
            tau_d = (0.0,) * 5
            nu_d, nu_dot_d = ctrl.nu_d, ctrl.nu_dot_d
            saturated, dof_saturated = (False,) * len(self._zeros), (False,) * 4
        if fault is None and sup.armed and not sup.estop:
            rpm_cmd, thrust, power, tau = alloc.rpm, alloc.thrust, alloc.power, alloc.tau
        else:
            rpm_cmd = thrust = power = self._zeros
            tau = (0.0,) * 6
        if self.link is not None:
            self.io.set_armed(sup.armed and not sup.estop)
        self.io.write(t, rpm_cmd)
        self._actuation = _new(Actuation, (tau, tuple(rpm_cmd)))
        if power is not self._zeros:              # disarmed or faulted: nothing drawn
            energy = self.energy_j
            for i, p in enumerate(power):
                energy[i] += p * h
        if ctx.events:
            self._flush_events()
        # StepRecord(...) and Actuation(...) above without the Python frame of a named tuple's __new__
        rec = _new(StepRecord, (t, self.step_count, m, ref, nu_d, nu_dot_d, tau_d, tau, rpm_cmd, thrust,
                                power, saturated, dof_saturated, sup.current.name, sup.armed, sup.estop))
        self.step_count += 1
        return rec

    def _link_status(self, t: float) -> LinkStatus:
        try:
            return self.io.link_status(t)
        except Exception as exc:                  # a broken link check is a lost link, not a dead loop
            log.exception("vehicle link status failed")
            return LinkStatus(False, f"link status failed: {type(exc).__name__}")

    def _guidance(self, ctx: Context, m: Measurement) -> Reference:
        """The mode's reference through the filters, acting on the modes' requests within the step."""
        sup = self.supervisor
        ref = sup.reference(ctx, m)
        if ctx.mode_request is not None:          # the mode finished (mission done → DP hold) or tripped
            self._act_on_request(m)
            ref = sup.reference(ctx, m)
        ctx.rejoin_request = False
        for f in self.filters:
            ref = f.apply(ctx, m, ref, sup.mode)
        again = False
        if ctx.mode_request is not None:          # a filter asked for a mode (no path: DP holds here)
            self._act_on_request(m)
            again = True
        if ctx.rejoin_request and sup.current.rejoin(ctx, m):
            again = True                           # the filter handed back: this step's reference, from here
        if again:
            ref = sup.reference(ctx, m)
            ctx.mode_request = None                # the new mode's first step asks for nothing more this step
            for f in self.filters:
                ref = f.apply(ctx, m, ref, sup.mode)
        return ref

    def _act_on_request(self, m: Measurement) -> None:
        request, self.ctx.mode_request = self.ctx.mode_request, None
        try:
            self.supervisor.switch(self.ctx, request, m)
        except ValidationError as exc:
            self.ctx.emit("alarm", f"mode change to {request.mode} refused: {exc.reason}")

    def _flush_events(self) -> None:
        ctx = self.ctx
        if ctx.events:
            for kind, text in ctx.events:
                if kind == "alarm":
                    self._raise_alarm(text)
                self._event({"kind": kind, "text": text, "source": "internal"})
            ctx.events.clear()

    def safe_step(self, t: float, why: str) -> StepRecord | None:
        """The last resort when :meth:`step` itself raised: zero the thrusters, idle, alarm, and a
        record of what is known, so the loop goes on. Never raises."""
        try:
            self.io.write(t, self._zeros)
        except Exception:
            log.exception("writing zero thrust failed")
        try:
            self.fault_count += 1
            self.supervisor.fall_back(self.ctx, "internal error")
            self.ctx.emit("alarm", f"internal error in the step: {why}")
            self._flush_events()
            m = self.last_good or self.last_measurement or Measurement(t, (0.0,) * 6, (0.0,) * 6, self._zeros)
            ref = Reference((OFF,) * 4, (m.eta[0], m.eta[1], m.eta[2], m.eta[5]))
            n = len(self._zeros)
            rec = StepRecord(t, self.step_count, m, ref, (0.0,) * 4, (0.0,) * 4, (0.0,) * 5, (0.0,) * 6, self._zeros,
                             self._zeros, self._zeros, (False,) * n, (False,) * 4, self.supervisor.mode,
                             self.supervisor.armed, self.supervisor.estop)
            self.step_count += 1
            return rec
        except Exception:
            log.exception("the safe step failed too")
            self.step_count += 1
            return None

    @property
    def energy_wh(self) -> list[float]:
        return [e / J_PER_WH for e in self.energy_j]
