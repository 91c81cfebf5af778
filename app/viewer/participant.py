"""The participant's view: the task's cubes seen from the virtual head, the camera driven from Python.

Blinded by construction: this scene has its own ViserServer and reads only a frame's task state and
head pose, never its label or controller, so nothing its server sends can name a controller. The
blinded label and the countdown are drawn by the HTML page around the viewer
(static/participant.html), which also keeps the participant from moving the camera.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import viser

from app.geometry import DEFAULT_HEAD_ORIGIN
from app.runtime.frames import LiveFrame
from app.viewer.camera import aim_camera
from app.viewer.conversions import to_viser_points
from app.viewer.cubes import SentCubes, add_task_cubes, set_task_cubes
from app.viewer.server import loopback_server

# Vertical field of view (viser's fov is vertical): 100 degrees, about an HMD's (the Vive Pro Eye
# shows ~100-110 degrees per eye), so the cubes appear at the size and eccentricity they had in VR.
# On a wide monitor the horizontal extent is larger than the headset's.
FOV = np.deg2rad(100.0)
NEAR = 0.05  # metres; search targets fly at the head (spec A.5): clip only their last centimetres
FAR = 1000.0  # the DC raycast reaches 999 m
UP = np.array([0.0, 0.0, 1.0])  # viser's world up; the virtual head never rolls (head_rotation)
STRAIGHT_AHEAD = np.array([0.0, 0.0, 1.0])  # internal +z: the neutral view between trials
AMBIENT = 1.0  # ambient light intensity (three.js units)
MESSAGE_DISTANCE = 3.0  # metres ahead of the neutral view, where the idle message floats


@dataclass
class ParticipantScene:
    """Owns the participant's server and every handle; `show` once per tick, `idle` between trials."""

    # Core.
    server: viser.ViserServer
    # Handles (created once).
    cubes: viser.BatchedMeshHandle
    message: viser.LabelHandle
    # Cached visualization state: the camera pose (viser frame) every client is held at, the
    # internal pose it came from, and what was last sent (a frame sends only what changed).
    eye: np.ndarray = field(init=False, default_factory=lambda: to_viser_points(DEFAULT_HEAD_ORIGIN))
    look_at: np.ndarray = field(
        init=False, default_factory=lambda: to_viser_points(DEFAULT_HEAD_ORIGIN + STRAIGHT_AHEAD)
    )
    _pose: tuple[list[float], list[float]] | None = field(init=False, default=None)
    _sent_cubes: SentCubes = field(init=False, default_factory=SentCubes)
    _message_shown: bool = field(init=False, default=False)

    @staticmethod
    def create() -> ParticipantScene:
        """Start a server on a free loopback port with the (hidden) cubes and idle message."""
        server = loopback_server()
        server.gui.main_panel.minimize()  # no GUI here; keep the panel out of the view
        # Image-based lighting took most of the renderer's frame time (software GL: 11 fps with the
        # default environment map, ~45 without), and the view must keep up with 90 Hz updates. An
        # ambient light instead lights the faces turned to the viewer (search cubes face the head)
        # near their task colour; the default lights shade the rest. Shadows would fall on nothing.
        server.scene.configure_environment_map(None)
        server.scene.configure_default_lights(cast_shadow=False)
        server.scene.add_light_ambient("/ambient", intensity=AMBIENT)
        # The lens and neutral pose a browser starts with, before its first per-client update.
        server.initial_camera.fov = FOV
        server.initial_camera.near = NEAR
        server.initial_camera.far = FAR
        server.initial_camera.up = UP
        server.initial_camera.position = to_viser_points(DEFAULT_HEAD_ORIGIN)
        server.initial_camera.look_at = to_viser_points(DEFAULT_HEAD_ORIGIN + STRAIGHT_AHEAD)
        cubes = add_task_cubes(server.scene, "/cubes")
        message = server.scene.add_label(
            "/message",
            "",
            position=to_viser_points(DEFAULT_HEAD_ORIGIN + MESSAGE_DISTANCE * STRAIGHT_AHEAD),
            anchor="center-center",
            font_screen_scale=2.0,
            visible=False,
        )
        scene = ParticipantScene(server=server, cubes=cubes, message=message)
        server.on_client_connect(scene._on_connect)
        return scene

    @property
    def port(self) -> int:
        return self.server.get_port()

    def show(self, frame: LiveFrame) -> None:
        """Draw one tick: the cubes, then every client's camera at the virtual head (when it moved)."""
        with self.server.atomic():
            set_task_cubes(self.cubes, frame.task, self._sent_cubes)
            if self._message_shown:
                self.message.visible = False
                self._message_shown = False
        self.server.flush()
        self._aim(frame.head_position, frame.head_forward)

    def idle(self, message: str) -> None:
        """Between trials: no cubes, a straight-ahead view and `message` (shown to the participant)."""
        with self.server.atomic():
            self.cubes.visible = False
            self.message.text = message
            self.message.visible = True
            self._message_shown = True
        self.server.flush()
        self._aim(DEFAULT_HEAD_ORIGIN, STRAIGHT_AHEAD)

    def close(self) -> None:
        """Stop the server and free its port."""
        self.server.stop()

    def _aim(self, head_position: np.ndarray, head_forward: np.ndarray) -> None:
        """Hold every connected client's camera at the head (internal frame in, viser frame out).

        A client whose camera is already there (as far as the server knows: viser keeps each
        camera's last reported pose) is sent nothing; the head turns only at the controller's
        steps, so that is about every other tick.
        """
        pose = (np.asarray(head_position).tolist(), np.asarray(head_forward).tolist())
        if pose != self._pose:
            self._pose = pose
            self.eye = to_viser_points(head_position)
            self.look_at = to_viser_points(np.asarray(head_position) + head_forward)
        for client in self.server.get_clients().values():
            self._point(client)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        """A new browser jumps from the neutral initial pose to the current head pose."""
        self._point(client)

    def _point(self, client: viser.ClientHandle) -> None:
        aim_camera(client, self.eye, self.look_at)
