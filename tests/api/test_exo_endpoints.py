"""The exo endpoints: emergency stop, the found button, a trial's safety events and their export."""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass
from pathlib import Path

from app.db.engine import make_engine, make_session_factory
from app.db.safety import add_safety_events
from app.db.session_flow import get_trial
from app.tasks.symbol_wall import COLOURS, SHAPES
from tests.utils.study import API, audit_kinds, export, new_session, register, row_counts, start_session


@dataclass(frozen=True)
class Event:
    t: float
    kind: str
    detail: str


EVENTS = [
    Event(12.5, "limit_slide", "flexion held at 25.0 deg"),
    Event(3.25, "speed_limited", "commanded 91.7 deg/s, sent 57.3 deg/s"),
    Event(40.0, "estop", "emergency stop by alice"),
]


# A live exo trial long enough for the requests below; the e-stop ends it early.
LIVE_EXO_PROTOCOL = """
name: exo_live_short
title: Short live exo protocol for tests
version: 1
layer: exo
controllers: [quadrant, vector]
tasks:
  - {name: symbol_wall, familiarization_s: 0, trial_s: 30}
comparison: {scheme: knockout, allow_no_preference: true, tie_policy: random_advance}
scoring: {source: entered, normalization: l2, average_repeats: true}
randomization: {seed: 11}
"""
# Replayed gaze drives the brace and never dwells on the wall: every find is a button press.
REPLAY = {"source": "replay", "path": "Users/User115_SmoothLinear_0.txt"}


def store_events(db_url: str, trial_id: int, events: list[Event]) -> None:
    engine = make_engine(db_url)
    with make_session_factory(engine)() as db:
        add_safety_events(db, get_trial(db, trial_id), events)
        db.commit()
    engine.dispose()


def test_a_trials_safety_events_are_listed_in_order_and_exported(client, auth, db_url) -> None:
    session = new_session(client, auth, "exo_symbol_wall")
    trial = session["next"]["trial"]["id"]
    r = client.get(f"{API}/trials/{trial}/safety-events", headers=auth)
    assert r.status_code == 200 and r.json() == []

    store_events(db_url, trial, EVENTS)
    r = client.get(f"{API}/trials/{trial}/safety-events", headers=auth)
    assert r.status_code == 200
    listed = r.json()
    assert [(e["t"], e["kind"], e["detail"]) for e in listed] == [
        (e.t, e.kind, e.detail) for e in sorted(EVENTS, key=lambda e: e.t)
    ]
    assert all(e["at"].endswith(("Z", "+00:00")) for e in listed), "UTC timestamps"
    assert "trial.safety_events" in audit_kinds(client, auth, session["id"])

    study = session["study_id"]
    rows = export(client, auth, study, "safety_events")
    assert [(r["trial_id"], r["kind"]) for r in rows] == [(trial, e["kind"]) for e in listed]
    assert rows[0]["participant"] == session["participant"] and rows[0]["task"] == "symbol_wall"
    table = list(csv.DictReader(io.StringIO(export(client, auth, study, "safety_events", format="csv"))))
    assert [{k: "" if v is None else str(v) for k, v in r.items()} for r in rows] == table
    assert export(client, auth, study, "safety_events", task="symbol_wall") == rows


def test_unknown_trials_and_sessions_are_404(client, auth) -> None:
    for method, path in (
        ("get", "/trials/999999/safety-events"),
        ("post", "/trials/999999/found"),
        ("post", "/sessions/999999/live/estop"),
    ):
        r = getattr(client, method)(f"{API}{path}", headers=auth)
        assert r.status_code == 404 and "999999" in r.json()["detail"], r.text


def test_found_needs_an_exo_trial_running_live(client, auth, db_url) -> None:
    vr = new_session(client, auth, "vr_four_tasks")
    r = client.post(f"{API}/trials/{vr['next']['trial']['id']}/found", headers=auth)
    assert r.status_code == 422 and "only exo trials" in r.json()["detail"], r.text

    exo = new_session(client, auth, "exo_symbol_wall")
    before = row_counts(db_url)
    r = client.post(f"{API}/trials/{exo['next']['trial']['id']}/found", headers=auth)
    assert r.status_code == 409 and "not running live" in r.json()["detail"], r.text
    assert row_counts(db_url) == before, "a refused click changes nothing"


def test_an_estop_without_a_live_runtime_is_409_with_the_reason(client, auth, db_url) -> None:
    session = new_session(client, auth, "exo_symbol_wall")
    before = row_counts(db_url)
    r = client.post(f"{API}/sessions/{session['id']}/live/estop", headers=auth)
    assert r.status_code == 409 and "no live runtime" in r.json()["detail"], r.text
    assert row_counts(db_url) == before


def test_the_endpoints_are_for_experimenters_only(client, auth) -> None:
    session = new_session(client, auth, "exo_symbol_wall")
    trial = session["next"]["trial"]["id"]
    participant = {"Authorization": f"Bearer {session['participant_token']}"}
    requests = [
        ("get", f"/trials/{trial}/safety-events"),
        ("post", f"/trials/{trial}/found"),
        ("post", f"/sessions/{session['id']}/live/estop"),
    ]
    client.cookies.clear()  # the sign-in's dashboard cookie would authenticate the bare requests
    for method, path in requests:
        assert getattr(client, method)(f"{API}{path}").status_code == 401
        assert getattr(client, method)(f"{API}{path}", headers=participant).status_code == 403


def _live_exo_trial(client, auth) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    """An exo session live on a simulated brace with its first trial running: (session, trial)."""
    r = client.post(
        f"{API}/studies", json={"name": "exo-live", "protocol_yaml": LIVE_EXO_PROTOCOL}, headers=auth
    )
    assert r.status_code == 201, r.text
    session = start_session(client, auth, r.json()["id"], register(client, auth))
    r = client.post(f"{API}/sessions/{session['id']}/live", json=REPLAY, headers=auth)
    assert r.status_code == 200 and r.json()["device"] == "SimulatedBrace", r.text
    trial = session["next"]["trial"]["id"]
    assert client.post(f"{API}/trials/{trial}/run", headers=auth).status_code == 202
    return session["id"], trial


def _wait_idle(client, auth, session_id: int, timeout: float = 30.0) -> float:  # type: ignore[no-untyped-def]
    """Seconds until the session's runtime runs no trial."""
    start = time.monotonic()
    while client.get(f"{API}/sessions/{session_id}/live", headers=auth).json()["running_trial"] is not None:
        assert time.monotonic() - start < timeout, "the trial did not end"
        time.sleep(0.02)
    return time.monotonic() - start


def test_found_counts_the_running_exo_trials_finds_once_per_click(client, auth, recordings_dir: Path) -> None:
    sid, trial = _live_exo_trial(client, auth)
    try:
        asked = client.get(f"{API}/sessions/{sid}/live", headers=auth).json()["request_text"]
        colour, shape = asked.split(" ")
        assert colour in COLOURS and shape in SHAPES, asked
        counts = []
        for _ in range(3):
            r = client.post(f"{API}/trials/{trial}/found", headers=auth)
            assert r.status_code == 200, r.text
            counts.append(r.json()["found"])
        assert counts == [1, 2, 3]
        key = {"Idempotency-Key": "click-4"}
        first = client.post(f"{API}/trials/{trial}/found", headers=auth | key)
        again = client.post(f"{API}/trials/{trial}/found", headers=auth | key)
        assert first.status_code == again.status_code == 200 and first.json() == again.json() == {
            "trial_id": trial,
            "found": 4,
        }, "a retried click is counted once"
        live = client.get(f"{API}/sessions/{sid}/live", headers=auth).json()
        assert live["found"] == 4
        assert live["request_text"] != asked, "each find moves on to the next request (read aloud)"
    finally:
        client.post(f"{API}/sessions/{sid}/live/stop", headers=auth)
    _wait_idle(client, auth, sid)
    r = client.post(f"{API}/trials/{trial}/found", headers=auth)
    assert r.status_code == 409 and "not running live" in r.json()["detail"], r.text


def test_the_emergency_stop_halts_a_running_exo_trial_and_is_logged(
    client, auth, recordings_dir: Path
) -> None:
    sid, trial = _live_exo_trial(client, auth)
    time.sleep(0.5)  # the brace is moving
    r = client.post(f"{API}/sessions/{sid}/live/estop", headers=auth)
    assert r.status_code == 200, r.text
    assert r.json() == {"session_id": sid, "running_trial": trial}
    # Held at zero for the loop's hold time, then the trial ends aborted long before its 30 s.
    assert _wait_idle(client, auth, sid) < 10.0
    rows = {
        t["trial_id"]: t
        for t in export(
            client, auth, client.get(f"{API}/sessions/{sid}", headers=auth).json()["study_id"], "trials"
        )
    }
    assert rows[trial]["status"] == "aborted" and "alice" in rows[trial]["abort_reason"]
    events = client.get(f"{API}/trials/{trial}/safety-events", headers=auth).json()
    estops = [e for e in events if e["kind"] == "estop"]
    assert len(estops) == 1 and "alice" in estops[0]["detail"] and 0.0 < estops[0]["t"] < 30.0
    kinds = audit_kinds(client, auth, sid)
    assert "live.estop" in kinds and "trial.safety_events" in kinds and "trial.aborted" in kinds
    step = client.get(f"{API}/sessions/{sid}/next", headers=auth).json()
    assert step["trial"]["id"] != trial and step["trial"]["status"] == "pending", "a replacement is queued"
    # Between trials the stop is still accepted (the brace is held), and audited again.
    assert client.post(f"{API}/sessions/{sid}/live/estop", headers=auth).json()["running_trial"] is None
    assert audit_kinds(client, auth, sid).count("live.estop") == 2


def test_an_estop_on_a_vr_session_is_409(client, auth, recordings_dir: Path) -> None:
    session = new_session(client, auth, "vr_four_tasks")
    assert client.post(f"{API}/sessions/{session['id']}/live", json=REPLAY, headers=auth).status_code == 200
    r = client.post(f"{API}/sessions/{session['id']}/live/estop", headers=auth)
    assert r.status_code == 409 and "runs no brace" in r.json()["detail"], r.text
