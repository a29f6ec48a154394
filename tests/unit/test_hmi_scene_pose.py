"""The 3D view's pose updates: a vehicle holding station sends the browsers nothing where nothing visible
moved (sub-millimetre jitter), and every visible move still goes out. A real viser server on 127.0.0.1 (no
browser); the messages counted are the ones viser queues for its websocket."""

import math

import pytest
import viser

from conftest import free_port
from hmi.scene import VehicleScene, shown_eta


@pytest.fixture
def scene_and_sent():
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    scene = VehicleScene(srv)
    sent: list = []
    queue = srv.scene._queue_scene_message

    def counting(message):
        sent.append(type(message).__name__)
        queue(message)

    srv.scene._queue_scene_message = counting
    yield scene, sent
    srv.stop()


def state(eta, eta_d=(0.0, 0.0, 5.0, 0.0), setpoint=None):
    return {"eta": list(eta), "eta_d": list(eta_d), "guidance": {"setpoint": setpoint}}


SETPOINT = {"north": 0.0, "east": 0.0, "down": 5.0, "heading_deg": 0.0}


def test_station_keeping_jitter_sends_nothing_and_a_visible_move_does(scene_and_sent):
    scene, sent = scene_and_sent
    base = (1.0, 2.0, 5.0, 0.01, -0.02, 0.5)
    scene.update_pose(state(base, setpoint=SETPOINT))
    sent.clear()
    for k in range(100):                        # 100 states of DP hold: ±0.3 mm, ±0.2 mrad
        jitter = 3e-4 * math.sin(k)
        eta = tuple(x + jitter for x in base[:3]) + tuple(x + 0.6 * jitter for x in base[3:])
        scene.update_pose(state(eta, setpoint=SETPOINT))
    assert sent == [], f"{len(sent)} messages for jitter under a millimetre: {sorted(set(sent))}"

    scene.update_pose(state((1.005,) + base[1:], setpoint=SETPOINT))          # 5 mm north
    assert "SetPositionMessage" in sent
    sent.clear()
    scene.update_pose(state(base[:5] + (0.52,), setpoint=SETPOINT))           # heading 1.1° on
    assert "SetOrientationMessage" in sent


def test_shown_eta_is_the_pose_to_a_millimetre_and_a_milliradian():
    eta = (12.34567, -0.00049, 7.9996, 0.12345, -0.00051, 3.14159)
    assert shown_eta(eta) == (12.346, -0.0, 8.0, 0.123, -0.001, 3.142)
    assert all(abs(a - b) <= 5e-4 + 1e-12 for a, b in zip(shown_eta(eta), eta))
