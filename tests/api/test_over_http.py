"""Over real HTTP, against one server process: 30 participants through the VR protocol and the
study's exports, then simultaneous double submits."""

from __future__ import annotations

import csv
import io
import math
import random
import threading
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from tests.utils.server import LiveServer
from tests.utils.study import (
    API,
    VR_CONTROLLERS,
    VR_TASKS,
    Auth,
    answer,
    audit_kinds,
    create_study,
    export,
    finish_trial,
    login,
    new_session,
    next_step,
    points_by_rule,
    register,
    run_session,
    score_body,
    start_session,
    start_trial,
)

PARTICIPANTS = 30
# A few experimenters' browsers at once: the server's locking is exercised, and the run is shorter.
PARALLEL = 3


def run_participant(base_url: str, auth: Auth, study_id: int, seed: int) -> int:
    """One participant's whole session with random scores, answers and the odd undone click.

    Returns the number of comparisons of the final tree that were answered "no preference".
    """
    rng = random.Random(seed)
    with httpx.Client(base_url=base_url, timeout=60) as client:
        code = register(client, auth, age=rng.randint(18, 80))
        sid = start_session(client, auth, study_id, code)["id"]
        while (step := next_step(client, auth, sid))["kind"] != "finished":
            if step["kind"] == "trial":
                start_trial(client, auth, step["trial"]["id"])
                finish_trial(client, auth, step["trial"]["id"], score_body(step["trial"], rng))
                continue
            comparison = step["comparison"]["id"]
            answer(client, auth, comparison, rng.choice(["first", "second", "none"]))
            if rng.random() < 0.1:  # a mistaken click, withdrawn and answered again
                r = client.post(
                    f"{API}/sessions/{sid}/undo", json={"comparison_id": comparison}, headers=auth
                )
                assert r.status_code == 200, r.text
                answer(client, auth, comparison, rng.choice(["first", "second", "none"]))
        rows = export(client, auth, study_id, "comparisons", participant=code)
        return sum(r["answer"] == "none" for r in rows if not r["voided"])


@pytest.mark.slow
def test_thirty_participants_give_thirty_points_per_task(live_server: LiveServer) -> None:
    with httpx.Client(base_url=live_server.base_url, timeout=60) as client:
        auth = login(client, "alice")
        study_id = create_study(client, auth, "vr_four_tasks", name="vr-e2e")["id"]
        with ThreadPoolExecutor(PARALLEL) as pool:
            nones = list(
                pool.map(
                    lambda s: run_participant(live_server.base_url, auth, study_id, s), range(PARTICIPANTS)
                )
            )

        sessions = client.get(f"{API}/studies/{study_id}/sessions", headers=auth).json()
        assert len(sessions) == PARTICIPANTS and {s["status"] for s in sessions} == {"finished"}

        points = export(client, auth, study_id, "points")
        for task in VR_TASKS:
            assert math.isclose(sum(r["points"] for r in points if r["task"] == task), PARTICIPANTS)
        rule = points_by_rule(export(client, auth, study_id, "comparisons"))
        assert len(rule) == PARTICIPANTS * len(VR_TASKS)
        for r in points:
            assert r["points"] == rule[(r["participant"], r["task"])].get(r["controller"], 0.0)

        summary = export(client, auth, study_id, "summary")
        assert sorted(summary["points_per_task"]) == sorted(VR_TASKS)
        for task, per in summary["points_per_task"].items():
            assert math.isclose(sum(per.values()), PARTICIPANTS)
            for controller, value in per.items():
                mine = [r["points"] for r in points if r["task"] == task and r["controller"] == controller]
                assert math.isclose(value, sum(mine))

        answered = PARTICIPANTS * len(VR_TASKS) * (len(VR_CONTROLLERS) - 1)
        counts = summary["preference_counts"]
        assert sum(c["shown"] for c in counts.values()) == 2 * answered
        assert sum(c["no_preference"] for c in counts.values()) == 2 * sum(nones)
        assert sum(c["preferred"] for c in counts.values()) == answered - sum(nones)
        assert sum(c["not_preferred"] for c in counts.values()) == answered - sum(nones)

        normalized = export(client, auth, study_id, "normalized_scores")
        assert len(normalized) == PARTICIPANTS * len(VR_TASKS) * len(VR_CONTROLLERS)
        for controller, stats in summary["normalized_scores"].items():
            values = [n["normalized"] for n in normalized if n["controller"] == controller]
            mean = sum(values) / len(values)
            assert stats["n"] == len(values) and math.isclose(stats["mean"], mean)
            assert math.isclose(stats["sd"], math.sqrt(sum((v - mean) ** 2 for v in values) / len(values)))

        table = list(csv.DictReader(io.StringIO(export(client, auth, study_id, "summary", format="csv"))))
        for row in table:
            if row["section"] == "points":
                assert math.isclose(
                    float(row["value"]), summary["points_per_task"][row["task"]][row["controller"]]
                )
            elif row["section"] == "preferences":
                assert int(row["value"]) == counts[row["controller"]][row["metric"]]


def test_concurrent_double_submits_change_the_session_once(live_server: LiveServer) -> None:
    """Eight simultaneous clicks: one answer, one opened comparison, one start (real server, threads)."""
    with httpx.Client(base_url=live_server.base_url, timeout=60) as client:
        auth = login(client, "alice")
        session = new_session(client, auth)
        sid = session["id"]
        run_session(client, auth, sid, random.Random(0), until=lambda s: s["kind"] == "answer")
        comparison = next_step(client, auth, sid)["comparison"]["id"]

        def together(request) -> list[httpx.Response]:  # type: ignore[no-untyped-def]
            barrier, out = threading.Barrier(8), []

            def go() -> None:
                with httpx.Client(base_url=live_server.base_url, timeout=60) as c:
                    barrier.wait()
                    out.append(request(c))

            threads = [threading.Thread(target=go) for _ in range(8)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            return out

        answers = together(
            lambda c: c.post(f"{API}/comparisons/{comparison}/answer", json={"answer": "first"}, headers=auth)
        )
        assert {r.status_code for r in answers} == {200}
        comparisons = client.get(
            f"{API}/studies/{session['study_id']}/export/comparisons", headers=auth
        ).json()
        assert [c["comparison_index"] for c in comparisons] == [0, 1], "the next comparison was opened once"
        trial = next_step(client, auth, sid)["trial"]["id"]
        starts = together(
            lambda c: c.post(f"{API}/trials/{trial}/start", headers=auth | {"Idempotency-Key": "s1"})
        )
        assert {r.status_code for r in starts} == {200} and len({r.text for r in starts}) == 1
        kinds = audit_kinds(client, auth, sid)
        assert kinds.count("comparison.answered") == 1 and kinds.count("trial.started") == 4
