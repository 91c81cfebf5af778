"""Idempotency-Key: a repeat returns the first response and changes nothing; a different body is 409."""

from __future__ import annotations

import random

from tests.utils.study import (
    API,
    audit_count,
    audit_kinds,
    login,
    make_experimenter,
    new_session,
    next_step,
    row_counts,
    run_session,
)


def test_repeats_with_a_key_replay_the_first_response_and_change_nothing(client, auth, db_url) -> None:
    keys = iter(f"key-{i}" for i in range(100))

    def once_then_again(path: str, body=None, other=None) -> dict:  # type: ignore[no-untyped-def]
        """POST with a fresh key, then repeat it: same response, no new rows, no new audit events."""
        headers = auth | {"Idempotency-Key": next(keys)}
        first = client.post(path, json=body, headers=headers)
        assert first.status_code in (200, 201), first.text
        rows, events = row_counts(db_url), audit_count(db_url)
        for _ in range(2):
            again = client.post(path, json=body, headers=headers)
            assert (again.status_code, again.json()) == (first.status_code, first.json())
        # The same key with another body, or on another endpoint, is refused.
        if other is not None:
            r = client.post(path, json=other, headers=headers)
            assert r.status_code == 409 and "Idempotency-Key" in r.json()["detail"], r.text
        r = client.post(f"{API}/participants", json={"age": 99}, headers=headers)
        assert r.status_code == 409 and "Idempotency-Key" in r.json()["detail"]
        assert row_counts(db_url) == rows, f"a repeat of {path} changed rows"
        assert audit_count(db_url) == events, f"a repeat of {path} was audited"
        return first.json()

    study = once_then_again(
        f"{API}/studies",
        {"name": "idem", "protocol": "vr_four_tasks"},
        {"name": "other", "protocol": "vr_four_tasks"},
    )
    code = once_then_again(f"{API}/participants", {"age": 30}, {"age": 31})["code"]
    session = once_then_again(
        f"{API}/studies/{study['id']}/sessions", {"participant": code}, {"participant": "PXXXXXX"}
    )
    assert session["participant_token"], "the replay carries the token the first response gave"
    sid = session["id"]
    while (step := next_step(client, auth, sid))["kind"] == "trial":
        trial = step["trial"]["id"]
        once_then_again(f"{API}/trials/{trial}/start")
        if step["trial"]["kind"] == "comparison":
            once_then_again(
                f"{API}/trials/{trial}/finish",
                {"score": 2.0, "max_score": 3.0},
                {"score": 1.0, "max_score": 3.0},
            )
        else:
            once_then_again(f"{API}/trials/{trial}/finish", {}, {"score": 1.0, "max_score": 3.0})
    comparison = step["comparison"]["id"]
    once_then_again(f"{API}/comparisons/{comparison}/answer", {"answer": "first"}, {"answer": "none"})
    once_then_again(f"{API}/sessions/{sid}/undo", {"comparison_id": comparison}, {})
    once_then_again(f"{API}/comparisons/{comparison}/answer", {"answer": "second"}, {"answer": "first"})
    kinds = audit_kinds(client, auth, sid)
    assert kinds.count("comparison.answered") == 2 and kinds.count("comparison.undone") == 1
    assert kinds.count("trial.started") == kinds.count("trial.finished") == 3


def test_keys_belong_to_their_experimenter(client, auth, db_url) -> None:
    make_experimenter(db_url, "bob")
    bob = login(client, "bob")
    a = client.post(f"{API}/participants", json={}, headers=auth | {"Idempotency-Key": "shared"})
    b = client.post(f"{API}/participants", json={}, headers=bob | {"Idempotency-Key": "shared"})
    assert a.status_code == b.status_code == 201 and a.json()["code"] != b.json()["code"]


def test_without_a_key_a_repeated_answer_is_harmless_and_a_different_one_conflicts(client, auth) -> None:
    session = new_session(client, auth)
    run_session(client, auth, session["id"], random.Random(0), until=lambda s: s["kind"] == "answer")
    comparison = next_step(client, auth, session["id"])["comparison"]["id"]
    path = f"{API}/comparisons/{comparison}/answer"
    first = client.post(path, json={"answer": "first"}, headers=auth)
    again = client.post(path, json={"answer": "first"}, headers=auth)
    assert first.status_code == again.status_code == 200 and first.json() == again.json()
    r = client.post(path, json={"answer": "second"}, headers=auth)
    assert r.status_code == 409 and "undo it first" in r.json()["detail"]
    assert audit_kinds(client, auth, session["id"]).count("comparison.answered") == 1
