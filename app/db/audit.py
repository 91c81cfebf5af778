"""Append-only audit events, added in the caller's transaction."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.db.models import AuditEvent


def record(
    session: Session,
    *,
    actor: str,
    kind: str,
    study_id: int | None = None,
    session_id: int | None = None,
    **payload: Any,
) -> None:
    session.add(AuditEvent(actor=actor, kind=kind, study_id=study_id, session_id=session_id, payload=payload))
