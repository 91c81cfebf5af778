"""Request dependencies: database session, experimenter and participant credentials, idempotency key."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Path, Request, status
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.accounts import experimenter_for_token
from app.db.models import Experimenter, StudySession
from app.db.session_flow import session_for_participant_token
from app.study.protocol import Protocol

COOKIE_NAME = "neckstudy_token"

# Database ids in paths: bounded so no back end overflows on a hostile value.
DbId = Annotated[int, Path(ge=1, le=2**31 - 1)]


def get_db(request: Request) -> Iterator[Session]:
    with request.app.state.session_factory() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_db)]


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]


def get_protocols(request: Request) -> dict[str, Protocol]:
    return request.app.state.protocols


ProtocolsDep = Annotated[dict[str, Protocol], Depends(get_protocols)]


def _bearer(request: Request) -> str | None:
    header = request.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return None


def current_experimenter(request: Request, db: SessionDep) -> Experimenter:
    token = _bearer(request) or request.cookies.get(COOKIE_NAME)
    if not token:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            "sign in: send 'Authorization: Bearer <token>'",
            headers={"WWW-Authenticate": "Bearer"},
        )
    user = experimenter_for_token(db, token)
    if user is None:
        if session_for_participant_token(db, token) is not None:
            raise HTTPException(
                status.HTTP_403_FORBIDDEN, "a participant token cannot use experimenter endpoints"
            )
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED, "invalid or expired token", headers={"WWW-Authenticate": "Bearer"}
        )
    return user


CurrentExperimenter = Annotated[Experimenter, Depends(current_experimenter)]


def current_participant_session(
    request: Request,
    db: SessionDep,
    x_participant_token: Annotated[str | None, Header(max_length=200)] = None,
) -> StudySession:
    token = x_participant_token or _bearer(request) or request.query_params.get("token")
    if not token:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "send the session's participant token")
    ss = session_for_participant_token(db, token)
    if ss is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "unknown participant token")
    return ss


ParticipantSession = Annotated[StudySession, Depends(current_participant_session)]

IdempotencyKey = Annotated[
    str | None,
    Header(alias="Idempotency-Key", min_length=1, max_length=200, description="repeat-safe POSTs"),
]


def actor_of(user: Experimenter) -> str:
    return f"experimenter:{user.username}"
