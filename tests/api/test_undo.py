"""Undo of a mistaken answer: the tree and the points follow the new answer; everything is audited."""

from __future__ import annotations

import random

from tests.utils.study import (
    API,
    answer,
    audit_kinds,
    export,
    new_session,
    next_step,
    points_by_rule,
    run_session,
    start_trial,
)


def undo(client, auth, session_id: int, **body) -> dict:  # type: ignore[no-untyped-def]
    r = client.post(f"{API}/sessions/{session_id}/undo", json=body or None, headers=auth)
    assert r.status_code == 200, r.text
    return r.json()


def play_until_answer(client, auth, session_id: int) -> dict:  # type: ignore[no-untyped-def]
    run_session(client, auth, session_id, random.Random(0), until=lambda s: s["kind"] == "answer")
    return next_step(client, auth, session_id)


def test_undo_then_a_different_answer_rebuilds_the_tree(client, auth) -> None:
    session = new_session(client, auth)
    sid = session["id"]
    step = play_until_answer(client, auth, sid)
    first = step["comparison"]
    wrong = answer(client, auth, first["id"], "first")
    assert wrong["winner"] == first["first"]
    # The experimenter already started the next comparison's first trial before noticing.
    opened = next_step(client, auth, sid)
    assert opened["comparison"]["index"] == 1
    assert first["first"] in (opened["comparison"]["first"], opened["comparison"]["second"])
    start_trial(client, auth, opened["trial"]["id"])

    reverted = undo(client, auth, sid, comparison_id=first["id"])
    assert reverted["next"]["kind"] == "answer" and reverted["next"]["comparison"]["id"] == first["id"]
    assert reverted["next"]["comparison"]["answer"] is None
    # The withdrawn comparison's trial can no longer be used.
    r = client.post(
        f"{API}/trials/{opened['trial']['id']}/finish", json={"score": 1, "max_score": 2}, headers=auth
    )
    assert r.status_code == 409 and "undo" in r.json()["detail"]

    right = answer(client, auth, first["id"], "second")
    assert right["winner"] == first["second"]
    reopened = next_step(client, auth, sid)["comparison"]
    assert reopened["index"] == 1 and first["second"] in (reopened["first"], reopened["second"])
    assert reopened["id"] != opened["comparison"]["id"]

    kinds = audit_kinds(client, auth, sid)
    assert kinds.count("comparison.answered") == 2 and kinds.count("comparison.undone") == 1
    assert kinds.index("comparison.undone") > kinds.index("comparison.answered")
    events = client.get(f"{API}/sessions/{sid}/audit", headers=auth).json()
    answered = [e["payload"]["answer"] for e in events if e["kind"] == "comparison.answered"]
    assert answered == ["first", "second"]
    undone = next(e for e in events if e["kind"] == "comparison.undone")
    assert undone["payload"] == {"comparison": first["id"], "previous_answer": "first"}
    assert undone["actor"] == "experimenter:alice"

    trials = export(client, auth, session["study_id"], "trials")
    voided = [t for t in trials if t["voided"]]
    assert [t["trial_id"] for t in voided] == [opened["trial"]["id"], opened["trial"]["id"] + 1]
    assert voided[0]["status"] == "running", "kept as it was, only marked voided"
    comparisons = export(client, auth, session["study_id"], "comparisons")
    assert [c["voided"] for c in comparisons] == [False, True, False]


def test_undo_after_a_finished_task_moves_its_point(client, auth) -> None:
    session = new_session(client, auth)
    sid, study_id = session["id"], session["study_id"]
    rng = random.Random(2)
    run_session(client, auth, sid, rng, answers=("first",), until=lambda s: s["block"] == 1)
    before = {r["controller"]: r["points"] for r in export(client, auth, study_id, "points")}
    last = export(client, auth, study_id, "comparisons", task="linear_pursuit")[-1]
    assert last["comparison_index"] == 2 and before[last["first"]] == 1.0
    assert next_step(client, auth, sid)["task"] == "arc_pursuit"

    reverted = undo(client, auth, sid)
    assert reverted["next"]["kind"] == "answer" and reverted["next"]["task"] == "linear_pursuit"
    assert export(client, auth, study_id, "points") == [], "an unfinished task has no points"
    answer(client, auth, reverted["next"]["comparison"]["id"], "second")
    after = {r["controller"]: r["points"] for r in export(client, auth, study_id, "points")}
    assert after[last["second"]] == 1.0 and after[last["first"]] == 0.0
    # The next task starts again from its familiarization; the first one was withdrawn.
    step = next_step(client, auth, sid)
    assert step["task"] == "arc_pursuit" and step["trial"]["kind"] == "familiarization"

    run_session(client, auth, sid, rng)
    comparisons = export(client, auth, study_id, "comparisons")
    rule = points_by_rule(comparisons)
    for row in export(client, auth, study_id, "points"):
        assert row["points"] == rule[(row["participant"], row["task"])].get(row["controller"], 0.0)
    voided = [t for t in export(client, auth, study_id, "trials") if t["voided"]]
    # The withdrawn start of arc_pursuit: its familiarization and its first comparison's two trials.
    assert [(t["task"], t["kind"], t["status"]) for t in voided] == [
        ("arc_pursuit", "familiarization", "pending"),
        ("arc_pursuit", "comparison", "pending"),
        ("arc_pursuit", "comparison", "pending"),
    ]


def test_undo_of_the_last_answer_reopens_a_finished_session(client, auth) -> None:
    session = new_session(client, auth, "exo_symbol_wall")
    sid, study_id = session["id"], session["study_id"]
    run_session(client, auth, sid, random.Random(4), answers=("first",), max_score=20)
    assert len(export(client, auth, study_id, "normalized_scores")) == 3
    reverted = undo(client, auth, sid)
    assert reverted["status"] == "active" and reverted["finished_at"] is None
    assert export(client, auth, study_id, "normalized_scores") == []
    answer(client, auth, reverted["next"]["comparison"]["id"], "none")
    assert next_step(client, auth, sid)["kind"] == "finished"
    assert len(export(client, auth, study_id, "normalized_scores")) == 3
    points = {r["controller"]: r["points"] for r in export(client, auth, study_id, "points") if r["points"]}
    last = export(client, auth, study_id, "comparisons")[-1]
    assert points == {last["first"]: 0.5, last["second"]: 0.5}


def test_undo_refuses_when_there_is_nothing_to_undo_or_the_click_is_stale(client, auth) -> None:
    session = new_session(client, auth)
    sid = session["id"]
    r = client.post(f"{API}/sessions/{sid}/undo", headers=auth)
    assert r.status_code == 409 and "no answer" in r.json()["detail"]
    step = play_until_answer(client, auth, sid)
    answer(client, auth, step["comparison"]["id"], "first")
    undo(client, auth, sid, comparison_id=step["comparison"]["id"])
    # A second click of the same undo would withdraw an earlier answer; it is refused instead.
    r = client.post(
        f"{API}/sessions/{sid}/undo", json={"comparison_id": step["comparison"]["id"]}, headers=auth
    )
    assert r.status_code == 409
    assert audit_kinds(client, auth, sid).count("comparison.undone") == 1
    assert next_step(client, auth, sid)["kind"] == "answer"
