"""`aim_camera` leaves a client's camera exactly as viser's public setters would, and sends the same."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest
import viser
from numpy.testing import assert_allclose

from app.viewer import camera as camera_module
from app.viewer.camera import aim_camera
from app.viewer.participant import ParticipantScene
from tests.viewer.wire import RawClient, decode, wait_for


def _look_ats(client: RawClient) -> list[tuple[float, ...]]:
    """Every SetCameraLookAtMessage the client received, in order."""
    out = []
    for raw in list(client.received):
        size = int.from_bytes(raw[:8], "little")
        for message in msgspec.msgpack.decode(decode(raw)[:size])["messages"]:
            if message["type"] == "SetCameraLookAtMessage":
                out.append(tuple(message["look_at"]))
    return out


def _wait_until_pointed(scene: ParticipantScene, *clients: viser.ClientHandle) -> None:
    """The scene points a new client's camera from viser's thread pool: let that land first."""

    def pointed() -> bool:
        return all(np.allclose(c.camera.look_at, scene.look_at) for c in clients)

    wait_for(pointed, what="the connect callbacks")


def test_fast_path_equals_the_public_setters(participant_scene: ParticipantScene) -> None:
    assert camera_module._FAST, "written for the pinned viser version"
    server = participant_scene.server
    with RawClient(participant_scene.port) as fast_wire, RawClient(participant_scene.port) as public_wire:
        wait_for(lambda: len(server.get_clients()) == 2, what="two raw clients")
        fast, public = server.get_clients().values()
        _wait_until_pointed(participant_scene, fast, public)
        eye = np.array([0.2, -0.1, 1.35])
        rng = np.random.default_rng(0)
        targets = eye + rng.normal(size=(200, 3))
        targets[5] = targets[4]  # an unchanged pose sends nothing
        targets[9] = eye + [0.0, 0.0, 1.0]  # straight up: the up direction's fallback (public path)
        for target in targets:
            aim_camera(fast, eye, target)
            with public.atomic():
                public.camera.position = eye
                public.camera.look_at = target
            public.flush()
            for name in ("position", "look_at", "up_direction"):
                assert_allclose(getattr(fast.camera, name), getattr(public.camera, name), rtol=0, atol=0)
            # The same rotation, to rounding (the sign is viser's own choice in both).
            assert_allclose(fast.camera.wxyz, public.camera.wxyz, rtol=0, atol=1e-12)
        # viser replaces a queued camera message by a newer one, so the wire may skip some: each
        # message is one of the targets, bit for bit, and both clients end at the last one.
        last = tuple(targets[-1].tolist())
        for wire in (fast_wire, public_wire):
            wait_for(lambda wire=wire: _look_ats(wire)[-1:] == [last], what="the last look-at")
        sent = {tuple(t.tolist()) for t in targets} | {
            tuple(participant_scene.look_at.tolist())
        }  # on connect
        assert set(_look_ats(fast_wire)) <= sent and len(_look_ats(fast_wire)) > 1


def test_a_moving_eye_and_bad_input_take_the_public_setters(participant_scene: ParticipantScene) -> None:
    server = participant_scene.server
    with RawClient(participant_scene.port):
        wait_for(lambda: len(server.get_clients()) == 1, what="the raw client")
        (client,) = server.get_clients().values()
        _wait_until_pointed(participant_scene, client)
        aim_camera(client, np.array([1.0, 2.0, 1.35]), np.array([1.0, 3.0, 1.35]))
        assert_allclose(client.camera.position, [1.0, 2.0, 1.35])
        assert_allclose(client.camera.look_at, [1.0, 3.0, 1.35])
        with pytest.raises(ValueError):
            aim_camera(client, np.array([1.0, 2.0, 1.35]), np.array([np.nan, 3.0, 1.35]))
        assert_allclose(client.camera.look_at, [1.0, 3.0, 1.35])  # rolled back by viser
