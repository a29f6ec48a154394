"""Axis state of the joystick mode: reference model (3.10) with saturation, capture after the stop."""

import math

import pytest

from core.modes.joystick_axes import CAPTURE_TIMEOUT_S, RELEASE_DEBOUNCE_S, STOP_LINEAR_M_S, STOP_YAW_RAD_S, Axes

H = 0.02


def axes(omega=1.0, zeta=1.0) -> Axes:
    a = Axes()
    a.configure((omega,) * 4, (zeta,) * 4, H)
    return a


def run(a: Axes, i, target, seconds, measured=0.0, hold=True, t0=0.0, lim=(-1.0, 1.0, 10.0)):
    """Step axis i for ``seconds``; returns (time of the first capture or None, end time)."""
    t, captured = t0, None
    for _ in range(round(seconds / H)):
        m = measured(a) if callable(measured) else measured
        if a.step(i, target, lim[0], lim[1], lim[2], m, hold, t) and captured is None:
            captured = t
        t += H
    return captured, t


def test_flying_axis_converges_to_the_stick_speed_and_never_holds():
    a = axes()
    captured, _ = run(a, 0, 0.4, 15.0)
    assert captured is None and not a.held[0]
    assert a.refs[0].v == pytest.approx(0.4, abs=1e-4)


def test_released_axis_captures_only_once_stopped():
    a = axes()
    run(a, 0, 0.4, 15.0)
    # the vehicle follows the reference exactly: capture when both are below the stop speed
    captured, _ = run(a, 0, None, 20.0, measured=lambda ax: ax.refs[0].v, t0=15.0)
    assert captured is not None and a.held[0]
    assert a.refs[0].v == 0.0
    # the reference was still moving just before: the capture did not happen at the release
    assert captured > 15.0 + 3.0


def test_capture_waits_for_a_lagging_vehicle_then_times_out():
    a = axes()
    run(a, 1, 0.3, 10.0)
    captured, _ = run(a, 1, None, 30.0, measured=0.1, t0=10.0)     # pushed: never below 2 × stop
    assert captured is not None
    ref_stopped = 10.0 + 6.0          # (1 + ωt) e^(−ωt) · 0.3 < 0.02 after ≈ 5 s at ω = 1
    assert ref_stopped < captured <= ref_stopped + CAPTURE_TIMEOUT_S + 2.0


def test_hold_off_never_captures_and_a_held_axis_is_released_when_hold_goes_off():
    a = axes()
    assert run(a, 2, None, 5.0, hold=False)[0] is None and not a.held[2]
    assert run(a, 2, None, RELEASE_DEBOUNCE_S + 0.1, hold=True, t0=5.0)[0] is not None and a.held[2]
    a.step(2, None, -1.0, 1.0, 10.0, 0.0, False, 6.0)
    assert not a.held[2]


def test_stick_out_of_deadband_releases_a_hold():
    a = axes()
    run(a, 3, None, RELEASE_DEBOUNCE_S + 0.1)
    assert a.held[3]
    a.step(3, 0.5, -1.0, 1.0, 10.0, 0.0, True, 1.0)
    assert not a.held[3] and a.refs[3].v > 0.0


def test_reference_respects_speed_and_acceleration_limits():
    a = axes(omega=5.0)
    worst_a = 0.0
    t = 0.0
    for _ in range(500):
        a.step(0, 2.0, -0.55, 1.03, 0.3, 0.0, True, t)
        worst_a = max(worst_a, abs(a.refs[0].a))
        assert -0.55 <= a.refs[0].v <= 1.03
        t += H
    assert worst_a <= 0.3 + 1e-12
    assert a.refs[0].v == pytest.approx(1.03)


def test_stop_thresholds_are_small():
    assert STOP_LINEAR_M_S <= 0.02 and STOP_YAW_RAD_S <= math.radians(1.0)


def test_a_short_blip_of_released_stick_neither_captures_nor_restarts_the_axis():
    # a jittery stream: the stick reads centred for 0.2 s early in an acceleration
    a = axes()
    run(a, 0, 0.4, 0.3)
    v = a.refs[0].v
    assert 0.0 < v < STOP_LINEAR_M_S                       # still slow: a capture would be allowed by speed
    captured, t = run(a, 0, None, 0.2, t0=0.3)
    assert captured is None and not a.held[0]
    run(a, 0, 0.4, 3.0, t0=t)
    assert a.refs[0].v > 0.1                               # it kept accelerating instead of starting over
