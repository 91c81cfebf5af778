"""Blinding: nothing a participant token can read names a controller, at any point of a session."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import pytest

from app.config import PROJECT_ROOT
from tests.utils.study import (
    API,
    EXO_CONTROLLERS,
    VR_CONTROLLERS,
    experimenter_routes,
    new_session,
    run_session,
    start_session,
)

PROTOCOLS = Path(PROJECT_ROOT) / "study_protocols"
PARTICIPANT_VIEW_FIELDS = {
    "status",
    "task",
    "step",
    "label",
    "duration_s",
    "time_left_s",
    "labels",
    "tasks_done",
    "tasks_total",
}


def participant_bodies(client, token: str, *, every_form: bool = False) -> list[str]:  # type: ignore[no-untyped-def]
    """What the participant's client gets with its token right now (in each way it can send it)."""
    forms = [{"headers": {"X-Participant-Token": token}}]
    if every_form:
        forms += [{"headers": {"Authorization": f"Bearer {token}"}}, {"params": {"token": token}}]
    views = [client.get(f"{API}/participant/view", **form) for form in forms]
    assert all(v.status_code == 200 for v in views)
    assert all(v.json() == views[0].json() for v in views)
    return [v.text for v in views]


def assert_blind(bodies: list[str], controllers: list[str]) -> None:
    for body in bodies:
        for name in controllers:
            assert name.lower() not in body.lower(), f"{name!r} leaked in {body}"


@pytest.mark.parametrize(
    ("protocol", "controllers"), [("vr_four_tasks", VR_CONTROLLERS), ("exo_symbol_wall", EXO_CONTROLLERS)]
)
def test_nothing_a_participant_can_read_names_a_controller(client, auth, protocol, controllers) -> None:
    session = new_session(client, auth, protocol)
    token = session["participant_token"]
    seen: list[dict] = []

    def scan(step: dict) -> None:
        bodies = participant_bodies(client, token, every_form=step["kind"] != "trial")
        assert_blind(bodies, controllers)
        seen.append(json.loads(bodies[0]))
        if step["kind"] == "trial" and step["trial"]["status"] == "pending":
            # Also while the trial runs: start it here, the driver then finishes it.
            client.post(f"{API}/trials/{step['trial']['id']}/start", headers=auth)
            running = participant_bodies(client, token)
            assert_blind(running, controllers)
            seen.append(json.loads(running[0]))
            step["trial"]["status"] = "running"

    run_session(client, auth, session["id"], random.Random(11), on_step=scan, max_score=20)
    # What the participant saw: waiting/running trials with their label and time, then the labels to choose.
    # A new field is a new thing the participant learns: it must be added here, after a look at it.
    assert all(set(v) == PARTICIPANT_VIEW_FIELDS for v in seen)
    assert {v["status"] for v in seen} == {"waiting", "running", "answer", "finished"}
    running = [v for v in seen if v["status"] == "running"]
    assert all(0 < v["time_left_s"] <= v["duration_s"] for v in running)  # counted from the stored start
    assert all(v["time_left_s"] is None for v in seen if v["status"] != "running")
    assert {v["label"] for v in seen if v["step"] == "trial"} == {"A", "B"}
    assert all(v["labels"] in (["A", "B"], ["B", "A"]) for v in seen if v["step"] == "answer")
    assert seen[-1]["tasks_done"] == seen[-1]["tasks_total"]

    # The participant's token on everything else: refusals, which must not name anything either.
    refusals = []
    for method, path in experimenter_routes(client.app):
        r = client.request(method, path, headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 403
        refusals.append(r.text)
    refusals.append(client.get(f"{API}/no/such/page", headers={"Authorization": f"Bearer {token}"}).text)
    refusals.append(client.post(f"{API}/participant/view", headers={"Authorization": f"Bearer {token}"}).text)
    assert_blind(refusals, controllers)


def test_a_blinded_experimenter_sees_labels_only(client, auth) -> None:
    text = (PROTOCOLS / "exo_symbol_wall.yaml").read_text()
    text = text.replace("experimenter_blinded: false", "experimenter_blinded: true")
    r = client.post(f"{API}/studies", json={"name": "blind", "protocol_yaml": text}, headers=auth)
    assert r.status_code == 201, r.text
    code = client.post(f"{API}/participants", json={}, headers=auth).json()["code"]
    session = start_session(client, auth, r.json()["id"], code)
    bodies: list[str] = []

    def scan(step: dict) -> None:
        bodies.append(client.get(f"{API}/sessions/{session['id']}", headers=auth).text)

    steps = run_session(client, auth, session["id"], random.Random(2), on_step=scan, max_score=20)
    bodies += [str(s) for s in steps]
    audit = client.get(f"{API}/sessions/{session['id']}/audit", headers=auth)
    assert {e["kind"] for e in audit.json()} >= {"comparison.answered", "block.finished"}
    bodies.append(audit.text)
    assert_blind(bodies, EXO_CONTROLLERS)
    # The analyst's exports are not blinded.
    assert "quadrant" in client.get(f"{API}/studies/{r.json()['id']}/export/points", headers=auth).text


@pytest.mark.parametrize(
    ("edit", "word"),
    [
        (
            ("controllers: [quadrant, vector, mlp, lstm]", "controllers: [quadrant, vector, mlp, answer]"),
            "answer",
        ),
        (
            (
                "controllers: [quadrant, vector, mlp, lstm]",
                "controllers: [quadrant, vector, mlp, rapid_search]",
            ),
            "rapid_search",
        ),
        (("labels: [A, B]", "labels: [A, mlp-2]"), "mlp"),
        (
            ("controllers: [quadrant, vector, mlp, lstm]", "controllers: [quadrant, vector, mlp, token]"),
            "token",
        ),
    ],
)
def test_a_protocol_whose_controller_names_a_visible_word_is_refused(client, auth, edit, word) -> None:
    text = (PROTOCOLS / "vr_four_tasks.yaml").read_text().replace(*edit)
    for path, body in (
        ("/protocols/validate", {"yaml": text}),
        ("/studies", {"name": "leaky", "protocol_yaml": text}),
    ):
        r = client.post(f"{API}{path}", json=body, headers=auth)
        assert r.status_code == 422, r.text
        assert re.search(rf"controllers: '{word}' also occurs", r.json()["detail"]), r.text
