"""Reference models (3.7), (3.10): exact step responses; DP saturation, heading wrap, waiting."""

import math

import numpy as np
import pytest
from scipy import signal

from core.modes import dp_kernel as K
from core.angles import wrap_pi
from core.reference import SecondOrderReference, ThirdOrderReference, third_order_matrices


def analytic_third_order(omega, zeta, t):
    k = 2 * zeta + 1
    sys = signal.lti([omega**3], [1, k * omega, k * omega**2, omega**3])
    _, y = signal.step(sys, T=t)
    return y


@pytest.mark.parametrize("omega,zeta", [(0.2, 1.0), (0.5, 0.7), (1.0, 1.5)])
def test_third_order_step_matches_analytic(omega, zeta):
    h = 0.02
    ref = ThirdOrderReference()
    ref.configure(omega, zeta, h)
    t = np.arange(0, 40.0, h)
    xs = []
    for _ in t:
        xs.append(ref.x)
        ref.step(10.0, h)
    assert np.max(np.abs(np.array(xs) - 10.0 * analytic_third_order(omega, zeta, t))) < 1e-6


def test_third_order_critical_damping_closed_form():
    omega, h = 0.3, 0.05
    ref = ThirdOrderReference()
    ref.configure(omega, 1.0, h)
    for _ in range(200):
        ref.step(1.0, h)
    wt = omega * 200 * h
    assert ref.x == pytest.approx(1 - math.exp(-wt) * (1 + wt + wt * wt / 2), abs=1e-9)


def test_second_order_velocity_reference():
    omega, zeta, h = 0.8, 1.0, 0.02
    ref = SecondOrderReference()
    ref.configure(omega, zeta, h)
    t = np.arange(0, 15, h)
    vs = []
    for _ in t:
        vs.append(ref.v)
        ref.step(0.3)
    _, y = signal.step(signal.lti([omega**2], [1, 2 * zeta * omega, omega**2]), T=t)
    assert np.max(np.abs(np.array(vs) - 0.3 * y)) < 1e-7
    assert vs[-1] == pytest.approx(0.3, abs=1e-3)          # (3.11)


def test_nonlinear_damping_slows_large_steps():
    h = 0.02
    plain, damped = ThirdOrderReference(), ThirdOrderReference()
    plain.configure(0.5, 1.0, h)
    damped.configure(0.5, 1.0, h, delta=5.0)
    vmax_plain = vmax_damped = 0.0
    for _ in range(8000):
        plain.step(20.0, h)
        damped.step(20.0, h)
        vmax_plain, vmax_damped = max(vmax_plain, plain.v), max(vmax_damped, damped.v)
    assert vmax_damped < 0.7 * vmax_plain
    assert damped.x == pytest.approx(20.0, abs=0.05)


def _dp_state(omega=0.2, zeta=1.0, h=0.02, lim=(1.03, 0.55, 0.5, 0.5, math.radians(60), 0.3, 0.12, 0.2, math.radians(30))):
    S = np.zeros((5, K.COLS))
    for i in range(4):
        phi, gamma = third_order_matrices(omega, zeta, h)
        S[i, K.C_PHI:K.C_PHI + 9] = phi.ravel()
        S[i, K.C_GAMMA:K.C_GAMMA + 3] = gamma
        S[i, K.C_T_STOP] = 1.0
        S[i, K.C_T_START] = 0.3
    S[K.LIM_ROW, 0:9] = lim
    S[K.LIM_ROW, K.C_POWER] = 1.0
    S[K.LIM_ROW, K.C_H] = h
    return S


OUT = np.zeros(20)


def _step(S, wait=False, eta=(0.0, 0.0, 0.0, 0.0), nu=(0.0, 0.0, 0.0, 0.0)):
    K.dp_step(S, wait, *eta, *nu, OUT)


def _run(S, targets, steps, wait=False, eta=(0.0, 0.0, 0.0, 0.0), nu=(0.0, 0.0, 0.0, 0.0)):
    vel, acc = [], []
    for _ in range(steps):
        S[:4, K.C_TARGET] = targets
        _step(S, wait, eta, nu)
        vel.append(S[:4, K.C_X + 1].copy())
        acc.append(S[:4, K.C_X + 2].copy())
    return np.array(vel), np.array(acc)


def test_dp_kernel_unsaturated_matches_analytic():
    S = _dp_state(omega=0.2)
    h = 0.02
    xs = []
    for _ in range(1500):
        S[:4, K.C_TARGET] = (2.0, 0.0, 0.0, 0.0)
        _step(S)
        xs.append(S[0, K.C_X])
    t = np.arange(0, 1501) * h          # xs[k] is the state after k + 1 steps
    assert np.max(np.abs(np.array(xs) - 2.0 * analytic_third_order(0.2, 1.0, t)[1:])) < 1e-6


@pytest.mark.parametrize("heading_deg,target,limit_index,limit", [
    (0.0, (100.0, 0.0), 0, 1.03),       # forward along north
    (0.0, (-100.0, 0.0), 1, 0.55),      # backward: the smaller limit (Table 4.1)
    (90.0, (100.0, 0.0), 2, 0.5),       # heading east, moving north = sway
])
def test_dp_velocity_saturation_in_body_frame(heading_deg, target, limit_index, limit):
    S = _dp_state(omega=1.0)
    psi = math.radians(heading_deg)
    S[3, K.C_X] = psi
    vel, acc = _run(S, (target[0], target[1], 0.0, psi), 3000)
    c, s = math.cos(psi), math.sin(psi)
    body = np.column_stack([c * vel[:, 0] + s * vel[:, 1], -s * vel[:, 0] + c * vel[:, 1]])
    speed = np.abs(body).max(axis=0)
    axis = 0 if limit_index in (0, 1) else 1
    assert speed[axis] == pytest.approx(limit, rel=1e-9)            # reaches the limit …
    assert speed[axis] <= limit * (1 + 1e-12)                        # … and never passes it
    body_acc = np.column_stack([c * acc[:, 0] + s * acc[:, 1], -s * acc[:, 0] + c * acc[:, 1]])
    assert np.abs(body_acc[:, 0]).max() <= 0.3 + 1e-12
    assert np.abs(body_acc[:, 1]).max() <= 0.12 + 1e-12


def test_dp_heading_goes_the_short_way_round():
    S = _dp_state(omega=0.5)
    start, goal = math.radians(170.0), math.radians(-170.0)
    S[3, K.C_X] = start
    headings = []
    for _ in range(2000):
        S[:4, K.C_TARGET] = (0.0, 0.0, 0.0, S[3, K.C_X] + wrap_pi(goal - S[3, K.C_X]))
        _step(S)
        headings.append(S[3, K.C_X])
    h = np.degrees(np.array(headings))
    assert np.all(np.abs(h) >= 169.0)            # never swings back through 0°
    assert abs(wrap_pi(headings[-1] - goal)) < math.radians(0.01)
    assert np.all(S[3, K.C_X + 1] <= math.radians(60) + 1e-12)


def test_waiting_freezes_when_the_vehicle_lags_and_restarts_when_it_catches_up():
    S = _dp_state(omega=0.5)
    # vehicle stuck at the origin: the north reference runs ahead until the lag passes t_stop = 1 m
    vel, _ = _run(S, (10.0, 0.0, 0.0, 0.0), 400, wait=True, eta=(0.0, 0.0, 0.0, 0.0))
    assert S[0, K.C_WAITING] == 1.0
    assert 1.0 <= S[0, K.C_X] <= 1.0 + 0.02        # frozen just past t_stop
    assert S[0, K.C_X + 1] == 0.0 and S[0, K.C_X + 2] == 0.0
    assert S[1:4, K.C_WAITING].sum() == 0.0          # the other DOFs are not waiting
    frozen_at = S[0, K.C_X]
    _run(S, (10.0, 0.0, 0.0, 0.0), 100, wait=True, eta=(0.5, 0.0, 0.0, 0.0))   # lag 0.5 m > t_start
    assert S[0, K.C_WAITING] == 1.0 and S[0, K.C_X] == frozen_at
    _run(S, (10.0, 0.0, 0.0, 0.0), 1, wait=True, eta=(frozen_at - 0.2, 0.0, 0.0, 0.0),
         nu=(0.2, 0.0, 0.0, 0.0))                                                     # lag 0.2 < 0.3
    assert S[0, K.C_WAITING] == 0.0
    assert S[0, K.C_X + 1] > 0.0                      # restarted with the vehicle's own velocity


def test_waiting_ignores_a_vehicle_ahead_of_its_reference():
    S = _dp_state(omega=0.5)
    _run(S, (10.0, 0.0, 0.0, 0.0), 400, wait=True, eta=(9.0, 0.0, 0.0, 0.0))
    assert S[0, K.C_WAITING] == 0.0


def test_waiting_keeps_a_pushed_back_vehicle_within_t_stop():
    S = _dp_state(omega=0.5)
    _run(S, (10.0, 0.0, 0.0, 0.0), 400, wait=True, eta=(0.0, 0.0, 0.0, 0.0))
    _run(S, (10.0, 0.0, 0.0, 0.0), 10, wait=True, eta=(-3.0, 0.0, 0.0, 0.0))   # current pushes it back
    assert S[0, K.C_X] == pytest.approx(-3.0 + 1.0)
    assert S[0, K.C_WAITING] == 1.0


def test_wrap_pi():
    assert wrap_pi(math.pi) == pytest.approx(math.pi)
    assert wrap_pi(-math.pi) == pytest.approx(math.pi)
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_pi(-7.0) == pytest.approx(-7.0 + 2 * math.pi)
