"""Comparisons: the participant's preference between the two trials just run."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from app.api.deps import CurrentExperimenter, DbId, IdempotencyKey, SessionDep, actor_of
from app.api.respond import commit_once
from app.api.schemas import AnswerIn, ComparisonOut
from app.api.views import comparison_out, experimenter_blinded
from app.db.session_flow import answer_comparison, get_comparison

router = APIRouter(prefix="/comparisons", tags=["comparisons"])


@router.post("/{comparison_id}/answer", response_model=ComparisonOut, responses={404: {}, 409: {}, 422: {}})
def answer(
    comparison_id: DbId,
    body: AnswerIn,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Record first / second / none once both trials finished; the knockout advances."""

    def action() -> tuple[int, ComparisonOut]:
        c = answer_comparison(
            db,
            comparison=get_comparison(db, comparison_id, for_update=True),
            answer=body.answer,
            actor=actor_of(user),
        )
        return 200, comparison_out(c, blinded=experimenter_blinded(c.block.session))

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )
