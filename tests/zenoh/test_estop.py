"""E-stop: thrusters to zero at once, latched (arm and DP refused) until ``reset``; then DP again."""

from __future__ import annotations

import math
import time

import pytest

from conftest import StateRecorder, state_after, wait_for

pytestmark = pytest.mark.zenoh

TURNING_RPM = 50.0
HOLD_RADIUS = 0.3        # m
HOLD_SPEED = 0.05        # m/s


@pytest.fixture(scope="module")
def core(module_core_factory):
    return module_core_factory(vehicle="minerva-thesis")


def _ok(reply: dict) -> dict:
    assert reply["ok"] is True, reply
    return reply


def _drive(rov) -> dict:
    """Armed in DP with a set-point 5 m north at 1 m: returns a state with thrusters turning."""
    _ok(rov.command("arm"))
    _ok(rov.command("mode", mode="dp"))
    eta = rov.state()["eta"]
    sp = _ok(rov.command("setpoint", north=eta[0] + 5.0, down=1.0))
    return wait_for(lambda: (lambda s: s if s["step"] >= sp["step"] and max(map(abs, s["rpm_cmd"])) > TURNING_RPM
                             else None)(rov.state()), 5.0, what=f"|rpm_cmd| > {TURNING_RPM} in DP")


def _assert_stopped(states: list[dict]) -> None:
    for s in states:
        assert s["rpm_cmd"] == [0.0] * len(s["thrusters"]), (s["step"], s["rpm_cmd"])
        assert s["thrust"] == [0.0] * len(s["thrusters"]) and s["power"] == [0.0] * len(s["thrusters"])
        assert s["armed"] is False and s["estop"] is True and s["mode"] == "idle", s["step"]
        assert "estop" in s["alarms"]


def test_estop_stops_thrusters_latches_until_reset(core):
    rov = core.client()
    rec = StateRecorder(rov)
    turning = _drive(rov)
    assert turning["armed"] and turning["mode"] == "dp"

    stop = _ok(rov.command("estop"))
    assert stop["detail"] == {"estop": True}
    # every state message from the e-stop's step on: all zero, disarmed, latched, idle
    # (state is published with congestion control DROP: a message may be missing, never late)
    after = rec.wait_count(stop["step"], 10)
    assert after[0]["step"] <= stop["step"] + 3
    _assert_stopped(after)
    before = [s for s in list(rec.messages) if s["step"] < stop["step"]]
    assert before and max(map(abs, before[-1]["rpm_cmd"])) > TURNING_RPM   # it was turning just before

    # latched: arm and DP refused, nothing changes
    arm = rov.command("arm")
    assert arm["ok"] is False and arm["error"] == "estop" and arm["field"] == "arm", arm
    dp = rov.command("mode", mode="dp")
    assert dp["ok"] is False and dp["error"] == "estop", dp
    _assert_stopped([state_after(rov, dp["step"] + 1)])
    arm = rov.command("arm")
    assert arm["ok"] is False, arm
    _assert_stopped(rec.wait_count(arm["step"] + 1, 3))

    # reset: not armed yet, alarm cleared
    reset = _ok(rov.command("reset"))
    assert reset["detail"]["was_latched"] is True
    st = state_after(rov, reset["step"] + 1)
    assert st["estop"] is False and st["armed"] is False and st["mode"] == "idle" and "estop" not in st["alarms"]
    assert st["rpm_cmd"] == [0.0] * len(st["thrusters"])

    # reset + arm + dp: holds again where it is
    _ok(rov.command("arm"))
    dp = _ok(rov.command("mode", mode="dp"))
    entry = rec.wait_count(dp["step"], 1)[0]
    sp = entry["guidance"]["setpoint"]
    hold = [sp["north"], sp["east"], sp["down"]]
    # DP holds where the vehicle was at the step that switched (exactly, if we got that message)
    late = entry["step"] - dp["step"]
    assert hold == pytest.approx(entry["eta"][:3], abs=1e-9 if late == 0 else 0.05 * late)
    t0 = time.monotonic()
    _, worst = _wait_holding(rec, dp["step"], hold, sp)
    print(f"\nafter reset+arm+dp: holding within {HOLD_RADIUS} m after {time.monotonic() - t0:.1f} s; "
          f"farthest from the hold point on the way: {worst:.2f} m")
    assert worst < 5.0


def _wait_holding(rec: StateRecorder, step: int, hold: list[float], sp: dict, timeout: float = 30.0):
    """Until the vehicle has stayed within HOLD_RADIUS of ``hold`` and below HOLD_SPEED for 1 s (50
    states), every state in DP, armed, thrusters commanded (not the e-stop's zeros), set-point
    unchanged. The time it takes
    depends on how fast the vehicle moved when DP took over (the reference starts from the
    vehicle's own velocity), hence a generous deadline; a vehicle already still settles at once."""
    deadline = time.monotonic() + timeout
    checked, run, worst = 0, 0, 0.0
    while True:
        states = rec.since(step)
        for s in states[checked:]:
            assert s["armed"] is True and s["estop"] is False and s["mode"] == "dp", s["step"]
            assert s["guidance"]["setpoint"] == sp
            assert any(x != 0.0 for x in s["rpm_cmd"]), f"step {s['step']}: DP is not driving the thrusters"
            off = math.dist(s["eta"][:3], hold)
            worst = max(worst, off)
            still = math.hypot(*s["nu"][:3]) < HOLD_SPEED
            run = run + 1 if off < HOLD_RADIUS and still else 0
            if run >= 50:
                return s, worst
        checked = len(states)
        assert time.monotonic() < deadline, f"not holding within {timeout} s (farthest {worst:.2f} m)"
        time.sleep(0.05)


def test_estop_as_put_stops_thrusters(core):
    """The e-stop of a client that cannot query (fire-and-forget put) works the same way."""
    rov = core.client()
    rov.command("reset")
    rec = StateRecorder(rov)
    _drive(rov)
    events: list[dict] = []
    rov.subscribe_events(events.append)
    rov.put_command("estop")
    ev = wait_for(lambda: next((e for e in list(events) if e.get("command") == "estop"), None), 5.0,
                  what="estop event")
    assert ev["ok"] is True and ev["source"] == "put"
    _assert_stopped(rec.wait_count(ev["step"], 5))
    _ok(rov.command("reset"))
