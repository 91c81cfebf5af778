"""Both scenes driven by a few hundred synthetic frames: handles follow the frames, ports are freed."""

from __future__ import annotations

import socket
from dataclasses import replace

import numpy as np
from numpy.testing import assert_allclose

from app.geometry import head_rotation
from app.tasks.base import TaskState
from app.viewer.conversions import to_viser_matrices, to_viser_points, to_viser_wxyz, wxyz_from_matrix
from app.viewer.experimenter import GAZE_LENGTH, IDLE, ExperimenterScene
from app.viewer.participant import ParticipantScene
from tests.viewer.synthetic import frames
from tests.viewer.wire import RawClient, click, gui_by_label, markdown, wait_for

N_FRAMES = 300


def _port_is_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


def _assert_cubes(handle, task: TaskState) -> None:  # type: ignore[no-untyped-def]
    assert handle.visible
    assert_allclose(handle.batched_positions, to_viser_points(task.positions), atol=1e-5)
    assert_allclose(handle.batched_wxyzs, to_viser_wxyz(task.rotations), atol=1e-6)
    assert_allclose(handle.batched_colors, np.clip(task.colours * 255, 0, 255).astype(np.uint8))


def test_participant_scene_follows_frames(participant_scene: ParticipantScene) -> None:
    with RawClient(participant_scene.port):
        wait_for(lambda: len(participant_scene.server.get_clients()) == 1, what="the raw client")
        for frame in frames(N_FRAMES):
            participant_scene.show(frame)
        _assert_cubes(participant_scene.cubes, frame.task)
        assert len(frame.task.positions) == 6  # three targets and three distractors
        assert not participant_scene.message.visible
        # The client's camera sits at the virtual head, looking along its forward (viser frame).
        (client,) = participant_scene.server.get_clients().values()
        assert_allclose(client.camera.position, to_viser_points(frame.head_position))
        assert_allclose(client.camera.look_at, to_viser_points(frame.head_position + frame.head_forward))

        participant_scene.idle("Please rest")
        assert not participant_scene.cubes.visible
        assert participant_scene.message.visible and participant_scene.message.text == "Please rest"
        assert_allclose(client.camera.look_at - client.camera.position, [0.0, 1.0, 0.0])  # straight ahead


def test_cube_count_follows_the_task(participant_scene: ParticipantScene) -> None:
    for frame in frames(3):
        participant_scene.show(frame)
    for frame in frames(3, task="linear_pursuit"):
        participant_scene.show(frame)
    assert participant_scene.cubes.batched_positions.shape == (1, 3)
    _assert_cubes(participant_scene.cubes, frame.task)


def test_experimenter_scene_follows_frames() -> None:
    started, stopped = [], []
    scene = ExperimenterScene.create(on_start=lambda: started.append(1), on_stop=lambda: stopped.append(1))
    try:
        seen_closed = seen_open = False
        for frame in frames(N_FRAMES):
            scene.show(frame)
            assert scene.gaze["left"].visible == (frame.gaze_left is not None)
            assert scene.focal.visible == (frame.focal_point is not None)
            seen_closed |= frame.gaze_left is None
            seen_open |= frame.gaze_left is not None
        assert seen_closed and seen_open
        _assert_cubes(scene.cubes, frame.task)
        assert_allclose(scene.head.position, to_viser_points(frame.head_position))
        expected = wxyz_from_matrix(to_viser_matrices(head_rotation(frame.head_forward)))
        assert abs(float(np.dot(scene.head.wxyz, expected))) > 1 - 1e-9
        ray = scene.gaze["right"].points[0]
        assert_allclose(ray[0], to_viser_points(frame.eye_positions[1]), atol=1e-5)
        assert_allclose(ray[1] - ray[0], GAZE_LENGTH * to_viser_points(frame.gaze_right), atol=1e-4)
        hud = scene.hud.content
        assert f"{frame.task.score} / {frame.task.total}" in hud
        assert "quadrant" in hud and "label A" in hud and "rapid_search_avoidance" in hud
        assert scene.start.disabled and not scene.stop.disabled  # a trial runs: only Stop

        for frame in frames(2, controller=None):
            scene.show(frame)
        assert "quadrant" not in scene.hud.content and "hidden (blinded)" in scene.hud.content
        scene.show(replace(frame, kind="familiarization", label=None))
        assert "none (familiarization)" in scene.hud.content

        # Rays that diverge "meet" behind the eyes: no focal point is drawn there.
        assert frame.focal_point is not None and scene.focal.visible
        scene.show(replace(frame, focal_point=frame.head_position - frame.head_forward))
        assert not scene.focal.visible
        scene.show(frame)
        assert scene.focal.visible

        scene.idle("Waiting for trial 3")
        assert scene.hud.content == "Waiting for trial 3"
        assert not any(h.visible for h in (scene.cubes, scene.head, scene.focal, *scene.gaze.values()))
        assert not scene.start.disabled and scene.stop.disabled  # between trials: only Start
    finally:
        scene.close()
    assert started == [] and stopped == []  # GUI callbacks run only on a click


def test_buttons_call_their_callbacks_and_start_explains_itself() -> None:
    calls: list[str] = []
    replies = iter([None, "Waiting for the participant's preference (A or B)"])

    def start() -> str | None:
        calls.append("start")
        return next(replies)

    scene = ExperimenterScene.create(on_start=start, on_stop=lambda: calls.append("stop"))
    try:
        with RawClient(scene.port) as client:
            wait_for(lambda: len(scene.server.get_clients()) == 1, what="the raw client")
            wait_for(lambda: gui_by_label(client, "Stop") is not None, what="the buttons")
            assert not gui_by_label(client, "Start")["disabled"] and gui_by_label(client, "Stop")["disabled"]
            assert markdown(client) == [IDLE, ""]
            click(client, "Start")
            wait_for(lambda: calls == ["start"], what="the first click")
            scene.show(next(frames(1)))  # the trial runs: Stop is the only control
            wait_for(lambda: gui_by_label(client, "Start")["disabled"], what="Start disabled")
            assert not gui_by_label(client, "Stop")["disabled"]
            click(client, "Stop")
            wait_for(lambda: calls == ["start", "stop"], what="the stop click")
            scene.idle("trial stopped")
            wait_for(lambda: not gui_by_label(client, "Start")["disabled"], what="Start enabled")
            assert gui_by_label(client, "Stop")["disabled"]
            click(client, "Start")  # nothing to start: the reason shows under the buttons
            wait_for(lambda: "preference (A or B)" in markdown(client)[1], what="the notice")
            assert markdown(client)[0] == "trial stopped"
            scene.show(next(frames(1)))  # a trial started elsewhere clears the notice
            wait_for(lambda: markdown(client)[1] == "", what="the notice to clear")
    finally:
        scene.close()
    assert calls == ["start", "stop", "start"]


def test_buttons_without_callbacks_are_disabled(experimenter_scene: ExperimenterScene) -> None:
    assert experimenter_scene.start.disabled and experimenter_scene.stop.disabled


def test_close_frees_the_ports() -> None:
    participant, experimenter = ParticipantScene.create(), ExperimenterScene.create()
    ports = participant.port, experimenter.port
    assert ports[0] != ports[1] and not any(_port_is_free(p) for p in ports)
    participant.close()
    experimenter.close()
    assert all(_port_is_free(p) for p in ports)


def test_cubes_send_rotations_and_colours_only_when_they_change(participant_scene: ParticipantScene) -> None:
    sent: list[str] = []
    handle = participant_scene.cubes
    queue = handle._queue_update
    handle._queue_update = lambda name, value: (sent.append(name), queue(name, value))  # type: ignore[method-assign]
    rotations = colours = None
    expected = {"batched_positions": 0, "batched_wxyzs": 0, "batched_colors": 0}
    for frame in frames(N_FRAMES):
        participant_scene.show(frame)
        expected["batched_positions"] += 1
        expected["batched_wxyzs"] += rotations is None or not np.array_equal(rotations, frame.task.rotations)
        c8 = np.clip(frame.task.colours * 255, 0, 255).astype(np.uint8)
        expected["batched_colors"] += colours is None or not np.array_equal(colours, c8)
        rotations, colours = frame.task.rotations, c8
        _assert_cubes(handle, frame.task)
    assert {name: sent.count(name) for name in expected} == expected
    assert 0 < expected["batched_wxyzs"] < N_FRAMES / 10  # respawns only
    assert expected["batched_colors"] < N_FRAMES


def test_experimenter_draws_skippable_frames_at_its_rate(experimenter_scene: ExperimenterScene) -> None:
    now = [0.0]
    experimenter_scene.clock = lambda: now[0]
    server = experimenter_scene.server
    flush, flushes = server.flush, []
    server.flush = lambda: (flushes.append(1), flush())  # type: ignore[method-assign]
    drawn = []
    for i, frame in enumerate(frames(90)):  # one second of 90 Hz frames, a little jittery
        now[0] = i / 90 + (0.002 if i % 2 else 0.0)
        before = len(flushes)
        experimenter_scene.show(replace(frame, skippable=i < 89))
        drawn.append(len(flushes) > before)
    assert sum(drawn) == 31 and drawn[-1]  # every third frame (30 Hz), and the trial's last frame
    _assert_cubes(experimenter_scene.cubes, frame.task)
