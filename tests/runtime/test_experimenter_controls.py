"""The experimenter view's Start and Stop, clicked over viser's wire, drive the stored session flow.

A raw client connects to a live session's experimenter scene the way the browser does and presses
its buttons: Start runs the session's next trial (the same as `POST /trials/{id}/run`), Stop
aborts it with the experimenter's reason, the buttons follow whether a trial runs, and when there
is nothing to run the panel says why instead of anything failing.
"""

from __future__ import annotations

import time
import uuid
from typing import Any

from sqlalchemy import update

from app.db.engine import make_engine
from app.db.models import Trial
from tests.utils.study import API, login, make_experimenter, register, start_session
from tests.viewer.wire import RawClient, click, gui_by_label, markdown, wait_for

PROTOCOL = """
name: controls
title: Start and Stop from the experimenter view
version: 1
layer: vr
controllers: [quadrant, vector]
tasks:
  - {{name: linear_pursuit, familiarization_s: {familiarization}, trial_s: 0.5}}
comparison: {{scheme: knockout, allow_no_preference: true, tie_policy: random_advance}}
scoring: {{source: task_engine, normalization: none, average_repeats: true}}
blinding: {{labels: [A, B], experimenter_blinded: {blinded}}}
randomization: {{seed: 3}}
"""


def _live_session(client, auth, *, familiarization: float, blinded: bool = False) -> tuple[dict, int]:  # type: ignore[no-untyped-def]
    """A session of the short protocol with a simulated participant: (session, experimenter port)."""
    r = client.post(
        f"{API}/studies",
        json={
            "name": f"controls-{uuid.uuid4().hex[:6]}",
            "protocol_yaml": PROTOCOL.format(familiarization=familiarization, blinded=str(blinded).lower()),
        },
        headers=auth,
    )
    assert r.status_code == 201, r.text
    session = start_session(client, auth, r.json()["id"], register(client, auth))
    r = client.post(f"{API}/sessions/{session['id']}/live", json={"source": "simulated"}, headers=auth)
    assert r.status_code == 200, r.text
    return session, r.json()["experimenter_viewer_port"]


def _running(client, auth, session_id: int) -> int | None:  # type: ignore[no-untyped-def]
    return client.get(f"{API}/sessions/{session_id}/live", headers=auth).json()["running_trial"]


def _enabled(viewer: RawClient, label: str) -> bool:
    button = gui_by_label(viewer, label)
    return button is not None and not button["disabled"]


def _trials(client, auth, session: dict) -> list[dict[str, Any]]:  # type: ignore[no-untyped-def]
    r = client.get(f"{API}/studies/{session['study_id']}/export/trials", headers=auth)
    assert r.status_code == 200, r.text
    return r.json()


def _start_and_finish(client, auth, viewer: RawClient, session_id: int) -> None:  # type: ignore[no-untyped-def]
    """Press Start and wait until the trial it started has ended."""
    before = client.get(f"{API}/sessions/{session_id}/next", headers=auth).json()["trial"]["id"]
    click(viewer, "Start")
    wait_for(lambda: _running(client, auth, session_id) is not None, what="the trial to start")
    wait_for(lambda: _running(client, auth, session_id) is None, timeout=20, what="the trial to end")
    wait_for(lambda: _enabled(viewer, "Start"), what="Start enabled again")
    step = client.get(f"{API}/sessions/{session_id}/next", headers=auth).json()
    assert step["kind"] == "answer" or step["trial"]["id"] != before


def test_start_runs_the_next_trial_stop_aborts_it_and_nothing_to_run_is_explained(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    session, port = _live_session(client, auth, familiarization=3.0)
    sid = session["id"]
    with RawClient(port) as viewer:
        wait_for(lambda: gui_by_label(viewer, "Stop") is not None, what="the buttons")
        assert _enabled(viewer, "Start") and not _enabled(viewer, "Stop")

        # Start runs the session's next trial (the familiarization), Stop aborts it.
        first = session["next"]["trial"]
        click(viewer, "Start")
        wait_for(lambda: _running(client, auth, sid) == first["id"], what="the familiarization to run")
        wait_for(lambda: _enabled(viewer, "Stop") and not _enabled(viewer, "Start"), what="Stop enabled")
        click(viewer, "Stop")
        wait_for(lambda: _running(client, auth, sid) is None, what="the trial to stop")
        wait_for(lambda: _enabled(viewer, "Start") and not _enabled(viewer, "Stop"), what="Start enabled")
        rows = {row["trial_id"]: row for row in _trials(client, auth, session)}
        assert rows[first["id"]]["status"] == "aborted"
        assert rows[first["id"]]["abort_reason"] == "stopped by the experimenter"
        assert rows[first["id"]]["recording_path"]  # what ran is kept

        # Its replacement, then both comparison trials, each from one click.
        for _ in range(3):
            _start_and_finish(client, auth, viewer, sid)
        rows = _trials(client, auth, session)
        assert [r["status"] for r in rows if r["kind"] == "comparison"] == ["finished", "finished"]
        assert all(r["score"] is not None for r in rows if r["kind"] == "comparison")
        audit = client.get(f"{API}/sessions/{sid}/audit", headers=auth).json()
        started = [e for e in audit if e["kind"] == "trial.started"]
        assert len(started) == 4 and {e["actor"] for e in started} == {"experimenter-view"}

        # Nothing to run: the panel says what the session waits for; nothing starts or fails.
        step = client.get(f"{API}/sessions/{sid}/next", headers=auth).json()
        assert step["kind"] == "answer"
        click(viewer, "Start")
        labels = f"{step['comparison']['first_label']} or {step['comparison']['second_label']}"
        wait_for(lambda: f"preference ({labels})" in markdown(viewer)[-1], what="the waiting notice")
        time.sleep(0.2)
        assert _running(client, auth, sid) is None and len(_trials(client, auth, session)) == 4
        r = client.post(
            f"{API}/comparisons/{step['comparison']['id']}/answer", json={"answer": "none"}, headers=auth
        )
        assert r.status_code == 200, r.text
        click(viewer, "Start")
        wait_for(lambda: markdown(viewer)[-1] == "The session is finished.", what="the finished notice")
        assert client.get(f"{API}/sessions/{sid}", headers=auth).json()["status"] == "finished"


def test_a_double_click_starts_one_trial(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    session, port = _live_session(client, auth, familiarization=2.0)
    sid = session["id"]
    with RawClient(port) as viewer:
        wait_for(lambda: gui_by_label(viewer, "Start") is not None, what="the buttons")
        click(viewer, "Start")
        click(viewer, "Start")  # both clicks' callbacks run at once on viser's thread pool
        wait_for(lambda: _running(client, auth, sid) is not None, what="the trial to start")
        time.sleep(0.5)
        click(viewer, "Stop")
        wait_for(lambda: _running(client, auth, sid) is None, what="the trial to stop")
    audit = client.get(f"{API}/sessions/{sid}/audit", headers=auth).json()
    assert [e["kind"] for e in audit if e["kind"].startswith("trial.")] == ["trial.started", "trial.aborted"]


def test_a_blinded_experimenter_is_told_why_without_the_controller(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    session, port = _live_session(client, auth, familiarization=0, blinded=True)
    trial = session["next"]["trial"]
    assert trial["kind"] == "comparison" and trial["controller"] is None  # blinded over REST too
    # A checkpoint gone after the study was created: the trial's controller cannot be loaded.
    engine = make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(update(Trial).where(Trial.id == trial["id"]).values(controller="quadrant-missing"))
    engine.dispose()
    with RawClient(port) as viewer:
        wait_for(lambda: gui_by_label(viewer, "Start") is not None, what="the buttons")
        click(viewer, "Start")
        wait_for(lambda: markdown(viewer)[-1] != "", what="the notice")
        notice = markdown(viewer)[-1]
    assert f"Trial {trial['id']}, label {trial['label']}, cannot start" in notice
    assert not any(name in notice for name in ("quadrant", "vector", "mlp", "lstm"))
    step = client.get(f"{API}/sessions/{session['id']}/next", headers=auth).json()
    assert step["trial"]["id"] == trial["id"] and step["trial"]["status"] == "pending"  # nothing changed
