"""The participant's page in a real browser: the view follows the scene, never the participant.

Chromium (Debian's, through Playwright) opens /participant/{token} on a live server whose
participant scene is fed moving frames by a thread. It checks that the embedded viewer connects,
that the rendered cubes move, that the camera has the HMD lens, and that mouse drags, the wheel and
the keys of viser's camera controls (WASD, arrows, Q/E) leave the camera exactly where the server
put it, while the same gestures on a bare /viewer page do move it (so the probe can see motion).
And that its countdown, after a reload, shows the running trial's time left, not its duration.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import httpx
import numpy as np
import pytest

from app.api.routes.pages import set_viewer_lookup
from app.viewer.participant import FOV, ParticipantScene
from tests.utils.study import finish_trial, login, make_experimenter, new_session, start_trial
from tests.viewer.browser import (
    BATCHED_POSITIONS_JS,
    CAMERA_JS,
    CONNECTED_JS,
    screenshot,
    serve,
    viewer_frame,
)
from tests.viewer.synthetic import CONTROLLER_NAMES, frames
from tests.viewer.wire import wait_for

TICK = 1.0 / 90.0
VIEWPORT = {"width": 640, "height": 360}
# The page rounds up to whole seconds and re-syncs with the server's time left every half second;
# seconds more under load (the machine is shared), still well apart from a restarted countdown.
COUNTDOWN_TOLERANCE_S = 2.5
CAMERA_KEYS = ["w", "a", "s", "d", "q", "e", "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight"]

# Records, every rendered frame from now on, how far the camera strayed from its pose at the start.
PROBE_JS = """() => {
  const camera = window.__viserMutable.camera;
  const p0 = camera.position.clone(), q0 = camera.quaternion.clone();
  const probe = { moved: 0, turned: 0, frames: 0 };
  const sample = () => {
    probe.moved = Math.max(probe.moved, camera.position.distanceTo(p0));
    const dot = Math.min(1, Math.abs(camera.quaternion.dot(q0)));
    probe.turned = Math.max(probe.turned, 2 * Math.acos(dot));
    probe.frames += 1;
    requestAnimationFrame(sample);
  };
  window.__lockProbe = probe;
  requestAnimationFrame(sample);
}"""


@dataclass
class Feeder:
    """Shows synthetic frames at 90 Hz; holding `lock` pauses it (the server camera stays put)."""

    scene: ParticipantScene
    lock: threading.Lock = field(default_factory=threading.Lock)
    done: threading.Event = field(default_factory=threading.Event)
    shown: int = 0

    def run(self) -> None:
        deadline = time.perf_counter()
        for frame in frames(None):
            if self.done.is_set():
                return
            with self.lock:
                self.scene.show(frame)
                self.shown += 1
            deadline = max(deadline + TICK, time.perf_counter())
            time.sleep(max(0.0, deadline - time.perf_counter()))


@contextmanager
def _feeding(scene: ParticipantScene) -> Iterator[Feeder]:
    feeder = Feeder(scene)
    thread = threading.Thread(target=feeder.run, daemon=True)
    thread.start()
    try:
        yield feeder
    finally:
        feeder.done.set()
        thread.join(timeout=5)


def _drags(page: Any) -> None:
    """Drags with each mouse button and the wheel (orbit, pan, dolly in viser's controls)."""
    cx, cy = VIEWPORT["width"] / 2, VIEWPORT["height"] / 2
    for button in ("left", "right", "middle"):
        page.mouse.move(cx, cy)
        page.mouse.down(button=button)
        for k in range(1, 5):
            page.mouse.move(cx + 40 * k, cy + 20 * k)
        page.mouse.up(button=button)
    page.mouse.wheel(0, 600)
    page.wait_for_timeout(200)


def _keys(page: Any) -> None:
    """Holds each key of viser's keyboard camera controls in turn."""
    for key in CAMERA_KEYS:
        page.keyboard.down(key)
        page.wait_for_timeout(80)
        page.keyboard.up(key)
    page.wait_for_timeout(200)


def _probe(page: Any, frame: Any, gesture: Any) -> dict[str, float]:
    """How far `gesture` on `page` moved the camera rendered in `frame` (metres, radians)."""
    frame.evaluate(PROBE_JS)
    gesture(page)
    return frame.evaluate("() => window.__lockProbe")


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)  # the browser, not the database
def test_participant_page_shows_moving_cubes_with_a_locked_camera(browser, app, db_url) -> None:  # type: ignore[no-untyped-def]
    scene = ParticipantScene.create()
    try:
        with serve(app) as base, _feeding(scene) as feeder:
            make_experimenter(db_url, "alice")
            with httpx.Client(base_url=base) as http:
                session = new_session(http, login(http, "alice"))
            set_viewer_lookup(app, lambda session_id: scene.port if session_id == session["id"] else None)

            page = browser.new_page(viewport=VIEWPORT)
            page.goto(f"{base}/participant/{session['participant_token']}")
            frame = viewer_frame(page)
            assert not [name for name in CONTROLLER_NAMES if name in page.content()]

            # The rendered cubes move with the task.
            frame.wait_for_function(
                f"() => ({BATCHED_POSITIONS_JS})('/cubes')?.length === 6", timeout=10_000, polling=100
            )
            before = np.array(frame.evaluate(BATCHED_POSITIONS_JS, "/cubes"))
            page.wait_for_timeout(500)
            after = np.array(frame.evaluate(BATCHED_POSITIONS_JS, "/cubes"))
            assert np.abs(after - before).max() > 0.2, "the cubes did not move in the browser"
            assert feeder.shown > 45

            # The HMD lens.
            assert math.isclose(frame.evaluate(CAMERA_JS)["fov"], math.degrees(FOV), abs_tol=0.01)

            # The lock: with the server camera held still, no gesture may move the view.
            with feeder.lock:
                page.wait_for_timeout(400)  # the last camera update lands
                page.keyboard.press("Tab")  # would move the focus into the viewer if it could take it
                probes = {"drags": _probe(page, frame, _drags), "keys": _probe(page, frame, _keys)}
                (client,) = scene.server.get_clients().values()
                reported_eye, reported_target = client.camera.position.copy(), client.camera.look_at.copy()
                expected_eye, expected_target = scene.eye.copy(), scene.look_at.copy()
            for gesture, probe in probes.items():
                assert probe["frames"] > 5, f"the viewer did not render during the {gesture}"
                assert probe["moved"] < 1e-6 and probe["turned"] < 1e-6, (
                    f"{gesture} moved the camera: {probe}"
                )
            # What the browser reports is where the server put it: the virtual head (viser frame).
            np.testing.assert_allclose(reported_eye, expected_eye, atol=1e-3)
            np.testing.assert_allclose(reported_target, expected_target, atol=1e-3)

            # Control: each kind of gesture does move the bare viewer's camera, so the probe sees motion.
            bare = browser.new_page(viewport=VIEWPORT)
            with feeder.lock:
                bare.goto(f"{base}/viewer/?websocket=ws://127.0.0.1:{scene.port}")
                bare.wait_for_function(CONNECTED_JS, timeout=20_000, polling=100)
                bare.wait_for_timeout(400)
                controls = {
                    "drags": _probe(bare, bare.main_frame, _drags),
                    "keys": _probe(bare, bare.main_frame, _keys),
                }
                bare.close()
                wait_for(lambda: len(scene.server.get_clients()) == 1, what="the bare viewer to leave")
            for gesture, control in controls.items():
                assert control["moved"] > 0.01 or control["turned"] > 0.01, (
                    f"{gesture}: the probe saw no motion"
                )

            page.wait_for_timeout(300)
            screenshot(page, "participant.png")
            page.close()
    finally:
        scene.close()


def _countdown(page: Any) -> int | None:
    """The page's countdown in seconds (None while it shows none)."""
    text = page.inner_text("#countdown").strip()
    if not text:
        return None
    minutes, seconds = text.split(":")
    return 60 * int(minutes) + int(seconds)


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)  # the browser, not the database
def test_participant_countdown_survives_a_reload(browser, app, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url, "alice")
    with serve(app) as base, httpx.Client(base_url=base) as http:
        auth = login(http, "alice")
        session = new_session(http, auth)
        trial = session["next"]["trial"]
        duration = trial["duration_s"]
        page = browser.new_page(viewport=VIEWPORT)
        page.goto(f"{base}/participant/{session['participant_token']}")
        page.wait_for_selector("#notice:not([hidden])")
        assert _countdown(page) is None  # nothing runs yet

        # The stored start is what counts (a trial started over REST runs with no live runtime).
        start_trial(http, auth, trial["id"])
        started = time.monotonic()
        for reload in (False, True):
            if reload:
                page.wait_for_timeout(3000)
                page.reload()
            page.wait_for_function("() => document.querySelector('#countdown').textContent !== ''")
            left, expected = _countdown(page), duration - (time.monotonic() - started)
            assert left is not None and abs(left - expected) <= COUNTDOWN_TOLERANCE_S, (left, expected)
        assert left <= duration - 2, f"the reloaded page restarted the countdown at {left} s"
        assert page.inner_text("#label") == "Practice"

        finish_trial(http, auth, trial["id"], {})
        page.wait_for_function("() => document.querySelector('#countdown').textContent === ''")
        page.close()
