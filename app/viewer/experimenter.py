"""The experimenter's view: the scene from outside, with the head, both gaze rays and the focal point.

A free camera (it starts behind and above the head), the task's cubes, a heads-up panel with the
trial's state (the controller's name only when the frame carries one: a blinded experimenter's
frames do not) and Start / Stop buttons. Its own ViserServer, apart from the participant's.

The buttons only call what the interface layer gives them (the scene knows no database): Start
returns a message when it started nothing, which the panel shows. Frames mean a trial runs, `idle`
that none does; the buttons follow: Start is enabled between trials, Stop during one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import viser

from app.geometry import DEFAULT_HEAD_ORIGIN, head_axes
from app.runtime.frames import LiveFrame
from app.viewer.controls import StartCallback, TrialButtons, set_visible
from app.viewer.conversions import to_viser_points, wxyz_from_columns
from app.viewer.cubes import SentCubes, add_task_cubes, set_task_cubes
from app.viewer.server import loopback_server

GAZE_LENGTH = 20.0  # metres of each drawn gaze ray: past the search cubes' spawn plane (z = 20)
GAZE_COLOURS = {"left": (30, 144, 255), "right": (255, 64, 64)}  # RGB
FOCAL_RADIUS = 0.08  # metres
HEAD_AXES = 0.3  # metres; red = right, green = forward, blue = up (viser's x, y, z)
FLOOR_SIZE = 80.0  # metres: covers the pursuit planes and the search spawn area
# Initial camera, internal frame: 5 m behind and 2.5 m above the default head, looking down the task.
CAMERA_OFFSET = np.array([0.0, 2.5, -5.0])
CAMERA_TARGET = np.array([0.0, DEFAULT_HEAD_ORIGIN[1], 10.0])
# The experimenter's overview is redrawn at most this often from the live loop's 90 Hz frames
# (frames marked `skippable` in between are dropped). A frame costs this view ~1 ms of the
# interpreter lock that every session in the process shares (viser's per-property work and its
# send path), and an overview watched from outside reads as smooth at 30 Hz; the participant's
# view keeps the full rate.
DRAW_HZ = 30.0
IDLE = "No trial running."  # the panel before the first trial


@dataclass
class ExperimenterScene(TrialButtons):
    """Owns the experimenter's server and every handle; `show` once per tick, `idle` between trials."""

    # Core.
    server: viser.ViserServer
    # Handles (created once).
    cubes: viser.BatchedMeshHandle
    head: viser.FrameHandle
    gaze: dict[str, viser.LineSegmentsHandle]  # keyed "left", "right"
    focal: viser.IcosphereHandle
    hud: viser.GuiMarkdownHandle
    start: viser.GuiButtonHandle
    stop: viser.GuiButtonHandle
    notice: viser.GuiMarkdownHandle  # under the buttons: why Start started nothing
    # Controls (None: the button stays disabled).
    on_start: StartCallback | None = None
    on_stop: Callable[[], None] | None = None
    # Visualization settings.
    draw_hz: float | None = DRAW_HZ  # None: draw every frame
    clock: Callable[[], float] = field(default=time.perf_counter, repr=False)  # paces `draw_hz`
    # Cached visualization state: what was last sent, so a frame sends only what changed.
    _drawn_at: float = field(init=False, default=-math.inf)
    _sent_cubes: SentCubes = field(init=False, default_factory=SentCubes)
    _head_position: list[float] | None = field(init=False, default=None)
    _head_forward: list[float] | None = field(init=False, default=None)
    _hud: str | None = field(init=False, default=None)
    _running: bool = field(init=False, default=False)

    @staticmethod
    def create(
        on_start: StartCallback | None = None,
        on_stop: Callable[[], None] | None = None,
        draw_hz: float | None = DRAW_HZ,
    ) -> ExperimenterScene:
        """Start a server on a free loopback port; a missing callback leaves its button disabled.

        Args:
            on_start: starts the session's next trial; returns a message for the panel when there
                is nothing to start (None when a trial started). Runs on viser's thread pool.
            on_stop: stops the running trial.
            draw_hz: caps how often `show` draws skippable frames (None: every frame).
        """
        server = loopback_server()
        server.initial_camera.position = to_viser_points(DEFAULT_HEAD_ORIGIN + CAMERA_OFFSET)
        server.initial_camera.look_at = to_viser_points(CAMERA_TARGET)
        scene = server.scene
        scene.add_grid(
            "/floor", FLOOR_SIZE, FLOOR_SIZE, plane="xy", cell_size=1.0, section_size=5.0, shadow_opacity=0.0
        )
        cubes = add_task_cubes(scene, "/targets")
        head = scene.add_frame("/head", axes_length=HEAD_AXES, axes_radius=0.015, visible=False)
        gaze = {
            eye: scene.add_line_segments(
                f"/gaze/{eye}",
                points=np.zeros((1, 2, 3), dtype=np.float32),
                colors=colour,
                thickness=3.0,
                thickness_units="screen",
                visible=False,
            )
            for eye, colour in GAZE_COLOURS.items()
        }
        focal = scene.add_icosphere("/gaze/focal", radius=FOCAL_RADIUS, color=(255, 200, 0), visible=False)
        hud = server.gui.add_markdown(IDLE)
        start = server.gui.add_button("Start", disabled=on_start is None, hint="start the next trial")
        stop = server.gui.add_button("Stop", disabled=True, color="red", hint="abort this trial")
        notice = server.gui.add_markdown("")
        scene = ExperimenterScene(
            server=server,
            cubes=cubes,
            head=head,
            gaze=gaze,
            focal=focal,
            hud=hud,
            start=start,
            stop=stop,
            notice=notice,
            on_start=on_start,
            on_stop=on_stop,
            draw_hz=draw_hz,
        )
        start.on_click(lambda _event: scene._start_clicked())
        stop.on_click(lambda _event: scene._stop_clicked())
        return scene

    @property
    def port(self) -> int:
        return self.server.get_port()

    def show(self, frame: LiveFrame) -> None:
        """Draw one tick: cubes, head frame, the open eyes' rays, the focal point and the panel.

        A skippable frame is dropped when the last draw began less than 0.8 / `draw_hz` ago: of
        90 Hz frames every third is drawn, with room for their jitter. Other frames always draw.
        """
        now = self.clock()
        if frame.skippable and self.draw_hz is not None and now - self._drawn_at < 0.8 / self.draw_hz:
            return
        self._drawn_at = now
        rays = {"left": frame.gaze_left, "right": frame.gaze_right}
        eyes = frame.eye_positions.tolist()
        with self.server.atomic():
            self._set_running(True)
            set_task_cubes(self.cubes, frame.task, self._sent_cubes)
            position = np.asarray(frame.head_position).tolist()
            if position != self._head_position:  # the head sits at one place
                self._head_position = position
                self.head.position = to_viser_points(frame.head_position)
            forward = np.asarray(frame.head_forward).tolist()
            if forward != self._head_forward:  # and turns at the controller's steps only
                self._head_forward = forward
                self.head.wxyz = head_wxyz(frame.head_forward)
            set_visible(self.head, True)
            for i, (eye, direction) in enumerate(rays.items()):
                handle = self.gaze[eye]
                if direction is not None:
                    (ox, oy, oz), (dx, dy, dz) = eyes[i], np.asarray(direction).tolist()
                    far = (ox + GAZE_LENGTH * dx, oy + GAZE_LENGTH * dy, oz + GAZE_LENGTH * dz)
                    # (1, 2, 3) in viser's frame (y and z swapped), float32 as viser stores it.
                    handle.points = np.array([[[ox, oz, oy], [far[0], far[2], far[1]]]], dtype=np.float32)
                set_visible(handle, direction is not None)
            focal = _in_front(frame.focal_point, frame.head_position, frame.head_forward)
            if focal is not None:
                self.focal.position = to_viser_points(focal)
            set_visible(self.focal, focal is not None)
            hud = _hud(frame)
            if hud != self._hud:  # viser re-parses the markdown on every assignment
                self._hud = hud
                self.hud.content = hud
        self.server.flush()

    def idle(self, message: str) -> None:
        """Between trials: only the floor, and `message` in the panel."""
        with self.server.atomic():
            self._set_running(False)
            for handle in (self.cubes, self.head, self.focal, *self.gaze.values()):
                handle.visible = False
            self.hud.content = self._hud = message
        self.server.flush()


def _in_front(point: np.ndarray | None, head: np.ndarray, forward: np.ndarray) -> np.ndarray | None:
    """The focal point if it lies ahead of the head: diverging rays meet behind the eyes, where
    nothing is looked at (the recordings' focal points are filtered the same way)."""
    if point is None or float(np.dot(np.asarray(point) - head, forward)) <= 0.0:
        return None
    return point


def head_wxyz(forward: np.ndarray) -> tuple[float, float, float, float]:
    """The head frame's orientation in viser's frame, M R M for R = `head_rotation(forward)`, as a
    quaternion (scalar first); in plain floats, once per head step."""
    axes = head_axes(*np.asarray(forward, dtype=np.float64).tolist())
    if axes is None:
        return 1.0, 0.0, 0.0, 0.0
    (rx, ry, rz), (ux, uy, uz), (fx, fy, fz) = axes
    # M swaps y and z: column j of M R M is M times column M(j) of R (right, forward, up).
    return wxyz_from_columns((rx, rz, ry), (fx, fz, fy), (ux, uz, uy))


def _controller(frame: LiveFrame) -> str:
    if frame.controller is not None:
        return frame.controller
    return "none (familiarization)" if frame.kind == "familiarization" else "hidden (blinded)"


def _hud(frame: LiveFrame) -> str:
    """The panel's markdown; a tenth of a second resolution keeps it to ~10 updates a second."""
    lines = [
        f"**Task** {frame.task.task}",
        f"**Trial** {frame.kind}" + (f", label {frame.label}" if frame.label is not None else ""),
        f"**Time left** {max(frame.time_left, 0.0):.1f} s",
        f"**Score** {frame.task.score} / {frame.task.total}",
        f"**Controller** {_controller(frame)}",
    ]
    return "  \n".join(lines)
