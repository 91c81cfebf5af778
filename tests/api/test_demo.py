"""The demo's database rules: it fills a new database (or resumes its own), refuses a lab's, creates
each study and participant once, and leaves a user's additions to a demo database alone."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.api.demo import (
    DATA_DIR,
    DATABASE_URL,
    DemoRefused,
    demo_participants,
    demo_plan,
    demo_settings,
    prepare,
)
from app.config import PROJECT_ROOT, Settings
from app.db.engine import make_engine, make_session_factory
from app.db.studies import create_study, register_participant
from app.study.protocol import bundled_protocols
from tests.utils.cli import invoke
from tests.utils.study import API, row_counts

PROTOCOLS = {p.name: p for p in bundled_protocols(PROJECT_ROOT / "study_protocols")}


def _prepare(url: str, participants: int) -> dict[str, int]:
    engine = make_engine(url)
    try:
        return prepare(make_session_factory(engine, write=True), PROTOCOLS, demo_plan(participants))
    finally:
        engine.dispose()


def _lab(url: str, *, study: str | None = None, participant: bool = False) -> None:
    """A lab's data: a study (named `study`) and/or a participant, created as the REST API does."""
    engine = make_engine(url)
    with make_session_factory(engine, write=True)() as db:
        if study is not None:
            create_study(
                db, name=study, title=None, protocol=PROTOCOLS["vr_four_tasks"], actor="lab", created_by=None
            )
        if participant:
            register_participant(db, actor="lab", age=30)
        db.commit()
    engine.dispose()


def _codes(url: str) -> list[str]:
    engine = make_engine(url)
    with make_session_factory(engine)() as db:
        codes = [p.code for p in demo_participants(db)]
    engine.dispose()
    return codes


def test_a_new_database_gets_the_studies_and_participants_once(db_url: str) -> None:
    ids = _prepare(db_url, 3)
    assert set(ids) == {"demo-vr", "demo-exo"}
    codes = _codes(db_url)
    assert len(codes) == 3
    counts = row_counts(db_url)
    assert counts["studies"] == 2 and counts["participants"] == 3 and counts["consents"] == 3
    assert counts["sessions"] == 0  # sessions are the seeding's, one by one
    # Again: nothing new. Larger: only the missing participants, the first ones kept.
    assert _prepare(db_url, 3) == ids
    assert row_counts(db_url) == counts
    assert _prepare(db_url, 5) == ids
    assert _codes(db_url)[:3] == codes and len(_codes(db_url)) == 5


def test_the_demo_has_its_own_database_unless_the_environment_names_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("NECKSTUDY_DATABASE_URL", raising=False)
    monkeypatch.delenv("NECKSTUDY_DATA_DIR", raising=False)
    lab = Settings()
    demo = demo_settings(lab)
    assert demo.DATABASE_URL == DATABASE_URL != lab.DATABASE_URL
    assert demo.DATA_DIR == DATA_DIR != lab.DATA_DIR
    monkeypatch.setenv("NECKSTUDY_DATABASE_URL", "sqlite:///./mine.db")
    named = demo_settings(Settings())
    assert named.DATABASE_URL == "sqlite:///./mine.db" and named.DATA_DIR == DATA_DIR


def test_the_exo_study_is_at_most_twelve_of_the_vr_participants() -> None:
    vr, exo = demo_plan()
    assert (vr.participants, exo.participants) == (30, 12)
    assert (vr.protocol, exo.protocol) == ("vr_four_tasks", "exo_symbol_wall")
    assert [d.participants for d in demo_plan(2)] == [2, 2]


@pytest.mark.parametrize(
    "lab",
    [{"study": "pilot"}, {"participant": True}, {"study": "demo-vr"}],
    ids=["study", "participant", "name"],
)
def test_a_lab_database_is_refused_and_left_unchanged(db_url: str, lab: dict) -> None:
    _lab(db_url, **lab)
    before = row_counts(db_url)
    with pytest.raises(DemoRefused):
        _prepare(db_url, 2)
    assert row_counts(db_url) == before


def test_a_users_additions_to_a_demo_database_do_not_stop_the_demo(db_url: str) -> None:
    ids = _prepare(db_url, 2)
    _lab(db_url, study="my-pilot", participant=True)
    assert _prepare(db_url, 2) == ids
    assert len(_codes(db_url)) == 2  # the user's participant is not a demo one


def test_serve_demo_on_a_lab_database_exits_with_the_reason(db_url: str, tmp_path: Path) -> None:
    _lab(db_url, study="pilot")
    before = row_counts(db_url)
    result = invoke(["serve", "--demo", "--port", "1"], database_url=db_url, NECKSTUDY_DATA_DIR=str(tmp_path))
    assert result.exit_code == 2, result.output
    assert "--demo" in result.output and "no demo" in result.output
    assert "NECKSTUDY_DATABASE_URL" in result.output  # how to start the demo instead
    assert row_counts(db_url) == before  # refused before serve writes anything, its admin account too


def test_a_server_without_the_demo_says_so(client, auth) -> None:  # type: ignore[no-untyped-def]
    r = client.get(f"{API}/demo", headers=auth)
    assert r.status_code == 200, r.text
    assert r.json() == {"enabled": False, "participants_done": 0, "total": 0, "running": False, "studies": []}
