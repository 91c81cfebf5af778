"""Sessions: one participant's run through a study, and the "what next" of it."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from sqlalchemy import select

from app.api.deps import CurrentExperimenter, DbId, IdempotencyKey, SessionDep, actor_of
from app.api.respond import commit_once
from app.api.schemas import AuditOut, SessionCreate, SessionCreated, SessionOut, StepOut, UndoIn
from app.api.views import audit_out, experimenter_blinded, session_out, step_out
from app.db.models import AuditEvent
from app.db.session_flow import create_session, get_session, list_sessions, undo_last_answer
from app.db.studies import get_participant, get_study

router = APIRouter(tags=["sessions"])


@router.post(
    "/studies/{study_id}/sessions",
    status_code=201,
    response_model=SessionCreated,
    responses={404: {}, 409: {}},
)
def create_session_route(
    study_id: DbId,
    body: SessionCreate,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Start a participant's session; the response carries the participant token (shown once)."""

    def action() -> tuple[int, SessionCreated]:
        study = get_study(db, study_id)
        participant = get_participant(db, body.participant)
        ss, token = create_session(db, study=study, participant=participant, actor=actor_of(user))
        return 201, SessionCreated(**session_out(ss).model_dump(), participant_token=token)

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )


@router.get("/studies/{study_id}/sessions", response_model=list[SessionOut], responses={404: {}})
def read_study_sessions(study_id: DbId, db: SessionDep, _user: CurrentExperimenter) -> list[SessionOut]:
    """A study's sessions."""
    get_study(db, study_id)
    return [session_out(ss) for ss in list_sessions(db, study_id=study_id)]


@router.get("/sessions/{session_id}", response_model=SessionOut, responses={404: {}})
def read_session(session_id: DbId, db: SessionDep, _user: CurrentExperimenter) -> SessionOut:
    """One session with its next step."""
    return session_out(get_session(db, session_id))


@router.get("/sessions/{session_id}/next", response_model=StepOut, responses={404: {}})
def read_next(session_id: DbId, db: SessionDep, _user: CurrentExperimenter) -> StepOut:
    """Which task, trial, blinded label and duration come next, or which comparison awaits its answer."""
    return step_out(get_session(db, session_id))


@router.post("/sessions/{session_id}/undo", response_model=SessionOut, responses={404: {}, 409: {}})
def undo_answer(
    session_id: DbId,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    body: UndoIn | None = None,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Withdraw the last preference answer (a mistaken click); audited, nothing deleted.

    Send `comparison_id` so that a repeated click cannot withdraw the answer before it too.
    """

    def action() -> tuple[int, SessionOut]:
        ss = get_session(db, session_id, for_update=True)
        expected = body.comparison_id if body is not None else None
        undo_last_answer(db, ss=ss, actor=actor_of(user), expected=expected)
        db.refresh(ss)
        return 200, session_out(ss)

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )


@router.get("/sessions/{session_id}/audit", response_model=list[AuditOut], responses={404: {}})
def read_audit(session_id: DbId, db: SessionDep, _user: CurrentExperimenter) -> list[AuditOut]:
    """The session's audit trail, oldest first (without controller names when the experimenter is blinded)."""
    blinded = experimenter_blinded(get_session(db, session_id))
    events = db.scalars(select(AuditEvent).where(AuditEvent.session_id == session_id).order_by(AuditEvent.id))
    return [audit_out(e, blinded=blinded) for e in events]
