"""Sign-in: bearer tokens for scripts, the same token as a cookie for the dashboard."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, Response, status

from app.api.deps import (
    COOKIE_NAME,
    CurrentExperimenter,
    SessionDep,
    SettingsDep,
    actor_of,
    experimenter_credential,
)
from app.api.schemas import ExperimenterOut, LoginIn, TokenOut
from app.db.accounts import authenticate, issue_token, revoke_token

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post(
    "/token", response_model=TokenOut, responses={401: {"description": "wrong username or password"}}
)
def login(body: LoginIn, response: Response, db: SessionDep, settings: SettingsDep) -> TokenOut:
    """Exchange a username and password for a bearer token (also set as a cookie)."""
    user = authenticate(db, username=body.username, password=body.password)
    if user is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "wrong username or password")
    token = issue_token(db, user=user, ttl_hours=settings.TOKEN_TTL_HOURS)
    db.commit()
    ttl = settings.TOKEN_TTL_HOURS * 3600
    response.set_cookie(COOKIE_NAME, token, max_age=ttl, httponly=True, samesite="strict")
    return TokenOut(access_token=token, expires_in=ttl)


@router.post("/logout", status_code=204)
def logout(request: Request, response: Response, user: CurrentExperimenter, db: SessionDep) -> None:
    """Revoke the token used for this request."""
    # The same credential the request was authenticated with, never some other header's value.
    revoke_token(db, experimenter_credential(request) or "", actor=actor_of(user))
    db.commit()
    response.delete_cookie(COOKIE_NAME)


@router.get("/me", response_model=ExperimenterOut)
def read_me(user: CurrentExperimenter) -> ExperimenterOut:
    """The signed-in experimenter."""
    return ExperimenterOut.model_validate(user)
