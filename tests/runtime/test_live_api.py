"""Live trials over REST: a replayed recording and a real LSL stream drive trials whose scores and
recordings are stored, with predictions on the WebSocket stream."""

from __future__ import annotations

import threading
import time
import uuid

import numpy as np
import pylsl
import pytest
from starlette.websockets import WebSocketDisconnect

from app.gaze.raw import load_raw_trial
from tests.utils.study import login, make_experimenter, register, start_session

SHORT_PROTOCOL = """
name: live_short
title: Short live protocol for tests
version: 1
layer: vr
controllers: [quadrant, vector]
tasks:
  - {name: rapid_search, familiarization_s: 0.3, trial_s: 0.6}
comparison: {scheme: knockout, allow_no_preference: true, tie_policy: random_advance}
scoring: {source: task_engine, normalization: none, average_repeats: true}
randomization: {seed: 7}
"""


def _study(client, auth) -> dict:  # type: ignore[no-untyped-def]
    r = client.post(
        "/api/v1/studies",
        json={"name": f"live-{uuid.uuid4().hex[:6]}", "protocol_yaml": SHORT_PROTOCOL},
        headers=auth,
    )
    assert r.status_code == 201, r.text
    return r.json()


def _wait_not_running(client, auth, session_id: int, timeout: float = 20.0) -> dict:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = client.get(f"/api/v1/sessions/{session_id}/live", headers=auth).json()
        if status["running_trial"] is None:
            return client.get(f"/api/v1/sessions/{session_id}/next", headers=auth).json()
        time.sleep(0.05)
    raise AssertionError("trial did not end")


def _run_session_live(client, auth, session_id: int) -> list[dict]:  # type: ignore[no-untyped-def]
    finished = []
    step = client.get(f"/api/v1/sessions/{session_id}/next", headers=auth).json()
    while step["kind"] != "finished":
        if step["kind"] == "trial":
            r = client.post(f"/api/v1/trials/{step['trial']['id']}/run", headers=auth)
            assert r.status_code == 202, r.text
            step = _wait_not_running(client, auth, session_id)
            finished.append(r.json())
        else:
            r = client.post(
                f"/api/v1/comparisons/{step['comparison']['id']}/answer",
                json={"answer": "none"},
                headers=auth,
            )
            assert r.status_code == 200, r.text
            step = client.get(f"/api/v1/sessions/{session_id}/next", headers=auth).json()
    return finished


def test_replayed_recording_runs_a_session_live(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    study = _study(client, auth)
    session = start_session(client, auth, study["id"], register(client, auth))
    r = client.post(
        f"/api/v1/sessions/{session['id']}/live",
        json={"source": "replay", "path": "Users/UserNarayani_RapidMovement_0.txt"},
        headers=auth,
    )
    assert r.status_code == 200, r.text
    trials = _run_session_live(client, auth, session["id"])
    assert len(trials) == 3  # familiarization + two comparison trials
    rows = client.get(f"/api/v1/studies/{study['id']}/export/trials", headers=auth).json()
    scored = [row for row in rows if row["kind"] == "comparison"]
    assert all(row["status"] == "finished" and row["max_score"] >= 1 for row in scored)
    assert all(row["recording_path"] for row in rows)
    for row in rows:
        user = client.get(f"/api/v1/trials/{row['trial_id']}/recording", headers=auth)
        objects = client.get(f"/api/v1/trials/{row['trial_id']}/recording?part=objects", headers=auth)
        assert user.status_code == 200 and objects.status_code == 200
        assert user.headers["content-type"].startswith("text/plain")
        back = load_raw_trial(__import__("pathlib").Path(row["recording_path"]))
        assert back.task == "rapid_search" and len(back) > 10 and back.targets is not None
    assert client.get(f"/api/v1/sessions/{session['id']}", headers=auth).json()["status"] == "finished"


def test_bad_live_requests_get_reasons(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    session = start_session(client, auth, _study(client, auth)["id"], register(client, auth))
    sid = session["id"]
    trial_id = session["next"]["trial"]["id"]
    r = client.post(f"/api/v1/trials/{trial_id}/run", headers=auth)
    assert r.status_code == 409 and "no live runtime" in r.json()["detail"]
    r = client.post(
        f"/api/v1/sessions/{sid}/live", json={"source": "replay", "path": "../../etc/passwd"}, headers=auth
    )
    assert r.status_code == 422
    r = client.post(
        f"/api/v1/sessions/{sid}/live",
        json={"source": "lsl", "name": "nothing-here", "timeout": 0.2},
        headers=auth,
    )
    assert r.status_code == 422  # unknown option
    assert client.get(f"/api/v1/sessions/{sid}/live", headers=auth).status_code == 404
    bad = {"Authorization": "Bearer not-a-token"}
    assert (
        client.post(f"/api/v1/sessions/{sid}/live", json={"source": "websocket"}, headers=bad).status_code
        == 401
    )


def test_lsl_outlet_feeds_a_trial_end_to_end_with_predictions_on_the_stream(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    study = _study(client, auth)
    session = start_session(client, auth, study["id"], register(client, auth))
    sid = session["id"]
    name = f"neckstudy-test-{uuid.uuid4().hex[:8]}"
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "Gaze", 9, 200, pylsl.cf_float32, name))
    stop = threading.Event()
    gaze_right = np.array([np.sin(0.3), 0.0, np.cos(0.3)])  # 17 degrees right: quadrant turns right

    def publish() -> None:
        while not stop.is_set():
            outlet.push_sample([*gaze_right, *gaze_right, 0.0, 0.0, 1.0])
            time.sleep(0.005)

    feeder = threading.Thread(target=publish, daemon=True)
    feeder.start()
    try:
        r = client.post(f"/api/v1/sessions/{sid}/live", json={"source": "lsl", "name": name}, headers=auth)
        assert r.status_code == 200, r.text
        token = auth["Authorization"].split()[1]
        step = client.get(f"/api/v1/sessions/{sid}/next", headers=auth).json()
        assert client.post(f"/api/v1/trials/{step['trial']['id']}/run", headers=auth).status_code == 202
        step = _wait_not_running(client, auth, sid)
        assert step["trial"]["kind"] == "comparison"
        with client.websocket_connect(f"/api/v1/sessions/{sid}/stream?token={token}") as ws:
            assert client.post(f"/api/v1/trials/{step['trial']['id']}/run", headers=auth).status_code == 202
            messages = [ws.receive_json() for _ in range(20)]
        assert {"t", "gaze", "delta", "angular_velocity", "head"} <= set(messages[0])
        if step["trial"]["controller"] == "quadrant":
            assert all(m["delta"][1] > 0 for m in messages)  # yaw to the right, per step
        assert all(np.isfinite(m["head"]).all() for m in messages)
        _wait_not_running(client, auth, sid)
        rows = client.get(f"/api/v1/studies/{study['id']}/export/trials", headers=auth).json()
        done = [row for row in rows if row["kind"] == "comparison" and row["status"] == "finished"]
        assert done and done[0]["score"] is not None and done[0]["max_score"] >= 1
    finally:
        stop.set()
        feeder.join()


def test_participant_token_gets_only_blinded_stream_fields(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    session = start_session(client, auth, _study(client, auth)["id"], register(client, auth))
    sid = session["id"]
    client.post(f"/api/v1/sessions/{sid}/live", json={"source": "websocket"}, headers=auth)
    token = session["participant_token"]
    with client.websocket_connect(f"/api/v1/sessions/{sid}/ingest?token={token}") as ingest:
        ingest.send_json({"gaze": [0.1, 0, 1, 0.1, 0, 1]})
        step = client.get(f"/api/v1/sessions/{sid}/next", headers=auth).json()
        client.post(f"/api/v1/trials/{step['trial']['id']}/run", headers=auth)
        step = None
        for _ in range(200):
            ingest.send_json({"gaze": [0.1, 0, 1, 0.1, 0, 1]})
            time.sleep(0.005)
        step = _wait_not_running(client, auth, sid)
        with client.websocket_connect(f"/api/v1/sessions/{sid}/stream?token={token}") as ws:
            client.post(f"/api/v1/trials/{step['trial']['id']}/run", headers=auth)
            for _ in range(40):
                ingest.send_json({"gaze": [0.1, 0, 1, 0.1, 0, 1]})
            message = ws.receive_json()
        assert set(message) == {"t", "head"}
        ingest.send_json({"gaze": [1, 2]})
        assert "error" in ingest.receive_json()
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect(f"/api/v1/sessions/{sid}/stream?token=wrong") as ws:
            ws.receive_json()


LONG_PROTOCOL = SHORT_PROTOCOL.replace(
    "familiarization_s: 0.3, trial_s: 0.6", "familiarization_s: 60, trial_s: 60"
)


@pytest.mark.parametrize("how", ["stop", "close"])
def test_stopping_a_running_trial_answers_at_once_and_stores_the_abort(client, db_url, how) -> None:  # type: ignore[no-untyped-def]
    """The request's sign-in must not hold the database while the trial's last result is written:
    on SQLite that was the single write lock, and the request waited the runtime's 5 s join."""
    make_experimenter(db_url)
    auth = login(client)
    r = client.post(
        "/api/v1/studies", json={"name": f"stop-{how}", "protocol_yaml": LONG_PROTOCOL}, headers=auth
    )
    session = start_session(client, auth, r.json()["id"], register(client, auth))
    sid, trial = session["id"], session["next"]["trial"]["id"]
    assert (
        client.post(f"/api/v1/sessions/{sid}/live", json={"source": "simulated"}, headers=auth).status_code
        == 200
    )
    assert client.post(f"/api/v1/trials/{trial}/run", headers=auth).status_code == 202
    time.sleep(0.5)  # a few ticks recorded
    began = time.monotonic()
    if how == "stop":
        r = client.post(f"/api/v1/sessions/{sid}/live/stop", headers=auth)
        assert r.status_code == 200 and r.json()["running_trial"] is None, r.text
    else:
        assert client.delete(f"/api/v1/sessions/{sid}/live", headers=auth).status_code == 204
    took = time.monotonic() - began
    assert took < 2.5, f"the request took {took:.1f} s"
    rows = client.get(f"/api/v1/studies/{session['study_id']}/export/trials", headers=auth).json()
    (stopped,) = [row for row in rows if row["trial_id"] == trial]
    reason = "stopped by the experimenter" if how == "stop" else "session runtime closed"
    assert stopped["status"] == "aborted" and stopped["abort_reason"] == reason, stopped
    assert stopped["recording_path"]
