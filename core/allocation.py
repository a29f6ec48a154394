"""Thrust allocation: desired generalised force τ → thrust per thruster → shaft speed.

Weighted least squares (Fossen 2011, §12.3.2): f = W⁻¹ᐟ² (Q¹ᐟ² T W⁻¹ᐟ²)⁺ Q¹ᐟ² τ over the controlled
rows of τ (X, Y, Z, K, N — K asked to be zero keeps the vertical pair balanced; M has no thruster).
Q weights the degrees of freedom (which one gives way first when the thrusters cannot deliver τ),
W the thrusters (who works first when there is a choice). For a feasible τ and enough thrusters
this reproduces τ exactly.

Saturation is handled by redistribution (the "redistributed pseudo-inverse"): the thruster that
most exceeds its limit is fixed at that limit, its force is taken out of τ, and the others are
solved again for what remains — repeated until none exceeds. No thruster is ever commanded past
its limit and the others give what they still can, instead of the whole vector being clipped.
The solution matrices of all 2ⁿ subsets of free thrusters are computed once; the iteration itself
is compiled (``core.allocation_kernel``).

Thruster health (``set_health``, from core's fault detection): a thruster with reduced efficiency η keeps
its place with η times its force limits (and needs 1/√η more shaft speed for a force); a dead one
(η ≈ 0) or a jammed one leaves the solution — a jammed one's force at its stuck shaft speed is taken out of
τ first — and the others are solved for the rest. When what is left cannot give X, Y, Z, K and N
independently, τ_K gives way first (``allocation.weight.K_degraded``): roll rights itself on the vehicle's
metacentric height, so one vertical thruster can hold depth with a small heel.
"""

from __future__ import annotations

import struct
from operator import itemgetter
from typing import NamedTuple, Sequence

import numpy as np

from core.allocation_kernel import allocate
from core.control_kernel import P_MASK0, P_MAX_RPM, P_N, p_layout
from core.model.jit import BufferViews
from core.params import Param, Registry
from core.model.propeller import coefficients, nominal_power, nominal_thrust
from core.model.vehicle import Vehicle

ROWS = (0, 1, 2, 3, 5)          # X, Y, Z, K, N of τ
ROW_NAMES = ("X", "Y", "Z", "K", "N")
# chosen: K and N 10× X, Y, Z — the vertical pair stays balanced and heading holds when thrust runs short
_DEFAULT_WEIGHTS = {"X": 1.0, "Y": 1.0, "Z": 1.0, "K": 10.0, "N": 10.0}


def declare(reg: Registry, vehicle: Vehicle) -> None:
    reg.declare(Param("allocation.max_rpm", float(vehicle.max_rpm), "RPM",
                      f"derated shaft-speed limit for every thruster (vehicle: {vehicle.max_rpm:g})",
                      minimum=100.0, maximum=float(vehicle.max_rpm)))
    for dof, w in _DEFAULT_WEIGHTS.items():
        reg.declare(Param(f"allocation.weight.{dof}", w, "1/unit²",
                          f"priority of τ_{dof} when the thrusters saturate (higher keeps it closer)",
                          minimum=0.01, maximum=1000.0))
    reg.declare(Param("allocation.weight.K_degraded", 0.01, "1/unit²", "priority of τ_K when a failed thruster "
                      "leaves the rest unable to give every DOF (roll rights itself: it gives way first)",
                      minimum=1e-4, maximum=1000.0))

_NO_DOF = (False, False, False, False)
_new = tuple.__new__
DEAD = 0.02          # efficiency below this: the thruster leaves the solution (it gives nothing to allocate)


class Allocation(NamedTuple):
    thrust: tuple[float, ...]      # N per thruster
    rpm: tuple[float, ...]         # commanded shaft speed per thruster
    power: tuple[float, ...]       # W per thruster at that speed (3.46)
    tau: tuple[float, ...]         # achieved (X, Y, Z, K, M, N)
    saturated: Sequence[bool]      # per thruster: held at its limit
    dof_saturated: tuple[bool, bool, bool, bool]  # surge, sway, heave, yaw could not be delivered


class Allocator(BufferViews):
    _VIEWS = ("_buf", "_read_out")

    def __init__(self, vehicle: Vehicle, max_rpm: float | None = None,
                 dof_weights: dict[str, float] | None = None, thruster_weights=None):
        self.vehicle = vehicle
        self.T = vehicle.configuration_matrix()
        self.Tc = self.T[list(ROWS)]
        self.n = self.T.shape[1]
        self._coeffs = coefficients(vehicle)
        self._cpos = [c.c_thrust_pos for c in self._coeffs]
        self._cneg = [c.c_thrust_neg for c in self._coeffs]
        self._ppos = [c.c_power_pos for c in self._coeffs]
        self._pneg = [c.c_power_neg for c in self._coeffs]
        self._thruster_w = np.ones(self.n) if thruster_weights is None else np.asarray(thruster_weights, float)
        self.efficiency = [1.0] * self.n
        self.stuck_rpm: list[float | None] = [None] * self.n
        self.k_degraded = 0.01
        self.configure(max_rpm or vehicle.max_rpm, dof_weights or _DEFAULT_WEIGHTS)

    def configure(self, max_rpm: float, dof_weights: dict[str, float], k_degraded: float | None = None) -> None:
        self.max_rpm = float(max_rpm)
        self._dof_weights = dict(dof_weights)
        if k_degraded is not None:
            self.k_degraded = float(k_degraded)
        eff = self.efficiency
        self.f_pos = [e * nominal_thrust(self.max_rpm, cp, cn) for e, cp, cn in zip(eff, self._cpos, self._cneg)]
        self.f_neg = [-e * nominal_thrust(-self.max_rpm, cp, cn) for e, cp, cn in zip(eff, self._cpos, self._cneg)]
        usable = [i for i in range(self.n) if self.stuck_rpm[i] is None and eff[i] >= DEAD]
        self.mask0 = sum(1 << i for i in usable)
        q = np.array([dof_weights[d] for d in ROW_NAMES])
        Tu = self.Tc[:, usable]
        if not usable or np.linalg.matrix_rank(Tu) < len(ROWS):
            q[ROW_NAMES.index("K")] = self.k_degraded             # roll rights itself: it gives way first
            xyzn = [0, 1, 2, 4]
            if usable and np.linalg.matrix_rank(Tu[xyzn]) < 4:
                q[ROW_NAMES.index("Y")] = self.k_degraded         # then sway: yaw is what turns the bow to the load
        qs = np.sqrt(q)
        ws_inv = 1.0 / np.sqrt(self._thruster_w)
        # everything the compiled allocation reads, in one array (``core.control_kernel.p_layout``)
        n, rows = self.n, len(ROWS)
        layout = p_layout(n, rows)
        self.P = np.zeros(layout["out"][1])
        view = {name: self.P[a:b] for name, (a, b) in layout.items()}
        self.P[P_N], self.P[P_MAX_RPM], self.P[P_MASK0] = n, self.max_rpm, self.mask0
        # one solution matrix per subset of free thrusters (bit i set = thruster i free)
        self._mats = view["mats"].reshape((1 << n, n, rows))
        for mask in range(1, 1 << n):
            free = [i for i in range(n) if mask >> i & 1]
            Ts = self.Tc[:, free] * ws_inv[free]
            self._mats[mask, free] = (ws_inv[free, None] * np.linalg.pinv(qs[:, None] * Ts)) * qs[None, :]
        self._cols_arr = view["cols"].reshape((n, rows))
        self._cols_arr[:] = self.Tc.T
        cpos = [max(e, DEAD) * c for e, c in zip(eff, self._cpos)]
        cneg = [max(e, DEAD) * c for e, c in zip(eff, self._cneg)]
        self._lims = view["lims"].reshape((6, n))
        self._lims[:] = np.array([self.f_pos, self.f_neg, cpos, cneg, self._ppos, self._pneg])
        self._fixed = view["fixed"]
        self._fixed_rpm = view["fixed_rpm"]
        for i, s in enumerate(self.stuck_rpm):
            if s is not None:
                self._fixed_rpm[i] = s
                self._fixed[i] = eff[i] * nominal_thrust(s, self._cpos[i], self._cneg[i])
        self.out = self._out = view["out"]
        # the result read back in one ``struct`` call on P's buffer (``BufferViews``)
        self._at_out = 8 * layout["out"][0]
        self._views()
        # … and cut into thrust, RPM, power, the achieved τ (X, Y, Z, K, N), saturated, DOFs not delivered
        k = 4 * n
        self._pieces = itemgetter(slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), k, k + 1, k + 2, k + 3, k + 4,
                                  slice(3 * n, k), slice(k + 5, k + 9))
        self._none_saturated = (False,) * n

    def _views(self) -> None:
        self._buf, self._read_out = self.P.data, struct.Struct(f"{4 * self.n + 9}d").unpack_from

    def set_health(self, efficiency, stuck_rpm) -> None:
        """Re-solve for what the thrusters can still give: ``efficiency`` per thruster (thrust per nominal
        thrust, 1 = as new), ``stuck_rpm`` the shaft speed a jammed one holds (None: free)."""
        self.efficiency = [min(1.0, max(0.0, float(e))) for e in efficiency]
        self.stuck_rpm = [None if s is None else float(s) for s in stuck_rpm]
        self.configure(self.max_rpm, self._dof_weights)

    @property
    def usable(self) -> list[bool]:
        return [bool(self.mask0 >> i & 1) for i in range(self.n)]

    def uncontrollable(self) -> list[str]:
        """The DOFs (surge, sway, heave, yaw) the usable thrusters cannot give on their own (the others at 0)."""
        Tc = self.Tc[[0, 1, 2, 4]][:, self.usable]
        out = []
        for j, name in enumerate(("surge", "sway", "heave", "yaw")):
            e = np.zeros(4)
            e[j] = 1.0
            if Tc.shape[1] == 0 or np.linalg.norm(Tc @ np.linalg.lstsq(Tc, e, rcond=None)[0] - e) > 1e-6:
                out.append(name)
        return out

    def solve(self, tau_d) -> Allocation:
        """Allocate ``tau_d`` = (X, Y, Z, K, N) desired."""
        t0, t1, t2, t3, t4 = tau_d
        allocate(t0, t1, t2, t3, t4, self._mats, self._cols_arr, self._lims, self.max_rpm, self.mask0, self._fixed,
                 self._fixed_rpm, self._out)
        return self.result()

    def result(self) -> Allocation:
        """The allocation the compiled kernel left in ``out`` (:meth:`solve`, or the controller's fused call)."""
        f, rpm, power, tx, ty, tz, tk, tn, sat, dof = self._pieces(self._read_out(self._buf, self._at_out))
        # nothing saturated (most steps): the one shared all-False tuple, not a new list
        # Allocation(...) without the Python frame of the named tuple's __new__ (once per step)
        return _new(Allocation, (f, rpm, power, (tx, ty, tz, tk, 0.0, tn),
                                 list(map(bool, sat)) if any(sat) else self._none_saturated,
                                 (dof[0] != 0.0, dof[1] != 0.0, dof[2] != 0.0, dof[3] != 0.0) if any(dof) else _NO_DOF))

    def thrust_and_power(self, rpm) -> tuple[list[float], list[float]]:
        """Nominal thrust (3.44, times the efficiency core assumes) and power (3.46) of every thruster at
        shaft speeds ``rpm``."""
        thrust = [e * nominal_thrust(r, cp, cn) for e, r, cp, cn in zip(self.efficiency, rpm, self._cpos, self._cneg)]
        power = [nominal_power(r, pp, pn) for r, pp, pn in zip(rpm, self._ppos, self._pneg)]
        return thrust, power
