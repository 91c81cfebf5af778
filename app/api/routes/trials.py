"""Trials: start, finish with a score, abort (a replacement is queued)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from app.api.deps import CurrentExperimenter, DbId, IdempotencyKey, SessionDep, actor_of
from app.api.respond import commit_once
from app.api.schemas import TrialAbort, TrialFinish, TrialOut
from app.api.views import experimenter_blinded, trial_out
from app.db.session_flow import abort_trial, finish_trial, get_trial, start_trial

router = APIRouter(prefix="/trials", tags=["trials"])


@router.post("/{trial_id}/start", response_model=TrialOut, responses={404: {}, 409: {}})
def start(
    trial_id: DbId,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Start the session's next trial (409 if it is not the next one)."""

    def action() -> tuple[int, TrialOut]:
        trial = start_trial(db, trial=get_trial(db, trial_id, for_update=True), actor=actor_of(user))
        return 200, trial_out(trial, blinded=experimenter_blinded(trial.block.session))

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=None, action=action
    )


@router.post("/{trial_id}/finish", response_model=TrialOut, responses={404: {}, 409: {}, 422: {}})
def finish(
    trial_id: DbId,
    body: TrialFinish,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Finish a running trial with its score and maximum score."""

    def action() -> tuple[int, TrialOut]:
        trial = finish_trial(
            db,
            trial=get_trial(db, trial_id, for_update=True),
            score=body.score,
            max_score=body.max_score,
            actor=actor_of(user),
        )
        return 200, trial_out(trial, blinded=experimenter_blinded(trial.block.session))

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )


@router.post("/{trial_id}/abort", response_model=TrialOut, responses={404: {}, 409: {}})
def abort(
    trial_id: DbId,
    body: TrialAbort,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Abort a pending or running trial; returns the replacement trial queued in its place."""

    def action() -> tuple[int, TrialOut]:
        replacement = abort_trial(
            db, trial=get_trial(db, trial_id, for_update=True), reason=body.reason, actor=actor_of(user)
        )
        return 200, trial_out(replacement, blinded=experimenter_blinded(replacement.block.session))

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )
