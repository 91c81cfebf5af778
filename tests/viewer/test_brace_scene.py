"""The exo experimenter's scene on a real viser server with a raw client: the brace follows the
measured pose, the limits' cone, the gaze ray on the wall, the panel, the buttons and blinding."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from viser._messages import GuiUpdateMessage

from app.brace.envelope import SafetyEvent
from app.brace.kinematics import (
    angles_from_forward,
    head_forward,
    head_matrix,
    inverse,
    joint_points,
    load_geometry,
)
from app.brace.limits import Limits
from app.geometry import DEFAULT_HEAD_ORIGIN, normalize
from app.runtime.frames import ExoFrame
from app.tasks.symbol_wall import SymbolWall
from app.viewer.brace_scene import BraceScene
from app.viewer.conversions import to_viser_matrices, to_viser_points, wxyz_from_matrix
from tests.viewer.wire import RawClient, wait_for

GEOMETRY = load_geometry()
SEED = 3


def exo_frame(
    pose_deg: tuple[float, float, float],
    *,
    wall: SymbolWall | None = None,
    gaze_dir: np.ndarray | None = None,
    controller: str | None = "vector",
    stopped: bool = False,
    events: tuple[SafetyEvent, ...] = (),
    t: float = 1.0,
) -> ExoFrame:
    """A frame of the brace at `pose_deg` (flexion, rotation, roll in degrees), actuators from the IK."""
    wall = wall or SymbolWall(SEED)
    pose = np.radians(pose_deg)
    forward = head_forward(pose)
    return ExoFrame(
        t=t,
        time_left=90.0 - t,
        pose=pose,
        actuators=inverse(GEOMETRY, pose),
        command=np.zeros(3),
        head_position=DEFAULT_HEAD_ORIGIN,
        head_forward=forward,
        gaze_origin=DEFAULT_HEAD_ORIGIN,
        gaze_dir=forward if gaze_dir is None else gaze_dir,
        wall=wall.state(),
        label="B",
        controller=controller,
        kind="comparison",
        stopped=stopped,
        events=events,
        sample_time=t,
    )


class Calls(list[str]):
    def __call__(self, name: str):  # type: ignore[no-untyped-def]
        def call() -> None:
            self.append(name)

        return call


@pytest.fixture
def calls() -> Calls:
    return Calls()


@pytest.fixture
def scene(calls: Calls) -> Iterator[BraceScene]:
    def start() -> str:
        calls.append("start")
        return "Waiting for the participant's preference (A or B): enter it, then Start."

    brace = BraceScene.create(
        GEOMETRY,
        SymbolWall(SEED).layout,
        on_estop=calls("estop"),
        on_found=calls("found"),
        on_start=start,
        on_stop=calls("stop"),
        draw_hz=None,
    )
    try:
        yield brace
    finally:
        brace.close()


def _connected(scene: BraceScene) -> RawClient:
    client = RawClient(scene.port).__enter__()
    wait_for(lambda: len(scene.server.get_clients()) == 1, what="the raw client")
    return client


def _joint_bytes(pose_deg: tuple[float, float, float]) -> bytes:
    """The joints' instance positions as viser sends them (float32, viser frame)."""
    pose = np.radians(pose_deg)
    p = joint_points(GEOMETRY, inverse(GEOMETRY, pose), pose)
    return (
        to_viser_points(np.concatenate([p["shoulder"], p["elbow"], p["head"]])).astype(np.float32).tobytes()
    )


def test_the_brace_moves_with_the_measured_pose(scene: BraceScene) -> None:
    client = _connected(scene)
    try:
        assert not scene.joints.visible and not scene.head.visible, "no brace before the first frame"
        poses = [(0.0, 0.0, 0.0), (20.0, -25.0, 0.0), (-2.0, 28.0, 1.0)]
        drawn = []
        for pose_deg in poses:
            scene.show(exo_frame(pose_deg))
            pose = np.radians(pose_deg)
            points = joint_points(GEOMETRY, inverse(GEOMETRY, pose), pose)
            joints = np.concatenate([points["shoulder"], points["elbow"], points["head"]])
            assert_allclose(scene.joints.batched_positions, to_viser_points(joints), atol=1e-6)
            # Legs: link 1 shoulder -> elbow, link 2 elbow -> head joint, per leg.
            assert_allclose(scene.legs.points[:3, 0], to_viser_points(points["shoulder"]), atol=1e-6)
            assert_allclose(scene.legs.points[:3, 1], to_viser_points(points["elbow"]), atol=1e-6)
            assert_allclose(scene.legs.points[3:, 1], to_viser_points(points["head"]), atol=1e-6)
            assert_allclose(scene.head_ring.position, to_viser_points(points["head_centre"]), atol=1e-9)
            expected = wxyz_from_matrix(to_viser_matrices(head_matrix(pose)))
            for node in (scene.head, scene.head_ring):
                assert abs(float(np.dot(node.wxyz, expected))) > 1 - 1e-9
            assert scene.joints.visible and scene.legs.visible and scene.head.visible
            drawn.append(np.array(scene.joints.batched_positions))
            # viser sends only the newest of quick updates: each pose is awaited on the wire.
            wait_for(
                lambda p=pose_deg: _joint_bytes(p) in client.payload(), what=f"pose {pose_deg} on the wire"
            )
        # Only the shoulder joints stay put; elbows and head joints move between the poses.
        assert_allclose(drawn[0][:3], drawn[1][:3])
        assert np.min(np.linalg.norm(drawn[0][3:] - drawn[1][3:], axis=1)) > 0.005

        scene.idle("trial finished")
        assert not any(h.visible for h in (scene.joints, scene.legs, scene.head_ring, scene.head, scene.gaze))
    finally:
        client.__exit__(None, None, None)


def test_the_limits_cone_spans_the_allowed_head_directions_to_the_wall(scene: BraceScene) -> None:
    vertices = np.asarray(scene.cone.vertices, dtype=np.float64)
    apex, rim = vertices[0], vertices[1:]
    assert_allclose(apex, to_viser_points(DEFAULT_HEAD_ORIGIN), atol=1e-6)
    assert_allclose(rim[:, 1], scene.wall_z, atol=1e-5, err_msg="the rim lies on the wall plane (viser y)")
    assert scene.cone.visible and 0 < scene.cone.opacity < 1, "a translucent surface"
    # Every rim point is a head direction on the edge of the limits' box; its four corners are on it.
    limits = Limits()
    flexion, rotation, _ = angles_from_forward(to_viser_points(rim) - DEFAULT_HEAD_ORIGIN).T
    on_flexion = np.isclose(flexion, -limits.extension_max) | np.isclose(flexion, limits.flexion_max)
    on_rotation = np.isclose(np.abs(rotation), limits.rotation_max)
    assert np.all(on_flexion | on_rotation)
    assert np.all(flexion >= -limits.extension_max - 1e-6) and np.all(flexion <= limits.flexion_max + 1e-6)
    assert np.sum(on_flexion & on_rotation) == 4
    assert math.isclose(np.max(np.abs(rotation)), math.radians(30.0), abs_tol=1e-6)


def test_the_gaze_ray_ends_on_the_wall_at_the_symbol_looked_at(scene: BraceScene) -> None:
    wall = SymbolWall(SEED)
    target = wall.state().request
    gaze = normalize(wall.layout.positions[target] - DEFAULT_HEAD_ORIGIN)
    wall.step(0.02, DEFAULT_HEAD_ORIGIN, gaze)
    assert wall.state().looked_at == target
    scene.show(exo_frame((10.0, 15.0, 0.0), wall=wall, gaze_dir=gaze))
    start, end = np.asarray(scene.gaze.points[0], dtype=np.float64)
    assert_allclose(start, to_viser_points(DEFAULT_HEAD_ORIGIN), atol=1e-6)
    assert_allclose(end, to_viser_points(wall.layout.positions[target]), atol=1e-5)
    assert scene.gaze.visible
    head_end = np.asarray(scene.head_ray.points[0, 1], dtype=np.float64)
    assert math.isclose(head_end[1], scene.wall_z, abs_tol=1e-5), "the head's ray ends on the wall too"
    assert scene.wall.request is not None and scene.wall.request.visible, "the request is outlined"

    scene.show(replace(exo_frame((10.0, 15.0, 0.0), wall=wall), gaze_dir=None))
    assert not scene.gaze.visible, "eyes closed: no gaze ray"


def test_the_panel_reads_the_request_and_the_brace_state(scene: BraceScene) -> None:
    wall = SymbolWall(SEED)
    scene.show(exo_frame((0.0, 0.0, 0.0), wall=wall, t=12.34))
    hud = scene.hud.content
    assert f"`{wall.state().request_text}`" in hud and "Time left** 77.7 s" in hud
    assert "Found** 0" in hud and "vector" in hud and "label B" in hud and "moving" in hud

    wall.found()
    stop = SafetyEvent(13.0, "estop", "emergency stop by alice")
    scene.show(exo_frame((0.0, 0.0, 0.0), wall=wall, stopped=True, events=(stop,), t=13.0))
    scene.show(exo_frame((0.0, 0.0, 0.0), wall=wall, stopped=True, t=13.02))  # the event is remembered
    hud = scene.hud.content
    assert "Found** 1" in hud and f"`{wall.state().request_text}`" in hud
    assert "STOPPED** (emergency stop)" in hud and "13.0 s, estop: emergency stop by alice" in hud

    scene.idle("trial stopped")
    assert scene.hud.content.startswith("trial stopped") and "emergency stop by alice" in scene.hud.content
    scene.show(exo_frame((0.0, 0.0, 0.0)))
    assert "Last safety event** none" in scene.hud.content, "a new trial starts with a clean record"


def test_the_controller_is_never_sent_when_the_experimenter_is_blinded(calls: Calls) -> None:
    payloads = {}
    for blinded in (True, False):
        brace = BraceScene.create(GEOMETRY, SymbolWall(SEED).layout, on_estop=calls("e"), on_found=calls("f"))
        try:
            with RawClient(brace.port) as client:
                wait_for(lambda b=brace: len(b.server.get_clients()) == 1, what="the raw client")
                for i in range(30):
                    brace.show(exo_frame((i * 0.5, i * 0.5, 0.0), controller=None if blinded else "vector"))
                # viser may replace a panel update by the next one sent in the same window: see it first.
                shown = b"hidden (blinded)" if blinded else b"vector"
                wait_for(lambda c=client, x=shown: x in c.payload(), what="the controller line in the panel")
                brace.idle("trial finished")
                wait_for(lambda c=client: b"trial finished" in c.payload(), what="the idle screen")
                payloads[blinded] = client.payload()
        finally:
            brace.close()
    assert b"vector" not in payloads[True] and b"hidden (blinded)" in payloads[True]
    assert b"vector" in payloads[False], "the capture sees what the panel shows"


def test_the_buttons_call_their_callbacks(scene: BraceScene, calls: Calls) -> None:
    assert not scene.estop.disabled and not scene.start.disabled
    assert scene.found.disabled and scene.stop.disabled, "nothing to find or stop between trials"
    client = _connected(scene)
    try:

        def click(button) -> None:  # type: ignore[no-untyped-def]
            n = len(calls)
            client.send(GuiUpdateMessage(uuid=button._impl.uuid, updates={"value": True}))
            wait_for(lambda: len(calls) > n, what="the click's callback")

        click(scene.start)
        wait_for(lambda: "preference (A or B)" in scene.notice.content, what="Start's reason in the panel")
        scene.show(exo_frame((5.0, 5.0, 0.0)))
        assert scene.start.disabled and not scene.found.disabled and not scene.stop.disabled
        assert scene.notice.content == "", "a running trial clears the last notice"
        for button in (scene.found, scene.found, scene.estop, scene.stop):
            click(button)
        wait_for(lambda: "Emergency stop sent" in scene.notice.content, what="the e-stop's notice")
    finally:
        client.__exit__(None, None, None)
    assert calls == ["start", "found", "found", "estop", "stop"]


def test_frames_are_drawn_at_most_at_draw_hz_but_events_at_once(calls: Calls) -> None:
    brace = BraceScene.create(GEOMETRY, SymbolWall(SEED).layout, on_estop=calls("e"), on_found=calls("f"))
    try:
        now = [0.0]
        brace.clock = lambda: now[0]
        flush, flushes = brace.server.flush, []
        brace.server.flush = lambda: (flushes.append(1), flush())  # type: ignore[method-assign]
        drawn = []
        for i in range(50):  # one second of the 50 Hz loop
            now[0] = i / 50
            event = (SafetyEvent(now[0], "speed_limited", "1.2 rad/s"),) if i == 21 else ()
            before = len(flushes)
            brace.show(exo_frame((i * 0.4, 0.0, 0.0), events=event, t=now[0]))
            drawn.append(len(flushes) > before)
        assert 20 <= sum(drawn) <= 30 and drawn[0] and drawn[21]
        assert "speed_limited: 1.2 rad/s" in brace.hud.content
        # The newest drawn frame's pose is on the brace.
        last = max(i for i, d in enumerate(drawn) if d)
        pose = np.radians([last * 0.4, 0.0, 0.0])
        expected = wxyz_from_matrix(to_viser_matrices(head_matrix(pose)))
        assert abs(float(np.dot(brace.head.wxyz, expected))) > 1 - 1e-9
    finally:
        brace.close()
    assert calls == []
    time.sleep(0)  # nothing else to wait for: the server is stopped


def test_another_trials_wall_arrangement_is_redrawn(scene: BraceScene) -> None:
    first = scene.wall
    scene.set_layout(SymbolWall(SEED).layout)
    assert scene.wall is first, "the same arrangement is kept as drawn"
    other = SymbolWall(SEED + 1).layout
    scene.set_layout(other)
    assert scene.wall is not first and scene.wall.layout is other
    crosses = [i for i, shape in enumerate(other.shapes) if shape == "X"]
    assert_allclose(
        scene.wall.symbols["X"].batched_positions, to_viser_points(other.positions[crosses]), atol=1e-6
    )
    assert not np.allclose(first.symbols["X"].batched_positions, scene.wall.symbols["X"].batched_positions)
    assert not scene.wall.panel.visible, "hidden between trials"
    scene.show(exo_frame((0.0, 0.0, 0.0)))
    assert scene.wall.panel.visible


def test_a_trials_first_frame_brings_its_own_wall(scene: BraceScene) -> None:
    """The loop's frames carry their trial's arrangement: the scene redraws it when a trial starts."""
    other = SymbolWall(SEED + 2)
    frame = replace(exo_frame((0.0, 0.0, 0.0), wall=other), layout=other.layout)
    scene.show(frame)
    assert scene.wall.layout is other.layout
    request = other.layout.positions[other.request]
    outline = np.asarray(scene.wall.request.position)  # type: ignore[union-attr]
    assert_allclose(outline[[0, 2]], to_viser_points(request)[[0, 2]], atol=1e-6)  # just in front of it
