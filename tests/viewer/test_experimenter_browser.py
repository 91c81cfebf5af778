"""The experimenter's view in a real browser: Start runs the session's next trial, Stop aborts it.

Chromium opens `/viewer/` on a live server's experimenter scene through the server's signed-in
proxy (as the dashboard embeds it: never the scene's raw port), presses Start in viser's panel,
sees the trial run in the rendered scene (the cubes move, the head frame shows), presses Stop, and
finds over REST that the trial was aborted with the experimenter's reason. The buttons are enabled
only when they can act.
"""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np
import pytest

from app.config import PROJECT_ROOT
from tests.utils.study import API, login, make_experimenter, register, start_session
from tests.viewer.browser import (
    BATCHED_POSITIONS_JS,
    CONNECTED_JS,
    NODE_JS,
    PAGE_WAIT_S,
    assert_proxied,
    screenshot,
    serve,
    viewer_url,
    websockets_of,
)
from tests.viewer.wire import wait_for

VIEWPORT = {"width": 960, "height": 540}
# The paper's protocol with a familiarization long enough never to end before the test stops it.
PROTOCOL = (
    (PROJECT_ROOT / "study_protocols" / "vr_four_tasks.yaml")
    .read_text()
    .replace("name: vr_four_tasks", "name: vr_long_familiarization")
    .replace("familiarization_s: 30", "familiarization_s: 600")
)


def _running(http: httpx.Client, auth: dict[str, str], session_id: int) -> int | None:
    return http.get(f"{API}/sessions/{session_id}/live", headers=auth).json()["running_trial"]


def _buttons(page: Any) -> dict[str, bool]:
    """Which of Start and Stop the browser shows enabled."""
    return {name: page.get_by_role("button", name=name).is_enabled() for name in ("Start", "Stop")}


def _wait_buttons(page: Any, *, start: bool, stop: bool) -> None:
    expected = {"Start": start, "Stop": stop}
    wait_for(lambda: _buttons(page) == expected, timeout=PAGE_WAIT_S, what=f"the buttons to be {expected}")


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)  # the browser, not the database
def test_start_and_stop_in_the_experimenter_view(browser, app, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url, "alice")
    with serve(app) as base, httpx.Client(base_url=base) as http:
        auth = login(http, "alice")
        r = http.post(f"{API}/studies", json={"name": "long", "protocol_yaml": PROTOCOL}, headers=auth)
        assert r.status_code == 201, r.text
        session = start_session(http, auth, r.json()["id"], register(http, auth))
        sid = session["id"]
        first = session["next"]["trial"]  # linear pursuit's familiarization
        r = http.post(f"{API}/sessions/{sid}/live", json={"source": "simulated", "seed": 1}, headers=auth)
        assert r.status_code == 200, r.text
        port = r.json()["experimenter_viewer_port"]

        errors: list[str] = []
        page = browser.new_page(viewport=VIEWPORT)
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        sockets = websockets_of(page)
        proxy = f"{API}/sessions/{sid}/viewer"
        page.goto(viewer_url(base, proxy, auth["Authorization"].removeprefix("Bearer ")))
        page.wait_for_function(CONNECTED_JS, timeout=PAGE_WAIT_S * 1000, polling=100)
        page.get_by_text("No trial running.").wait_for(timeout=PAGE_WAIT_S * 1000)
        assert _buttons(page) == {"Start": True, "Stop": False}
        assert page.evaluate(NODE_JS, "/head")["visible"] is False

        page.get_by_role("button", name="Start").click()
        wait_for(
            lambda: _running(http, auth, sid) == first["id"], timeout=PAGE_WAIT_S, what="the trial to run"
        )
        page.get_by_text("Time left").wait_for(timeout=PAGE_WAIT_S * 1000)
        page.wait_for_function(
            f"() => ({BATCHED_POSITIONS_JS})('/targets')?.length === 1",
            timeout=PAGE_WAIT_S * 1000,
            polling=100,
        )
        _wait_buttons(page, start=False, stop=True)
        before = np.array(page.evaluate(BATCHED_POSITIONS_JS, "/targets"))
        wait_for(
            lambda: np.abs(np.array(page.evaluate(BATCHED_POSITIONS_JS, "/targets")) - before).max() > 0.05,
            timeout=PAGE_WAIT_S,
            what="the pursuit cube to move in the browser",
        )
        assert page.evaluate(NODE_JS, "/head")["visible"] is True
        assert "linear_pursuit" in page.inner_text("body") and "familiarization" in page.inner_text("body")
        screenshot(page, "experimenter.png")

        page.get_by_role("button", name="Stop").click()
        wait_for(lambda: _running(http, auth, sid) is None, timeout=PAGE_WAIT_S, what="the trial to stop")
        page.get_by_text("trial stopped").wait_for(timeout=PAGE_WAIT_S * 1000)
        _wait_buttons(page, start=True, stop=False)
        rows = http.get(f"{API}/studies/{session['study_id']}/export/trials", headers=auth).json()
        stopped = next(row for row in rows if row["trial_id"] == first["id"])
        assert stopped["status"] == "aborted" and stopped["abort_reason"] == "stopped by the experimenter"
        step = http.get(f"{API}/sessions/{sid}/next", headers=auth).json()
        assert step["trial"]["status"] == "pending" and step["trial"]["id"] != first["id"]  # its replacement
        page.close()
        assert errors == []
        assert_proxied(sockets, base, proxy)  # the scene moved and took clicks, over the server's port
        assert not any(f":{port}" in url for url in sockets)
