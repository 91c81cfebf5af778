"""Browser-test helpers: Debian's Chromium through Playwright, a server in a thread, viewer probes.

`playwright install` cannot download browsers here, so the system's /usr/bin/chromium runs with
software WebGL (shared/notes/viser.md). Screenshots go to test-artifacts/ at the project root
(git-ignored).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any
from urllib.parse import quote, urlsplit

import pytest
import uvicorn

from app.config import PROJECT_ROOT
from tests.utils.server import free_port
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
ARTIFACTS = PROJECT_ROOT / "test-artifacts"
PAGE_WAIT_S = 60.0  # for a page to load and connect: generous, the machine is shared with other jobs

# In a viewer's window: connected (the camera exists and the "Connecting..." overlay is gone).
CONNECTED_JS = """() => window.__viserMutable?.camera && !document.body.innerText.includes('Connecting...')"""
# The instance positions of the batched mesh under scene node `name`, as rendered (null before it exists).
BATCHED_POSITIONS_JS = """(name) => {
  const root = window.__viserMutable.nodeRefFromName[name];
  let mesh = null;
  root?.traverse((o) => { if (o.getPositionAt && o.instancesCount !== undefined) mesh = o; });
  if (mesh === null) return null;
  return Array.from({ length: mesh.instancesCount }, (_, i) => mesh.getPositionAt(i).toArray());
}"""
CAMERA_JS = """() => {
  const c = window.__viserMutable.camera;
  return { fov: c.fov, pos: c.position.toArray(), quat: c.quaternion.toArray() };
}"""
# A scene node's pose and visibility (null before it exists).
NODE_JS = """(name) => {
  const o = window.__viserMutable.nodeRefFromName[name];
  return o ? { visible: o.visible, pos: o.position.toArray(), quat: o.quaternion.toArray() } : null;
}"""


def unavailable(message: str) -> None:
    """No browser: a failure in CI, a skip elsewhere."""
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


@contextmanager
def chromium() -> Iterator[Any]:
    """A headless Chromium (Playwright's Browser)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        unavailable("playwright is not installed (pip install playwright)")
    playwright = sync_playwright().start()
    try:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
    except Exception as exc:  # noqa: BLE001 - any launch failure means no browser
        playwright.stop()
        unavailable(f"Chromium cannot start from {CHROMIUM} (apt-get install -y chromium): {exc}")
    try:
        yield browser
    finally:
        browser.close()
        playwright.stop()


@contextmanager
def serve(app: Any) -> Iterator[str]:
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


def viewer_url(base: str, path: str, token: str) -> str:
    """The /viewer/ page on a scene through the server's signed-in proxy at `path`, as the pages open it."""
    socket = f"{base.replace('http://', 'ws://')}{path}?token={quote(token, safe='')}"
    return f"{base}/viewer/?websocket={quote(socket, safe='')}&hideViserLogo"


def websockets_of(page: Any) -> list[str]:
    """The URLs of the WebSockets `page` opens from now on (viser's, opened in a worker, included)."""
    urls: list[str] = []
    page.on("websocket", lambda ws: urls.append(ws.url))
    return urls


def assert_proxied(urls: list[str], base: str, path: str) -> None:
    """The viewer connected, only ever to the server's own host and port at `path` (signed in), never
    to a scene's raw viser port."""
    assert urls, "the viewer opened no WebSocket"
    own = urlsplit(base).netloc
    for url in urls:
        parts = urlsplit(url)
        assert (parts.scheme, parts.netloc, parts.path) == ("ws", own, path), url
        assert parts.query.startswith("token="), url


def viewer_frame(page: Any) -> Any:
    """The participant page's embedded viewer, once connected."""
    page.wait_for_selector("#viewer:not([hidden])", timeout=PAGE_WAIT_S * 1000)
    deadline = time.monotonic() + PAGE_WAIT_S
    while not any("/viewer/" in f.url for f in page.frames):
        assert time.monotonic() < deadline, "timed out waiting for the viewer iframe"
        # A Playwright call, not a sleep: only while one runs are the frame's navigation events delivered.
        page.wait_for_timeout(50)
    frame = next(f for f in page.frames if "/viewer/" in f.url)
    frame.wait_for_function(CONNECTED_JS, timeout=PAGE_WAIT_S * 1000, polling=100)
    return frame


def screenshot(page: Any, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / name))
