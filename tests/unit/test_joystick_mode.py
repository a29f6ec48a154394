"""The joystick mode in core's loop with the twin (lock-step): commands, refusals, dead-man, holds, frames."""

import json
import math

import pytest

from core.scenarios.harness import Harness, ScenarioError
from core.scenarios.joystick import Pilot

H = 0.02


def reply(p: Pilot, name: str, payload) -> dict:
    """Submit one command, step once, return core's answer."""
    out = []
    text = payload if isinstance(payload, str) else json.dumps(payload)
    p.h.core.submit(name, text, source="query", reply=lambda m, ok: out.append(m))
    if not out:
        p.h.step()
    return out[0]


@pytest.fixture
def pilot() -> Pilot:
    p = Pilot()
    p.fly({}, 1.0)
    return p


# --- entry -----------------------------------------------------------------------------------------
def test_joystick_mode_needs_arming():
    h = Harness()
    with pytest.raises(ScenarioError, match="arm first"):
        h.command("mode", {"mode": "joystick"})


def test_stick_stream_is_refused_outside_joystick_mode():
    h = Harness()
    h.command("arm")
    h.command("mode", {"mode": "dp"})
    out = []
    h.core.submit("joystick", '{"surge": 1}', reply=lambda m, ok: out.append(m))
    h.step()
    assert out[0]["ok"] is False and out[0]["error"] == "wrong_mode"


# --- malformed samples ---------------------------------------------------------------------------------
MALFORMED = [
    ('{"surge": 1.5}', "out_of_range", "surge"),
    ('{"yaw": -1.0001}', "out_of_range", "yaw"),
    ('{"surge": NaN}', "bad_json", "$"),
    ('{"heave": -Infinity}', "bad_json", "$"),
    ('{"surge": 1.0, "frame": "xyz"}', "type", "frame"),
    ('{"surge": 1.0, "frame": 3}', "type", "frame"),
    ('{"surge": 1.0, "boost": true}', "unknown_field", "boost"),
    ('{"surge": "1"}', "type", "surge"),
    ('{"surge": true}', "type", "surge"),
    ('{"surge": null}', "type", "surge"),
    ('{"surge": 1.0, "gain": 1.5}', "out_of_range", "gain"),
    ('{"surge": 1.0, "gain": 0}', "out_of_range", "gain"),
    ('{"surge": 1.0, "hold_depth": "yes"}', "type", "hold_depth"),
    ('{"surge": 1.0, "source": ""}', "out_of_range", "source"),
    ('[1, 0, 0, 0]', "type", "$"),
    ('{"surge": 1', "bad_json", "$"),
]


@pytest.mark.parametrize("payload,error,field", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_sample_is_refused_and_changes_nothing(pilot, payload, error, field):
    mode = pilot.mode
    before = (mode.sticks, mode.last_input_t, mode.source, mode.frame, mode.gain)
    out = reply(pilot, "joystick", payload)
    assert out["ok"] is False and out["error"] == error and out["field"] == field and out["reason"]
    assert (mode.sticks, mode.last_input_t, mode.source, mode.frame, mode.gain) == before


def test_a_stream_of_malformed_samples_moves_nothing_and_trips_the_dead_man(pilot):
    start = pilot.h.recorder.arrays()["eta"][-1]
    i0, i1 = pilot.fly('{"surge": 1.0, "frame": "sideways"}', 2.0)
    a = pilot.h.recorder.arrays()
    assert pilot.refused == (i1 - i0) // 2
    assert max(abs(x - y) for x, y in zip(a["eta"][-1][:3], start[:3])) < 0.01
    assert pilot.h.core.supervisor.mode == "dp"


# --- dead-man ------------------------------------------------------------------------------------------
def test_dead_man_fires_with_no_command_at_all():
    p = Pilot()
    t_entry = p.h.t
    while p.h.core.supervisor.mode == "joystick":
        p.h.step()
        assert p.h.t < 5.0
    t_dp = p.h.recorder.rows["t"][-1]
    assert 1.0 <= t_dp - t_entry <= 1.0 + 2 * H
    assert any("dead-man" in a for a in p.h.core.alarms)


def test_dead_man_switches_to_dp_within_its_time_and_dp_holds_there(pilot):
    pilot.fly({"surge": 0.8}, 10.0)
    t_last = pilot.last_sent_t
    i0, _ = pilot.quiet(3.0)
    rows = pilot.h.recorder.rows
    t_dp = next(t for t, m in zip(rows["t"][i0:], rows["mode"][i0:]) if m == "dp")
    assert t_dp - t_last <= 1.0 + 2 * H
    sp = pilot.h.core.supervisor.modes["dp"].setpoint
    eta_dp = rows["eta"][rows["t"].index(t_dp)]
    assert math.hypot(sp[0] - eta_dp[0], sp[1] - eta_dp[1]) < 0.02      # held where it was at the trip
    assert pilot.mode.trips == 1


def test_stale_input_centres_the_sticks_before_the_dead_man(pilot):
    pilot.fly({"surge": 0.8}, 8.0)
    u_ref = pilot.mode._out["nu_ref"][0]
    pilot.quiet(0.5)                                   # stale (0.3 s) but not dead (1 s)
    assert pilot.h.core.supervisor.mode == "joystick"
    assert pilot.mode._out["nu_ref"][0] < u_ref        # the reference is coming down, not driving on


def test_param_constraint_stale_below_deadman():
    h = Harness()
    out = []
    h.core.submit("param", json.dumps({"values": {"joystick.stale_s": 2.0, "joystick.deadman_s": 1.5}}),
                  reply=lambda m, ok: out.append(m))
    h.step()
    assert out[0]["ok"] is False and out[0]["field"] == "joystick.stale_s"


# --- one source at a time ---------------------------------------------------------------------------------
def test_second_source_is_refused_while_the_first_flies_then_may_take_over(pilot):
    pilot.fly({"surge": 0.5, "source": "pad"}, 1.0)
    out = reply(pilot, "joystick", {"sway": 1.0, "source": "hmi:1"})
    assert out["ok"] is False and out["error"] == "busy" and "pad is flying" in out["reason"]
    pilot.quiet(0.4)                                   # pad quiet longer than stale_s
    assert reply(pilot, "joystick", {"source": "hmi:1"})["ok"]
    assert pilot.mode.source == "hmi:1"


# --- holds, gain, deadband ---------------------------------------------------------------------------------
def test_released_axes_are_position_dofs_and_moved_ones_velocity(pilot):
    pilot.fly({"surge": 0.6}, 5.0)
    control = pilot.h.core.supervisor.current.step(pilot.h.core.ctx, pilot.h.core.last_measurement).control
    assert control == ("velocity", "velocity", "position", "position")   # sway corrected inside the velocity
    pilot.fly({}, 15.0)
    assert pilot.mode.flight.axes.held == [True, True, True, True]
    assert pilot.h.recorder.rows["mode"][-1] == "joystick"


def test_depth_hold_off_leaves_heave_a_velocity_dof(pilot):
    pilot.fly({"hold_depth": False}, 3.0)
    r = pilot.mode.flight.step(pilot.h.core.ctx, pilot.h.core.last_measurement, pilot.mode._s, [0.0] * 4, 0.5,
                               (True, False, True))[0]
    assert r.control[2] == "velocity" and r.nu_d[2] == 0.0
    assert not pilot.mode.flight.axes.held[2]


def test_gain_in_the_sample_scales_the_speed(pilot):
    pilot.fly({"surge": 1.0, "gain": 0.2}, 12.0)
    assert pilot.mode._out["nu_ref"][0] == pytest.approx(0.2 * 1.03, abs=1e-3)
    pilot.fly({"surge": -1.0, "gain": 0.2}, 15.0)
    assert pilot.mode._out["nu_ref"][0] == pytest.approx(-0.2 * 0.55, abs=1e-3)   # backward limit


def test_stick_inside_the_deadband_does_not_drive(pilot):
    start = pilot.h.recorder.arrays()["eta"][-1]
    pilot.fly({"surge": 0.04, "sway": -0.04, "heave": 0.04, "yaw": 0.04}, 10.0)
    end = pilot.h.recorder.arrays()["eta"][-1]
    assert math.hypot(end[0] - start[0], end[1] - start[1]) < 0.01
    assert pilot.mode.flight.axes.held == [True, True, True, True]


def test_heave_stick_stops_at_the_minimum_depth():
    p = Pilot()
    p.h.command("param", {"name": "joystick.min_depth_m", "value": 9.0})
    p.fly({"heave": -1.0, "gain": 1.0}, 30.0)
    assert 8.7 < p.h.recorder.rows["eta"][-1][2] < 9.3


# --- frames and the cylinder centre ------------------------------------------------------------------------
def test_cylinder_frame_without_a_centre_uses_the_look_at_point(pilot):
    out = reply(pilot, "joystick", {"frame": "cylinder"})
    assert out["ok"]
    eta = pilot.h.recorder.rows["eta"][-1]
    c = pilot.mode.flight.centre
    assert math.hypot(c[0] - eta[0], c[1] - eta[1]) == pytest.approx(5.0, abs=0.01)
    assert math.atan2(c[1] - eta[1], c[0] - eta[0]) == pytest.approx(eta[5], abs=1e-3)


@pytest.mark.parametrize("payload,field", [
    ({"north": 1.0}, "east"),
    ({"range_m": 5.0, "north": 1.0}, "range_m"),
    ({"range_m": 0.5}, "range_m"),
    ({"range_m": 500.0}, "range_m"),
    ({"north": 0.2, "east": 0.1}, "north"),           # inside the minimum radius
    ({"north": 400.0, "east": 0.0}, "north"),         # beyond max_distance_m
    ({"range_m": 5.0, "radius_m": 0.1}, "radius_m"),
    ({}, "$"),                                        # no centre yet
    ({"north": float("nan"), "east": 1.0}, "$"),     # NaN is not JSON
])
def test_bad_cylinder_centres_are_refused(pilot, payload, field):
    out = reply(pilot, "cylinder", json.dumps(payload))
    assert out["ok"] is False and out["field"] == field
    assert pilot.mode.flight.centre is None


def test_cylinder_centre_is_accepted_in_any_mode():
    h = Harness()
    h.command("cylinder", {"north": 10.0, "east": 0.0, "radius_m": 4.0})
    joy = h.core.supervisor.modes["joystick"]
    assert joy.flight.centre == (10.0, 0.0) and joy.flight.radius_request == 4.0


def test_cylinder_radius_request_moves_the_vehicle_to_that_radius(pilot):
    reply(pilot, "cylinder", {"range_m": 5.0, "radius_m": 4.0})
    pilot.fly({"frame": "cylinder"}, 40.0)
    eta = pilot.h.recorder.rows["eta"][-1]
    c = pilot.mode.flight.centre
    assert math.hypot(eta[0] - c[0], eta[1] - c[1]) == pytest.approx(4.0, abs=0.05)


def test_yaw_stick_is_ignored_in_the_cylinder_frame(pilot):
    pilot.fly({"frame": "cylinder", "yaw": 1.0}, 10.0)
    st = pilot.h.core.supervisor.current.status()["joystick"]
    assert abs(st["cylinder"]["bearing_error_deg"]) < 0.5


def test_frame_change_is_bumpless(pilot):
    pilot.fly({"surge": 0.8}, 10.0)
    u_before = pilot.h.recorder.rows["nu"][-1][0]
    pilot.fly({"surge": 0.8, "frame": "ned"}, 0.1)
    # the NED axes start from the vehicle's velocity: no jump in the reference
    assert pilot.mode._out["nu_ref"][0] == pytest.approx(u_before, abs=0.02)


def test_status_reports_the_stream(pilot):
    pilot.fly({"sway": 0.3, "source": "pad"}, 0.5)
    st = pilot.h.core.supervisor.current.status()["joystick"]
    assert st["frame"] == "body" and st["source"] == "pad" and st["sticks"] == [0.0, 0.3, 0.0, 0.0]
    assert st["input_age_s"] <= 0.04 and st["holds"] == {"position": True, "depth": True, "heading": True}
