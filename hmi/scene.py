"""The shared 3D scene: the vehicle, its desired pose as a ghost, trail, thrust jets, path, seabed.

The scene is in NED with the up direction set to −z, so core's η goes in unchanged and the mesh,
built in the body frame (x forward, y starboard, z down), needs no conversion.

The vehicle's own parts — its mesh, the ghost's mesh, the thrust jets at its thrusters — come from
core's vehicle description (``hmi.vehicle``) and are built again by :meth:`VehicleScene.set_vehicle`
when core describes another vehicle; until the first description arrives the scene has none of them.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import viser

TRAIL_POINTS = 900
JET_SCALE_M_PER_N = 0.01         # a 100 N thrust draws a 1 m jet


# What the 3D view can show: 1 mm and 1 mrad (0.06°) are under a pixel at the views' distances. The pose is
# rounded to them before it goes to the browsers, so a vehicle holding station — most of a dive — sends no
# update where nothing visible moved (viser sends a pose only when it changed), and a browser without a GPU
# does not redraw its scene 30 times a second for sub-millimetre jitter.
SHOWN_POSITION_DECIMALS = 3
SHOWN_ANGLE_DECIMALS = 3


def shown_eta(eta) -> tuple[float, ...]:
    """η as the 3D view shows it: positions to 1 mm, angles to 1 mrad."""
    return (round(eta[0], SHOWN_POSITION_DECIMALS), round(eta[1], SHOWN_POSITION_DECIMALS),
            round(eta[2], SHOWN_POSITION_DECIMALS), round(eta[3], SHOWN_ANGLE_DECIMALS),
            round(eta[4], SHOWN_ANGLE_DECIMALS), round(eta[5], SHOWN_ANGLE_DECIMALS))


def quat_wxyz(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion of the ZYX Euler angles (Fossen 2.2.2), as viser wants it."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


class VehicleScene:
    def __init__(self, server: viser.ViserServer, seabed_depth: float = 30.0):
        self.server = server
        self.vehicle = None
        sc = server.scene
        sc.set_up_direction("-z")
        # viser's default lights without their shadow maps: in a browser without a GPU (software WebGL)
        # the shadow passes made each frame ≈ 2× as costly (a page's GPU process 49 → 30 % of a core),
        # and at depth there is no sun to cast one — the depth line shows the height above the seabed
        sc.configure_default_lights(enabled=True, cast_shadow=False)
        sc.add_light_hemisphere("/light/sky", sky_color=(200, 220, 255), ground_color=(20, 40, 60), intensity=1.2)
        sc.add_light_directional("/light/sun", intensity=1.5, position=(0.0, 0.0, -50.0))
        self.surface = sc.add_grid("/world/surface", width=200.0, height=200.0, plane="xy", position=(0.0, 0.0, 0.0),
                                   cell_color=(120, 170, 220), section_color=(60, 120, 200), cell_size=5.0,
                                   section_size=25.0)
        self.seabed = sc.add_grid("/world/seabed", width=200.0, height=200.0, plane="xy",
                                  position=(0.0, 0.0, seabed_depth), cell_color=(150, 130, 100),
                                  section_color=(110, 90, 60), cell_size=1.0, section_size=10.0)
        sc.add_label("/world/north", "N ↑", position=(12.0, 0.0, 0.0))
        self.body = sc.add_frame("/vehicle", show_axes=False)
        self.mesh = self.ghost_mesh = None
        self.ghost = sc.add_frame("/ghost", show_axes=False)
        self.setpoint = sc.add_frame("/setpoint", axes_length=0.8, axes_radius=0.03, origin_radius=0.06)
        self.depth_line = sc.add_line_segments("/vehicle_depth", np.zeros((1, 2, 3)), colors=(255, 200, 0),
                                               thickness=1.5, thickness_units="screen")
        self.depth_label = sc.add_label("/vehicle/depth_label", "", position=(0.0, 0.0, -0.9))
        self.trail = sc.add_line_segments("/trail", np.zeros((1, 2, 3)), colors=(0, 200, 255), thickness=2.0,
                                          thickness_units="screen")
        self.jets = None
        self._thr_pos = self._thr_dir = np.zeros((0, 3))
        self.path = sc.add_line_segments("/path", np.zeros((1, 2, 3)), colors=(255, 120, 0), thickness=2.5,
                                         thickness_units="screen", visible=False)
        self.window = sc.add_line_segments("/avoidance/window", np.zeros((4, 2, 3)), colors=(230, 160, 0),
                                           thickness=2.0, thickness_units="screen", visible=False)
        self.obstacles = None
        self.map_version = None
        self.map_source = None
        self.obstacle_cells = 0
        self._trail: deque = deque(maxlen=TRAIL_POINTS)
        self._last_trail_point = None

    # --- the vehicle core describes (HMI update thread) -------------------------------------------
    def set_vehicle(self, vehicle) -> None:
        """Build (or build again) the vehicle's mesh, the ghost's and one thrust jet per thruster."""
        sc = self.server.scene
        for handle in (self.mesh, self.ghost_mesh, self.jets):
            if handle is not None:
                handle.remove()
        self.mesh = sc.add_glb("/vehicle/mesh", vehicle.mesh_glb)
        self.ghost_mesh = sc.add_glb("/ghost/mesh", vehicle.ghost_glb)
        n = len(vehicle.thrusters)
        self._thr_pos = np.array([t.position for t in vehicle.thrusters], dtype=float)
        self._thr_dir = np.array([t.direction for t in vehicle.thrusters], dtype=float)
        self.jets = sc.add_line_segments("/vehicle/jets", np.zeros((n, 2, 3)), colors=np.zeros((n, 2, 3), np.uint8),
                                         thickness=4.0, thickness_units="screen")
        self.vehicle = vehicle

    # --- updates (HMI update thread) -------------------------------------------------------------
    def update_pose(self, s: dict) -> None:
        eta, eta_d = shown_eta(s["eta"]), s["eta_d"]
        eta_d = (round(eta_d[0], SHOWN_POSITION_DECIMALS), round(eta_d[1], SHOWN_POSITION_DECIMALS),
                 round(eta_d[2], SHOWN_POSITION_DECIMALS), round(eta_d[3], SHOWN_ANGLE_DECIMALS))
        self.body.position = (eta[0], eta[1], eta[2])
        self.body.wxyz = quat_wxyz(eta[3], eta[4], eta[5])
        self.ghost.position = (eta_d[0], eta_d[1], eta_d[2])
        self.ghost.wxyz = quat_wxyz(0.0, 0.0, eta_d[3])
        sp = s.get("guidance", {}).get("setpoint")
        if sp:
            self.setpoint.visible = True
            self.setpoint.position = (sp["north"], sp["east"], sp["down"])
            self.setpoint.wxyz = quat_wxyz(0.0, 0.0, math.radians(sp["heading_deg"]))
        else:
            self.setpoint.visible = False
        self.depth_line.points = np.array([[[eta[0], eta[1], eta[2]], [eta[0], eta[1], 0.0]]])
        p = (eta[0], eta[1], eta[2])
        if self._last_trail_point is None or sum((a - b) ** 2 for a, b in zip(p, self._last_trail_point)) > 0.01:
            self._trail.append(p)
            self._last_trail_point = p

    def update_slow(self, s: dict) -> None:
        """Things that need not move at 30 Hz: the trail, thrust jets, depth label."""
        if len(self._trail) >= 2:
            pts = np.array(self._trail)
            self.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)
        thrust = np.asarray(s["thrust"], dtype=float)
        self.depth_label.text = f"{s['eta'][2]:.1f} m"
        if self.jets is None or thrust.shape != (len(self._thr_pos),):
            return                     # no description yet, or state from a core about to describe another vehicle
        start = self._thr_pos
        end = start - self._thr_dir * (thrust * JET_SCALE_M_PER_N)[:, None]      # the jet leaves backwards
        self.jets.points = np.stack([start, end], axis=1)
        colors = np.where(thrust[:, None] >= 0, np.array([[40, 220, 90]]), np.array([[230, 60, 60]])).astype(np.uint8)
        self.jets.colors = np.repeat(colors[:, None, :], 2, axis=1)

    def clear_trail(self) -> None:
        self._trail.clear()
        self._last_trail_point = None

    def set_path(self, points: np.ndarray | None, color=(255, 120, 0)) -> None:
        """Draw a path (N × 3 NED points) or hide it; modes with waypoints call this."""
        if points is None or len(points) < 2:
            self.path.visible = False
            return
        pts = np.asarray(points, dtype=float)
        self.path.points = np.stack([pts[:-1], pts[1:]], axis=1)
        self.path.colors = color
        self.path.visible = True


    def set_obstacles(self, doc: dict | None, depth: float) -> None:
        """Occupied cells of core's certainty grid as 2 m tall blocks at ``depth``, darker = more certain."""
        import trimesh

        if self.obstacles is not None:
            self.obstacles.remove()
            self.obstacles = None
        self.map_version = None if doc is None else doc["version"]
        self.map_source = None if doc is None else doc.get("source")
        self.obstacle_cells = 0 if doc is None else len(doc["nonzero"])
        if not doc or not doc["nonzero"]:
            return
        cell = doc["cell_size"]
        n0, e0 = doc["origin"]
        boxes = []
        for row, col, c in doc["nonzero"]:
            box = trimesh.creation.box((cell, cell, 2.0))
            box.apply_translation((n0 + (row + 0.5) * cell, e0 + (col + 0.5) * cell, depth))
            shade = int(200 - 15 * min(c, 10))
            box.visual.face_colors = (shade + 40, shade // 2, shade // 3, 255)
            boxes.append(box)
        self.obstacles = self.server.scene.add_mesh_trimesh("/avoidance/cells", trimesh.util.concatenate(boxes))

    def update_window(self, avoidance: dict | None, depth: float) -> None:
        """The VFH active window, outlined at the vehicle's depth (hidden when there is none)."""
        win = None if not avoidance else avoidance.get("window")
        if not win:
            self.window.visible = False
            return
        c = [(n, e, depth) for n, e in win["corners"]]
        self.window.points = np.array([[c[i], c[(i + 1) % 4]] for i in range(4)])
        self.window.visible = True


FREE_OFFSET = (-3.6, -3.6, -2.4)     # ≈ 5.6 m from the vehicle: Minerva (1.44 m long) fills a good part of the view
TOP_HEIGHT = 15.0
FOLLOW_MIN_MOVE = 0.02                # m: closer than this, the camera is left alone (no message)


def camera_preset(client: viser.ClientHandle, preset: str, eta) -> None:
    """Point this browser's camera: "free" (orbit, behind and above), "top" (north up), "chase"."""
    n, e, d, psi = shown_eta(eta)[0:3] + (round(eta[5], SHOWN_ANGLE_DECIMALS),)
    cam = client.camera
    if preset == "top":
        cam.up_direction = (1.0, 0.0, 0.0)        # north at the top of the screen
        cam.position = (n - 0.001, e, d - TOP_HEIGHT)
        cam.look_at = (n, e, d)
    elif preset == "chase":
        cam.up_direction = (0.0, 0.0, -1.0)
        cam.position = (n - 5.0 * math.cos(psi), e - 5.0 * math.sin(psi), d - 2.0)
        cam.look_at = (n + 2.0 * math.cos(psi), e + 2.0 * math.sin(psi), d)
    else:
        cam.up_direction = (0.0, 0.0, -1.0)
        cam.position = (n + FREE_OFFSET[0], e + FREE_OFFSET[1], d + FREE_OFFSET[2])
        cam.look_at = (n, e, d)


def follow(position, look_at, target, min_move: float = FOLLOW_MIN_MOVE):
    """The camera moved with the vehicle: (position, look_at) keeping the operator's orbit (the offset
    from the point looked at, as they left it), or None if the vehicle has not moved enough to matter."""
    shift = [t - l for t, l in zip(target, look_at)]
    if math.sqrt(sum(x * x for x in shift)) < min_move:
        return None
    return tuple(p + x for p, x in zip(position, shift)), tuple(float(t) for t in target)
