"""Safety events stored on trials: rows in order, one audit event per batch, the export table."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime

import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import export
from app.db.engine import make_engine, make_session_factory
from app.db.models import AuditEvent, StudySession
from app.db.safety import add_safety_events, safety_events_for
from tests.utils.db import stored_session


@dataclass(frozen=True)
class Event:
    """Anything with t, kind and detail is stored (the watchdog's SafetyEvent is one such)."""

    t: float
    kind: str
    detail: str


@pytest.fixture
def session(db_url: str) -> Iterator[Session]:
    engine = make_engine(db_url)
    with make_session_factory(engine)() as s:
        yield s
    engine.dispose()


def exo_session(session: Session, name: str = "exo") -> StudySession:
    return stored_session(session, "exo_symbol_wall", name)


def test_events_are_stored_in_order_with_one_audit_event_per_batch(session: Session) -> None:
    ss = exo_session(session)
    familiarization, first = ss.blocks[0].trials[:2]
    before = datetime.now(UTC)
    add_safety_events(
        session,
        first,
        [Event(2.5, "limit_slide", "flexion at 25.0 deg"), Event(0.4, "speed_limited", "1.3 rad/s")],
    )
    add_safety_events(session, first, [Event(1.0, "speed_limited", "1.1 rad/s")], actor="experimenter:alice")
    assert add_safety_events(session, first, []) == []
    session.commit()

    rows = safety_events_for(session, first.id)
    assert [(e.t, e.kind) for e in rows] == [
        (0.4, "speed_limited"),
        (1.0, "speed_limited"),
        (2.5, "limit_slide"),
    ]
    assert rows[2].detail == "flexion at 25.0 deg"
    assert all(e.at.tzinfo is not None and e.at >= before.replace(microsecond=0) for e in rows)
    assert safety_events_for(session, familiarization.id) == []

    audits = session.scalars(
        select(AuditEvent).where(AuditEvent.kind == "trial.safety_events").order_by(AuditEvent.id)
    ).all()
    assert [(a.actor, a.session_id, a.payload) for a in audits] == [
        ("runtime", ss.id, {"trial": first.id, "count": 2, "kinds": {"limit_slide": 1, "speed_limited": 1}}),
        ("experimenter:alice", ss.id, {"trial": first.id, "count": 1, "kinds": {"speed_limited": 1}}),
    ]


def test_the_export_lists_each_event_with_its_trial_and_follows_the_filters(session: Session) -> None:
    ss = exo_session(session)
    other = exo_session(session, name="other")
    trial = ss.blocks[0].trials[1]
    add_safety_events(session, trial, [Event(3.0, "estop", "by alice"), Event(1.0, "stale_gaze", "0.12 s")])
    add_safety_events(session, other.blocks[0].trials[1], [Event(0.5, "non_finite", "nan")])
    session.commit()

    rows = export.safety_events(session, ss.study_id)
    assert [(r["trial_id"], r["t"], r["kind"]) for r in rows] == [
        (trial.id, 1.0, "stale_gaze"),
        (trial.id, 3.0, "estop"),
    ], "only this study's events, in the order they happened"
    assert rows[0] | {"at": None} == {
        "participant": ss.participant.code,
        "session_id": ss.id,
        "task": "symbol_wall",
        "block": 0,
        "trial_id": trial.id,
        "trial_kind": "comparison",
        "controller": trial.controller,
        "label": trial.label,
        "t": 1.0,
        "kind": "stale_gaze",
        "detail": "0.12 s",
        "at": None,
    }
    assert export.safety_events(session, ss.study_id, participant=ss.participant.code) == rows
    assert export.safety_events(session, ss.study_id, participant=other.participant.code) == []
    assert export.safety_events(session, ss.study_id, task="other_task") == []
