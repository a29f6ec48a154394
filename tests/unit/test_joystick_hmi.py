"""The Joystick tab's pure parts: pad buttons → stick values, and the 3D click ray → cylinder centre."""

import pytest

from hmi.tabs import TAB_MODULES
from hmi.tabs.joystick import HOLD_TIMEOUT_S, PAD, pad_axes, ray_to_depth


def held(*labels, at=10.0):
    """(pressed, last hold time) per pad button, the named ones held."""
    return [label in labels for label, *_ in PAD], [at if label in labels else -1e9 for label, *_ in PAD]


def test_no_button_no_stick():
    assert pad_axes(*held(), 10.0, 0.6) == [0.0, 0.0, 0.0, 0.0]


def test_each_button_deflects_its_axis_with_its_sign():
    assert pad_axes(*held("Forward"), 10.0, 0.6) == [0.6, 0.0, 0.0, 0.0]
    assert pad_axes(*held("Port", "Up", "Yaw stbd"), 10.0, 0.5) == [0.0, -0.5, -0.5, 0.5]


def test_opposite_buttons_cancel_and_full_deflection_is_clipped():
    assert pad_axes(*held("Forward", "Back"), 10.0, 1.0) == [0.0, 0.0, 0.0, 0.0]


def test_sparse_hold_messages_keep_the_button_pressed_until_the_click():
    pressed, at = held("Forward")
    assert pad_axes(pressed, at, 10.0 + 0.7, 0.6)[0] == 0.6         # a slow browser: 0.7 s between holds
    pressed[0] = False                                             # the click at pointer-up
    assert pad_axes(pressed, at, 10.0 + 0.01, 0.6)[0] == 0.0


def test_a_button_whose_hold_messages_stop_without_a_click_is_released():
    pressed, at = held("Forward")
    assert pad_axes(pressed, at, 10.0 + HOLD_TIMEOUT_S * 1.01, 0.6)[0] == 0.0


def test_click_ray_meets_the_depth_plane():
    # camera 6 m above the vehicle's 10 m depth plane, looking down and north at 45°
    assert ray_to_depth((0.0, 0.0, 4.0), (0.7071, 0.0, 0.7071), 10.0) == pytest.approx((6.0, 0.0), abs=1e-3)


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 0.7, -0.7)])
def test_rays_that_never_reach_the_plane_give_nothing(direction):
    assert ray_to_depth((0.0, 0.0, 4.0), direction, 10.0) is None


def test_the_tab_is_registered():
    assert "hmi.tabs.joystick" in TAB_MODULES
