"""The numerical inner part of DP mode, compiled: 4-DOF reference step, saturation, waiting.

Pure functions over small arrays owned by :class:`core.modes.dp.DPMode` (compiled with numba:
in Python they cost ≈ 10 µs per step, a quarter of the closed-loop budget; compiled, ≈ 1 µs).

Everything lives in one array ``S`` (DP_ROWS × 24; one argument to a compiled call costs ≈ 0.2 µs):
rows 0–3 are north, east, down, heading with the columns below; row 4 holds the limits
[forward, backward, lateral, vertical, turn rate, accel surge, sway, heave, yaw] (SI), the damping
exponent p and the step h; rows 5 and 6 are :func:`dp_step_to`'s inputs and outputs. ``X`` = η_d, η̇_d,
η̈_d; ``Phi`` (9) and ``Gamma`` (3) are the exact ZOH discretisation of (3.7) per row (``core.reference``).
"""

from __future__ import annotations

import math

from numba import njit

from core.control_kernel import wrap_pi
from core.model.jit import compiled, kernel

NO_CHANGE, FROZE, RESTARTED = 0, 1, 2
# columns of rows 0–3
C_X, C_PHI, C_GAMMA, C_DELTA, C_TARGET, C_WAITING = 0, 3, 12, 15, 16, 17
C_ETA, C_RATE, C_T_STOP, C_T_START, C_TRANSITION, C_LAG = 18, 19, 20, 21, 22, 23
COLS = 24
# row 4
LIM_ROW, C_POWER, C_H = 4, 9, 10
# :func:`dp_step_to`'s rows: its inputs (waiting on, η, ν, the set-point) and its outputs
IN_ROW, OUT_ROW = 5, 6
IN_WAIT, IN_ETA, IN_NU, IN_SP = 0, 1, 7, 13
IN_SIZE, OUT_SIZE = 17, 21
DP_ROWS = 7


@njit(cache=True)
def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True)
def _clamp(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


@njit(cache=True)
def reference_step(X, Phi, Gamma, delta, power, targets, waiting, lim, h):
    """One step of the four 3rd-order reference models (3.7) with nonlinear damping (3.8–3.9),
    then velocity/acceleration saturation: north/east as a pair in the body frame at the reference
    heading (Table 4.1: forward ≠ backward), down and heading on their own. Frozen (waiting) rows
    are not stepped."""
    for i in range(4):
        if waiting[i] != 0.0:
            continue
        x, v, a = X[i, 0], X[i, 1], X[i, 2]
        r = targets[i]
        X[i, 0] = Phi[i, 0] * x + Phi[i, 1] * v + Phi[i, 2] * a + Gamma[i, 0] * r
        X[i, 1] = Phi[i, 3] * x + Phi[i, 4] * v + Phi[i, 5] * a + Gamma[i, 1] * r
        X[i, 2] = Phi[i, 6] * x + Phi[i, 7] * v + Phi[i, 8] * a + Gamma[i, 2] * r
        if delta[i] != 0.0:
            X[i, 2] -= h * delta[i] * abs(v) ** power * v
    c, s = math.cos(X[3, 0]), math.sin(X[3, 0])
    u = _clamp(c * X[0, 1] + s * X[1, 1], -lim[1], lim[0])
    w = _clamp(-s * X[0, 1] + c * X[1, 1], -lim[2], lim[2])
    X[0, 1], X[1, 1] = c * u - s * w, s * u + c * w
    au = _clamp(c * X[0, 2] + s * X[1, 2], -lim[5], lim[5])
    aw = _clamp(-s * X[0, 2] + c * X[1, 2], -lim[6], lim[6])
    X[0, 2], X[1, 2] = c * au - s * aw, s * au + c * aw
    X[2, 1] = _clamp(X[2, 1], -lim[3], lim[3])
    X[2, 2] = _clamp(X[2, 2], -lim[7], lim[7])
    X[3, 1] = _clamp(X[3, 1], -lim[4], lim[4])
    X[3, 2] = _clamp(X[3, 2], -lim[8], lim[8])
    X[3, 0] = _wrap(X[3, 0])


@njit(cache=True)
def waiting_step(X, eta, rates, targets, waiting, t_stop, t_start, transitions, lags):
    """The waiting algorithm (4.1–4.2) per DOF; see :mod:`core.modes.dp` for the rule.

    ``lags`` receives each DOF's lag (vehicle behind its reference along the direction of motion;
    heading in rad), ``transitions`` NO_CHANGE / FROZE / RESTARTED.
    """
    for i in range(4):
        heading = i == 3
        transitions[i] = NO_CHANGE
        err = X[i, 0] - eta[i]
        if heading:
            err = _wrap(err)
        if abs(X[i, 1]) > 1e-6:
            direction = 1.0 if X[i, 1] > 0.0 else -1.0
        else:
            to_go = targets[i] - X[i, 0]
            if heading:
                to_go = _wrap(to_go)
            direction = 0.0 if abs(to_go) < 1e-9 else (1.0 if to_go > 0.0 else -1.0)
        lag = err * direction
        lags[i] = lag
        if waiting[i] == 0.0:
            if lag > t_stop[i]:
                waiting[i] = 1.0
                transitions[i] = FROZE
                X[i, 1] = 0.0
                X[i, 2] = 0.0
        else:
            if lag < t_start[i]:
                waiting[i] = 0.0
                transitions[i] = RESTARTED
                X[i, 1] = rates[i]
                X[i, 2] = 0.0
            elif lag > t_stop[i]:
                # pushed back: keep the frozen reference within t_stop of the vehicle
                X[i, 0] = eta[i] + direction * t_stop[i]
                if heading:
                    X[i, 0] = _wrap(X[i, 0])


@compiled
def _dp_step(S, wait_on, n, e, d, psi, u, v, w, r, out):
    """:func:`dp_step` for any layout of ``out`` (a row of ``S`` from :func:`dp_step_to`)."""
    X = S[0:4, C_X:C_X + 3]
    waiting = S[0:4, C_WAITING]
    c, s = math.cos(psi), math.sin(psi)
    S[0, C_ETA], S[1, C_ETA], S[2, C_ETA], S[3, C_ETA] = n, e, d, psi
    S[0, C_RATE], S[1, C_RATE], S[2, C_RATE], S[3, C_RATE] = c * u - s * v, s * u + c * v, w, r
    reference_step(X, S[0:4, C_PHI:C_PHI + 9], S[0:4, C_GAMMA:C_GAMMA + 3], S[0:4, C_DELTA], S[LIM_ROW, C_POWER],
                   S[0:4, C_TARGET], waiting, S[LIM_ROW, 0:9], S[LIM_ROW, C_H])
    if wait_on:
        waiting_step(X, S[0:4, C_ETA], S[0:4, C_RATE], S[0:4, C_TARGET], waiting, S[0:4, C_T_STOP],
                     S[0:4, C_T_START], S[0:4, C_TRANSITION], S[0:4, C_LAG])
    else:
        for i in range(4):
            S[i, C_TRANSITION] = NO_CHANGE
    for i in range(4):
        out[i] = X[i, 0]
        out[4 + i] = X[i, 1]
        out[8 + i] = X[i, 2]
        out[12 + i] = waiting[i]
        out[16 + i] = S[i, C_TRANSITION]


@kernel("void(float64[:, ::1], boolean, " + "float64, " * 8 + "float64[::1])")
def dp_step(S, wait_on, n, e, d, psi, u, v, w, r, out):
    """One DP reference step towards the targets in ``S``: (3.7) with saturation, then the waiting algorithm
    (4.1–4.2).

    The measurement comes as floats (η: n, e, d, ψ; ν: u, v, w, r); ``out`` receives η_d (n, e, d, ψ), η̇_d,
    η̈_d, the waiting flags and the transitions, four of each (20 numbers).
    """
    _dp_step(S, wait_on, n, e, d, psi, u, v, w, r, out)


@kernel("void(float64[:, ::1])")
def dp_step_to(S):
    """:func:`dp_step` towards the set-point, all in ``S`` (``DP_ROWS`` rows; one argument to pass): the inputs
    in row ``IN_ROW`` (``IN_*``: whether waiting is on, η, ν, the set-point n, e, d, ψ), the heading's target
    the set-point the short way round from the reference, and in row ``OUT_ROW`` :func:`dp_step`'s 20 numbers
    and whether the reference still moves (21)."""
    i = S[IN_ROW]
    sp_n, sp_e, sp_d, sp_psi = i[IN_SP], i[IN_SP + 1], i[IN_SP + 2], i[IN_SP + 3]
    psi_d = S[3, C_X]
    S[0, C_TARGET], S[1, C_TARGET], S[2, C_TARGET] = sp_n, sp_e, sp_d
    S[3, C_TARGET] = psi_d + wrap_pi(sp_psi - psi_d)
    out = S[OUT_ROW]
    _dp_step(S, i[IN_WAIT] != 0.0, i[IN_ETA], i[IN_ETA + 1], i[IN_ETA + 2], i[IN_ETA + 5], i[IN_NU], i[IN_NU + 1],
             i[IN_NU + 2], i[IN_NU + 5], out)
    X = S[0:4, C_X:C_X + 3]
    moving = (abs(X[0, 1]) + abs(X[1, 1]) + abs(X[2, 1]) + abs(X[3, 1]) > 1e-4
              or abs(sp_n - X[0, 0]) + abs(sp_e - X[1, 0]) + abs(sp_d - X[2, 0])
              + abs(wrap_pi(sp_psi - X[3, 0])) > 1e-3)
    out[20] = 1.0 if moving else 0.0
