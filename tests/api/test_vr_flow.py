"""The whole VR protocol over HTTP, one participant: what next, trials, answers, points."""

from __future__ import annotations

import random

from tests.utils.study import (
    API,
    VR_CONTROLLERS,
    VR_TASKS,
    answer,
    export,
    finish_trial,
    new_session,
    next_step,
    points_by_rule,
    run_session,
    start_trial,
)


def test_vr_session_runs_every_task_and_awards_one_point_per_task(client, auth) -> None:
    session = new_session(client, auth)
    first = session["next"]
    assert first["kind"] == "trial" and first["task"] == "linear_pursuit" and first["block"] == 0
    assert first["trial"]["kind"] == "familiarization"
    assert first["trial"]["duration_s"] == 30 and first["trial"]["label"] is None
    steps = run_session(client, auth, session["id"], random.Random(1))
    trials = [s for s in steps if s["kind"] == "trial"]
    answers = [s for s in steps if s["kind"] == "answer"]
    # 4 tasks x (1 familiarization + 3 comparisons x 2 trials); 3 answers per task
    assert len(trials) == 4 * (1 + 6)
    assert len(answers) == 4 * 3
    assert [s["task"] for s in trials[::7]] == VR_TASKS
    assert steps[-1] == {"kind": "finished", "task": None, "block": None, "trial": None, "comparison": None}
    study_id = session["study_id"]
    points = export(client, auth, study_id, "points")
    per_task: dict[str, float] = {}
    for row in points:
        per_task[row["task"]] = per_task.get(row["task"], 0) + row["points"]
    assert per_task == {t: 1.0 for t in VR_TASKS}
    assert client.get(f"{API}/sessions/{session['id']}", headers=auth).json()["status"] == "finished"

    # VR scores are reported as they are: the mean fraction per controller, not normalized.
    trials = [t for t in export(client, auth, study_id, "trials") if t["kind"] == "comparison"]
    normalized = export(client, auth, study_id, "normalized_scores")
    assert {n["method"] for n in normalized} == {"none"} and len(normalized) == 4 * 4
    for n in normalized:
        mine = [
            t["fraction"] for t in trials if t["task"] == n["task"] and t["controller"] == n["controller"]
        ]
        assert n["trials"] == len(mine)
        assert abs(n["mean_score"] - sum(mine) / len(mine)) < 1e-12
        assert n["normalized"] == n["mean_score"]


def test_each_step_says_which_trial_label_and_duration_and_the_tree_advances(client, auth) -> None:
    session = new_session(client, auth)
    sid = session["id"]
    rng = random.Random(7)
    for _task in VR_TASKS:
        step = next_step(client, auth, sid)
        assert step["trial"]["kind"] == "familiarization"
        start_trial(client, auth, step["trial"]["id"])
        finish_trial(client, auth, step["trial"]["id"], {})
        survivor = None
        for index in range(3):
            pair = []
            for presentation in (1, 2):
                step = next_step(client, auth, sid)
                trial, comparison = step["trial"], step["comparison"]
                assert step["kind"] == "trial" and comparison["index"] == index
                assert trial["presentation"] == presentation and trial["duration_s"] == 30
                expected_label = comparison["first_label" if presentation == 1 else "second_label"]
                assert trial["label"] == expected_label and trial["label"] in ("A", "B")
                assert trial["controller"] == comparison["first" if presentation == 1 else "second"]
                started = start_trial(client, auth, trial["id"])
                assert started["status"] == "running"
                assert next_step(client, auth, sid)["trial"]["status"] == "running"
                done = finish_trial(client, auth, trial["id"], {"score": 3.0, "max_score": 4.0})
                assert done["status"] == "finished" and done["score"] == 3.0 and done["max_score"] == 4.0
                pair.append(trial["controller"])
            if survivor is not None:
                assert survivor in pair, "the preferred controller meets the next one"
            step = next_step(client, auth, sid)
            assert step["kind"] == "answer" and step["trial"] is None
            assert sorted([step["comparison"]["first"], step["comparison"]["second"]]) == sorted(pair)
            answered = answer(client, auth, step["comparison"]["id"], rng.choice(["first", "second"]))
            survivor = answered["winner"]
            assert survivor == answered[answered["answer"]]
    assert next_step(client, auth, sid)["kind"] == "finished"
    comparisons = export(client, auth, session["study_id"], "comparisons")
    assert len(comparisons) == 12 and all(
        set(VR_CONTROLLERS) >= {c["first"], c["second"]} for c in comparisons
    )
    rule = points_by_rule(comparisons)
    for row in export(client, auth, session["study_id"], "points"):
        assert row["points"] == rule[(row["participant"], row["task"])].get(row["controller"], 0.0)


def test_no_preference_advances_a_drawn_controller_and_splits_the_point(client, auth) -> None:
    session = new_session(client, auth)
    steps = run_session(
        client, auth, session["id"], random.Random(3), answers=("none",), until=lambda s: s["block"] == 1
    )
    assert sum(s["kind"] == "answer" for s in steps) == 3
    comparisons = export(client, auth, session["study_id"], "comparisons", task="linear_pursuit")
    assert all(c["answer"] == "none" and c["drawn"] for c in comparisons)
    points = export(client, auth, session["study_id"], "points", task="linear_pursuit")
    # Three no-preference answers in a row: all four controllers are equally preferred.
    assert {r["controller"]: r["points"] for r in points} == {c: 0.25 for c in VR_CONTROLLERS}


def test_an_aborted_trial_is_replaced_and_its_comparison_can_still_be_answered(client, auth) -> None:
    session = new_session(client, auth)
    sid = session["id"]
    run_session(
        client, auth, sid, random.Random(0), until=lambda s: s["trial"] and s["trial"]["kind"] == "comparison"
    )
    trial = next_step(client, auth, sid)["trial"]
    start_trial(client, auth, trial["id"])
    r = client.post(f"{API}/trials/{trial['id']}/abort", json={"reason": "headset slipped"}, headers=auth)
    assert r.status_code == 200, r.text
    replacement = r.json()
    assert replacement["id"] != trial["id"] and replacement["status"] == "pending"
    assert {k: replacement[k] for k in ("label", "controller", "presentation", "duration_s")} == {
        k: trial[k] for k in ("label", "controller", "presentation", "duration_s")
    }
    assert next_step(client, auth, sid)["trial"]["id"] == replacement["id"]
    step = run_session(client, auth, sid, random.Random(1), until=lambda s: s["kind"] == "answer")
    assert step, "the replacement and the second trial ran"
    comparison = next_step(client, auth, sid)["comparison"]
    assert answer(client, auth, comparison["id"], "second")["winner"] == comparison["second"]
    rows = {t["trial_id"]: t for t in export(client, auth, session["study_id"], "trials")}
    assert rows[trial["id"]]["status"] == "aborted" and rows[trial["id"]]["abort_reason"] == "headset slipped"
    assert rows[replacement["id"]]["status"] == "finished" and not rows[trial["id"]]["voided"]
