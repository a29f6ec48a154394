"""Thruster-fault detection and reconfiguration (our extension: the thesis's vehicle had none).

Two residuals, both from what core already has each step:

- **shaft speed**: the speed each thruster should turn at, from the commands through the thrusters' own lag
  and rate limit (the vehicle file's ``[thruster_dynamics]``), against the speed it reports. A shaft that
  stays more than ``faults.rpm_tolerance`` off for ``faults.rpm_persist_s`` is jammed at what it reports
  (at ≈ 0: a dead motor) — judged only while another shaft is seen turning as commanded: several off at
  once, or none to prove the reporting works (a bridge without shaft speeds), is a reporting fault.
- **the model against the observer**: the Kalman filter drives the vehicle's own model with the forces the
  allocation achieved and estimates, beside η, ν and the current, a force bias b — the force the motion
  needed beyond the model (``core.observer.kalman``). That is the residual in X, Y, Z and N; in roll,
  which the 4-DOF filter does not estimate, it is the window's M₄₄·Δp/T − m·z_g·Δv/T against the roll
  moment the thrusters should give less damping and the metacentric restoring (measured φ, p). The filter
  also hands a lasting force over to its current estimate, so the damping of the current it has moved to
  since before the suspicion is added back. The residual r (X, Y, Z, K, N) is high-passed
  (``faults.residual_tau_s``) so a slowly wrong model does not count. A
  thruster i that gives only (1 − k) of its thrust f_i leaves r ≈ −k·f_i·t_i (t_i its column of the
  configuration matrix): per thruster the least-squares k_i and the share of ‖r‖² it explains; the one that
  explains enough (``faults.explained``) with k ≥ ``faults.loss``, for ``faults.persist_s`` and a full window
  of the fault's own data, is reduced to 1 − k (dead below ``faults.dead_below``). This needs the observer's
  model: with the pass-through (ideal sensors) only the shaft speeds are checked.

A detection raises an alarm (latched until the operator's ``reset``), marks the thruster in the state
(``thruster_status``, ``thruster_efficiency``), and core re-solves the allocation without it or with its
reduced capacity, and tells the observer. When what is left cannot give sway on its own (the lateral
thruster lost) DP weathervanes: its heading turns to the horizontal force the controller asks for, so the
longitudinal pair carries it. The ``thruster_health`` command sets a thruster's efficiency by hand (1: back
in service).
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np

from core.faults_kernel import (I_FIXED, R_FIXED, RES_HP, RES_R, RES_SLOW, S_BG, S_DLP, S_DQP, S_HP_TAU, S_K, S_M44,
                                S_MZG, S_NW, S_PERSIST, S_RPM_TOL, TH_COLS, accumulate, isolate, model_layout,
                                state_layout)
from core.model.dynamics import pack
from core.model.jit import BufferViews
from core.params import Param, Registry

OK, REDUCED, DEAD, STUCK = "ok", "reduced", "dead", "stuck"
LEVER_M = 0.3          # moments are compared with forces over this arm (the thrusters' typical lever)


def declare(reg: Registry, vehicle) -> None:
    reg.declare(
        Param("faults.enabled", True, "", "detect thruster faults and re-solve the allocation without them"),
        Param("faults.window_s", 2.0, "s", "window of the residual: the thrusters' mean expected thrust and the roll "
              "balance over it; a suspicion must also last it (longer: less noise, later detection)", 0.2, 20.0),
        Param("faults.residual_tau_s", 20.0, "s", "the residual's high-pass time constant: slower model errors "
              "(a current the estimate has not caught, a thrust fit) are not faults", 2.0, 600.0),
        Param("faults.min_residual_n", 8.0, "N", "smallest residual force worth explaining (moments over a 0.3 m "
              "arm); the estimate's noise at sea gives ≈ 1–2 N", 0.5, 500.0),
        Param("faults.min_thrust_n", 5.0, "N", "a thruster giving less than this cannot be judged (its loss is "
              "invisible)", 0.1, 500.0),
        Param("faults.loss", 0.4, "", "share of its thrust a thruster must have lost to be declared faulty", 0.05, 1.0),
        Param("faults.explained", 0.7, "", "share of the residual (squared) one thruster's loss must "
                                           "explain", 0.1, 1.0),
        Param("faults.persist_s", 1.0, "s", "the same thruster must explain the residual this long", 0.0, 30.0),
        Param("faults.dead_below", 0.15, "", "an estimated efficiency below this is a dead thruster (0)", 0.0, 0.9),
        Param("faults.rpm_tolerance", 150.0, "RPM", "reported shaft speed this far from the expected one is a "
              "jammed shaft", 10.0, 1450.0),
        Param("faults.rpm_persist_s", 0.5, "s", "… for this long", 0.02, 30.0),
        Param("faults.warmup_s", 30.0, "s", "no model-residual verdict before the observer's current estimate and "
              "the high-pass have settled", 0.0, 600.0),

    )


SHAFT_REPORTING = 3    # this many shafts off their speed at once is the reporting, not the thrusters
_NO_BIAS = (0.0, 0.0, 0.0, 0.0)


def messages(found: list[dict], names: list[str], lost: list[str], weathervane: bool) -> list[tuple[str, str]]:
    """The events for a reconfiguration: (kind, text)."""
    out = []
    for d in found:
        name = names[d["index"]]
        if d.get("operator"):
            out.append(("info", f"thruster {name} set to {100 * d['efficiency']:.0f} % by the operator"))
            continue
        if d["status"] == STUCK:
            what = f"jammed at {d['stuck_rpm']:.0f} RPM"
        elif d["status"] == REDUCED:
            what = f"reduced to {100 * d['efficiency']:.0f} % thrust"
        else:
            what = "dead"
        out.append(("alarm", f"thruster {name} {what} ({d['why']}): allocation re-solved without "
                             f"{'its lost thrust' if d['status'] == REDUCED else 'it'}"))
    if lost:
        how = "DP weathervanes (the bow takes the load)" if weathervane else "DP cannot hold every DOF"
        out.append(("alarm", f"thrusters left cannot give {' and '.join(lost)} independently: {how}"))
    return out


class FaultDetector(BufferViews):
    """Per-thruster health and the residual machinery; ``step`` every loop, after the observer."""

    _VIEWS = ("_buf", "_inp")

    def __init__(self, vehicle, values: dict | None = None, h: float = 0.02):
        self.vehicle = vehicle
        self.names = vehicle.thruster_names
        self.n = n = len(self.names)
        mp, thr = pack(vehicle)
        T = vehicle.configuration_matrix()
        # the kernel's model: one array (``core.faults_kernel.model_layout``), named views into it
        km = model_layout(n)
        self._K = np.zeros(km["wrow"].stop)
        self._K[km["mp"]], self._K[km["thr"]] = mp, thr.ravel()
        self.mp, self.thr = self._K[km["mp"]], self._K[km["thr"]].reshape(thr.shape)
        self.cols = self._K[km["cols"]].reshape((n, 5))
        self.cols[:] = T[[0, 1, 2, 3, 5]].T                         # per thruster: X, Y, Z, K, N
        self.wrow = self._K[km["wrow"]]
        self.wrow[:] = (1.0, 1.0, 1.0, 1.0 / LEVER_M ** 2, 1.0 / LEVER_M ** 2)
        # … and its state with the step's inputs (``state_layout``): the health and stuck shaft speeds (NaN:
        # free) outlive a reset, the rest is the residual's history
        ks = self._layout = state_layout(n)
        self._S = np.zeros(ks["inp"].stop)
        self._hs = self._S[ks["hs"]].reshape((2, n))
        self._th = self._S[ks["th"]].reshape((n, TH_COLS))
        self._sums, self._st = self._S[ks["sums"]], self._S[ks["st"]]
        self._res = self._S[ks["res"]].reshape((3, 5))
        self._out = self._S[ks["out"]]
        # the inputs go in with one ``struct`` call on the array's buffer (a tuple of them would be unboxed
        # number by number by the compiled call; ``struct`` also takes any number type the vehicle reports)
        self._at_inp = 8 * ks["inp"].start
        self._views()
        M = vehicle.mass_total()
        self.m44 = float(M[3, 3])
        self.m_zg = vehicle.mass * vehicle.r_g[2]                   # sway–roll coupling of M_RB
        self.bg = vehicle.r_g[2] * vehicle.weight - vehicle.r_b[2] * vehicle.buoyancy   # roll restoring, N·m/rad
        self.h = h
        self.efficiency = [1.0] * n
        self.stuck_rpm: list[float | None] = [None] * n
        self.status = [OK] * n
        self._hs[0] = 1.0
        self._hs[1] = np.nan
        self._nw = 0
        self.detections: list[dict] = []
        self.events: list[tuple[str, str]] = []      # what the loop should tell the operator (then cleared)
        self.shaft_reporting_fault = False
        self.configure(values or {})
        self.reset()

    def _views(self) -> None:
        self._buf, self._inp = self._S.data, struct.Struct(f"{I_FIXED + 2 * self.n}d")

    def configure(self, v: dict) -> None:
        g = v.get
        self.enabled = bool(g("faults.enabled", True))
        self.window = float(g("faults.window_s", 2.0))
        self.hp_tau = float(g("faults.residual_tau_s", 20.0))
        self.min_res = float(g("faults.min_residual_n", 8.0))
        self.min_thrust = float(g("faults.min_thrust_n", 5.0))
        self.loss = float(g("faults.loss", 0.4))
        self.explained = float(g("faults.explained", 0.7))
        self.persist = float(g("faults.persist_s", 1.0))
        self.dead_below = float(g("faults.dead_below", 0.15))
        self.rpm_tol = float(g("faults.rpm_tolerance", 150.0))
        self.rpm_persist = float(g("faults.rpm_persist_s", 0.5))
        self.warmup = float(g("faults.warmup_s", 30.0))
        nw = max(2, int(round(self.window / self.h)))
        if nw != self._nw:
            self._nw = nw
            self.reset()
        st = self._st
        st[S_RPM_TOL], st[S_PERSIST], st[S_HP_TAU] = self.rpm_tol, self.rpm_persist, self.hp_tau

    def reset(self) -> None:
        """Forget the residual's history (the health stays)."""
        n, nw = self.n, self._nw
        self._S[self._layout["th"].start:] = 0.0          # all but the health
        self._ring = np.zeros((nw, n + R_FIXED))
        st = self._st
        st[S_NW], st[S_M44], st[S_MZG], st[S_BG] = nw, self.m44, self.m_zg, self.bg
        st[S_DLP], st[S_DQP] = self.vehicle.damping_linear[3], self.vehicle.damping_quadratic[3]
        st[S_RPM_TOL], st[S_PERSIST], st[S_HP_TAU] = self.rpm_tol, self.rpm_persist, self.hp_tau
        self._t_prev: float | None = None
        self._t0: float | None = None
        self._started = False
        self._iso = np.zeros(3)
        self._judged = np.array([0.0 if st in (DEAD, STUCK) else 1.0 for st in self.status])
        self.r, self.r_slow, self.r_hp = self._res[RES_R], self._res[RES_SLOW], self._res[RES_HP]
        self.candidate: int | None = None
        self.candidate_k = 0.0
        self._cand_since = 0.0
        self._fresh = True
        self._cur_window: list = []          # the observer's current over the last window (oldest first)
        self._cur_before = None
        self._held: tuple | None = None       # … and the one from before the suspicion, while it lasts

    # --- health ------------------------------------------------------------------------------------------
    def set_health(self, i: int, efficiency: float, stuck_rpm: float | None = None) -> None:
        self.efficiency[i] = efficiency
        self.stuck_rpm[i] = stuck_rpm
        self._hs[0, i] = efficiency
        self._hs[1, i] = np.nan if stuck_rpm is None else stuck_rpm
        self._judged[i] = 1.0
        if stuck_rpm is not None:
            self.status[i] = DEAD if abs(stuck_rpm) < 30.0 else STUCK
            self._judged[i] = 0.0
        elif efficiency <= 0.0:
            self.status[i] = DEAD
            self._judged[i] = 0.0
        elif efficiency < 1.0:
            self.status[i] = REDUCED
        else:
            self.status[i] = OK
        self.reset_residual()

    def reset_residual(self) -> None:
        """After a reconfiguration the window refills with what the new allocation does, and the residual's
        high-pass starts again from it (the bias it had learnt was the fault's)."""
        self._st[S_K] = 0.0
        self._sums[:] = 0.0
        self.candidate = self._held = None
        self._cur_window.clear()
        self._t0 = self._t_prev
        self._fresh = True

    @property
    def degraded(self) -> bool:
        return any(s != OK for s in self.status)

    # --- the step -------------------------------------------------------------------------------------------
    def step(self, t: float, raw, est, rpm_cmd, current, bias=None) -> list[dict]:
        """Detections this step: ``[{"index", "status", "efficiency", "stuck_rpm", "why"}]`` (mostly empty).
        ``current``, ``bias``: the observer's estimates (None with the pass-through)."""
        if not self.enabled or len(raw.rpm) != self.n:
            return []
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        if self._t0 is None:
            self._t0 = t
        n = self.n
        if not self._started:                   # the shafts start where they are
            self._th[:, 0] = raw.rpm
            self._started = True
        cn, ce = current if current is not None else (0.0, 0.0)
        if current is not None and self.candidate is None:
            cw = self._cur_window
            cw.append(current)
            if len(cw) > self._nw:
                del cw[0]
        fresh = self._fresh and bias is not None
        c0 = self._held or (self._cur_window[0] if self._cur_window else (cn, ce))
        b = bias if bias is not None else _NO_BIAS
        # the order of ``core.faults_kernel``'s I_* inputs
        self._inp.pack_into(self._buf, self._at_inp, dt, *est.eta, *est.nu, cn, ce, fresh, self.candidate is not None,
                            bias is not None, *b, c0[0], c0[1], *raw.rpm, *rpm_cmd)
        out = self._out
        off, alive, full, norm2 = accumulate(self._K, self._S, self._ring)
        found: list[dict[str, Any]] = []
        if off:
            # a shaft is judged only while another proves the speeds are reported: turning, and where expected
            for i in range(n):
                if self.stuck_rpm[i] is None and out[i] >= self.rpm_persist and alive - out[2 * n + 2 + i] >= 1.0:
                    sr = float(raw.rpm[i])
                    found.append({"index": i, "status": DEAD if abs(sr) < 30.0 else STUCK,
                                  "efficiency": self.efficiency[i], "stuck_rpm": sr,
                                  "why": f"shaft at {sr:.0f} RPM, {self._th[i, 0]:.0f} expected"})
            if off >= SHAFT_REPORTING or not alive:
                # several shafts at once, or none that proves the reporting works (a bridge that reports no
                # shaft speed, a cable): not thruster faults
                if not self.shaft_reporting_fault:
                    self.shaft_reporting_fault = True
                    self.events.append(("alarm", f"shaft speeds of {int(off)} thrusters disagree with their commands "
                                                 f"and none is seen turning as commanded: taken as a reporting fault, "
                                                 f"the thrusters are kept"))
                found = []
        if not found and bias is not None and full:
            if fresh:
                self._fresh = False
            if norm2 >= self.min_res ** 2 or self.candidate is not None:
                found = self._model(t, norm2, out[n:2 * n])
            else:
                self.candidate = self._held = None
        for d in found:
            self.set_health(d["index"], d["efficiency"], d["stuck_rpm"])
            self.detections.append({**d, "t": t})
        return found

    @property
    def current_before(self) -> tuple[float, float] | None:
        """The observer's current estimate from before the last suspicion (what it was before it took the
        fault for current), or None."""
        return self._cur_before

    def _model(self, t: float, norm2: float, fbar) -> list[dict]:
        rh, W = self.r_hp, self.wrow
        t0 = t if self._t0 is None else self._t0          # step has set it
        warm = t - t0 >= (self.warmup if not self.detections else self.window)
        if not warm or norm2 < self.min_res ** 2:
            self.candidate = self._held = None
            return []
        iso = self._iso
        isolate(rh, W, self.cols, fbar, self._judged, self.min_thrust, self.loss, iso)
        best, best_k, best_ex = int(iso[0]), float(iso[1]), float(iso[2])
        if best < 0 or best_ex < self.explained:
            self.candidate = self._held = None
            return []
        if self.candidate != best:
            if self.candidate is None:
                self._cur_before = self._held = self._cur_window[0] if self._cur_window else None
            self.candidate, self._cand_since = best, t
        self.candidate_k = best_k
        # persist, and let the window fill with the fault's own data, so k is the whole loss
        if t - self._cand_since + 1e-9 < max(self.persist, self.window):
            return []
        eff = max(0.0, min(1.0, self.efficiency[best] * (1.0 - best_k)))
        eff = 0.0 if eff < self.dead_below else round(eff / 0.05) * 0.05
        return [{"index": best, "status": DEAD if eff == 0.0 else REDUCED, "efficiency": eff, "stuck_rpm": None,
                 "why": f"model residual {math.sqrt(norm2):.0f} N, {100 * best_ex:.0f} % of it explained by a "
                        f"{min(100.0, 100 * best_k):.0f} % loss"}]

    def telemetry(self) -> dict:
        return {"status": list(self.status), "efficiency": [round(e, 3) for e in self.efficiency],
                "stuck_rpm": list(self.stuck_rpm),
                "residual": [round(float(x), 2) for x in self.r_hp],
                "candidate": None if self.candidate is None else self.names[self.candidate]}
