"""Request dependencies: database session, experimenter and participant credentials, idempotency key."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Path, Request, status
from fastapi.requests import HTTPConnection
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.accounts import experimenter_for_token
from app.db.models import Experimenter, StudySession
from app.db.session_flow import session_for_participant_token
from app.study.protocol import Protocol

COOKIE_NAME = "neckstudy_token"

# What a request without valid credentials is told; a participant's client can receive these too,
# so they are part of the vocabulary that must not name a controller (views.participant_vocabulary).
SIGN_IN = "sign in: send 'Authorization: Bearer <token>'"
WS_SIGN_IN = "sign in: send ?token=<token>"  # WebSockets: a browser cannot set their headers
BAD_TOKEN = "invalid or expired token"
PARTICIPANT_NOT_ALLOWED = "a participant token cannot use experimenter endpoints"
PARTICIPANT_SIGN_IN = "send the session's participant token"
UNKNOWN_PARTICIPANT_TOKEN = "unknown participant token"
NO_VIEWER = "no live viewer for session"  # followed by the session's id
VIEWER_CLOSED = "the viewer closed"
AUTH_MESSAGES = (
    SIGN_IN,
    WS_SIGN_IN,
    BAD_TOKEN,
    PARTICIPANT_NOT_ALLOWED,
    PARTICIPANT_SIGN_IN,
    UNKNOWN_PARTICIPANT_TOKEN,
    NO_VIEWER,
    VIEWER_CLOSED,
)

# Database ids in paths: bounded so no back end overflows on a hostile value.
DbId = Annotated[int, Path(ge=1, le=2**31 - 1)]


SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def get_db(request: Request) -> Iterator[Session]:
    """One database session per request; requests that may change state get a writing session."""
    factory = (
        request.app.state.session_factory
        if request.method in SAFE_METHODS
        else request.app.state.write_session_factory
    )
    with factory() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_db)]


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]


def get_protocols(request: Request) -> dict[str, Protocol]:
    return request.app.state.protocols


ProtocolsDep = Annotated[dict[str, Protocol], Depends(get_protocols)]


def _bearer(request: HTTPConnection) -> str | None:
    header = request.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return None


def experimenter_credential(request: Request) -> str | None:
    """The token the request authenticates with: the bearer header, else the dashboard cookie."""
    return _bearer(request) or request.cookies.get(COOKIE_NAME) or None


def websocket_credential(websocket: HTTPConnection) -> str | None:
    """A WebSocket's token: `?token=` (browsers cannot set headers on one), else the bearer header."""
    return websocket.query_params.get("token") or _bearer(websocket) or None


def current_experimenter(request: Request) -> Experimenter:
    """The signed-in experimenter, read in a reading session of its own: a writing request's session
    holds SQLite's one write lock until the request ends, and a request that stops a trial waits for
    the trial's thread to store its result (which needs that lock)."""
    token = experimenter_credential(request)
    if not token:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, SIGN_IN, headers={"WWW-Authenticate": "Bearer"})
    with request.app.state.session_factory() as db:
        return experimenter_of(db, token)


def experimenter_of(db: Session, token: str) -> Experimenter:
    """The token's experimenter; HTTPException 403 for a participant's token, 401 for any other
    (unknown, expired or revoked). The one rule for REST and the WebSockets alike."""
    user = experimenter_for_token(db, token)
    if user is None:
        if session_for_participant_token(db, token) is not None:
            raise HTTPException(status.HTTP_403_FORBIDDEN, PARTICIPANT_NOT_ALLOWED)
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, BAD_TOKEN, headers={"WWW-Authenticate": "Bearer"})
    return user


CurrentExperimenter = Annotated[Experimenter, Depends(current_experimenter)]


def current_participant_session(
    request: Request,
    db: SessionDep,
    x_participant_token: Annotated[str | None, Header(max_length=200)] = None,
) -> StudySession:
    token = x_participant_token or _bearer(request) or request.query_params.get("token")
    if not token:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, PARTICIPANT_SIGN_IN)
    ss = session_for_participant_token(db, token)
    if ss is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, UNKNOWN_PARTICIPANT_TOKEN)
    return ss


ParticipantSession = Annotated[StudySession, Depends(current_participant_session)]

IdempotencyKey = Annotated[
    str | None,
    Header(
        alias="Idempotency-Key",
        min_length=1,
        max_length=200,
        pattern=r"^[\x21-\x7e]+$",
        description="repeat-safe POSTs: a repeat returns the first response; visible ASCII",
    ),
]


def actor_of(user: Experimenter) -> str:
    return f"experimenter:{user.username}"
