"""`neckstudy serve --demo` in a real server process: the demo studies fill over REST with what the live
runtime produced (scores, recordings on disk, answers by the simulated preference policy); a SIGKILL
mid-seed loses nothing and duplicates nothing, and a restart of a complete demo changes nothing.

Shrunk for the test: 2 VR participants (the exo study the same 2) and the bundled protocols
with short trials (a protocol folder of their copies), so the whole demo runs in well under a minute.
"""

from __future__ import annotations

import os
import signal
import statistics
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
import yaml
from sqlalchemy import func, select

from app.config import PROJECT_ROOT
from app.db.engine import make_engine, make_session_factory
from app.db.models import AuditEvent, Trial
from app.gaze.raw import load_raw_trial
from app.runtime.exo_recorder import read_exo_recording
from app.study.knockout import derive_seed
from app.study.simulated_answer import simulated_answer
from tests.api.browser.dashboard import Dashboard
from tests.utils.server import NECKSTUDY, LiveServer
from tests.utils.study import API, EXO_CONTROLLERS, VR_CONTROLLERS, export, row_counts

VR, EXO = 2, 2  # --demo-participants 2: the exo study has min(2, 12)
SHORT = {"vr_four_tasks": (1, 2), "exo_symbol_wall": (1, 6)}  # protocol -> (familiarization_s, trial_s)
RESTARTED = "the server stopped during the trial"


@dataclass
class DemoServer(LiveServer):
    """`neckstudy serve --demo`, shrunk to `participants` VR participants."""

    participants: int = VR

    @property
    def command(self) -> list[str]:
        return [str(NECKSTUDY), "serve", "--demo", "--demo-participants", str(self.participants)]


def short_protocols(folder: Path) -> Path:
    """Copies of the bundled protocols with short trials (same names, same everything else)."""
    folder.mkdir()
    for path in (PROJECT_ROOT / "study_protocols").glob("*.yaml"):
        protocol = yaml.safe_load(path.read_text())
        if protocol["name"] in SHORT:
            familiarization, trial = SHORT[protocol["name"]]
            for task in protocol["tasks"]:
                task["familiarization_s"], task["trial_s"] = familiarization, trial
        (folder / path.name).write_text(yaml.safe_dump(protocol))
    return folder


def admin(server: LiveServer) -> httpx.Client:
    client = httpx.Client(base_url=server.base_url, timeout=30)
    r = client.post(f"{API}/auth/token", json={"username": "admin", "password": server.admin_password})
    assert r.status_code == 200, r.text
    client.headers["Authorization"] = f"Bearer {r.json()['access_token']}"
    return client


def demo_status(client: httpx.Client) -> dict:
    r = client.get(f"{API}/demo")
    assert r.status_code == 200, r.text
    return r.json()


def wait_until_seeded(server: LiveServer, client: httpx.Client, timeout: float = 150) -> dict:
    deadline = time.monotonic() + timeout
    while (status := demo_status(client))["running"]:
        assert time.monotonic() < deadline, f"the demo did not finish: {status}\n{server.log()}"
        time.sleep(0.5)
    assert all(s["state"] == "done" for s in status["studies"]), f"{status}\n{server.log()}"
    return status


def stored(url: str) -> dict[str, int]:
    """Rows per table, but the sign-ins' tokens and their audit events."""
    counts = row_counts(url)
    del counts["api_tokens"]
    engine = make_engine(url)
    with make_session_factory(engine)() as db:
        counts["audit_events"] -= db.scalar(
            select(func.count()).select_from(AuditEvent).where(AuditEvent.kind == "token.issued")
        )
    engine.dispose()
    return counts


def running_trials(url: str) -> set[int]:
    engine = make_engine(url)
    try:
        with make_session_factory(engine)() as db:
            return set(db.scalars(select(Trial.id).where(Trial.status == "running")))
    finally:
        engine.dispose()


def wait_stopped(pid: int, timeout: float = 5) -> None:
    """kill(SIGSTOP) returns before a thread running on the other core has stopped: wait until every
    thread is in state T, so that what the database shows is what the process left."""
    deadline = time.monotonic() + timeout
    while True:
        states = set()
        for task in Path(f"/proc/{pid}/task").iterdir():
            try:
                states.add((task / "stat").read_text().rsplit(")", 1)[1].split()[0])
            except (FileNotFoundError, ProcessLookupError):  # a thread that just ended
                continue
        if states <= {"T", "t"}:
            return
        assert time.monotonic() < deadline, f"the server did not stop: {states}"
        time.sleep(0.001)


def kill_mid_trial(server: LiveServer, url: str, timeout: float = 30) -> set[int]:
    """SIGKILL the server at a moment a trial runs; the ids of the trials it left running.

    The process is frozen (SIGSTOP) until the database shows a running trial, then killed; the set
    is read again after the kill, since a commit the freeze caught half-way may still count then.
    """
    assert server.process is not None
    pid = server.process.pid
    deadline = time.monotonic() + timeout
    while True:
        os.kill(pid, signal.SIGSTOP)
        wait_stopped(pid)
        if running_trials(url):
            break
        assert time.monotonic() < deadline, "no trial ran"
        os.kill(pid, signal.SIGCONT)  # between two trials: try again
        time.sleep(0.05)
    server.kill()
    return running_trials(url)


@pytest.mark.slow
def test_the_demo_seeds_through_the_runtime_survives_a_kill_and_never_duplicates(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, browser: Any
) -> None:
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    (tmp_path / "data").mkdir()
    # The server process inherits the environment: the short protocols replace the bundled ones.
    monkeypatch.setenv("NECKSTUDY_PROTOCOLS_DIR", str(short_protocols(tmp_path / "protocols")))
    server = DemoServer(database_url=url, data_dir=tmp_path / "data")
    try:
        server.start()
        client = admin(server)
        assert "sign in as 'admin'" in server.log() and server.base_url in server.log()
        # Kill it mid-seed and mid-trial: once the first VR participant is done, while a trial runs.
        deadline = time.monotonic() + 120
        while demo_status(client)["studies"][0]["done"] < 1:
            assert time.monotonic() < deadline, server.log()
            time.sleep(0.2)
        client.close()
        left_running = kill_mid_trial(server, url)

        server.start()
        client = admin(server)
        watch_the_home_page(browser, server)
        status = wait_until_seeded(server, client)
        assert status["enabled"] and status["participants_done"] == status["total"] == VR + EXO
        check_demo_data(client, left_running)
        client.close()

        # A restart of a complete demo runs nothing and adds nothing (but the sign-in's token).
        before = stored(url)
        server.stop()
        server.start()
        client = admin(server)
        assert wait_until_seeded(server, client, timeout=30)["participants_done"] == VR + EXO
        client.close()
        server.stop()
        assert stored(url) == before
    finally:
        server.stop()


def watch_the_home_page(browser: Any, server: LiveServer) -> None:
    """The dashboard's home page follows the seeding until both studies are done."""
    board = Dashboard.open(browser, server, name="demo-home")
    try:
        board.sign_in()  # lands on the home page
        page = board.page
        page.wait_for_selector("#demo-progress >> text=The demo studies are seeded", timeout=150_000)
        lines = [" ".join(t.split()) for t in page.locator(".demo-study").all_text_contents()]
        done = [f"demo-vr {VR} of {VR} participants done", f"demo-exo {EXO} of {EXO} participants done"]
        assert lines == done
        bars = page.locator(".demo-study progress")
        assert [(b.get_attribute("value"), b.get_attribute("max")) for b in bars.all()] == [
            (str(VR), str(VR)),
            (str(EXO), str(EXO)),
        ]
        board.shot("demo-home")
    finally:
        errors = board.close()
    assert not errors, errors


def check_demo_data(client: httpx.Client, left_running: set[int]) -> None:
    """What the pages show: both studies, every session finished with runtime-made trials and
    policy-made answers; the trials a killed server left running aborted and run again."""
    studies = {s["name"]: s for s in client.get(f"{API}/studies").json()}
    assert set(studies) == {"demo-vr", "demo-exo"}
    participants = client.get(f"{API}/participants").json()
    assert len(participants) == VR  # the exo participants are VR ones, none registered twice
    codes = {}
    for name, study in studies.items():
        sessions = client.get(f"{API}/studies/{study['id']}/sessions").json()
        assert all(s["status"] == "finished" for s in sessions)
        codes[name] = [s["participant"] for s in sessions]
    assert len(codes["demo-vr"]) == VR and codes["demo-exo"] == codes["demo-vr"][:EXO]
    aborted_seen = set()
    for name, hz, controllers, tasks in (
        ("demo-vr", 90, VR_CONTROLLERS, 4),
        ("demo-exo", 50, EXO_CONTROLLERS, 1),
    ):
        study = studies[name]
        trials = export(client, {}, study["id"], "trials")
        aborted = [t for t in trials if t["status"] == "aborted"]
        assert all(t["abort_reason"] == RESTARTED and t["trial_id"] in left_running for t in aborted)
        aborted_seen |= {t["trial_id"] for t in aborted}
        done = [t for t in trials if t["status"] == "finished"]
        assert len(done) + len(aborted) == len(trials)
        # Every finished trial was run by the runtime: its recording is on disk, one row per tick.
        for t in done:
            path = Path(t["recording_path"])
            rows = len(load_raw_trial(path)) if hz == 90 else len(read_exo_recording(path))
            assert rows == round(t["duration_s"] * hz), t
        scored = [t for t in done if t["kind"] == "comparison"]
        assert all(t["score"] is not None and t["max_score"] > 0 for t in scored)
        assert statistics.fmean(t["fraction"] for t in scored) > 0  # the simulated participant scores
        assert {t["controller"] for t in scored} == set(controllers)

        # Each answer is the policy's, from the two presentations' stored scores.
        fractions: dict[tuple, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
        for t in scored:
            fractions[(t["participant"], t["task"], t["comparison_index"])][t["presentation"]].append(
                t["fraction"]
            )
        comparisons = export(client, {}, study["id"], "comparisons")
        assert len(comparisons) == len(fractions) == len(codes[name]) * tasks * (len(controllers) - 1)
        for c in comparisons:
            key = (c["participant"], c["task"], c["comparison_index"])
            seed = derive_seed(
                study["seed"], c["participant"], "demo-answer", c["task"], c["comparison_index"]
            )
            first, second = (statistics.fmean(fractions[key][p]) for p in (1, 2))
            assert c["answer"] == simulated_answer(first, second, seed=seed).value, c
        points = export(client, {}, study["id"], "points")
        assert sum(p["points"] for p in points) == pytest.approx(len(codes[name]) * tasks)
    # The trials the kill interrupted were aborted on the restart and run again.
    assert aborted_seen == left_running
