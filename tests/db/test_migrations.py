"""`neckstudy db upgrade|downgrade|current` on both back ends, and models that match the migrations."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError

from app.db.engine import make_engine, make_session_factory
from app.db.models import Base
from tests.utils.cli import invoke
from tests.utils.db import stored_session

HEAD = "0003"


def schema_diffs(url: str) -> list:  # type: ignore[type-arg]
    engine = make_engine(url)
    try:
        with engine.connect() as conn:
            return compare_metadata(
                MigrationContext.configure(conn, opts={"compare_type": True}), Base.metadata
            )
    finally:
        engine.dispose()


def tables(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_upgrade_downgrade_base_upgrade_and_the_models_match(empty_url: str) -> None:
    assert "empty" in invoke(["db", "current"], database_url=empty_url).output
    result = invoke(["db", "upgrade"], database_url=empty_url)
    assert result.exit_code == 0, result.output
    assert invoke(["db", "current"], database_url=empty_url).output.strip() == HEAD
    assert schema_diffs(empty_url) == []

    result = invoke(["db", "downgrade", "base"], database_url=empty_url)
    assert result.exit_code == 0, result.output
    assert tables(empty_url) <= {"alembic_version"}

    assert invoke(["db", "upgrade"], database_url=empty_url).exit_code == 0
    assert tables(empty_url) >= {t.name for t in Base.metadata.sorted_tables}
    assert schema_diffs(empty_url) == [], "the models match the migrations (alembic compare_metadata)"


def test_the_live_comparison_index_migrates_stored_sessions(empty_url: str) -> None:
    assert invoke(["db", "upgrade", "0001"], database_url=empty_url).exit_code == 0
    engine = make_engine(empty_url)
    with make_session_factory(engine)() as session:
        ss = stored_session(session, "vr_four_tasks", "old")
        sid = ss.id
    # What a lost race left behind before 0002: the open comparison twice.
    copy = (
        'INSERT INTO comparisons (block_id, "index", incumbent, challenger, first, second, first_label,'
        ' second_label, drawn) SELECT block_id, "index", incumbent, challenger, first, second, first_label,'
        " second_label, drawn FROM comparisons"
    )
    with engine.begin() as conn:
        conn.execute(text(copy))
    result = invoke(["db", "upgrade"], database_url=empty_url)
    assert result.exit_code == 2 and "opened more than once" in result.output, result.output
    assert invoke(["db", "current"], database_url=empty_url).output.strip() == "0001"

    with engine.begin() as conn:
        latest = "(SELECT MAX(id) FROM comparisons)"
        conn.execute(text(f"UPDATE comparisons SET voided_at = CURRENT_TIMESTAMP WHERE id = {latest}"))
    assert invoke(["db", "upgrade"], database_url=empty_url).exit_code == 0
    trials = (
        "SELECT COUNT(*) FROM trials JOIN task_blocks ON trials.block_id = task_blocks.id"
        " WHERE task_blocks.session_id = :s"
    )
    with engine.connect() as conn:
        assert conn.execute(text(trials), {"s": sid}).scalar() == 3, "the stored session survived"
    # The index now refuses a second live comparison for the same step of the knockout.
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(text(copy + " WHERE voided_at IS NULL"))
    engine.dispose()


def test_safety_events_migrate_up_and_down_beside_stored_trials(empty_url: str) -> None:
    assert invoke(["db", "upgrade", "0002"], database_url=empty_url).exit_code == 0
    engine = make_engine(empty_url)
    with make_session_factory(engine)() as session:
        ss = stored_session(session, "exo_symbol_wall", "exo")
        trial_id = ss.blocks[0].trials[0].id
    assert "safety_events" not in tables(empty_url)
    assert invoke(["db", "upgrade"], database_url=empty_url).exit_code == 0
    insert = (
        "INSERT INTO safety_events (trial_id, t, kind, detail, at)"
        " VALUES (:trial, 1.5, 'estop', 'x', CURRENT_TIMESTAMP)"
    )
    with engine.begin() as conn:
        conn.execute(text(insert), {"trial": trial_id})
    # Deleting a trial takes its events with it (ON DELETE CASCADE on both back ends).
    with engine.begin() as conn:
        conn.execute(text("DELETE FROM trials WHERE id = :trial"), {"trial": trial_id})
        assert conn.execute(text("SELECT COUNT(*) FROM safety_events")).scalar() == 0
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(text(insert), {"trial": 999999})
    engine.dispose()

    assert invoke(["db", "downgrade", "0002"], database_url=empty_url).exit_code == 0
    assert "safety_events" not in tables(empty_url) and "trials" in tables(empty_url)
    assert invoke(["db", "upgrade"], database_url=empty_url).exit_code == 0
    assert schema_diffs(empty_url) == []


def test_bad_revisions_and_unreachable_databases_get_a_message(empty_url: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    result = invoke(["db", "upgrade", "nope"], database_url=empty_url)
    assert result.exit_code == 2 and "nope" in result.output
    result = invoke(["db", "current"], database_url=f"sqlite:///{tmp_path}/missing/dir/x.db")
    assert result.exit_code == 2 and "error" in result.output
