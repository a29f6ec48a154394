"""The digital twin of a vehicle: state, thrusters and environment behind core's ``VehicleIO``.

``read(t)`` first integrates the physics from the last time to ``t`` with the shaft speeds last
commanded by ``write``, then measures. So the same core step drives the twin in lock-step (t advances
by the nominal period) and in real time (t is the monotonic clock), like it drives hardware.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from core.errors import ValidationError, require_finite
from core.vehicle_io import Measurement
from twin import kernel
from twin.current import CurrentModel
from core.model.jit import BufferViews
from core.model.vehicle import Vehicle, load_vehicle

MAX_SUBSTEP_S = 0.01      # RK4 step: ≤ 10 ms keeps the roll/pitch pendulum (≈ 2.2 s) and the 0.2 s
                          # thruster lag resolved to far better than a millimetre per minute
_new = tuple.__new__
_CONTINUOUS = tuple(Measurement._field_defaults[f] for f in Measurement._fields[4:])   # on time, all valid
MAX_CATCH_UP_S = 0.5      # a stalled real-time loop is not replayed beyond this (the twin "freezes")


class Twin(BufferViews):
    """One simulated vehicle. Not thread-safe: core's loop is its only user."""

    name = "twin"
    _VIEWS = ("_buf", "_eta", "_rpm")

    def __init__(self, vehicle: Vehicle | str, t0: float = 0.0, eta0=None):
        self.vehicle = load_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
        self._model = kernel.pack(self.vehicle)
        self.nthr = n = len(self.vehicle.thrusters)
        layout = kernel.state_layout(n)
        self.s = np.zeros(layout["work"].stop)
        # named views into the one state array the kernel updates in place
        self.x, self.rpm, self.energy_j = self.s[layout["x"]], self.s[layout["rpm"]], self.s[layout["energy"]]
        self.thrust, self.power, self.tau = self.s[layout["thrust"]], self.s[layout["power"]], self.s[layout["tau"]]
        self.rpm_cmd, self.current_ned = self.s[layout["rpm_cmd"]], self.s[layout["current"]]
        self.efficiency, self.stuck_rpm = self.s[layout["efficiency"]], self.s[layout["stuck"]]
        self.efficiency[:] = 1.0
        self.stuck_rpm[:] = np.nan
        # η, ν and the shaft speeds out of ``s``, the commands into it, through its buffer (``BufferViews``)
        self._at_nu = 8 * (layout["x"].start + 6)
        self._at_rpm = 8 * layout["rpm"].start
        self._at_rpm_cmd = 8 * layout["rpm_cmd"].start
        self._views()
        self._substeps = (0.0, 1)                 # (dt, RK4 sub-steps) of the last advance: lock-step repeats it
        self.current_model = CurrentModel()
        # by default the vehicle floats at the surface, as it is before a dive
        self.x[:6] = eta0 if eta0 is not None else (0.0, 0.0, self.floating_depth(), 0.0, 0.0, 0.0)
        self.t = t0

    def _views(self) -> None:
        self._buf, self._eta, self._rpm = self.s.data, struct.Struct("6d"), struct.Struct(f"{self.nthr}d")

    def floating_depth(self) -> float:
        """Depth of CO where the submerged part of the frame carries the weight (kernel's surface model)."""
        v = self.vehicle
        height = v.dimensions[2]
        return height * min(1.0, v.weight / v.buoyancy) - 0.5 * height

    # --- VehicleIO -------------------------------------------------------------------------
    def read(self, t: float) -> Measurement:
        self.advance_to(t)
        s, six = self._buf, self._eta.unpack_from
        # Measurement(t, η, ν, rpm) with every other field at its default, without the Python frame of
        # the named tuple's __new__ (one per step)
        return _new(Measurement, (self.t, six(s), six(s, self._at_nu), self._rpm.unpack_from(s, self._at_rpm))
                    + _CONTINUOUS)

    def write(self, t: float, rpm) -> None:
        self._rpm.pack_into(self._buf, self._at_rpm_cmd, *rpm)

    def close(self) -> None:
        pass

    # --- physics ---------------------------------------------------------------------------
    def advance_to(self, t: float) -> None:
        dt = t - self.t
        if dt <= 0.0:
            return
        if dt > MAX_CATCH_UP_S:
            dt = MAX_CATCH_UP_S
        last_dt, nsub = self._substeps
        if dt != last_dt:
            nsub = max(1, math.ceil(dt / MAX_SUBSTEP_S - 1e-9))
            self._substeps = (dt, nsub)
        if self._current_varies:
            self.current_ned[:] = self._current_model.at(self.t, float(self.x[2]))
        kernel.advance(self.s, self._model, self.nthr, dt, nsub)
        self.t = t

    # --- environment -----------------------------------------------------------------------
    @property
    def current_model(self) -> CurrentModel:
        return self._current_model

    @current_model.setter
    def current_model(self, model: CurrentModel) -> None:
        self._current_model = model
        self._current_varies = model.varies        # read once: the twin asks at every read

    def set_current(self, speed: float | None, direction_deg: float = 0.0, down: float = 0.0,
                    speed_rate: float = 0.0, direction_rate_deg_s: float = 0.0, profile=None) -> dict:
        """Ocean current (``twin.current``): ``speed`` m/s flowing TOWARDS ``direction_deg`` (from north, east
        positive), drifting by ``speed_rate`` and ``direction_rate_deg_s`` from now; or a ``profile`` of
        (depth, speed, direction_deg) layers. Validated whole: a bad field raises and nothing changes."""
        model = CurrentModel.build(speed, direction_deg, down, speed_rate, direction_rate_deg_s, profile, t0=self.t)
        self.current_model = model
        self.current_ned[:] = model.at(self.t, float(self.x[2]))
        return model.describe()

    def current(self) -> tuple[float, float, float]:
        """The current where the vehicle is now (NED, m/s)."""
        return tuple(self.current_ned.tolist())

    # --- thruster faults (for tests of core's fault detection) ----------------------------------------
    def set_thruster_fault(self, name: str, efficiency: float = 1.0, stuck_rpm: float | None = None) -> dict:
        """Thruster ``name`` delivers ``efficiency`` (0…1) of its nominal thrust at each shaft speed (0: the
        propeller gone or fouled solid) and, with ``stuck_rpm``, its shaft holds that speed whatever it is
        commanded (0: a dead motor). ``efficiency = 1`` without ``stuck_rpm`` heals it."""
        names = self.vehicle.thruster_names
        if not isinstance(name, str) or name not in names:
            raise ValidationError("name", f"no thruster {name!r}; thrusters: {', '.join(names)}", "unknown")
        eff = require_finite("efficiency", efficiency)
        if not 0.0 <= eff <= 1.0:
            raise ValidationError("efficiency", f"must be within 0…1, got {eff:g}", "out_of_range")
        if stuck_rpm is not None:
            stuck_rpm = require_finite("stuck_rpm", stuck_rpm)
            lim = self.vehicle.max_rpm
            if abs(stuck_rpm) > lim:
                raise ValidationError("stuck_rpm", f"must be within ±{lim:g} RPM, got {stuck_rpm:g}", "out_of_range")
        i = names.index(name)
        self.efficiency[i] = eff
        self.stuck_rpm[i] = np.nan if stuck_rpm is None else stuck_rpm
        return self.thruster_faults()[name] | {"name": name}

    def thruster_faults(self) -> dict[str, dict]:
        """Per thruster: its efficiency and stuck shaft speed (None: free)."""
        return {n: {"efficiency": float(self.efficiency[i]),
                    "stuck_rpm": None if math.isnan(self.stuck_rpm[i]) else float(self.stuck_rpm[i])}
                for i, n in enumerate(self.vehicle.thruster_names)}
