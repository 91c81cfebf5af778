"""Safety events of exo trials: every intervention of the envelope, the watchdog or an emergency stop,
stored on its trial (the exo layer rejects controllers on preferences and safety events)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from typing import Protocol

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import audit
from app.db.models import SafetyEvent, Trial


class EventLike(Protocol):
    """What is stored of an event: `app.brace.watchdog.SafetyEvent` or anything with these fields."""

    @property
    def t(self) -> float: ...
    @property
    def kind(self) -> str: ...
    @property
    def detail(self) -> str: ...


def add_safety_events(
    session: Session, trial: Trial, events: Iterable[EventLike], *, actor: str = "runtime"
) -> list[SafetyEvent]:
    """Store `events` on `trial`, with one audit event counting them per kind (none if there are none).

    In the caller's transaction; a trial's events may be added in several calls (an e-stop, then the
    rest at the trial's end), so nothing here refuses a trial that already has some.
    """
    rows = [SafetyEvent(trial_id=trial.id, t=float(e.t), kind=e.kind, detail=e.detail) for e in events]
    if not rows:
        return rows
    session.add_all(rows)
    ss = trial.block.session
    audit.record(
        session,
        actor=actor,
        kind="trial.safety_events",
        study_id=ss.study_id,
        session_id=ss.id,
        trial=trial.id,
        count=len(rows),
        kinds=dict(Counter(r.kind for r in rows)),
    )
    session.flush()
    return rows


def safety_events_for(session: Session, trial_id: int) -> list[SafetyEvent]:
    """A trial's events in the order they happened."""
    query = (
        select(SafetyEvent).where(SafetyEvent.trial_id == trial_id).order_by(SafetyEvent.t, SafetyEvent.id)
    )
    return list(session.scalars(query))
