"""The controller of :mod:`core.control` and the allocation after it, compiled: the law itself, once.

``C`` (one array, ``C_SIZE``) holds the controller: its gains, the model numbers of the feed-forward, and
its state (integrals, what the allocation delivered last step, the heading of the last step, ν_d, ν̇_d
and τ desired of this one). :func:`control_step` is the whole law (see :mod:`core.control` for what it
does); :func:`control_allocate` runs it, the redistributed pseudo-inverse (``core.allocation_kernel``)
on its τ, checks every number on its way to the thrusters and, when all are finite, hands the allocation's
result back to the anti-windup for the next step — one compiled call per step instead of three Python
ones and the sums of ``core.health``.

The step's inputs — the mode's ``Reference``, the estimate, h — are in ``C`` too (``IN_*``): the caller packs
them with one ``struct`` call, and each call takes only its arrays (a compiled call costs ≈ 0.2 µs an argument,
and a tuple is unboxed number by number); ``codes`` per DOF are ``CODE_OFF``, ``CODE_POSITION``,
``CODE_VELOCITY``. The allocation's result goes into the ``out`` block of ``P``.
"""

from __future__ import annotations

import math

import numpy as np
from core.allocation_kernel import allocate
from core.model.jit import compiled, kernel

CODE_OFF, CODE_POSITION, CODE_VELOCITY = 0, 1, 2

# --- layout of C -----------------------------------------------------------------------------------------
KP, KD, KI, VKP, VKI, ILIM, MASS, DLIN, DQUAD = 0, 4, 8, 12, 16, 20, 24, 28, 32  # 4 each
NET_BUOYANCY, FEEDFORWARD, NED_INTEGRALS, PSI_PREV = 36, 37, 38, 39  # PSI_PREV NaN: no step yet
INTEGRAL, DOF_SAT, TAU_CMD = 40, 44, 48  # 4, 4, 6 (X, Y, Z, K, M, N achieved)
NU_D, NU_DOT_D, TAU_D = 54, 58, 62  # 4, 4, 5 (X, Y, Z, K, N desired)
# the step's inputs: codes, η_d, η̇_d, η̈_d, ν_d, ν̇_d and the integrators to reset (4 each, the Reference's
# fields in its order), whether there is a current feed-forward and its NED current, η, ν (6 each), h
IN_CODES, IN_ETA_D, IN_ETA_DOT_D, IN_ETA_DDOT_D, IN_NU_D, IN_NU_DOT_D, IN_RESET = 67, 71, 75, 79, 83, 87, 91
IN_HAS_FF, IN_CN, IN_CE, IN_ETA, IN_NU, IN_H = 95, 96, 97, 98, 104, 110
IN_SIZE = 44
C_SIZE = 111

# --- layout of the allocation's array P (``core.allocation.Allocator``) -----------------------------------
P_N, P_MAX_RPM, P_MASK0, P_HEAD = 0, 1, 2, 3  # then mats, cols, lims, fixed, fixed_rpm


def p_layout(n: int, rows: int) -> dict[str, tuple[int, int]]:
    """(start, end) in P of each block of the allocation for ``n`` thrusters and ``rows`` rows of τ."""
    sizes = (
        ("mats", (1 << n) * n * rows),
        ("cols", n * rows),
        ("lims", 6 * n),
        ("fixed", n),
        ("fixed_rpm", n),
        ("out", 4 * n + 9),
    )
    out, k = {}, P_HEAD
    for name, size in sizes:
        out[name] = (k, k + size)
        k += size
    return out


# signals in the order core names the first non-finite one (``core.loop``); 0: all finite
SIGNALS = ("", "eta_d", "eta_dot_d", "eta_ddot_d", "nu_d", "nu_dot_d", "tau_desired", "rpm", "thrust", "tau")

_TWO_PI = 2.0 * math.pi
_PI = math.pi


@compiled
def wrap_pi(a: float) -> float:
    """:func:`core.angles.wrap_pi` in compiled code, to the bit: the IEEE remainder of ``a`` by 2π (numba has
    no ``math.remainder``; ``np.fmod`` is exact, and so is the one subtraction of 2π after it, by Sterbenz'
    lemma), −π folded to +π (so a tie, ±π, needs no rule: it gives +π either way)."""
    if not math.isfinite(a):
        return a - a  # NaN (math.remainder: NaN for NaN, raises for ±inf)
    f = np.fmod(a, _TWO_PI)  # exact, the sign of a, |f| < 2π
    if f > _PI:
        f -= _TWO_PI
    elif f < -_PI:
        f += _TWO_PI
    return _PI if f <= -_PI else f


@kernel("void(float64[::1])")
def control_step(C: np.ndarray) -> None:
    """τ desired (X, Y, Z, K, N) into ``C[TAU_D:]``, ν_d and ν̇_d into ``C[NU_D:]``, ``C[NU_DOT_D:]``, from the
    inputs in ``C[IN_CODES:]``."""
    codes = C[IN_CODES : IN_CODES + 4]
    eta_d = C[IN_ETA_D : IN_ETA_D + 4]
    eta_dot_d = C[IN_ETA_DOT_D : IN_ETA_DOT_D + 4]
    eta_ddot_d = C[IN_ETA_DDOT_D : IN_ETA_DDOT_D + 4]
    nu_d_ref = C[IN_NU_D : IN_NU_D + 4]
    nu_dot_d_ref = C[IN_NU_DOT_D : IN_NU_DOT_D + 4]
    has_ff = C[IN_HAS_FF] != 0.0
    cn, ce = C[IN_CN], C[IN_CE]
    eta = C[IN_ETA : IN_ETA + 6]
    nu = C[IN_NU : IN_NU + 6]
    h = C[IN_H]
    for i in range(4):
        if C[IN_RESET + i] != 0.0:
            C[INTEGRAL + i] = 0.0
    psi = eta[5]
    c, s = math.cos(psi), math.sin(psi)
    r = nu[5]
    if C[NED_INTEGRALS] != 0.0 and not math.isnan(C[PSI_PREV]):
        # the integral holds a current's load, which is NED-fixed: turn it back as the body turns
        d = wrap_pi(psi - C[PSI_PREV])
        cd, sd = math.cos(d), math.sin(d)
        i0, i1 = C[INTEGRAL], C[INTEGRAL + 1]
        C[INTEGRAL], C[INTEGRAL + 1] = cd * i0 + sd * i1, -sd * i0 + cd * i1
    C[PSI_PREV] = psi
    nd, ed, dd, psid = eta_dot_d[0], eta_dot_d[1], eta_dot_d[2], eta_dot_d[3]
    ndd, edd, ddd, psidd = eta_ddot_d[0], eta_ddot_d[1], eta_ddot_d[2], eta_ddot_d[3]
    ud_p, vd_p = c * nd + s * ed, -s * nd + c * ed
    udot_p = c * ndd + s * edd + r * vd_p
    vdot_p = -s * ndd + c * edd - r * ud_p
    en, ee = eta_d[0] - eta[0], eta_d[1] - eta[1]
    pos_nu = (ud_p, vd_p, dd, psid)
    pos_nudot = (udot_p, vdot_p, ddd, psidd)
    pos_err = (c * en + s * ee, -s * en + c * ee, eta_d[2] - eta[2], wrap_pi(eta_d[3] - psi))
    meas = (nu[0], nu[1], nu[2], r)
    cur = (c * cn + s * ce, -s * cn + c * ce, 0.0, 0.0) if has_ff else (0.0, 0.0, 0.0, 0.0)
    feedforward = C[FEEDFORWARD] != 0.0
    tau = C[TAU_D : TAU_D + 5]
    tau[3] = 0.0
    for i in range(4):
        k = 4 if i == 3 else i  # τ row: X, Y, Z, (K), N
        mode = int(codes[i])
        if mode == CODE_OFF:
            C[INTEGRAL + i] = 0.0
            tau[k] = 0.0
            C[NU_D + i] = 0.0
            C[NU_DOT_D + i] = 0.0
            continue
        if mode == CODE_POSITION:
            vd, ad = pos_nu[i], pos_nudot[i]
            e = pos_err[i]
            t = C[KP + i] * e + C[KD + i] * (vd - meas[i])
            di = C[KI + i] * e * h
        else:
            vd, ad = nu_d_ref[i], nu_dot_d_ref[i]
            e = vd - meas[i]
            t = C[VKP + i] * e
            di = C[VKI + i] * e * h
        # conditional integration: hold the integral while this DOF is saturated in that direction
        prev_i = C[TAU_CMD + (5 if i == 3 else i)]
        if not (C[DOF_SAT + i] != 0.0 and di * prev_i > 0.0):
            lim = C[ILIM + i]
            x = C[INTEGRAL + i] + di
            C[INTEGRAL + i] = lim if x > lim else -lim if x < -lim else x
        t += C[INTEGRAL + i]
        if feedforward:
            vr = vd - cur[i]
            t += C[MASS + i] * ad + (C[DLIN + i] + C[DQUAD + i] * abs(vr)) * vr
        if i == 2:
            t += C[NET_BUOYANCY]
        tau[k] = t
        C[NU_D + i], C[NU_DOT_D + i] = vd, ad


@compiled
def _finite(a: np.ndarray) -> bool:
    for x in a:
        if not math.isfinite(x):
            return False
    return True


@kernel("int64(float64[::1], float64[::1])")
def control_allocate(C: np.ndarray, P: np.ndarray) -> int:
    """:func:`control_step`, the allocation of its τ into ``P``'s ``out`` (``core.allocation_kernel``), then the
    health check: the index in ``SIGNALS`` of the first signal that is not finite (0: none). Only when all
    are finite does the allocation's result go back to the anti-windup (the caller's fault handling resets
    the integrators otherwise)."""
    control_step(C)
    n = int(P[P_N])
    rows = 5
    k = P_HEAD
    mats = P[k : k + (1 << n) * n * rows].reshape(((1 << n), n, rows))
    k += (1 << n) * n * rows
    cols = P[k : k + n * rows].reshape((n, rows))
    k += n * rows
    lims = P[k : k + 6 * n].reshape((6, n))
    k += 6 * n
    fixed = P[k : k + n]
    fixed_rpm = P[k + n : k + 2 * n]
    out = P[k + 2 * n : k + 2 * n + 4 * n + 9]
    tau = C[TAU_D : TAU_D + 5]
    allocate(
        tau[0], tau[1], tau[2], tau[3], tau[4], mats, cols, lims, P[P_MAX_RPM], int(P[P_MASK0]), fixed, fixed_rpm, out
    )
    if not _finite(C[IN_ETA_D : IN_ETA_D + 4]):
        return 1
    if not _finite(C[IN_ETA_DOT_D : IN_ETA_DOT_D + 4]):
        return 2
    if not _finite(C[IN_ETA_DDOT_D : IN_ETA_DDOT_D + 4]):
        return 3
    if not _finite(C[IN_NU_D : IN_NU_D + 4]):
        return 4
    if not _finite(C[IN_NU_DOT_D : IN_NU_DOT_D + 4]):
        return 5
    if not _finite(tau):
        return 6
    if not _finite(out[n : 2 * n]):
        return 7
    if not _finite(out[0:n]):
        return 8
    a = out[4 * n : 4 * n + 5]
    if not _finite(a):
        return 9
    for i in range(4):
        C[DOF_SAT + i] = out[4 * n + 5 + i]
    C[TAU_CMD], C[TAU_CMD + 1], C[TAU_CMD + 2], C[TAU_CMD + 3] = a[0], a[1], a[2], a[3]
    C[TAU_CMD + 4], C[TAU_CMD + 5] = 0.0, a[4]
    return 0
