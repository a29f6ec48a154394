"""The joystick scenarios with the issue's numbers (issue 6, "Done when")."""

import pytest

from core import scenarios


@pytest.fixture(scope="module")
def body():
    return scenarios.run("joy-body")


@pytest.fixture(scope="module")
def ned():
    return scenarios.run("joy-ned")


@pytest.fixture(scope="module")
def cylinder():
    return scenarios.run("joy-cylinder")


def test_body_frame_moves_along_the_body_axes(body):
    legs = body["metrics"]["legs"]
    assert body["success"]
    assert legs["surge"]["along_m"] > 5.0 and legs["surge"]["across_max_m"] < 0.1
    assert legs["sway"]["along_m"] > 2.0 and legs["sway"]["across_max_m"] < 0.1
    assert legs["heave"]["down_change_m"] > 1.0 and legs["heave"]["horizontal_max_m"] < 0.1
    assert all(abs(leg["heading_change_deg"]) < 1.0 for leg in legs.values())
    # the stick's speed: 0.8 shaped (deadband 0.05, expo 0.3) ≈ 0.70 × gain 0.5 × Table 4.1
    assert legs["surge"]["speed_m_s"] == pytest.approx(0.70 * 0.5 * 1.03, rel=0.02)
    assert legs["sway"]["speed_m_s"] == pytest.approx(0.70 * 0.5 * 0.5, rel=0.02)


def test_released_sticks_hold_position(body, ned, cylinder):
    for r in (body, ned, cylinder):
        hold = r["metrics"]["hold"]
        assert hold["window_s"] == 60.0
        assert hold["drift_max_m"] < 0.2 and hold["depth_drift_max_m"] < 0.05 and hold["heading_drift_max_deg"] < 1.0


def test_ned_frame_moves_north_whatever_the_heading(ned):
    north = ned["metrics"]["north_leg"]
    assert ned["success"]
    assert north["along_m"] > 3.0 and north["across_max_m"] < 0.1
    assert abs(north["heading_change_deg"]) > 90.0                  # it turned while going north
    assert north["course_error_max_deg"] < 10.0
    assert ned["metrics"]["east_leg"]["across_max_m"] < 0.1


def test_cylinder_circles_the_centre(cylinder):
    m = cylinder["metrics"]
    assert cylinder["success"]
    assert m["radius_m"] == 5.0 and m["radius_error_max_m"] < 0.2
    assert m["heading_error_max_deg"] < 5.0
    assert m["tangential_speed_m_s"] == pytest.approx(0.2, abs=0.005)
    assert m["swept_deg"] >= 360.0
    change = m["radius_change"]
    assert change["radius_after_m"] < 4.5 and change["radius_error_max_m"] < 0.2


def test_stopping_the_stream_leaves_dp_hold_with_an_alarm():
    r = scenarios.run("joy-deadman")
    m = r["metrics"]
    assert r["success"]
    assert m["delay_s"] <= 1.5 and m["mode_after"] == "dp" and m["alarm_raised"]
    assert m["surge_at_trip_m_s"] < m["surge_at_last_sample_m_s"]   # it was not driving on the old stick
    assert m["dp_error_after_40_s_m"] < 0.2


def test_malformed_samples_move_nothing():
    r = scenarios.run("joy-malformed")
    m = r["metrics"]
    assert r["success"]
    assert m["malformed_refused"] == m["malformed_sent"] > 0
    assert m["max_displacement_m"] < 0.01
    assert {"bad_json", "out_of_range", "type", "unknown_field"} <= set(m["error_codes"])
    assert m["only_malformed_dp_after_s"] <= 1.5


def test_scenarios_are_deterministic(body):
    assert scenarios.run("joy-body")["metrics"] == body["metrics"]
