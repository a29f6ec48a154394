"""Compiled inner loop of the twin: thrusters and 6-DOF rigid-body dynamics, integrated with RK4.

    η̇ = J(η) ν
    M ν̇ + C_RB(ν) ν + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ + M_A ν̇_c      (Fossen 2011, §10.3)

with ν_r = ν − ν_c, ν_c the constant NED current seen in the body frame (irrotational),
buoyancy reduced to the submerged fraction of the vehicle's height at the surface, and
ν̇_c = [−ω × v_c; 0] because that body-frame current turns with the vehicle. Coriolis terms use the
momentum form C(ν)ν = [ω × p₁; v × p₁ + ω × p₂], p = Mν (Fossen 2011, Thm 3.2), valid for any
symmetric M. Thrust is held over each sub-step (the shaft speed moves on the thruster time scale,
10–40× slower than a sub-step).

Why numba: a pure-Python RK4 step of this model costs ≈ 40 µs (measured), the whole closed-loop
budget at 500× real time at 50 Hz; compiled it is ≈ 1 µs. Arrays are allocated once by the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from core.model.propeller import kt_of_j as _kt_of_j
from core.model.propeller import nominal_power as _nominal_power
from core.model.propeller import nominal_thrust as _nominal_thrust

# Column layout of the per-thruster table ``thr`` (one row per thruster).
T_C_POS, T_C_NEG, T_P_POS, T_P_NEG = 0, 1, 2, 3
T_POLY_POS, T_POLY_NEG = 4, 8          # four coefficients each, highest power first
T_RHO_POS, T_RHO_NEG, T_D = 12, 13, 14  # θ·ρ·D⁴ per direction, diameter
T_DIR, T_POS = 15, 18                   # unit direction, position (3 each)
T_COLS = 21

# Layout of the scalar table ``body``.
B_W, B_B, B_RG, B_RB, B_TAU_N, B_RATE, B_MAX_RPM, B_MODEL, B_HEIGHT = 0, 1, 2, 5, 8, 9, 10, 11, 12
B_COLS = 13
MODEL_NOMINAL, MODEL_ADVANCE = 0.0, 1.0


# inlined into advance: called four times a sub-step, it would take its ten arrays each time (≈ a third of the
# integration's cost, measured); the arithmetic is the same, so is every bit of the result
@njit(cache=True, inline="always")
def _derivative(x, tau, vc_n, body, mrb, madd, minv, dl, dq, out):
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    # R(Θ) body → NED (Fossen 2.18)
    r00, r01, r02 = cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st
    r10, r11, r12 = sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf
    r20, r21, r22 = -st, ct * sf, ct * cf
    out[0] = r00 * u + r01 * v + r02 * w
    out[1] = r10 * u + r11 * v + r12 * w
    out[2] = r20 * u + r21 * v + r22 * w
    out[3] = p + sf * st / ct * q + cf * st / ct * r
    out[4] = cf * q - sf * r
    out[5] = (sf * q + cf * r) / ct

    # current in body frame: v_c^b = R^T v_c^n
    ucb = r00 * vc_n[0] + r10 * vc_n[1] + r20 * vc_n[2]
    vcb = r01 * vc_n[0] + r11 * vc_n[1] + r21 * vc_n[2]
    wcb = r02 * vc_n[0] + r12 * vc_n[1] + r22 * vc_n[2]
    ur, vr, wr = u - ucb, v - vcb, w - wcb

    # rigid-body momentum p = M_RB ν
    p0 = p1 = p2 = p3 = p4 = p5 = 0.0
    for j in range(6):
        xj = x[6 + j]
        p0 += mrb[0, j] * xj
        p1 += mrb[1, j] * xj
        p2 += mrb[2, j] * xj
        p3 += mrb[3, j] * xj
        p4 += mrb[4, j] * xj
        p5 += mrb[5, j] * xj
    f0 = q * p2 - r * p1
    f1 = r * p0 - p * p2
    f2 = p * p1 - q * p0
    f3 = v * p2 - w * p1 + q * p5 - r * p4
    f4 = w * p0 - u * p2 + r * p3 - p * p5
    f5 = u * p1 - v * p0 + p * p4 - q * p3
    # added-mass momentum with relative velocity (M_A diagonal)
    a0, a1, a2 = madd[0] * ur, madd[1] * vr, madd[2] * wr
    a3, a4, a5 = madd[3] * p, madd[4] * q, madd[5] * r
    f0 += q * a2 - r * a1
    f1 += r * a0 - p * a2
    f2 += p * a1 - q * a0
    f3 += vr * a2 - wr * a1 + q * a5 - r * a4
    f4 += wr * a0 - ur * a2 + r * a3 - p * a5
    f5 += ur * a1 - vr * a0 + p * a4 - q * a3
    # damping D(ν_r) ν_r, linear + quadratic
    f0 += (dl[0] + dq[0] * abs(ur)) * ur
    f1 += (dl[1] + dq[1] * abs(vr)) * vr
    f2 += (dl[2] + dq[2] * abs(wr)) * wr
    f3 += (dl[3] + dq[3] * abs(p)) * p
    f4 += (dl[4] + dq[4] * abs(q)) * q
    f5 += (dl[5] + dq[5] * abs(r)) * r
    # restoring forces g(η) (Fossen 4.6); near the surface only the submerged part of the frame
    # gives buoyancy, so a positively buoyant vehicle left alone floats instead of flying
    W, B = body[B_W], body[B_B]
    height = body[B_HEIGHT]
    submerged = (x[2] + 0.5 * height) / height
    if submerged < 1.0:
        B *= max(submerged, 0.0)
    xg, yg, zg = body[B_RG], body[B_RG + 1], body[B_RG + 2]
    xb, yb, zb = body[B_RB], body[B_RB + 1], body[B_RB + 2]
    wb = W - B
    f0 += wb * st
    f1 -= wb * ct * sf
    f2 -= wb * ct * cf
    f3 += -(yg * W - yb * B) * ct * cf + (zg * W - zb * B) * ct * sf
    f4 += (zg * W - zb * B) * st + (xg * W - xb * B) * ct * cf
    f5 += -(xg * W - xb * B) * ct * sf - (yg * W - yb * B) * st
    # M_A ν̇_c with ν̇_c = [−ω × v_c^b; 0]
    c0 = -(q * wcb - r * vcb)
    c1 = -(r * ucb - p * wcb)
    c2 = -(p * vcb - q * ucb)
    g0 = tau[0] - f0 + madd[0] * c0
    g1 = tau[1] - f1 + madd[1] * c1
    g2 = tau[2] - f2 + madd[2] * c2
    g3 = tau[3] - f3
    g4 = tau[4] - f4
    g5 = tau[5] - f5
    for i in range(6):
        out[6 + i] = minv[i, 0] * g0 + minv[i, 1] * g1 + minv[i, 2] * g2 + minv[i, 3] * g3 + minv[i, 4] * g4 + minv[i, 5] * g5


@njit(cache=True)
def _thrusts(x, rpm, vc_n, body, thr, thrust):
    """Thrust of every thruster at the present shaft speed (nominal law or K_T(J))."""
    advance = body[B_MODEL] == MODEL_ADVANCE
    if advance:
        phi, theta, psi = x[3], x[4], x[5]
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
        ucb = cp * ct * vc_n[0] + sp * ct * vc_n[1] - st * vc_n[2]
        vcb = (-sp * cf + cp * st * sf) * vc_n[0] + (cp * cf + sf * st * sp) * vc_n[1] + ct * sf * vc_n[2]
        wcb = (sp * sf + cp * cf * st) * vc_n[0] + (-cp * sf + st * sp * cf) * vc_n[1] + ct * cf * vc_n[2]
        ur, vr, wr = x[6] - ucb, x[7] - vcb, x[8] - wcb
        p, q, r = x[9], x[10], x[11]
    for i in range(thr.shape[0]):
        n = rpm[i] / 60.0
        if not advance:
            thrust[i] = _nominal_thrust(rpm[i], thr[i, T_C_POS], thr[i, T_C_NEG])
            continue
        rx, ry, rz = thr[i, T_POS], thr[i, T_POS + 1], thr[i, T_POS + 2]
        # water speed at the thruster along its positive axis (advance speed for n > 0)
        va = (thr[i, T_DIR] * (ur + q * rz - r * ry)
              + thr[i, T_DIR + 1] * (vr + r * rx - p * rz)
              + thr[i, T_DIR + 2] * (wr + p * ry - q * rx))
        an = abs(n)
        if an < 1e-6:
            thrust[i] = 0.0
            continue
        j = va / (an * thr[i, T_D]) if n > 0.0 else -va / (an * thr[i, T_D])
        j = min(max(j, -0.5), 1.0)
        if n > 0.0:
            kt = _kt_of_j(j, thr[i, T_POLY_POS], thr[i, T_POLY_POS + 1], thr[i, T_POLY_POS + 2], thr[i, T_POLY_POS + 3])
            thrust[i] = kt * thr[i, T_RHO_POS] * n * n
        else:
            kt = _kt_of_j(j, thr[i, T_POLY_NEG], thr[i, T_POLY_NEG + 1], thr[i, T_POLY_NEG + 2], thr[i, T_POLY_NEG + 3])
            thrust[i] = -kt * thr[i, T_RHO_NEG] * n * n


# Layout of the state vector ``s`` the twin keeps (one array: one argument to pass, not eight).


def state_layout(nthr: int) -> dict[str, slice]:
    """Slices of ``s``: x (η, ν), rpm, energy (J), thrust, power, tau, rpm_cmd, current (NED), and the
    thruster faults: efficiency (thrust delivered per nominal thrust, 1 = healthy) and stuck (the shaft speed
    a jammed thruster holds, NaN = free); then the integrator's scratch (``work``: RK4's four slopes and its
    trial state)."""
    sizes = (("x", 12), ("rpm", nthr), ("energy", nthr), ("thrust", nthr), ("power", nthr), ("tau", 6),
             ("rpm_cmd", nthr), ("current", 3), ("efficiency", nthr), ("stuck", nthr), ("work", 5 * 12))
    out, k = {}, 0
    for name, n in sizes:
        out[name] = slice(k, k + n)
        k += n
    return out


@njit(cache=True)
def advance(s, model, nthr, dt, nsub):
    """Advance the vehicle ``dt`` seconds in ``nsub`` RK4 sub-steps, thrusters included, in place.

    ``s`` as :func:`state_layout`: η and ν; actual shaft speeds; energy per thruster (3.47 on the
    actual speed, J); thrust, power and τ of the last sub-step; commanded speeds; the current; the
    thruster faults (efficiency, stuck shaft speed); the integrator's scratch.
    ``model`` as :func:`pack` (one flat array: each argument of a compiled call costs ≈ 0.2 µs).
    """
    x = s[0:12]
    rpm = s[12:12 + nthr]
    energy = s[12 + nthr:12 + 2 * nthr]
    thrust = s[12 + 2 * nthr:12 + 3 * nthr]
    power = s[12 + 3 * nthr:12 + 4 * nthr]
    tau = s[12 + 4 * nthr:18 + 4 * nthr]
    rpm_cmd = s[18 + 4 * nthr:18 + 5 * nthr]
    vc_n = s[18 + 5 * nthr:21 + 5 * nthr]
    eff = s[21 + 5 * nthr:21 + 6 * nthr]
    stuck = s[21 + 6 * nthr:21 + 7 * nthr]
    work = s[21 + 7 * nthr:81 + 7 * nthr].reshape((5, 12))
    body = model[0:B_COLS]
    o = B_COLS
    mrb = model[o:o + 36].reshape((6, 6))
    madd = model[o + 36:o + 42]
    minv = model[o + 42:o + 78].reshape((6, 6))
    dl = model[o + 78:o + 84]
    dq = model[o + 84:o + 90]
    tconf = model[o + 90:o + 90 + 6 * nthr].reshape((6, nthr))
    o2 = o + 90 + 6 * nthr
    thr = model[o2:o2 + nthr * T_COLS].reshape((nthr, T_COLS))
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    h = dt / nsub
    tau_n, rate, nmax = body[B_TAU_N], body[B_RATE], body[B_MAX_RPM]
    lag = 1.0 - math.exp(-h / tau_n)
    for _ in range(nsub):
        for i in range(nthr):
            if not math.isnan(stuck[i]):
                rpm[i] = stuck[i]                    # a jammed shaft ignores its command
                continue
            cmd = min(max(rpm_cmd[i], -nmax), nmax)
            step = (cmd - rpm[i]) * lag
            lim = rate * h
            step = min(max(step, -lim), lim)
            rpm[i] += step
        _thrusts(x, rpm, vc_n, body, thr, thrust)
        for i in range(nthr):
            thrust[i] *= eff[i]                      # fouled or broken propeller: less thrust at that speed
        for k in range(6):
            acc = 0.0
            for i in range(nthr):
                acc += tconf[k, i] * thrust[i]
            tau[k] = acc
        for i in range(nthr):
            pw = _nominal_power(rpm[i], thr[i, T_P_POS], thr[i, T_P_NEG])
            power[i] = pw
            energy[i] += pw * h
        _derivative(x, tau, vc_n, body, mrb, madd, minv, dl, dq, k1)
        for i in range(12):
            tmp[i] = x[i] + 0.5 * h * k1[i]
        _derivative(tmp, tau, vc_n, body, mrb, madd, minv, dl, dq, k2)
        for i in range(12):
            tmp[i] = x[i] + 0.5 * h * k2[i]
        _derivative(tmp, tau, vc_n, body, mrb, madd, minv, dl, dq, k3)
        for i in range(12):
            tmp[i] = x[i] + h * k3[i]
        _derivative(tmp, tau, vc_n, body, mrb, madd, minv, dl, dq, k4)
        for i in range(12):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    # heading kept in (−π, π] so long runs do not lose precision
    x[5] = math.atan2(math.sin(x[5]), math.cos(x[5]))


def pack(vehicle) -> np.ndarray:
    """The flat model array :func:`advance` reads: body scalars, M_RB, M_A, M⁻¹, D_L, D_q, T, thrusters."""
    from core.model.propeller import PropellerCoefficients

    mrb = vehicle.mass_rigid_body()
    madd = np.array(vehicle.added_mass, dtype=float)
    minv = np.linalg.inv(vehicle.mass_total())
    body = np.zeros(B_COLS)
    body[B_W], body[B_B] = vehicle.weight, vehicle.buoyancy
    body[B_RG:B_RG + 3] = vehicle.r_g
    body[B_RB:B_RB + 3] = vehicle.r_b
    body[B_TAU_N] = vehicle.thruster_time_constant
    body[B_RATE] = vehicle.thruster_rate_limit
    body[B_MAX_RPM] = vehicle.max_rpm
    body[B_MODEL] = MODEL_ADVANCE if vehicle.thrust_model == "advance_ratio" else MODEL_NOMINAL
    body[B_HEIGHT] = vehicle.dimensions[2]
    thr = np.zeros((len(vehicle.thrusters), T_COLS))
    for i, t in enumerate(vehicle.thrusters):
        c = PropellerCoefficients.of(t, vehicle.rho)
        thr[i, :4] = c.c_thrust_pos, c.c_thrust_neg, c.c_power_pos, c.c_power_neg
        thr[i, T_POLY_POS:T_POLY_POS + 4] = t.kt_poly[0]
        thr[i, T_POLY_NEG:T_POLY_NEG + 4] = t.kt_poly[1]
        thr[i, T_RHO_POS] = t.theta[0] * vehicle.rho * t.diameter**4
        thr[i, T_RHO_NEG] = t.theta[1] * vehicle.rho * t.diameter**4
        thr[i, T_D] = t.diameter
        thr[i, T_DIR:T_DIR + 3] = t.direction
        thr[i, T_POS:T_POS + 3] = t.position
    parts = (body, mrb, madd, minv, np.array(vehicle.damping_linear, dtype=float),
             np.array(vehicle.damping_quadratic, dtype=float), vehicle.configuration_matrix(), thr)
    return np.concatenate([np.ascontiguousarray(p, dtype=float).ravel() for p in parts])
