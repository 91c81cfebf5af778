"""A whole simulated VR session of the paper's protocol, live on a real server, watched in Chromium.

The server runs in its own process (uvicorn on the app, as a lab serves it). A simulated
participant (sped up) does all 28 trials of `vr_four_tasks`; the experimenter's side is REST (run
each trial, give the answers between comparisons) while BOTH the participant's page and the
experimenter's view stay open in the browser for the whole run, both through the server's
signed-in proxy (never a scene's raw port). Each page carries a probe that
counts, every rendered frame, whether its camera, cubes or head frame changed, so each trial's
updates are seen however slowly the test polls. At the end: every trial finished (comparisons with
a score), each page saw every trial move, no page logged an error or lost its connection, and every
recording reads back through the loaders. Screenshots of both views go to test-artifacts/.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from app.db.migrate import upgrade
from app.gaze.raw import load_raw_trial
from tests.utils.server import LiveServer
from tests.utils.study import API, create_study, login, make_experimenter, register, start_session
from tests.viewer.browser import (
    BATCHED_POSITIONS_JS,
    CONNECTED_JS,
    PAGE_WAIT_S,
    assert_proxied,
    screenshot,
    viewer_frame,
    viewer_url,
    websockets_of,
)
from tests.viewer.synthetic import CONTROLLER_NAMES

SPEED = 30  # a 30 s trial in about a second of wall time (more when the machine is busy)
TRIALS = 4 * 7  # per task: a familiarization and three comparisons of two trials
TRIAL_TIMEOUT_S = 120.0
VIEWPORT = {"width": 800, "height": 450}

# Counts, every rendered frame, which of the watched things changed since the frame before: the
# camera pose, the batched cubes under `cubes`, the pose of the node `node` (null: none).
PROBE_JS = (
    """([cubes, node]) => {
  const m = window.__viserMutable;
  const positions = """
    + BATCHED_POSITIONS_JS
    + """;
  const read = () => {
    const n = node === null ? null : m.nodeRefFromName[node];
    return {
      camera: [...m.camera.position.toArray(), ...m.camera.quaternion.toArray()],
      cubes: (positions(cubes) ?? []).flat(),
      node: n ? [...n.position.toArray(), ...n.quaternion.toArray()] : [],
    };
  };
  const differs = (a, b) => a.length !== b.length || a.some((x, i) => Math.abs(x - b[i]) > 1e-6);
  const probe = { frames: 0, camera: 0, cubes: 0, node: 0 };
  let last = read();
  const sample = () => {
    const now = read();
    for (const key of ["camera", "cubes", "node"]) if (differs(now[key], last[key])) probe[key] += 1;
    last = now;
    probe.frames += 1;
    requestAnimationFrame(sample);
  };
  window.__changes = probe;
  requestAnimationFrame(sample);
}"""
)
READ_PROBE_JS = "() => ({ ...window.__changes })"


class Watched:
    """One open page: its viewer frame, its probe, and what it logged."""

    def __init__(self, page: Any, frame: Any, cubes: str, node: str | None) -> None:
        self.page, self.frame, self.errors = page, frame, []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        frame.evaluate(PROBE_JS, [cubes, node])

    def changes(self) -> dict[str, int]:
        assert self.frame.evaluate(CONNECTED_JS), "the viewer lost its connection"
        return self.frame.evaluate(READ_PROBE_JS)


@pytest.fixture
def server(tmp_path: Path) -> Iterator[LiveServer]:
    url = f"sqlite:///{tmp_path / 'live.db'}"
    upgrade(url)
    make_experimenter(url)
    (tmp_path / "data").mkdir()
    live = LiveServer(database_url=url, data_dir=tmp_path / "data")
    live.start()
    try:
        yield live
    finally:
        live.stop()


def _running(http: httpx.Client, auth: dict[str, str], session_id: int) -> int | None:
    r = http.get(f"{API}/sessions/{session_id}/live", headers=auth)
    assert r.status_code == 200, r.text
    return r.json()["running_trial"]


@pytest.mark.slow
@pytest.mark.timeout(420)
def test_a_whole_simulated_vr_session_runs_live_with_both_views_open(browser, server) -> None:  # type: ignore[no-untyped-def]
    began = time.monotonic()
    with httpx.Client(base_url=server.base_url, timeout=30) as http:
        auth = login(http)
        study = create_study(http, auth, "vr_four_tasks")
        session = start_session(http, auth, study["id"], register(http, auth))
        sid = session["id"]
        r = http.post(
            f"{API}/sessions/{sid}/live",
            json={"source": "simulated", "seed": 5, "speed": SPEED},
            headers=auth,
        )
        assert r.status_code == 200, r.text
        ports = r.json()

        participant_page = browser.new_page(viewport=VIEWPORT)
        participant_sockets = websockets_of(participant_page)
        participant_page.goto(f"{server.base_url}/participant/{session['participant_token']}")
        participant = Watched(participant_page, viewer_frame(participant_page), "/cubes", None)
        experimenter_page = browser.new_page(viewport=VIEWPORT)
        experimenter_sockets = websockets_of(experimenter_page)
        proxy = f"{API}/sessions/{sid}/viewer"
        token = auth["Authorization"].removeprefix("Bearer ")
        experimenter_page.goto(viewer_url(server.base_url, proxy, token))
        experimenter_page.wait_for_function(CONNECTED_JS, timeout=PAGE_WAIT_S * 1000, polling=100)
        experimenter = Watched(experimenter_page, experimenter_page.main_frame, "/targets", "/head")

        seen: list[dict[str, Any]] = []  # per trial: its step and what each page saw change
        participant_text: list[str] = []
        pictured = False
        step = http.get(f"{API}/sessions/{sid}/next", headers=auth).json()
        while step["kind"] != "finished":
            if step["kind"] == "answer":
                answer = ("first", "second", "none")[step["comparison"]["index"] % 3]
                r = http.post(
                    f"{API}/comparisons/{step['comparison']['id']}/answer",
                    json={"answer": answer},
                    headers=auth,
                )
                assert r.status_code == 200, r.text
            else:
                before = participant.changes(), experimenter.changes()
                r = http.post(f"{API}/trials/{step['trial']['id']}/run", headers=auth)
                assert r.status_code == 202, r.text
                deadline = time.monotonic() + TRIAL_TIMEOUT_S
                while _running(http, auth, sid) is not None:
                    assert time.monotonic() < deadline, f"trial {step['trial']['id']} did not end"
                    participant_text.append(participant_page.inner_text("body"))
                    if not pictured and "Time left" in experimenter_page.inner_text("body"):
                        pictured = True  # one picture of each view while a trial runs
                        screenshot(experimenter_page, "vr_session_experimenter.png")
                        screenshot(participant_page, "vr_session_participant.png")
                    time.sleep(0.1)
                after = participant.changes(), experimenter.changes()
                seen.append(
                    {
                        "trial": step["trial"],
                        "participant": {k: after[0][k] - before[0][k] for k in after[0]},
                        "experimenter": {k: after[1][k] - before[1][k] for k in after[1]},
                    }
                )
            step = http.get(f"{API}/sessions/{sid}/next", headers=auth).json()
        run_s = time.monotonic() - began

        # Both pages were drawn and updated during every trial; the participant's view turned with
        # the controller in every comparison, the experimenter's head frame with it.
        assert len(seen) == TRIALS
        for trial in seen:
            p, e = trial["participant"], trial["experimenter"]
            assert p["frames"] > 0 and e["frames"] > 0, trial
            assert p["cubes"] > 0 and e["cubes"] > 0, trial
            if trial["trial"]["kind"] == "comparison":
                assert p["camera"] > 0 and e["node"] > 0, trial
        assert participant.errors == [] and experimenter.errors == []
        # Both views moved over the server's own port, never a raw viser port.
        assert_proxied(participant_sockets, server.base_url, f"{API}/participant/viewer")
        assert_proxied(experimenter_sockets, server.base_url, proxy)
        raw = [f":{ports[key]}" for key in ("participant_viewer_port", "experimenter_viewer_port")]
        assert not [url for url in participant_sockets + experimenter_sockets if any(p in url for p in raw)]
        assert not [
            name for name in CONTROLLER_NAMES if any(name in text.lower() for text in participant_text)
        ]

        # Every trial finished, comparisons with their task score, and the points add up.
        rows = http.get(f"{API}/studies/{study['id']}/export/trials", headers=auth).json()
        assert len(rows) == TRIALS and all(row["status"] == "finished" for row in rows)
        comparisons = [row for row in rows if row["kind"] == "comparison"]
        assert all(row["score"] is not None and 0 <= row["score"] <= row["max_score"] for row in comparisons)
        assert max(row["score"] for row in comparisons) > 0
        points = http.get(f"{API}/studies/{study['id']}/export/points", headers=auth).json()
        assert sum(p["points"] for p in points) == pytest.approx(4.0)

        # Every recording reads back through the loaders, whole, and as served over REST.
        for row in rows:
            recording = load_raw_trial(Path(row["recording_path"]))
            assert recording.task == row["task"] and recording.targets is not None
            assert len(recording) == int(round(row["duration_s"] * 90))
            turned = np.ptp(recording.head, axis=0).max()
            assert (turned > 0.01) == (row["kind"] == "comparison"), (row["trial_id"], turned)
        served = http.get(f"{API}/trials/{rows[-1]['trial_id']}/recording", headers=auth)
        assert served.status_code == 200 and served.content == Path(rows[-1]["recording_path"]).read_bytes()
    fewest = {
        role: {k: min(t[role][k] for t in seen) for k in seen[0][role]}
        for role in ("participant", "experimenter")
    }
    print(f"\nwhole VR session, {TRIALS} trials at speed {SPEED} with both views open: {run_s:.0f} s")
    print(f"fewest changed frames in a trial: {fewest}")
