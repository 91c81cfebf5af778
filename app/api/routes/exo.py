"""The exo layer's live controls and records: emergency stop, the found-symbol button, safety events."""

from __future__ import annotations

from datetime import datetime

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict

from app.api.deps import CurrentExperimenter, DbId, IdempotencyKey, SessionDep, actor_of
from app.api.respond import commit_once
from app.db import audit
from app.db.errors import Conflict, Invalid
from app.db.safety import safety_events_for
from app.db.session_flow import get_session, get_trial

router = APIRouter(tags=["exo"])


class EstopOut(BaseModel):
    session_id: int
    running_trial: int | None  # the trial that was running when the brace was stopped


class FoundOut(BaseModel):
    trial_id: int
    found: int  # symbols found so far in the running trial


class SafetyEventOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: int
    t: float  # seconds since the trial started
    kind: str
    detail: str
    at: datetime


@router.post("/sessions/{session_id}/live/estop", response_model=EstopOut, responses={404: {}, 409: {}})
def emergency_stop(session_id: DbId, request: Request, db: SessionDep, user: CurrentExperimenter) -> EstopOut:
    """Stop the brace now (zero velocity); a running trial holds it, logs the stop and ends aborted."""
    runtime = request.app.state.runtimes.get(session_id)
    if runtime is None or runtime.brace is None:
        get_session(db, session_id)  # 404 for a session that does not exist
        why = "has no live runtime" if runtime is None else "runs no brace (not an exo session)"
        raise Conflict(f"session {session_id} {why}: nothing to stop")
    # The stop comes first: nothing the database does may delay it.
    running = runtime.running_trial
    runtime.estop(user.username)
    ss = get_session(db, session_id)
    audit.record(
        db, actor=actor_of(user), kind="live.estop", study_id=ss.study_id, session_id=ss.id, trial=running
    )
    db.commit()
    return EstopOut(session_id=session_id, running_trial=running)


@router.post("/trials/{trial_id}/found", response_model=FoundOut, responses={404: {}, 409: {}, 422: {}})
def count_found(
    trial_id: DbId,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """The experimenter's "found" button: count the symbol the participant found, ask for the next one.

    Send an Idempotency-Key so that a retried click is counted once.
    """
    # Locked first: a concurrent repeat of the same key waits here, then finds the stored response.
    trial = get_trial(db, trial_id, for_update=True)
    ss = trial.block.session
    if ss.study.layer != "exo":
        raise Invalid(f"trial {trial.id} is a {ss.study.layer} trial; only exo trials count found symbols")
    runtime = request.app.state.runtimes.get(ss.id)

    def action() -> tuple[int, FoundOut]:
        # found() is None when the runtime's trial has no wall (it is ending, or not an exo trial).
        found = runtime.found() if runtime is not None and runtime.running_trial == trial.id else None
        if found is None:
            raise Conflict(f"trial {trial.id} is not running live on session {ss.id}'s runtime")
        return 200, FoundOut(trial_id=trial.id, found=found)

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=None, action=action
    )


@router.get("/trials/{trial_id}/safety-events", response_model=list[SafetyEventOut], responses={404: {}})
def read_safety_events(trial_id: DbId, db: SessionDep, _user: CurrentExperimenter) -> list[SafetyEventOut]:
    """The trial's safety events (envelope interventions, watchdog stops, emergency stops) in order."""
    trial = get_trial(db, trial_id)
    return [SafetyEventOut.model_validate(e) for e in safety_events_for(db, trial.id)]
