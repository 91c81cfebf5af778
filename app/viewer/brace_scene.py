"""The exo experimenter's view: the brace at its measured pose, its limits, and the gaze on the wall.

Seen from outside (a free camera behind and to the right of the participant): the shoulder ring with
the three actuated joints, each leg's two links (shoulder -> elbow -> head joint, from
`kinematics.joint_points`), the head ring and the head frame at the measured pose, the software
limits as a translucent cone of the allowed head-forward directions from the head origin out to
the wall, the head's and the gaze's rays ending on the symbol wall, and a panel: the request to
read aloud, time left, symbols found, the brace's state and its last safety event, and the
controller unless the experimenter is blinded (a blinded experimenter's frames carry no name).

The buttons only call what the interface layer gives them (the scene knows no database), as in
`ExperimenterScene`: Start between trials, Stop and Found during one, EMERGENCY STOP always. Its own
ViserServer, apart from every other view.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import trimesh
import viser

from app.brace.envelope import SafetyEvent
from app.brace.kinematics import BraceGeometry, head_forward, head_matrix, joint_points
from app.brace.limits import Limits
from app.geometry import DEFAULT_HEAD_ORIGIN
from app.runtime.frames import ExoFrame
from app.tasks.symbol_wall import WallLayout
from app.viewer.controls import StartCallback, TrialButtons, set_visible
from app.viewer.conversions import to_viser_matrices, to_viser_points, wxyz_from_matrix
from app.viewer.experimenter import IDLE
from app.viewer.server import loopback_server
from app.viewer.symbol_wall import WallHandles, add_symbol_wall

# Drawn at most this often from the 50 Hz loop's frames (see ExperimenterScene.DRAW_HZ); a frame
# that raises a safety event or changes the brace's stopped state is always drawn.
DRAW_HZ = 30.0
JOINT_RADIUS = 0.012  # m
HEAD_AXES = 0.12  # m; red = right, green = forward, blue = up (viser's x, y, z)
RING_POINTS = 64  # segments of a drawn ring
CONE_STEPS = 12  # samples of each of the four edges of the limits' angle box
MISS_LENGTH = 3.0  # m of a ray that never reaches the wall plane
CONE_OPACITY = 0.15
COLOURS = {  # RGB
    "shoulder": (200, 60, 60),  # the actuated joints and their ring
    "elbow": (160, 160, 160),
    "head": (60, 110, 220),  # the spherical joints and the head ring
    "link1": (220, 130, 60),
    "link2": (90, 180, 120),
    "cone": (255, 200, 0),
    "head_ray": (120, 120, 120),
    "gaze": (255, 64, 64),
}
# Initial camera, internal frame: behind, right of and above the head, looking past it at the wall.
CAMERA_OFFSET = np.array([0.8, 0.35, -1.0])
CAMERA_TARGET = DEFAULT_HEAD_ORIGIN + np.array([-0.3, -0.15, 1.0])


@dataclass
class BraceScene(TrialButtons):
    """Owns the exo experimenter's server and every handle; `show` once per tick, `idle` between trials."""

    # Core.
    server: viser.ViserServer
    geometry: BraceGeometry
    wall_z: float  # internal z of the wall plane, where the rays end
    # Handles (created once).
    joints: viser.BatchedMeshHandle  # 9 spheres: shoulder, elbow, head joints of legs 0..2
    legs: viser.LineSegmentsHandle  # 6 segments: link 1 of each leg, then link 2 of each
    head_ring: viser.FrameHandle  # the ring's loop is its child, so only this pose is sent
    head: viser.FrameHandle
    head_ray: viser.LineSegmentsHandle
    gaze: viser.LineSegmentsHandle
    cone: viser.MeshHandle
    wall: WallHandles  # with the request outlined (the experimenter reads it aloud)
    hud: viser.GuiMarkdownHandle
    estop: viser.GuiButtonHandle
    start: viser.GuiButtonHandle
    stop: viser.GuiButtonHandle
    found: viser.GuiButtonHandle
    notice: viser.GuiMarkdownHandle  # under the buttons: why Start started nothing, the e-stop sent
    # Controls (Start and Stop stay disabled without theirs).
    on_estop: Callable[[], None]
    on_found: Callable[[], object]
    on_start: StartCallback | None = None
    on_stop: Callable[[], None] | None = None
    # Visualization settings.
    draw_hz: float | None = DRAW_HZ  # None: draw every frame
    clock: Callable[[], float] = field(default=time.perf_counter, repr=False)  # paces `draw_hz`
    # Cached visualization state.
    _drawn_at: float = field(init=False, default=-math.inf)
    _hud: str | None = field(init=False, default=None)
    _running: bool = field(init=False, default=False)
    _stopped: bool = field(init=False, default=False)
    _last_event: SafetyEvent | None = field(init=False, default=None)

    @staticmethod
    def create(
        geometry: BraceGeometry,
        layout: WallLayout,
        *,
        on_estop: Callable[[], None],
        on_found: Callable[[], object],
        on_start: StartCallback | None = None,
        on_stop: Callable[[], None] | None = None,
        limits: Limits | None = None,
        draw_hz: float | None = DRAW_HZ,
    ) -> BraceScene:
        """Start a server on a free loopback port with the static parts drawn and the brace hidden.

        Args:
            geometry: the brace drawn (`kinematics.load_geometry()`).
            layout: the symbol wall of the session's trials.
            on_estop: stops the brace now; runs on viser's thread pool.
            on_found: counts the requested symbol as found (its return value is not used).
            on_start: starts the session's next trial; returns a message for the panel when there
                is nothing to start (None when a trial started). None: Start stays disabled.
            on_stop: stops the running trial. None: Stop stays disabled.
            limits: the software limits drawn as the cone (default: the brace's `Limits()`).
            draw_hz: caps how often `show` draws (None: every frame).
        """
        server = loopback_server()
        server.initial_camera.position = to_viser_points(DEFAULT_HEAD_ORIGIN + CAMERA_OFFSET)
        server.initial_camera.look_at = to_viser_points(CAMERA_TARGET)
        scene = server.scene
        wall_z = float(layout.positions[0, 2])
        wall = add_symbol_wall(scene, layout, "/wall", show_request=True)
        wall.set_visible(False)
        _add_shoulder_ring(scene, geometry)
        cone = _add_limit_cone(scene, limits or Limits(), DEFAULT_HEAD_ORIGIN, wall_z)
        sphere = trimesh.creation.icosphere(subdivisions=2, radius=JOINT_RADIUS)
        joint_colours = np.repeat(
            np.array([COLOURS["shoulder"], COLOURS["elbow"], COLOURS["head"]]), 3, axis=0
        )
        joints = scene.add_batched_meshes_simple(
            "/brace/joints",
            vertices=sphere.vertices,
            faces=sphere.faces,
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (9, 1)),
            batched_positions=np.zeros((9, 3)),
            batched_colors=joint_colours.astype(np.uint8),
            lod="off",
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        link_colours = np.repeat(np.array([COLOURS["link1"], COLOURS["link2"]], dtype=np.uint8), 3, axis=0)
        legs = scene.add_line_segments(
            "/brace/legs",
            points=np.zeros((6, 2, 3), dtype=np.float32),
            colors=np.repeat(link_colours[:, None, :], 2, axis=1),
            thickness=4.0,
            thickness_units="screen",
            visible=False,
        )
        head_ring = scene.add_frame("/brace/head_ring", show_axes=False, visible=False)
        scene.add_line_segments(
            "/brace/head_ring/loop",
            points=_loop(_ring(geometry.head_radius)),
            colors=COLOURS["head"],
            thickness=3.0,
            thickness_units="screen",
        )
        head = scene.add_frame("/head", axes_length=HEAD_AXES, axes_radius=0.006, visible=False)
        head_ray, gaze = (
            scene.add_line_segments(
                name,
                points=np.zeros((1, 2, 3), dtype=np.float32),
                colors=COLOURS[key],
                thickness=thickness,
                thickness_units="screen",
                visible=False,
            )
            for name, key, thickness in (("/head_ray", "head_ray", 1.5), ("/gaze", "gaze", 3.0))
        )
        estop = server.gui.add_button(
            "EMERGENCY STOP", color="red", icon=viser.Icon.HAND_STOP, hint="stop the brace now"
        )
        hud = server.gui.add_markdown(IDLE)
        start = server.gui.add_button("Start", disabled=on_start is None, hint="start the next trial")
        found = server.gui.add_button("Found", disabled=True, color="green", hint="the symbol asked for")
        stop = server.gui.add_button("Stop", disabled=True, hint="abort this trial")
        notice = server.gui.add_markdown("")
        brace = BraceScene(
            server=server,
            geometry=geometry,
            wall_z=wall_z,
            joints=joints,
            legs=legs,
            head_ring=head_ring,
            head=head,
            head_ray=head_ray,
            gaze=gaze,
            cone=cone,
            wall=wall,
            hud=hud,
            estop=estop,
            start=start,
            stop=stop,
            found=found,
            notice=notice,
            on_estop=on_estop,
            on_found=on_found,
            on_start=on_start,
            on_stop=on_stop,
            draw_hz=draw_hz,
        )
        estop.on_click(lambda _event: brace._estop_clicked())
        start.on_click(lambda _event: brace._start_clicked())
        found.on_click(lambda _event: brace._found_clicked())
        stop.on_click(lambda _event: brace._stop_clicked())
        return brace

    @property
    def port(self) -> int:
        return self.server.get_port()

    def show(self, frame: ExoFrame) -> None:
        """Draw one tick: brace, head frame, rays and panel, at most `draw_hz` times a second.

        A frame is dropped when the last draw began less than 0.8 / `draw_hz` ago, unless it raises
        a safety event or changes the brace's stopped state; its events are kept for the panel.
        """
        starting = not self._running
        if starting:  # a new trial: its own events, the brace released, and its own wall
            self._last_event, self._stopped = None, False
            if frame.layout is not None:
                self.set_layout(frame.layout)
        if frame.events:
            self._last_event = frame.events[-1]
        now = self.clock()
        urgent = starting or bool(frame.events) or frame.stopped != self._stopped
        if not urgent and self.draw_hz is not None and now - self._drawn_at < 0.8 / self.draw_hz:
            return
        self._drawn_at = now
        self._stopped = frame.stopped
        points = joint_points(self.geometry, frame.actuators, frame.pose)
        with self.server.atomic():
            self._set_running(True)
            if all(np.all(np.isfinite(p)) for p in points.values()):  # a faulty reading keeps the last pose
                self.joints.batched_positions = to_viser_points(
                    np.concatenate([points["shoulder"], points["elbow"], points["head"]])
                )
                links = [
                    np.stack([points["shoulder"], points["elbow"]], 1),
                    np.stack([points["elbow"], points["head"]], 1),
                ]
                self.legs.points = to_viser_points(np.concatenate(links)).astype(np.float32)
                wxyz = head_wxyz(frame.pose)
                self.head_ring.position = to_viser_points(points["head_centre"])
                self.head_ring.wxyz = wxyz
                self.head.position = to_viser_points(frame.head_position)
                self.head.wxyz = wxyz
                for handle in (self.joints, self.legs, self.head_ring, self.head):
                    set_visible(handle, True)
            self.head_ray.points = _ray(frame.head_position, frame.head_forward, self.wall_z)
            set_visible(self.head_ray, True)
            if frame.gaze_dir is not None:
                self.gaze.points = _ray(frame.gaze_origin, frame.gaze_dir, self.wall_z)
            set_visible(self.gaze, frame.gaze_dir is not None)
            if starting:
                self.wall.set_visible(True)
            self.wall.update(frame.wall)
            hud = _hud(frame, self._last_event)
            if hud != self._hud:  # viser re-parses the markdown on every assignment
                self._hud = self.hud.content = hud
        self.server.flush()

    def idle(self, message: str) -> None:
        """Between trials: the brace's static parts and limits; `message` and the last safety event in
        the panel."""
        with self.server.atomic():
            self._set_running(False)
            for handle in (self.joints, self.legs, self.head_ring, self.head, self.head_ray, self.gaze):
                set_visible(handle, False)
            self.wall.set_visible(False)
            event = self._last_event
            self._hud = self.hud.content = message + (
                f"  \n{_event_line(event)}" if event is not None else ""
            )
        self.server.flush()

    def set_layout(self, layout: WallLayout) -> None:
        """Draw another wall arrangement (each trial has its own); nothing is sent for the same one.

        Call before the trial's first frame, from the thread that calls `show`.
        """
        if _same_layout(layout, self.wall.layout):
            return
        with self.server.atomic():
            self.wall.remove()
            self.wall = add_symbol_wall(self.server.scene, layout, "/wall", show_request=True)
            self.wall.set_visible(self._running)
        self.wall_z = float(layout.positions[0, 2])
        self.server.flush()

    def _running_changed(self, running: bool) -> None:
        self.found.disabled = not running

    def _estop_clicked(self) -> None:
        self.on_estop()
        self.say("**Emergency stop sent**: the brace holds until the trial ends.")

    def _found_clicked(self) -> None:
        self.on_found()


def _same_layout(a: WallLayout, b: WallLayout) -> bool:
    return a is b or (
        a.shapes == b.shapes
        and a.colours == b.colours
        and a.size == b.size
        and np.array_equal(a.positions, b.positions)
    )


def head_wxyz(pose: np.ndarray) -> np.ndarray:
    """(4,) the head's orientation at brace angles `pose` (3,) as viser's quaternion (scalar first)."""
    return wxyz_from_matrix(to_viser_matrices(head_matrix(pose)))


def _ray(origin: np.ndarray, direction: np.ndarray, wall_z: float) -> np.ndarray:
    """(1, 2, 3) float32, viser frame: from `origin` along `direction` to the wall plane z = `wall_z`
    (internal frame), or MISS_LENGTH metres when it never gets there."""
    o, d = np.asarray(origin, dtype=np.float64), np.asarray(direction, dtype=np.float64)
    reach = (wall_z - o[2]) / d[2] if d[2] > 1e-6 else -1.0
    end = o + (reach if 0.0 < reach < 100.0 else MISS_LENGTH) * d
    return to_viser_points(np.stack([o, end]))[None].astype(np.float32)


def _ring(radius: float, n: int = RING_POINTS) -> np.ndarray:
    """(n, 3) points of a horizontal circle about the origin (internal frame)."""
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([radius * np.sin(a), np.zeros(n), radius * np.cos(a)], -1)


def _loop(points: np.ndarray) -> np.ndarray:
    """(n, 3) internal points -> (n, 2, 3) float32 segments closing the loop, viser frame."""
    p = to_viser_points(points)
    return np.stack([p, np.roll(p, -1, axis=0)], 1).astype(np.float32)


def limit_cone(limits: Limits, apex: np.ndarray, wall_z: float, steps: int = CONE_STEPS) -> np.ndarray:
    """(4 * steps, 3) the rim of the allowed head-forward directions, where they meet the wall plane.

    The limits are a box in (flexion, rotation); its edge, walked once round (roll held), gives the
    boundary directions `head_forward`, each carried from `apex` out to z = `wall_z` (internal frame).
    """
    (f_lo, r_lo, _), (f_hi, r_hi, _) = limits.as_bounds()
    corners = np.array([[f_lo, r_lo], [f_hi, r_lo], [f_hi, r_hi], [f_lo, r_hi]])
    s = np.linspace(0.0, 1.0, steps, endpoint=False)[:, None]
    edge = np.concatenate(
        [a + s * (b - a) for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True)]
    )
    directions = head_forward(np.column_stack([edge, np.full(len(edge), limits.roll)]))
    apex = np.asarray(apex, dtype=np.float64)
    return apex + ((wall_z - apex[2]) / directions[:, 2])[:, None] * directions


def _add_limit_cone(
    scene: viser.SceneApi, limits: Limits, apex: np.ndarray, wall_z: float
) -> viser.MeshHandle:
    """The cone of allowed head-forward directions: a translucent fan from `apex` and its rim."""
    rim = limit_cone(limits, apex, wall_z)
    n = len(rim)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    cone = scene.add_mesh_simple(
        "/limits/cone",
        vertices=to_viser_points(np.vstack([apex, rim])),
        faces=faces,
        color=COLOURS["cone"],
        opacity=CONE_OPACITY,
        side="double",
        cast_shadow=False,
        receive_shadow=False,
    )
    scene.add_line_segments(
        "/limits/rim", points=_loop(rim), colors=COLOURS["cone"], thickness=2.0, thickness_units="screen"
    )
    return cone


def _add_shoulder_ring(scene: viser.SceneApi, geometry: BraceGeometry) -> None:
    """The shoulder ring never moves: drawn once, through the three actuated joints."""
    centre = np.asarray(geometry.origin, dtype=np.float64)
    scene.add_line_segments(
        "/brace/shoulder_ring",
        points=_loop(centre + _ring(geometry.shoulder_radius)),
        colors=COLOURS["shoulder"],
        thickness=3.0,
        thickness_units="screen",
    )


def _event_line(event: SafetyEvent) -> str:
    return f"**Last safety event** {event.t:.1f} s, {event.kind}: {event.detail}"


def _hud(frame: ExoFrame, last_event: SafetyEvent | None) -> str:
    """The panel's markdown; a tenth of a second resolution keeps it to ~10 updates a second.

    The request is a code span: the shapes (\\ < > | - +) are markdown syntax.
    """
    wall = frame.wall
    request = f"`{wall.request_text}`" if wall.request_text else "every symbol was found"
    brace = "moving"
    if frame.stopped:
        estop = last_event is not None and last_event.kind == "estop"
        brace = "**STOPPED** (emergency stop)" if estop else "**STOPPED** (see the last safety event)"
    lines = [
        f"### Ask for: {request}",
        f"**Trial** {frame.kind}" + (f", label {frame.label}" if frame.label is not None else ""),
        f"**Time left** {max(frame.time_left, 0.0):.1f} s",
        f"**Found** {wall.found}",
        f"**Controller** {frame.controller if frame.controller is not None else 'hidden (blinded)'}",
        f"**Brace** {brace}",
        _event_line(last_event) if last_event is not None else "**Last safety event** none",
    ]
    return "  \n".join(lines)
