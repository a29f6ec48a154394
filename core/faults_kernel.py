"""The per-step arithmetic of ``core.faults``, compiled: one call a step keeps detection off the loop's budget.

``accumulate`` advances the expected shaft speeds (the commands through the thrusters' lag and rate limit),
times how long each reported speed has been off them, keeps the sliding window (a ring of ``nw`` steps) the
residual needs — the expected thrust of every thruster and, for roll, the estimate's p and v and the
model's roll moment balance — and forms the residual and its high-pass. It takes three arrays (a compiled
call costs ≈ 0.2 µs an argument, a tuple more: each of its numbers is unboxed): the model ``K``
(:func:`model_layout`), the detector's state with this step's inputs ``S`` (:func:`state_layout`; the caller
packs the inputs into its ``inp`` block) and the window's ring.
"""

from __future__ import annotations

import math

from numba import njit

from core.model.jit import kernel
from core.model.dynamics import P_COLS, P_DL, P_DQ, thrust, thruster_lag
from core.model.dynamics import T_COLS as THR_COLS

# per-thruster rows of ``th`` (n × TH_COLS)
TH_RPM, TH_OFF = 0, 1
TH_COLS = 2
# the window ring ``ring`` (nw × (n + R_FIXED)): expected thrust per thruster, then p, v, the roll balance
R_P, R_V, R_KBAL = 0, 1, 2
R_FIXED = 3
# scalars ``st``: the window's counter and length, the roll model, and the settings the step reads
S_K, S_NW, S_M44, S_MZG, S_BG, S_DLP, S_DQP, S_RPM_TOL, S_PERSIST, S_HP_TAU = range(10)
ST_COLS = 10
# the step's inputs ``inp``: dt, the estimate's η and ν, the current estimate, whether the high-pass restarts,
# whether a suspicion holds it, whether there is a force bias, the bias (X, Y, Z, N), the current from before
# the suspicion; then the reported and the commanded shaft speeds (n each)
I_DT, I_ETA, I_NU, I_CN, I_CE, I_FRESH, I_HOLD, I_HAVE_BIAS, I_B, I_C0 = 0, 1, 7, 13, 14, 15, 16, 17, 18, 22
I_FIXED = 24
# ``res`` rows: the residual r, its slow part, r − slow (X, Y, Z, K, N)
RES_R, RES_SLOW, RES_HP = 0, 1, 2


def _blocks(sizes: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    out, k = {}, 0
    for name, size in sizes:
        out[name] = slice(k, k + size)
        k += size
    return out


def model_layout(n: int) -> dict[str, slice]:
    """Slices of ``K`` for ``n`` thrusters: the planar model (``core.model.dynamics.pack``), its thruster table
    (n × its T_COLS), each thruster's column of the configuration matrix (n × X, Y, Z, K, N) and the residual's
    weights (5)."""
    return _blocks((("mp", P_COLS), ("thr", n * THR_COLS), ("cols", n * 5), ("wrow", 5)))


def state_layout(n: int) -> dict[str, slice]:
    """Slices of ``S`` for ``n`` thrusters: health (row 0) and stuck shaft speed (row 1, NaN free) per thruster
    (2 × n), ``th`` (n × TH_COLS), the window's sums (n + R_FIXED), ``st``, ``res`` (3 × 5), ``out`` (3n + 4, see
    :func:`accumulate`) and the step's inputs ``inp`` (I_FIXED + 2n)."""
    return _blocks((("hs", 2 * n), ("th", n * TH_COLS), ("sums", n + R_FIXED), ("st", ST_COLS), ("res", 15),
                    ("out", 3 * n + 4), ("inp", I_FIXED + 2 * n)))


@kernel("UniTuple(float64, 4)(float64[::1], float64[::1], float64[:, ::1])")
def accumulate(K, S, ring):
    """One step, on the inputs in ``S``'s ``inp``. ``out``: [0:n] seconds each shaft has been off its expected
    speed, [n:2n] the window's mean expected thrust, [2n+2:3n+2] 1 where a free shaft turns as expected
    (|expected| above the tolerance: the reporting works). Returns (free shafts off for ``persist`` s, shafts
    that prove the reporting, window full, ‖r − slow‖²)."""
    n = ring.shape[1] - R_FIXED
    mp = K[0:P_COLS]
    o = P_COLS
    thr = K[o:o + n * THR_COLS].reshape((n, THR_COLS))
    o += n * THR_COLS
    cols = K[o:o + 5 * n].reshape((n, 5))
    wrow = K[o + 5 * n:o + 5 * n + 5]
    hs = S[0:2 * n].reshape((2, n))
    o = 2 * n
    th = S[o:o + n * TH_COLS].reshape((n, TH_COLS))
    o += n * TH_COLS
    sums = S[o:o + n + R_FIXED]
    o += n + R_FIXED
    st = S[o:o + ST_COLS]
    o += ST_COLS
    res = S[o:o + 15].reshape((3, 5))
    o += 15
    out = S[o:o + 3 * n + 4]
    o += 3 * n + 4
    inp = S[o:o + I_FIXED]
    rpm_rep = S[o + I_FIXED:o + I_FIXED + n]
    rpm_cmd = S[o + I_FIXED + n:o + I_FIXED + 2 * n]
    nw = int(st[S_NW])
    k = int(st[S_K])
    dt = inp[I_DT]
    u, v, w, p, r = inp[I_NU], inp[I_NU + 1], inp[I_NU + 2], inp[I_NU + 3], inp[I_NU + 5]
    psi = inp[I_ETA + 5]
    c, s = math.cos(psi), math.sin(psi)
    ucb, vcb = c * inp[I_CN] + s * inp[I_CE], -s * inp[I_CN] + c * inp[I_CE]
    ur, vr = u - ucb, v - vcb
    i = k % nw
    kbal = 0.0
    rpm_tol = st[S_RPM_TOL]
    alive = 0.0
    off = 0.0
    for q in range(n):
        rep = rpm_rep[q]
        out[2 * n + 2 + q] = 0.0
        if math.isnan(hs[1, q]):
            if dt > 0.0:
                th[q, TH_RPM] = thruster_lag(th[q, TH_RPM], rpm_cmd[q], dt, mp)
            if abs(rep - th[q, TH_RPM]) > rpm_tol:
                th[q, TH_OFF] += min(dt, 0.1)     # a stalled loop's one long step is not a long disagreement
                if th[q, TH_OFF] >= st[S_PERSIST]:
                    off += 1.0
            else:
                th[q, TH_OFF] = 0.0
                if abs(th[q, TH_RPM]) > rpm_tol:
                    out[2 * n + 2 + q] = 1.0
                    alive += 1.0
            rp = th[q, TH_RPM]
        else:
            th[q, TH_RPM] = rep
            th[q, TH_OFF] = 0.0
            rp = hs[1, q]
        f = thrust(q, rp, ur, vr, w, r, mp, thr) * hs[0, q]
        kbal += cols[q, 3] * f
        if k >= nw:
            sums[q] -= ring[i, q]
        ring[i, q] = f
        sums[q] += f
        out[q] = th[q, TH_OFF]
    # roll: K − D_p(p) p − BG·sin φ, the moment balance the model expects
    kbal -= (st[S_DLP] + st[S_DQP] * abs(p)) * p + st[S_BG] * math.sin(inp[I_ETA + 3])
    o = n + R_KBAL
    if k >= nw:
        sums[o] -= ring[i, o]
    ring[i, n + R_P] = p
    ring[i, n + R_V] = v
    ring[i, o] = kbal
    sums[o] += kbal
    st[S_K] = k + 1
    m = min(k + 1, nw)
    for q in range(n):
        out[n + q] = sums[q] / m
    if k + 1 < nw or dt <= 0.0:
        return off, alive, 0.0, 0.0
    if inp[I_HAVE_BIAS] == 0.0:
        return off, alive, 1.0, 0.0
    j = (k + 1) % nw                          # the oldest row
    span = (nw - 1) * dt
    dp = (p - ring[j, n + R_P]) / span
    dv = (v - ring[j, n + R_V]) / span
    # M44·ṗ − m·z_g·v̇ = K − D_p p − BG sin φ  (the sway–roll coupling of M_RB)
    rk = st[S_M44] * dp - st[S_MZG] * dv - sums[o] / nw
    # the filter explains a sudden force as bias and, over time, as current: what the current it has moved to
    # since (CN0, CE0) explains counts too, r = b − D(ν − ĉ)(ν − ĉ) + D(ν − c₀)(ν − c₀) in surge and sway
    u0 = u - (c * inp[I_C0] + s * inp[I_C0 + 1])
    v0 = v - (-s * inp[I_C0] + c * inp[I_C0 + 1])
    dux = (mp[P_DL] + mp[P_DQ] * abs(u0)) * u0 - (mp[P_DL] + mp[P_DQ] * abs(ur)) * ur
    dvy = (mp[P_DL + 1] + mp[P_DQ + 1] * abs(v0)) * v0 - (mp[P_DL + 1] + mp[P_DQ + 1] * abs(vr)) * vr
    rr = res[RES_R]
    rr[0], rr[1], rr[2], rr[3], rr[4] = inp[I_B] + dux, inp[I_B + 1] + dvy, inp[I_B + 2], rk, inp[I_B + 3]
    a = 1.0 if inp[I_FRESH] != 0.0 else min(1.0, dt / st[S_HP_TAU])
    norm2 = 0.0
    for q in range(5):
        if inp[I_HOLD] == 0.0:
            res[RES_SLOW, q] += a * (rr[q] - res[RES_SLOW, q])
        x = rr[q] - res[RES_SLOW, q]
        res[RES_HP, q] = x
        norm2 += wrow[q] * x * x
    return off, alive, 1.0, norm2


@njit(cache=True)
def isolate(rh, wrow, cols, fbar, judged, min_thrust, loss, out):
    """The thruster whose loss k explains the residual ``rh`` best, r ≈ −k·f̄_i·t_i (least squares in the
    ``wrow`` norm), among those ``judged`` giving at least ``min_thrust``: ``out`` = [index (−1: none with
    loss ≤ k ≤ 1.5), k, share of ‖r‖² explained]."""
    n = cols.shape[0]
    norm2 = 0.0
    for q in range(5):
        norm2 += wrow[q] * rh[q] * rh[q]
    out[0], out[1], out[2] = -1.0, 0.0, 0.0
    if norm2 <= 0.0:
        return
    for i in range(n):
        if judged[i] == 0.0 or abs(fbar[i]) < min_thrust:
            continue
        ss = 0.0
        sr = 0.0
        for q in range(5):
            sq = cols[i, q] * fbar[i]
            ss += wrow[q] * sq * sq
            sr += wrow[q] * sq * rh[q]
        k = -sr / ss
        if k < loss or k > 1.5:
            continue
        e2 = 0.0
        for q in range(5):
            x = rh[q] + k * cols[i, q] * fbar[i]
            e2 += wrow[q] * x * x
        ex = 1.0 - e2 / norm2
        if ex > out[2]:
            out[0], out[1], out[2] = float(i), k, ex
