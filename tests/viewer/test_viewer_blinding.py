"""Blinding on the wire: a participant's browser never receives a controller's name.

A raw websocket client connects to each scene's server the way the browser does and records every
message (broadcast and per-client) while frames of a trial run with `controller="quadrant"`. The
participant's bytes must not contain any controller name; the experimenter's, as a control that the
capture sees what the scene draws, must contain "quadrant".
"""

from __future__ import annotations

import time

from app.viewer.experimenter import ExperimenterScene
from app.viewer.participant import ParticipantScene
from tests.viewer.synthetic import CONTROLLER_NAMES, frames
from tests.viewer.wire import RawClient, wait_for

N_FRAMES = 180  # two seconds at 90 Hz
TICK = 1.0 / 90.0


def _capture(scene: ParticipantScene | ExperimenterScene) -> RawClient:
    """Connect, run a paced trial of quadrant frames, an idle screen, and return the recording."""
    with RawClient(scene.port) as client:
        wait_for(lambda: len(scene.server.get_clients()) == 1, what="the raw client")
        start = time.perf_counter()
        for i, frame in enumerate(frames(N_FRAMES, controller="quadrant")):
            scene.show(frame)
            time.sleep(max(0.0, start + (i + 1) * TICK - time.perf_counter()))
        n = len(client.received)  # before: the idle screen may arrive before the next line runs
        scene.idle("Please wait for the next trial")
        wait_for(lambda: len(client.received) > n, what="the idle screen")
        time.sleep(0.2)
    return client


def test_participant_wire_never_names_a_controller(participant_scene: ParticipantScene) -> None:
    client = _capture(participant_scene)
    # The capture holds the per-frame stream: cube updates and this client's camera.
    assert {"SceneNodeUpdateMessage", "SetCameraPositionMessage", "SetCameraLookAtMessage"} <= client.types()
    assert len(client.received) >= N_FRAMES / 2
    payload = client.payload().lower()
    assert b"please wait for the next trial" in payload  # decoded text is searchable
    leaked = [name for name in CONTROLLER_NAMES if name.encode() in payload]
    assert leaked == [], f"the participant's viewer was sent {leaked}"


def test_experimenter_wire_names_the_controller(experimenter_scene: ExperimenterScene) -> None:
    client = _capture(experimenter_scene)
    assert b"quadrant" in client.payload()
