"""Exo sessions over REST: a whole simulated study, and a real participant's trials scored by hand.

The study is the bundled exo_symbol_wall protocol (three controllers, a knockout of two comparisons
with the winner tried again, 90 s trials) for 12 simulated participants, every session live on its
own runtime and brace, sped up. Only the familiarization is shortened, from 300 s to 30 s: the brace
holds still while the participant practises, and its full length cost 45 % of the test's time (the
bundled 300 s is pinned in tests/api/test_exo_flow.py). 12 x (30 + 4 x 90) s = 78 min of task time,
234 000 brace-loop ticks: about 4 minutes on this 2-core machine even at full speed (see
docs/benchmarks.md, "Exo loop").
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import yaml
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.brace.kinematics import forward, load_geometry
from app.config import PROJECT_ROOT, Settings
from app.db.migrate import upgrade
from app.runtime.exo_recorder import read_exo_recording
from tests.utils.exo import assert_within_limits
from tests.utils.study import (
    API,
    EXO_CONTROLLERS,
    audit_kinds,
    export,
    login,
    make_experimenter,
    register,
    start_session,
)

PARTICIPANTS = 12
FAMILIARIZATION_S = 30
SAFETY_KINDS = {"speed_limited", "limit_slide", "roll_hold", "non_finite", "stale_gaze", "device_fault"}
SAFETY_KINDS |= {"estop", "outside_limits"}


def short_familiarization() -> str:
    """The bundled exo protocol with a familiarization of FAMILIARIZATION_S."""
    protocol = yaml.safe_load((PROJECT_ROOT / "study_protocols" / "exo_symbol_wall.yaml").read_text())
    (task,) = protocol["tasks"]
    assert task["familiarization_s"] == 300 and task["trial_s"] == 90
    task["familiarization_s"] = FAMILIARIZATION_S
    return yaml.safe_dump(protocol)


@pytest.mark.slow
@pytest.mark.timeout(3600)  # over the suite's 600 s: ~4 min on the quiet machine, ~7 under load
def test_twelve_simulated_participants_run_the_exo_protocol(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'exo.db'}"
    upgrade(url)
    make_experimenter(url)
    started = time.monotonic()
    with TestClient(create_app(Settings(DATABASE_URL=url, DATA_DIR=tmp_path / "data"))) as client:
        auth = login(client)
        body = {"name": "exo-12", "protocol_yaml": short_familiarization()}
        r = client.post(f"{API}/studies", json=body, headers=auth)
        assert r.status_code == 201, r.text
        study = r.json()
        # One participant after another, as a lab runs them: each session live on its own runtime and
        # brace (and viewer) while it runs; between trials the preference is answered over REST.
        ran: dict[int, int] = defaultdict(int)
        for i in range(PARTICIPANTS):
            sid = start_session(client, auth, study["id"], register(client, auth))["id"]
            r = client.post(
                f"{API}/sessions/{sid}/live",
                json={"source": "simulated_wall", "seed": i, "speed": 100},
                headers=auth,
            )
            assert r.status_code == 200, r.text
            assert r.json()["device"] == "SimulatedBrace" and r.json()["participant_viewer_port"] is None
            while (step := client.get(f"{API}/sessions/{sid}/next", headers=auth).json())[
                "kind"
            ] != "finished":
                if step["kind"] == "trial":
                    r = client.post(f"{API}/trials/{step['trial']['id']}/run", headers=auth)
                    assert r.status_code == 202, r.text
                    ran[sid] += 1
                    while client.get(f"{API}/sessions/{sid}/live", headers=auth).json()["running_trial"]:
                        assert time.monotonic() - started < 3600, "the study did not finish"
                        time.sleep(0.1)
                else:
                    answer = ("first", "second", "none")[(i + step["comparison"]["index"]) % 3]
                    r = client.post(
                        f"{API}/comparisons/{step['comparison']['id']}/answer",
                        json={"answer": answer},
                        headers=auth,
                    )
                    assert r.status_code == 200, r.text
            assert client.delete(f"{API}/sessions/{sid}/live", headers=auth).status_code == 204
            print(f"participant {i + 1} finished after {time.monotonic() - started:.0f} s", flush=True)
        elapsed = time.monotonic() - started

        assert list(ran.values()) == [5] * PARTICIPANTS  # familiarization + two comparisons of two trials
        rows = export(client, auth, study["id"], "trials")
        assert len(rows) == 5 * PARTICIPANTS and all(r["status"] == "finished" for r in rows)
        trials = [r for r in rows if r["kind"] == "comparison"]
        fams = [r for r in rows if r["kind"] == "familiarization"]
        assert all(r["duration_s"] == 90 for r in trials) and all(
            r["duration_s"] == FAMILIARIZATION_S for r in fams
        )
        assert all(r["score"] is None for r in fams)
        # Simulated scores: symbols found by gaze dwell, out of the wall's 48.
        assert all(r["max_score"] == 48 and 0 <= r["score"] <= 48 for r in trials)
        scores = np.array([r["score"] for r in trials])
        assert scores.mean() > 3 and np.ptp(scores) > 0, scores

        # The knockout: two comparisons per participant, the first's winner in the second (tried twice).
        comparisons = export(client, auth, study["id"], "comparisons")
        assert len(comparisons) == 2 * PARTICIPANTS and all(c["answer"] for c in comparisons)
        by_participant: dict[str, list[dict]] = defaultdict(list)
        for c in comparisons:
            by_participant[c["participant"]].append(c)
        for chain in by_participant.values():
            first, second = sorted(chain, key=lambda c: c["comparison_index"])
            assert first["winner"] in (second["first"], second["second"])
            assert {first["first"], first["second"], second["first"], second["second"]} == set(
                EXO_CONTROLLERS
            )
        points = export(client, auth, study["id"], "points")
        assert sum(p["points"] for p in points) == pytest.approx(PARTICIPANTS)

        # Normalized scores: each participant's repeat-averaged fractions, scaled to unit length.
        normalized = export(client, auth, study["id"], "normalized_scores")
        assert len(normalized) == 3 * PARTICIPANTS and all(n["method"] == "l2" for n in normalized)
        fractions: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
        for r in trials:
            fractions[r["participant"]][r["controller"]].append(r["score"] / r["max_score"])
        for n in normalized:
            mine = fractions[n["participant"]]
            assert n["trials"] == len(mine[n["controller"]])
            assert n["mean_score"] == pytest.approx(np.mean(mine[n["controller"]]))
            norm = math.hypot(*(np.mean(v) for v in mine.values()))
            assert n["normalized"] == pytest.approx(n["mean_score"] / norm)
        assert sorted(n["trials"] for n in normalized if n["participant"] == rows[0]["participant"]) == [
            1,
            1,
            2,
        ]

        # Safety events: stored on their trials, readable per trial and in the export.
        events = export(client, auth, study["id"], "safety_events")
        assert events and {e["kind"] for e in events} <= SAFETY_KINDS
        assert not {e["kind"] for e in events} & {"stale_gaze", "non_finite", "device_fault", "estop"}
        per_trial = 0
        for r in rows:
            got = client.get(f"/api/v1/trials/{r['trial_id']}/safety-events", headers=auth)
            assert got.status_code == 200
            assert all(0 <= e["t"] <= r["duration_s"] for e in got.json())
            per_trial += len(got.json())
        assert per_trial == len(events)

        # No pose outside the limits in any recording: the measured one (FK net) and the true one.
        geometry = load_geometry()
        for r in rows:
            rec = read_exo_recording(Path(r["recording_path"]))
            assert len(rec) == int(round(r["duration_s"] * 50))  # sped up, yet no tick skipped
            true = forward(geometry, rec["actuators"], guess=rec["pose"])
            assert_within_limits(rec["pose"], true)
            if r["kind"] == "familiarization":  # the brace holds still while the participant practises
                assert np.degrees(np.ptp(true[:, :2], axis=0)).max() < 0.1
            else:
                assert np.degrees(np.ptp(true[:, 1])) > 5  # the controller turned the head
    task_s = PARTICIPANTS * (FAMILIARIZATION_S + 4 * 90)
    print(f"\n12 simulated exo sessions: {elapsed:.0f} s wall for {task_s} s of task time")


ENTERED_PROTOCOL = """
name: exo_entered_short
title: Short exo protocol scored by hand
version: 1
layer: exo
controllers: [quadrant, vector]
tasks:
  - {name: symbol_wall, familiarization_s: 0.5, trial_s: 2}
comparison: {scheme: knockout, allow_no_preference: true, tie_policy: random_advance}
scoring: {source: entered, normalization: l2, average_repeats: true}
randomization: {seed: 3}
"""


def _wait_idle(client, auth, sid: int) -> dict:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + 60
    while (status := client.get(f"{API}/sessions/{sid}/live", headers=auth).json())[
        "running_trial"
    ] is not None:
        assert time.monotonic() < deadline, "the trial did not end"
        time.sleep(0.05)
    return status


def test_a_real_participants_finds_are_a_score_proposal_the_experimenter_confirms(
    client, db_url, recordings_dir: Path
) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    r = client.post(
        f"{API}/studies", json={"name": "exo-entered", "protocol_yaml": ENTERED_PROTOCOL}, headers=auth
    )
    assert r.status_code == 201, r.text
    sid = start_session(client, auth, r.json()["id"], register(client, auth))["id"]
    # Recorded gaze stands in for the tracker: a real source, so finds come from the button only.
    r = client.post(
        f"{API}/sessions/{sid}/live",
        json={"source": "replay", "path": "Users/User115_SmoothLinear_0.txt", "device": "simulated"},
        headers=auth,
    )
    assert r.status_code == 200 and r.json()["device"] == "SimulatedBrace", r.text
    assert (
        client.post(f"{API}/sessions/{sid}/live", json={"source": "simulated"}, headers=auth).status_code
        == 422
    )

    familiarization = client.get(f"{API}/sessions/{sid}/next", headers=auth).json()["trial"]
    assert client.post(f"{API}/trials/{familiarization['id']}/run", headers=auth).status_code == 202
    _wait_idle(client, auth, sid)
    trial = client.get(f"{API}/sessions/{sid}/next", headers=auth).json()["trial"]
    assert trial["kind"] == "comparison"
    assert client.post(f"{API}/trials/{trial['id']}/run", headers=auth).status_code == 202
    presses = [client.post(f"{API}/trials/{trial['id']}/found", headers=auth) for _ in range(3)]
    assert [p.json()["found"] for p in presses] == [1, 2, 3]
    assert _wait_idle(client, auth, sid)["found"] == 3  # the proposal, shown until it is entered

    # The trial waits for the experimenter's score; its recording and safety events are stored.
    step = client.get(f"{API}/sessions/{sid}/next", headers=auth).json()
    assert step["trial"]["id"] == trial["id"] and step["trial"]["status"] == "running"
    assert "trial.score_proposed" in audit_kinds(client, auth, sid)
    study = client.get(f"{API}/sessions/{sid}", headers=auth).json()["study_id"]
    row = next(r for r in export(client, auth, study, "trials") if r["trial_id"] == trial["id"])
    assert row["score"] is None and row["recording_path"]
    rec = read_exo_recording(Path(row["recording_path"]))
    # Real time at 50 Hz: a late tick on this shared machine is skipped, never bunched up.
    assert 50 <= len(rec) <= 100 and 1.9 <= rec["t"][-1] <= 1.98 + 1e-9 and rec["found"][-1] == 3
    r = client.post(f"{API}/trials/{trial['id']}/finish", json={"score": 3, "max_score": 48}, headers=auth)
    assert r.status_code == 200, r.text
    row = next(r for r in export(client, auth, study, "trials") if r["trial_id"] == trial["id"])
    assert row["status"] == "finished" and row["score"] == 3 and row["recording_path"], "the recording stays"
    client.delete(f"{API}/sessions/{sid}/live", headers=auth)
