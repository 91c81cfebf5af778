"""Participants: pseudonymous codes; demographics and consent only for admins."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import JSONResponse

from app.api.deps import CurrentExperimenter, IdempotencyKey, SessionDep, actor_of
from app.api.respond import commit_once
from app.api.schemas import Code, ParticipantCreate, ParticipantDetail, ParticipantOut
from app.db.errors import Forbidden, Invalid
from app.db.models import Experimenter, Participant
from app.db.studies import (
    consents_of,
    demographics_of,
    get_participant,
    list_participants,
    register_participant,
)

router = APIRouter(prefix="/participants", tags=["participants"])


def _detail(db: SessionDep, p: Participant) -> ParticipantDetail:
    d = demographics_of(db, p)
    return ParticipantDetail(
        code=p.code,
        created_at=p.created_at,
        age=d.age if d else None,
        sex=d.sex if d else None,
        vr_experience=d.vr_experience if d else None,
        glasses=d.glasses if d else None,
        consents=[{"version": c.version, "given_at": c.given_at.isoformat()} for c in consents_of(db, p)],
    )


def require_admin(user: Experimenter) -> None:
    if not user.is_admin:
        raise Forbidden("identifying data (demographics, consent) need an admin account")


@router.post("", status_code=201, response_model=ParticipantOut, responses={422: {}})
def create_participant(
    body: ParticipantCreate,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Register a participant; the server assigns the pseudonymous code."""
    if (body.consent_version is None) != (body.consent_given_at is None):
        raise Invalid("consent needs both consent_version and consent_given_at")

    def action() -> tuple[int, ParticipantOut]:
        p = register_participant(db, actor=actor_of(user), **body.model_dump())
        return 201, ParticipantOut(code=p.code, created_at=p.created_at)

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )


@router.get("", response_model=list[ParticipantOut])
def read_participants(db: SessionDep, _user: CurrentExperimenter) -> list[ParticipantOut]:
    """All participants, by code only."""
    return [ParticipantOut(code=p.code, created_at=p.created_at) for p in list_participants(db)]


@router.get(
    "/{code}",
    response_model=ParticipantDetail,
    response_model_exclude_unset=True,
    responses={403: {}, 404: {}},
)
def read_participant(
    code: Code,
    db: SessionDep,
    user: CurrentExperimenter,
    include_demographics: Annotated[bool, Query()] = False,
) -> ParticipantDetail | ParticipantOut:
    """One participant; demographics and consent when asked for by an admin."""
    p = get_participant(db, code)
    if not include_demographics:
        return ParticipantOut(code=p.code, created_at=p.created_at)
    require_admin(user)
    return _detail(db, p)
