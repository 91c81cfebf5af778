"""The participant's page in a real browser: the view follows the scene, never the participant.

Chromium (Debian's, through Playwright) opens /participant/{token} on a live server whose
participant scene is fed moving frames by a thread. It checks that the embedded viewer connects,
that the rendered cubes move, that the camera has the HMD lens, and that mouse drags, the wheel and
the keys of viser's camera controls (WASD, arrows, Q/E) leave the camera exactly where the server
put it, while the same gestures on a bare /viewer page do move it (so the probe can see motion).
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import httpx
import numpy as np
import pytest
import uvicorn

from app.api.routes.pages import set_viewer_lookup
from app.config import PROJECT_ROOT
from app.viewer.participant import FOV, ParticipantScene
from tests.utils.server import free_port
from tests.utils.study import login, make_experimenter, new_session
from tests.viewer.synthetic import CONTROLLER_NAMES, frames
from tests.viewer.wire import wait_for

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-component-update",
    "--disable-sync",
]
SCREENSHOT = PROJECT_ROOT / "test-artifacts" / "participant.png"
TICK = 1.0 / 90.0
VIEWPORT = {"width": 640, "height": 360}
CAMERA_KEYS = ["w", "a", "s", "d", "q", "e", "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight"]

# In the viewer's window. The cubes as rendered: the instance positions of the batched mesh.
CUBES_JS = """() => {
  const root = window.__viserMutable.nodeRefFromName['/cubes'];
  let mesh = null;
  root?.traverse((o) => { if (o.getPositionAt && o.instancesCount !== undefined) mesh = o; });
  if (mesh === null) return null;
  return Array.from({ length: mesh.instancesCount }, (_, i) => mesh.getPositionAt(i).toArray());
}"""
CAMERA_JS = (
    "() => { const c = window.__viserMutable.camera; return { fov: c.fov, pos: c.position.toArray() }; }"
)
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
CONNECTED_JS = """() => window.__viserMutable?.camera && !document.body.innerText.includes('Connecting...')"""


def _unavailable(message: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install playwright)")
    playwright = sync_playwright().start()
    try:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
    except Exception as exc:  # noqa: BLE001 - any launch failure means no browser
        playwright.stop()
        _unavailable(f"Chromium cannot start from {CHROMIUM} (apt-get install -y chromium): {exc}")
    try:
        yield chromium
    finally:
        chromium.close()
        playwright.stop()


@contextmanager
def _serve(app: Any) -> Iterator[str]:
    """uvicorn in a thread on a free port; yields the base URL."""
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        wait_for(lambda: server.started, what="uvicorn")
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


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


def _viewer_frame(page: Any) -> Any:
    page.wait_for_selector("#viewer:not([hidden])", timeout=15_000)
    wait_for(lambda: any("/viewer/" in f.url for f in page.frames), timeout=30.0, what="the viewer iframe")
    frame = next(f for f in page.frames if "/viewer/" in f.url)
    frame.wait_for_function(CONNECTED_JS, timeout=20_000, polling=100)
    return frame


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
        with _serve(app) as base, _feeding(scene) as feeder:
            make_experimenter(db_url, "alice")
            with httpx.Client(base_url=base) as http:
                session = new_session(http, login(http, "alice"))
            set_viewer_lookup(app, lambda session_id: scene.port if session_id == session["id"] else None)

            page = browser.new_page(viewport=VIEWPORT)
            page.goto(f"{base}/participant/{session['participant_token']}")
            frame = _viewer_frame(page)
            assert not [name for name in CONTROLLER_NAMES if name in page.content()]

            # The rendered cubes move with the task.
            frame.wait_for_function(f"() => ({CUBES_JS})()?.length === 6", timeout=10_000, polling=100)
            before = np.array(frame.evaluate(CUBES_JS))
            page.wait_for_timeout(500)
            after = np.array(frame.evaluate(CUBES_JS))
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
            SCREENSHOT.parent.mkdir(exist_ok=True)
            page.screenshot(path=str(SCREENSHOT))
            page.close()
    finally:
        scene.close()
