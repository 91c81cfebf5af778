"""Stored sessions made directly through the persistence functions (no server), for DB-level tests."""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.config import PROJECT_ROOT
from app.db.models import StudySession
from app.db.session_flow import create_session
from app.db.studies import create_study, register_participant
from app.study.protocol import load_protocol


def stored_session(session: Session, protocol: str, name: str) -> StudySession:
    """A study `name` from the bundled `protocol` with one participant's session, committed."""
    study = create_study(
        session,
        name=name,
        title=None,
        protocol=load_protocol(PROJECT_ROOT / "study_protocols" / f"{protocol}.yaml"),
        actor="test",
        created_by=None,
    )
    ss, _token = create_session(
        session, study=study, participant=register_participant(session, actor="test"), actor="test"
    )
    session.commit()
    return ss
