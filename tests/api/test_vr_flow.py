"""The whole VR protocol over HTTP, one participant."""

from __future__ import annotations

import random

from tests.utils.study import create_study, login, make_experimenter, register, run_session, start_session


def test_vr_session_runs_every_task_and_awards_one_point_per_task(client, db_url) -> None:
    make_experimenter(db_url)
    auth = login(client)
    study = create_study(client, auth)
    code = register(client, auth, age=30)
    session = start_session(client, auth, study["id"], code)
    assert session["next"]["kind"] == "trial"
    assert session["next"]["trial"]["kind"] == "familiarization"
    assert session["next"]["trial"]["duration_s"] == 30
    steps = run_session(client, auth, session["id"], random.Random(1))
    trials = [s for s in steps if s["kind"] == "trial"]
    answers = [s for s in steps if s["kind"] == "answer"]
    # 4 tasks x (1 familiarization + 3 comparisons x 2 trials); 3 answers per task
    assert len(trials) == 4 * (1 + 6)
    assert len(answers) == 4 * 3
    assert [s["task"] for s in trials[::7]] == ["linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance"]
    points = client.get(f"/api/v1/studies/{study['id']}/export/points", headers=auth).json()
    per_task: dict[str, float] = {}
    for row in points:
        per_task[row["task"]] = per_task.get(row["task"], 0) + row["points"]
    assert per_task == {t: 1.0 for t in ["linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance"]}
    assert client.get(f"/api/v1/sessions/{session['id']}", headers=auth).json()["status"] == "finished"
