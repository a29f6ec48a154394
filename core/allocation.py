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
The solution matrices of all 2ⁿ subsets of free thrusters are computed once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core.params import Param, Registry
from twin.propeller import coefficients, nominal_power, nominal_thrust, rpm_for_thrust
from twin.vehicle import Vehicle

ROWS = (0, 1, 2, 3, 5)          # X, Y, Z, K, N of τ
ROW_NAMES = ("X", "Y", "Z", "K", "N")
_NO_DOF = (False, False, False, False)
_DEFAULT_WEIGHTS = {"X": 1.0, "Y": 1.0, "Z": 1.0, "K": 10.0, "N": 10.0}


def declare(reg: Registry, vehicle: Vehicle) -> None:
    reg.declare(Param("allocation.max_rpm", float(vehicle.max_rpm), "RPM",
                      f"derated shaft-speed limit for every thruster (vehicle: {vehicle.max_rpm:g})",
                      minimum=100.0, maximum=float(vehicle.max_rpm)))
    for dof, w in _DEFAULT_WEIGHTS.items():
        reg.declare(Param(f"allocation.weight.{dof}", w, "1/unit²",
                          f"priority of τ_{dof} when the thrusters saturate (higher keeps it closer)",
                          minimum=0.01, maximum=1000.0))


class Allocation(NamedTuple):
    thrust: tuple[float, ...]      # N per thruster
    rpm: tuple[float, ...]         # commanded shaft speed per thruster
    power: tuple[float, ...]       # W per thruster at that speed (3.46)
    tau: tuple[float, ...]         # achieved (X, Y, Z, K, M, N)
    saturated: tuple[bool, ...]    # per thruster: held at its limit
    dof_saturated: tuple[bool, bool, bool, bool]  # surge, sway, heave, yaw could not be delivered


class Allocator:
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
        self.configure(max_rpm or vehicle.max_rpm, dof_weights or _DEFAULT_WEIGHTS)

    def configure(self, max_rpm: float, dof_weights: dict[str, float]) -> None:
        self.max_rpm = float(max_rpm)
        self.f_pos = [nominal_thrust(self.max_rpm, cp, cn) for cp, cn in zip(self._cpos, self._cneg)]
        self.f_neg = [-nominal_thrust(-self.max_rpm, cp, cn) for cp, cn in zip(self._cpos, self._cneg)]
        q = np.array([dof_weights[d] for d in ROW_NAMES])
        qs = np.sqrt(q)
        ws_inv = 1.0 / np.sqrt(self._thruster_w)
        # one solution matrix per subset of free thrusters (bit i set = thruster i free)
        if len(ROWS) != 5:
            raise AssertionError("solve() is written out for the five rows X, Y, Z, K, N")
        self._solve: list[list[list[float]] | None] = [None] * (1 << self.n)
        for mask in range(1, 1 << self.n):
            free = [i for i in range(self.n) if mask >> i & 1]
            Ts = self.Tc[:, free] * ws_inv[free]
            A = (ws_inv[free, None] * np.linalg.pinv(qs[:, None] * Ts)) * qs[None, :]
            full = np.zeros((self.n, len(ROWS)))
            full[free] = A
            self._solve[mask] = [tuple(row) for row in full.tolist()]
        self._free = [[i for i in range(self.n) if mask >> i & 1] for mask in range(1 << self.n)]
        self._all = (1 << self.n) - 1
        self._cols = [tuple(c) for c in self.Tc.T.tolist()]

    def solve(self, tau_d) -> Allocation:
        """Allocate ``tau_d`` = (X, Y, Z, K, N) desired."""
        r0, r1, r2, r3, r4 = tau_d
        f_pos, f_neg, cols, free_of = self.f_pos, self.f_neg, self._cols, self._free
        f = [0.0] * self.n
        saturated = [False] * self.n
        any_saturated = False
        mask = self._all
        while mask:
            A = self._solve[mask]
            worst, worst_ratio = -1, 1.0 + 1e-12
            for i in free_of[mask]:
                a0, a1, a2, a3, a4 = A[i]
                fi = a0 * r0 + a1 * r1 + a2 * r2 + a3 * r3 + a4 * r4
                f[i] = fi
                ratio = fi / f_pos[i] if fi >= 0.0 else -fi / f_neg[i]
                if ratio > worst_ratio:
                    worst, worst_ratio = i, ratio
            if worst < 0:
                break
            fw = f_pos[worst] if f[worst] > 0.0 else -f_neg[worst]
            f[worst] = fw
            saturated[worst] = any_saturated = True
            mask &= ~(1 << worst)
            c0, c1, c2, c3, c4 = cols[worst]
            r0, r1, r2, r3, r4 = r0 - c0 * fw, r1 - c1 * fw, r2 - c2 * fw, r3 - c3 * fw, r4 - c4 * fw
        max_rpm, cpos, cneg, ppos, pneg = self.max_rpm, self._cpos, self._cneg, self._ppos, self._pneg
        rpm, power = [], []
        for i, fi in enumerate(f):
            x = rpm_for_thrust(fi, cpos[i], cneg[i])
            x = max_rpm if x > max_rpm else -max_rpm if x < -max_rpm else x
            rpm.append(x)
            power.append(nominal_power(x, ppos[i], pneg[i]))
        t0, t1, t2, t3, t4 = tau_d
        if not any_saturated:
            return Allocation(tuple(f), tuple(rpm), tuple(power), (t0, t1, t2, t3, 0.0, t4), tuple(saturated), _NO_DOF)
        a0 = a1 = a2 = a3 = a4 = 0.0
        for i, fi in enumerate(f):
            c0, c1, c2, c3, c4 = cols[i]
            a0 += c0 * fi
            a1 += c1 * fi
            a2 += c2 * fi
            a3 += c3 * fi
            a4 += c4 * fi
        dof = (abs(a0 - t0) > 1e-6 + 1e-3 * abs(t0), abs(a1 - t1) > 1e-6 + 1e-3 * abs(t1),
               abs(a2 - t2) > 1e-6 + 1e-3 * abs(t2), abs(a4 - t4) > 1e-6 + 1e-3 * abs(t4))
        return Allocation(tuple(f), tuple(rpm), tuple(power), (a0, a1, a2, a3, 0.0, a4), tuple(saturated), dof)

    def thrust_and_power(self, rpm) -> tuple[list[float], list[float]]:
        """Nominal thrust (3.44) and power (3.46) of every thruster at shaft speeds ``rpm``."""
        thrust = [nominal_thrust(r, cp, cn) for r, cp, cn in zip(rpm, self._cpos, self._cneg)]
        power = [nominal_power(r, pp, pn) for r, pp, pn in zip(rpm, self._ppos, self._pneg)]
        return thrust, power
