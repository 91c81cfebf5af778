"""`neckstudy serve` killed with SIGKILL mid-session restarts and resumes the session exactly."""

from __future__ import annotations

import random
import threading
import time
from pathlib import Path

import httpx
import pytest

from tests.utils.server import LiveServer
from tests.utils.study import (
    API,
    VR_TASKS,
    answer,
    audit_kinds,
    create_study,
    export,
    finish_trial,
    login,
    next_step,
    register,
    run_session,
    start_session,
    start_trial,
)


def snapshot(client: httpx.Client, auth: dict[str, str], session: dict) -> tuple[dict, dict, dict]:  # type: ignore[type-arg]
    """What the experimenter and the participant are shown next, and the session itself."""
    view = client.get(
        f"{API}/participant/view", headers={"X-Participant-Token": session["participant_token"]}
    )
    full = client.get(f"{API}/sessions/{session['id']}", headers=auth)
    assert view.status_code == full.status_code == 200
    shown = view.json()
    # The countdown runs on the wall clock: it must survive the restart, but not stand still.
    time_left = shown.pop("time_left_s")
    assert time_left is None or 0.0 <= time_left <= shown["duration_s"]
    return next_step(client, auth, session["id"]), shown, full.json()


@pytest.mark.slow
def test_a_killed_server_resumes_the_session_exactly(db_url: str, tmp_path: Path) -> None:
    data_dir = tmp_path / "data"
    data_dir.mkdir()
    server = LiveServer(db_url, data_dir, neckstudy=True)
    server.start()
    rng = random.Random(5)
    try:
        client = httpx.Client(base_url=server.base_url, timeout=30)
        auth = login(client, "admin", server.admin_password)
        study = create_study(client, auth, "vr_four_tasks", name="crash")
        session = start_session(client, auth, study["id"], register(client, auth))
        sid = session["id"]
        # Half the session: the first two tasks, then into the third.
        run_session(
            client, auth, sid, rng, until=lambda s: s["block"] == 2 and s["trial"]["kind"] == "comparison"
        )

        # 1. Killed while a trial is running.
        step = next_step(client, auth, sid)
        start_trial(client, auth, step["trial"]["id"])
        before = snapshot(client, auth, session)
        assert before[0]["trial"]["status"] == "running" and before[1]["status"] == "running"
        server.restart_after_kill()
        assert snapshot(client, auth, session) == before
        finish_trial(client, auth, step["trial"]["id"], {"score": 40.0, "max_score": 100.0})

        # 2. Killed right after an answer was acknowledged.
        run_session(client, auth, sid, rng, until=lambda s: s["kind"] == "answer")
        answer(client, auth, next_step(client, auth, sid)["comparison"]["id"], "none")
        before = snapshot(client, auth, session)
        server.restart_after_kill()
        assert snapshot(client, auth, session) == before

        # 3. Killed while an answer is in flight: it either committed whole or not at all, and
        #    the dashboard's retry with the same Idempotency-Key settles it exactly once.
        run_session(client, auth, sid, rng, until=lambda s: s["kind"] == "answer")
        comparison = next_step(client, auth, sid)["comparison"]["id"]
        key = {"Idempotency-Key": f"answer-{comparison}"}
        in_flight = threading.Thread(
            target=lambda: _ignore_errors(
                lambda: client.post(
                    f"{API}/comparisons/{comparison}/answer", json={"answer": "first"}, headers=auth | key
                )
            )
        )
        in_flight.start()
        time.sleep(0.005)
        server.kill()
        in_flight.join()
        server.start()
        retried = answer(client, auth, comparison, "first", **key)
        assert retried["answer"] == "first"
        kinds = audit_kinds(client, auth, sid)
        answered = [
            e
            for e in client.get(f"{API}/sessions/{sid}/audit", headers=auth).json()
            if e["kind"] == "comparison.answered"
        ]
        assert [e["payload"]["comparison"] for e in answered].count(comparison) == 1

        # The rest of the session, on the restarted server.
        run_session(client, auth, sid, rng)
        assert client.get(f"{API}/sessions/{sid}", headers=auth).json()["status"] == "finished"
        points = export(client, auth, study["id"], "points")
        assert {t: sum(r["points"] for r in points if r["task"] == t) for t in VR_TASKS} == {
            t: 1.0 for t in VR_TASKS
        }
        kinds = audit_kinds(client, auth, sid)
        assert kinds.count("comparison.answered") == 12 and kinds.count("block.finished") == 4
        assert kinds.count("trial.started") == kinds.count("trial.finished") == 4 * 7
        assert kinds[-1] == "session.finished"
        client.close()
    finally:
        server.stop()


def _ignore_errors(request) -> None:  # type: ignore[no-untyped-def]
    """The in-flight request dies with the server; its outcome is read back after the restart."""
    try:
        request()
    except httpx.HTTPError:
        pass
