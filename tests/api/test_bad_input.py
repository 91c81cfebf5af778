"""Bad input gets a 4xx with a reason, never a 500, and changes nothing."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from app.config import PROJECT_ROOT
from tests.utils.study import (
    API,
    answer,
    audit_count,
    new_session,
    next_step,
    row_counts,
    run_session,
    start_trial,
)

VR_YAML = (Path(PROJECT_ROOT) / "study_protocols" / "vr_four_tasks.yaml").read_text()
BIG = "9" * 400  # far past any integer column, and past float range


@pytest.fixture
def at_answer(client, auth) -> dict:  # type: ignore[no-untyped-def, type-arg]
    """A VR session waiting for its first answer, with the next trials known."""
    session = new_session(client, auth)
    run_session(client, auth, session["id"], random.Random(0), until=lambda s: s["kind"] == "answer")
    step = next_step(client, auth, session["id"])
    return {
        "session": session,
        "comparison": step["comparison"]["id"],
        "trials": _trials(client, auth, session),
    }


def _trials(client, auth, session) -> list[dict]:  # type: ignore[no-untyped-def, type-arg]
    return [t for t in client.get(f"{API}/studies/{session['study_id']}/export/trials", headers=auth).json()]


def reason(r) -> str:  # type: ignore[no-untyped-def]
    """The response's reason as text (FastAPI's 422 lists per-field errors)."""
    detail = r.json()["detail"]
    return (
        detail
        if isinstance(detail, str)
        else " ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in detail)
    )


def test_unknown_things_are_404(client, auth) -> None:
    session = new_session(client, auth)
    cases = [
        ("get", f"{API}/studies/999", None, "no study 999"),
        ("get", f"{API}/sessions/999", None, "no session 999"),
        ("post", f"{API}/studies/999/sessions", {"participant": "P222222"}, "no study 999"),
        (
            "post",
            f"{API}/studies/{session['study_id']}/sessions",
            {"participant": "P222222"},
            "no participant",
        ),
        ("post", f"{API}/trials/999/start", None, "no trial 999"),
        ("post", f"{API}/comparisons/999/answer", {"answer": "first"}, "no comparison 999"),
        ("get", f"{API}/participants/P222222", None, "no participant"),
        ("get", f"{API}/protocols/nothing", None, "no bundled protocol"),
        ("post", f"{API}/studies", {"name": "x", "protocol": "nothing"}, "no bundled protocol"),
    ]
    for method, path, body, message in cases:
        r = (
            getattr(client, method)(path, json=body, headers=auth)
            if body
            else getattr(client, method)(path, headers=auth)
        )
        assert r.status_code == 404 and message in r.json()["detail"], (path, r.text)


def test_out_of_order_steps_are_409(client, auth, db_url, at_answer) -> None:
    comparison, trials = at_answer["comparison"], at_answer["trials"]
    sid = at_answer["session"]["id"]
    finished = trials[1]["trial_id"]  # a comparison trial already run
    rows, events = row_counts(db_url), audit_count(db_url)
    cases = [
        (f"{API}/trials/{finished}/start", None, "is finished, not pending"),
        (f"{API}/trials/{finished}/finish", {"score": 1, "max_score": 2}, "is finished, not running"),
        (f"{API}/trials/{finished}/abort", {"reason": "oops"}, "only a pending or running trial"),
        (f"{API}/sessions/{sid}/undo", {"comparison_id": comparison}, "has no answer to undo"),
    ]
    for path, body, message in cases:
        r = client.post(path, json=body, headers=auth)
        assert r.status_code == 409 and message in r.json()["detail"], (path, r.text)
    assert (row_counts(db_url), audit_count(db_url)) == (rows, events)

    answer(client, auth, comparison, "first")
    later = next_step(client, auth, sid)["trial"]
    second = later["id"] + 1  # the comparison's second trial, before its first
    r = client.post(f"{API}/trials/{second}/start", headers=auth)
    assert r.status_code == 409 and f"the session expects trial {later['id']}" in r.json()["detail"]
    start_trial(client, auth, later["id"])
    r = client.post(f"{API}/trials/{second}/start", headers=auth)
    assert r.status_code == 409, "one trial runs at a time"
    # Answering before both trials of the comparison finished.
    new = next_step(client, auth, sid)["comparison"]["id"]
    r = client.post(f"{API}/comparisons/{new}/answer", json={"answer": "first"}, headers=auth)
    assert r.status_code == 409 and "unfinished trials" in r.json()["detail"]
    # A repeated answer with a different value.
    r = client.post(f"{API}/comparisons/{comparison}/answer", json={"answer": "second"}, headers=auth)
    assert r.status_code == 409 and "already answered 'first'" in r.json()["detail"]
    # An earlier comparison is not the current one once it is voided... and a finished session takes nothing.
    r = client.post(
        f"{API}/studies/{at_answer['session']['study_id']}/sessions",
        json={"participant": at_answer["session"]["participant"]},
        headers=auth,
    )
    assert r.status_code == 409 and "already has a session" in r.json()["detail"]


def test_scores_must_lie_between_zero_and_their_maximum(client, auth, db_url) -> None:
    session = new_session(client, auth)
    sid = session["id"]
    run_session(
        client, auth, sid, random.Random(0), until=lambda s: s["trial"] and s["trial"]["kind"] == "comparison"
    )
    trial = next_step(client, auth, sid)["trial"]["id"]
    start_trial(client, auth, trial)
    rows, events = row_counts(db_url), audit_count(db_url)
    cases = [
        ({"score": 11, "max_score": 10}, "exceeds max_score"),
        ({"score": -1, "max_score": 10}, "must not be negative"),
        ({"score": 1, "max_score": 0}, "max_score must be positive"),
        ({"score": 1, "max_score": -5}, "max_score must be positive"),
        ({"score": 1}, "needs a score and a max_score"),
        ({}, "needs a score and a max_score"),
        ({"score": "lots", "max_score": 10}, "body.score"),
        ({"score": [1], "max_score": 10}, "body.score"),
        ({"score": True, "max_score": 10}, "body.score"),
        ({"score": 1, "max_score": 10, "bonus": 3}, "body.bonus: Extra inputs are not permitted"),
    ]
    for body, message in cases:
        r = client.post(f"{API}/trials/{trial}/finish", json=body, headers=auth)
        assert r.status_code == 422 and message in reason(r), (body, r.text)
    for raw, message in (
        ('{"score": NaN, "max_score": 10}', "finite number"),
        ('{"score": 1, "max_score": Infinity}', "finite number"),
        ('{"score": -Infinity, "max_score": 10}', "finite number"),
        (f'{{"score": {BIG}, "max_score": 10}}', "valid number"),
        ('{"score": 1e400, "max_score": 1e400}', "finite number"),
        ('{"score": ', "JSON decode error"),
        ("[1, 2]", "valid dictionary"),
        ('"score"', "valid dictionary"),
    ):
        r = client.post(
            f"{API}/trials/{trial}/finish", content=raw, headers=auth | {"content-type": "application/json"}
        )
        assert r.status_code == 422 and message in reason(r), (raw, r.text)
    r = client.post(
        f"{API}/trials/{trial}/finish",
        content='{"score": ' + "9" * 5000 + "}",
        headers=auth | {"content-type": "application/json"},
    )
    assert r.status_code == 400, "a number too long to parse"
    assert (row_counts(db_url), audit_count(db_url)) == (rows, events), "nothing stored"
    assert (
        client.post(
            f"{API}/trials/{trial}/finish", json={"score": 10, "max_score": 10}, headers=auth
        ).status_code
        == 200
    )


def test_ids_in_paths_are_bounded_integers(client, auth) -> None:
    for path in [
        f"/sessions/{BIG}",
        "/sessions/0",
        "/sessions/-3",
        "/sessions/2147483648",
        "/sessions/1.5",
        "/sessions/one",
        f"/studies/{BIG}/export/trials",
    ]:
        r = client.get(f"{API}{path}", headers=auth)
        assert r.status_code == 422 and ("session_id" in reason(r) or "study_id" in reason(r)), (path, r.text)


def test_bodies_with_wrong_types_or_huge_values_are_422(client, auth, at_answer) -> None:
    study = at_answer["session"]["study_id"]
    comparison = at_answer["comparison"]
    cases = [
        (f"{API}/participants", {"age": int(BIG)}, "body.age"),
        (f"{API}/participants", {"age": -1}, "body.age"),
        (f"{API}/participants", {"age": "thirty"}, "body.age"),
        (f"{API}/participants", {"sex": "f\x00"}, "body.sex"),
        (f"{API}/participants", {"consent_version": "v1"}, "needs both"),
        (
            f"{API}/participants",
            {"consent_version": "v1", "consent_given_at": "2026-01-01T10:00:00"},
            "needs a timezone",
        ),
        (
            f"{API}/participants",
            {"consent_version": "v1", "consent_given_at": "0001-01-01T00:00:00+05:00"},
            "out of range",
        ),
        (
            f"{API}/participants",
            {"consent_version": "v1", "consent_given_at": "not a date"},
            "consent_given_at",
        ),
        (f"{API}/studies/{study}/sessions", {"participant": 12}, "body.participant"),
        (f"{API}/studies/{study}/sessions", {}, "body.participant: Field required"),
        (f"{API}/comparisons/{comparison}/answer", {"answer": "both"}, "body.answer"),
        (f"{API}/comparisons/{comparison}/answer", {"answer": None}, "body.answer"),
        (f"{API}/studies", {"name": "Bad Name", "protocol": "vr_four_tasks"}, "body.name"),
        (f"{API}/studies", {"name": "x", "title": "a" * 201, "protocol": "vr_four_tasks"}, "body.title"),
        (f"{API}/studies", {"name": "x"}, "exactly one of"),
        (
            f"{API}/studies",
            {"name": "x", "protocol": "vr_four_tasks", "protocol_yaml": VR_YAML},
            "exactly one of",
        ),
        (f"{API}/auth/token", {"username": "a\x00", "password": "x"}, "body.username"),
        (f"{API}/trials/1/abort", {"reason": ""}, "body.reason"),
    ]
    for path, body, message in cases:
        r = client.post(path, json=body, headers=auth)
        assert r.status_code == 422 and message in reason(r), (path, body, r.text)
    r = client.post(f"{API}/participants", json={}, headers=auth | {"Idempotency-Key": "x" * 201})
    assert r.status_code == 422 and "idempotency-key" in reason(r).lower()


MALFORMED = [
    (("trial_s: 30", "trial_s: -1"), "tasks.0.trial_s: Input should be greater than 0"),
    (("trial_s: 30", "trial_s: .nan"), "tasks.0.trial_s"),
    (("trial_s: 30", "trial_s: thirty"), "tasks.0.trial_s"),
    (("layer: vr ", "layer: ar "), "layer"),
    (("controllers: [quadrant, vector, mlp, lstm]", "controllers: [quadrant]"), "controllers"),
    (
        ("controllers: [quadrant, vector, mlp, lstm]", "controllers: [mlp, mlp]"),
        "controllers must be distinct",
    ),
    (("name: linear_pursuit", "name: juggling"), "tasks.0.name: 'juggling' is not a vr task"),
    (("seed: 20250403", f"seed: {BIG[:30]}"), "randomization.seed: must fit in a signed 64-bit integer"),
    (
        ("trials_per_controller_presentation: 1", "trials_per_controller_presentation: 1000000"),
        "trials_per_controller_presentation: at most 20",
    ),
    (("trial_s: 30", "trial_s: 1e12"), "tasks.0.trial_s: at most 86400 s"),
    (("title: VR layer", f"title: {'x' * 300}"), "title: at most 200 characters"),
    (
        ("title: VR layer - four gaze tasks, knockout of four controllers", 'title: "a\\0b"'),
        "title: must not contain NUL",
    ),
    (("version: 1 ", "version: 1\nversion: 2\n#"), "duplicate key"),
    (("scheme: knockout", "scheme: [knockout"), "line"),
    (
        ("tie_policy: random_advance", "tie_policy: random_advance\n  surprise: 1"),
        "comparison.surprise: Extra inputs are not permitted",
    ),
    (("name: vr_four_tasks", "name: !!int 'x'"), "invalid literal"),
    (("seed: 20250403", "seed: !!timestamp 2025-13-40"), "YAML"),
    (("seed: 20250403", "seed: " + "9" * 5000), "YAML"),
]


def test_a_malformed_protocol_is_422_and_names_the_field(client, auth) -> None:
    for edit, message in MALFORMED:
        text = VR_YAML.replace(*edit, 1)
        assert text != VR_YAML, edit
        for path, body in (
            ("/protocols/validate", {"yaml": text}),
            ("/studies", {"name": "bad", "protocol_yaml": text}),
        ):
            r = client.post(f"{API}{path}", json=body, headers=auth)
            assert r.status_code == 422 and message in r.json()["detail"], (edit, path, r.text)


def test_hostile_yaml_is_422(client, auth) -> None:
    for yaml in [
        "[" * 3000,
        "{a: " * 3000,
        "? [a, b]\n: 1\n? [a, b]\n: 2",
        "- &a [x]\n- *a\n" * 10,
        "",
        "just a string",
        "\x00",
    ]:
        r = client.post(f"{API}/protocols/validate", json={"yaml": yaml}, headers=auth)
        assert r.status_code == 422 and r.json()["detail"], (yaml[:40], r.text)
