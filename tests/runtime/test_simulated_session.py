"""The simulated participant completes a whole VR session of the paper's protocol over REST, live
(sped up), with every trial's recording written and read back by the loaders."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.config import Settings
from app.db.migrate import upgrade
from app.gaze.raw import load_raw_trial
from tests.utils.study import create_study, login, make_experimenter, register, start_session


@pytest.mark.slow
def test_simulated_participant_runs_the_paper_vr_protocol(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'sim.db'}"
    upgrade(url)
    make_experimenter(url)
    with TestClient(create_app(Settings(DATABASE_URL=url, DATA_DIR=tmp_path / "data"))) as client:
        auth = login(client)
        study = create_study(client, auth, "vr_four_tasks")
        session = start_session(client, auth, study["id"], register(client, auth))
        sid = session["id"]
        r = client.post(
            f"/api/v1/sessions/{sid}/live",
            json={"source": "simulated", "seed": 4, "speed": 100},
            headers=auth,
        )
        assert r.status_code == 200, r.text
        step = client.get(f"/api/v1/sessions/{sid}/next", headers=auth).json()
        ran = 0
        while step["kind"] != "finished":
            if step["kind"] == "trial":
                assert (
                    client.post(f"/api/v1/trials/{step['trial']['id']}/run", headers=auth).status_code == 202
                )
                deadline = time.monotonic() + 120
                while (
                    client.get(f"/api/v1/sessions/{sid}/live", headers=auth).json()["running_trial"]
                    is not None
                ):
                    assert time.monotonic() < deadline, "trial did not end"
                    time.sleep(0.05)
                ran += 1
            else:
                answer = ("first", "second", "none")[step["comparison"]["index"] % 3]
                r = client.post(
                    f"/api/v1/comparisons/{step['comparison']['id']}/answer",
                    json={"answer": answer},
                    headers=auth,
                )
                assert r.status_code == 200, r.text
            step = client.get(f"/api/v1/sessions/{sid}/next", headers=auth).json()
        assert ran == 4 * 7
        rows = client.get(f"/api/v1/studies/{study['id']}/export/trials", headers=auth).json()
        assert all(r["status"] == "finished" for r in rows)
        for row in rows:
            trial = load_raw_trial(Path(row["recording_path"]))
            assert trial.targets is not None
            # 30 s at 90 Hz, every tick recorded (a sped-up simulation never skips ticks)
            assert len(trial) == int(round(row["duration_s"] * 90))
            assert trial.valid_left.mean() > 0.8  # mostly open eyes, some blinks
        points = client.get(f"/api/v1/studies/{study['id']}/export/points", headers=auth).json()
        assert sum(p["points"] for p in points) == pytest.approx(4.0)
        scores = [r["fraction"] for r in rows if r["kind"] == "comparison"]
        assert max(scores) > 0  # the simulated participant finds targets / follows cubes
