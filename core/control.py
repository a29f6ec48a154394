"""The 4-DOF motion controller (surge, sway, heave, yaw), in the body frame.

Per DOF, as the mode's reference asks:
- position: τ = K_p e + K_d ė + ∫K_i e + feed-forward, with e the NED position error rotated into the
  body frame at the measured heading (heading error taken the short way round);
- velocity: τ = K_p (ν_d − ν) + ∫K_i (ν_d − ν) + feed-forward (the path modes' controller, §4.1).
Feed-forward is the vehicle model along the reference: M ν̇_d + D(ν_d) ν_d, plus the net buoyancy
in heave; with a current estimate in the reference, the damping is that of the velocity through the
water, D(ν_d − ν_c)(ν_d − ν_c) in surge and sway (ν_c the estimate in the body frame), so the thrusters
push against the current at once instead of waiting for the integrators. Roll and pitch are left to the vehicle's metacentric stability (τ_K = 0 keeps the vertical
pair balanced, τ_M has no thruster).

Anti-windup: each integral is kept in force units and clamped to its limit, and it does not grow
while the allocation could not deliver that DOF in the direction the integral would push.

The law runs compiled (``core.control_kernel``, with the allocation after it in the same call: see
:meth:`Controller.step_allocate`); this module declares its parameters and keeps its state.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np

from core import control_kernel as K
from core.allocation import Allocation, Allocator
from core.model.jit import BufferViews
from core.model.vehicle import Vehicle
from core.modes.base import OFF, POSITION, Reference
from core.params import Param, Registry

DOFS = ("surge", "sway", "heave", "yaw")
_MASS_INDEX = (0, 1, 2, 5)
# closed-loop natural frequencies (rad/s) the default gains are placed at (critically damped)
# chosen: above the DP reference (dp.ref.omega 0.2/0.3), as thesis §3.1.2 asks; yaw 0.8 = its ω_ψ (§6.1.3)
_POSITION_BANDWIDTH = {"surge": 0.5, "sway": 0.5, "heave": 0.5, "yaw": 0.8}
# chosen: the inner (velocity) loop about twice the outer (position) one, so the cascade separates
_VELOCITY_BANDWIDTH = {"surge": 1.0, "sway": 1.0, "heave": 1.0, "yaw": 1.5}


def _mass(vehicle: Vehicle) -> list[float]:
    M = vehicle.mass_total()
    return [float(M[i, i]) for i in _MASS_INDEX]


def declare(reg: Registry, vehicle: Vehicle) -> None:
    mass = _mass(vehicle)
    for dof, m in zip(DOFS, mass):
        w = _POSITION_BANDWIDTH[dof]
        pu, fu = ("rad", "N·m") if dof == "yaw" else ("m", "N")
        kp, kd, ki = m * w * w, 2.0 * m * w, m * w**3 / 10.0
        how = f"default: pole placement at {w} rad/s, ζ = 1, on M = {m:.0f}"
        reg.declare(
            Param(f"control.position.{dof}.kp", round(kp, 2), f"{fu}/{pu}", f"{dof} position gain ({how})", 0.0, 20.0 * kp),
            Param(f"control.position.{dof}.kd", round(kd, 2), f"{fu}·s/{pu}", f"{dof} velocity-error gain in position control ({how})", 0.0, 20.0 * kd),
            Param(f"control.position.{dof}.ki", round(ki, 3), f"{fu}/({pu}·s)", f"{dof} integral gain in position control ({how}, ω/10)", 0.0, 50.0 * ki),
        )
        wv = _VELOCITY_BANDWIDTH[dof]
        vkp, vki = m * wv, m * wv * wv / 5.0
        reg.declare(
            Param(f"control.velocity.{dof}.kp", round(vkp, 2), f"{fu}·s/{pu}", f"{dof} gain of the velocity controller (default m·{wv} rad/s)", 0.0, 20.0 * vkp),
            Param(f"control.velocity.{dof}.ki", round(vki, 2), f"{fu}/{pu}", f"{dof} integral gain of the velocity controller", 0.0, 50.0 * vki),
        )
    pos, _ = vehicle.max_thrust()
    T = vehicle.configuration_matrix()
    for dof, row in zip(DOFS, (0, 1, 2, 5)):
        reach = float(np.sum(np.abs(T[row]) * pos))
        unit = "N·m" if dof == "yaw" else "N"
        reg.declare(Param(f"control.integral_limit.{dof}", round(0.5 * reach, 1), unit,
                          f"largest force the {dof} integrator may hold (anti-windup)", 0.0, reach))
    reg.declare(Param("control.feedforward", True, "", "add the model's M ν̇_d + D(ν_d) ν_d along the reference"))


Tau5 = tuple[float, float, float, float, float]
_CODE = {OFF: K.CODE_OFF, POSITION: K.CODE_POSITION}          # anything else: velocity
_codes: dict[tuple[str, ...], tuple[int, int, int, int]] = {}
_NO_FF = (False, 0.0, 0.0)
_Args = tuple[Any, Any, Any, Any, Any, Any, Any, Any, Any, Any, Any, Any]     # the inputs of C but h
# the step's inputs into C (``core.control_kernel``'s IN_* block) and its ν_d, ν̇_d, τ desired out of it, each one
# ``struct`` call on the array's buffer: a tuple of numbers (of any number type) in, tuples out
_INPUTS = struct.Struct(f"{K.IN_SIZE}d")
_AT_INPUTS = 8 * K.IN_CODES
_OUTPUTS = struct.Struct("13d")
_AT_OUTPUTS = 8 * K.NU_D


def _control_codes(control: tuple[str, ...]) -> tuple[int, int, int, int]:
    codes = _codes.get(control)
    if codes is None:
        c = [_CODE.get(x, K.CODE_VELOCITY) for x in control]
        codes = _codes[control] = (c[0], c[1], c[2], c[3])
    return codes


def _floats(x: Any, n: int) -> tuple[float, ...]:
    return tuple(float(v) for v in x)[:n]


class Controller(BufferViews):
    """Position/velocity controller; configure() when parameters change, step() every loop.

    The law is compiled (``core.control_kernel``); this class holds its array ``C`` and gives it names."""

    _VIEWS = ("_buf",)

    def __init__(self, vehicle: Vehicle):
        self.mass = _mass(vehicle)
        self.d_lin = [float(vehicle.damping_linear[i]) for i in _MASS_INDEX]
        self.d_quad = [float(vehicle.damping_quadratic[i]) for i in _MASS_INDEX]
        self.net_buoyancy = float(vehicle.net_buoyancy)
        self.C = np.zeros(K.C_SIZE)
        C = self.C
        self._views()               # the inputs go in and ν_d, ν̇_d, τ desired come out through C's buffer
        C[K.MASS:K.MASS + 4] = self.mass
        C[K.DLIN:K.DLIN + 4] = self.d_lin
        C[K.DQUAD:K.DQUAD + 4] = self.d_quad
        C[K.NET_BUOYANCY] = self.net_buoyancy
        C[K.PSI_PREV] = math.nan
        C[K.FEEDFORWARD] = 1.0
        self.integral = C[K.INTEGRAL:K.INTEGRAL + 4]        # views: the kernel's own numbers
        self.kp = self.kd = self.ki = self.vkp = self.vki = self.ilim = [0.0] * 4
        self.feedforward = True

    def _views(self) -> None:
        self._buf = self.C.data

    def configure(self, reg: Registry) -> None:
        v = reg.values
        C = self.C
        self.kp = [float(v[f"control.position.{d}.kp"]) for d in DOFS]
        self.kd = [float(v[f"control.position.{d}.kd"]) for d in DOFS]
        self.ki = [float(v[f"control.position.{d}.ki"]) for d in DOFS]
        self.vkp = [float(v[f"control.velocity.{d}.kp"]) for d in DOFS]
        self.vki = [float(v[f"control.velocity.{d}.ki"]) for d in DOFS]
        self.ilim = [float(v[f"control.integral_limit.{d}"]) for d in DOFS]
        self.feedforward = bool(v["control.feedforward"])
        for at, values in ((K.KP, self.kp), (K.KD, self.kd), (K.KI, self.ki), (K.VKP, self.vkp), (K.VKI, self.vki),
                           (K.ILIM, self.ilim)):
            C[at:at + 4] = values
        C[K.FEEDFORWARD] = 1.0 if self.feedforward else 0.0
        for i, lim in enumerate(self.ilim):
            C[K.INTEGRAL + i] = max(-lim, min(lim, float(C[K.INTEGRAL + i])))

    def reset(self, dofs: tuple[bool, ...] = (True, True, True, True)) -> None:
        for i, r in enumerate(dofs):
            if r:
                self.C[K.INTEGRAL + i] = 0.0

    @property
    def ned_integrals(self) -> bool:
        """Keep the surge/sway integral fixed in NED as the heading turns (a weathervaning DP)."""
        return bool(self.C[K.NED_INTEGRALS])

    @ned_integrals.setter
    def ned_integrals(self, on: bool) -> None:
        self.C[K.NED_INTEGRALS] = 1.0 if on else 0.0

    @property
    def nu_d(self) -> tuple[float, ...]:
        return tuple(self.C[K.NU_D:K.NU_D + 4].tolist())

    @property
    def nu_dot_d(self) -> tuple[float, ...]:
        return tuple(self.C[K.NU_DOT_D:K.NU_DOT_D + 4].tolist())

    @property
    def dof_saturated(self) -> tuple[bool, ...]:
        return tuple(bool(x) for x in self.C[K.DOF_SAT:K.DOF_SAT + 4])

    @property
    def tau_cmd(self) -> tuple[float, ...]:
        return tuple(self.C[K.TAU_CMD:K.TAU_CMD + 6].tolist())

    @staticmethod
    def _args(ref: Reference, eta: Any, nu: Any) -> _Args:
        ff = ref.current_ff
        has_ff, cn, ce = _NO_FF if ff is None else (True, ff[0], ff[1])
        return (_control_codes(ref.control), ref.eta_d, ref.eta_dot_d, ref.eta_ddot_d, ref.nu_d, ref.nu_dot_d,
                ref.reset_integrators, has_ff, cn, ce, eta, nu)

    @staticmethod
    def _normalised(args: _Args) -> _Args:
        """The same inputs, each of the length the kernel reads (a mode's longer tuple, say)."""
        codes, a, b, c, d, e, reset, has_ff, cn, ce, eta, nu = args
        return (codes, _floats(a, 4), _floats(b, 4), _floats(c, 4), _floats(d, 4), _floats(e, 4),
                tuple(bool(x) for x in reset)[:4], bool(has_ff), float(cn), float(ce), _floats(eta, 6), _floats(nu, 6))

    def _inputs(self, ref: Reference, eta: Any, nu: Any, h: float) -> None:
        """The step's inputs into ``C`` (the order of ``core.control_kernel``'s IN_* block)."""
        ff = ref.current_ff
        has_ff, cn, ce = _NO_FF if ff is None else (True, ff[0], ff[1])
        codes = _codes.get(ref.control) or _control_codes(ref.control)
        try:
            _INPUTS.pack_into(self._buf, _AT_INPUTS, *codes, *ref.eta_d, *ref.eta_dot_d, *ref.eta_ddot_d, *ref.nu_d,
                              *ref.nu_dot_d, *ref.reset_integrators, has_ff, cn, ce, *eta, *nu, h)
        except struct.error:
            args = self._normalised(self._args(ref, eta, nu))
            _INPUTS.pack_into(self._buf, _AT_INPUTS, *args[0], *args[1], *args[2], *args[3], *args[4], *args[5], *args[6],
                              *args[7:10], *args[10], *args[11], h)

    def step(self, ref: Reference, eta: Any, nu: Any, h: float) -> Tau5:
        """τ desired as (X, Y, Z, K, N) for the allocation."""
        self._inputs(ref, eta, nu, h)
        K.control_step(self.C)
        t = self.C[K.TAU_D:K.TAU_D + 5].tolist()
        return (t[0], t[1], t[2], t[3], t[4])

    def step_allocate(self, ref: Reference, eta: Any, nu: Any, h: float,
                      allocator: Allocator) -> tuple[Tau5, tuple[float, ...], tuple[float, ...], Allocation, str | None]:
        """:meth:`step`, then ``allocator`` on its τ, in one compiled call: τ desired, ν_d, ν̇_d, the allocation,
        and the name of the first signal on the way to the thrusters that is not finite (None: all are; only
        then does the allocation's result reach the anti-windup, as :meth:`saturation_feedback` would)."""
        ff = ref.current_ff
        has_ff, cn, ce = _NO_FF if ff is None else (True, ff[0], ff[1])
        codes = _codes.get(ref.control) or _control_codes(ref.control)
        buf = self._buf
        try:      # :meth:`_inputs`, inline: this is the step's hot path
            _INPUTS.pack_into(buf, _AT_INPUTS, *codes, *ref.eta_d, *ref.eta_dot_d, *ref.eta_ddot_d, *ref.nu_d,
                              *ref.nu_dot_d, *ref.reset_integrators, has_ff, cn, ce, *eta, *nu, h)
        except struct.error:
            self._inputs(ref, eta, nu, h)
        bad = K.control_allocate(self.C, allocator.P)
        c = _OUTPUTS.unpack_from(buf, _AT_OUTPUTS)
        return c[8:13], c[0:4], c[4:8], allocator.result(), K.SIGNALS[bad] if bad else None

    def saturation_feedback(self, dof_saturated: tuple[bool, ...], tau_achieved: tuple[float, ...]) -> None:
        """What the allocation delivered last step (for the anti-windup condition)."""
        C = self.C
        C[K.DOF_SAT:K.DOF_SAT + 4] = [1.0 if x else 0.0 for x in dof_saturated]
        C[K.TAU_CMD:K.TAU_CMD + 6] = tau_achieved
