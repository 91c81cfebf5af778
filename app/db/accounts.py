"""Experimenter accounts and bearer tokens (argon2 password hashes, SHA-256 token hashes)."""

from __future__ import annotations

import hashlib
import re
import secrets
from datetime import timedelta

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from sqlalchemy import select
from sqlalchemy.orm import Session, joinedload

from app.db import audit
from app.db.errors import Conflict, Invalid
from app.db.models import ApiToken, Experimenter, utcnow

_hasher = PasswordHasher()

# Usernames end up in audit actors ("experimenter:<name>", 80 characters) and in log lines.
USERNAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.@-]{0,63}")


def token_digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def create_experimenter(
    session: Session, *, username: str, password: str, is_admin: bool = False
) -> Experimenter:
    if not USERNAME_PATTERN.fullmatch(username):
        raise Invalid(
            f"username {username!r} must be 1-64 letters, digits or _.@- (starting with a letter or digit)"
        )
    if len(password) < 8:
        raise Invalid("password must have at least 8 characters")
    if session.scalar(select(Experimenter).where(Experimenter.username == username)):
        raise Conflict(f"experimenter {username!r} exists")
    user = Experimenter(username=username, password_hash=_hasher.hash(password), is_admin=is_admin)
    session.add(user)
    session.flush()
    audit.record(session, actor="cli", kind="experimenter.created", username=username, is_admin=is_admin)
    return user


def authenticate(session: Session, *, username: str, password: str) -> Experimenter | None:
    user = session.scalar(select(Experimenter).where(Experimenter.username == username))
    if user is None:
        _hasher.hash(password)  # same cost as a real check, so timing does not reveal usernames
        return None
    try:
        _hasher.verify(user.password_hash, password)
    except (VerificationError, InvalidHashError):
        return None
    return user


def issue_token(session: Session, *, user: Experimenter, ttl_hours: int) -> str:
    token = secrets.token_urlsafe(32)
    session.add(
        ApiToken(
            experimenter_id=user.id,
            token_hash=token_digest(token),
            expires_at=utcnow() + timedelta(hours=ttl_hours),
        )
    )
    audit.record(session, actor=f"experimenter:{user.username}", kind="token.issued")
    return token


def experimenter_for_token(session: Session, token: str) -> Experimenter | None:
    row = session.scalar(
        select(ApiToken)
        .options(joinedload(ApiToken.experimenter))  # one query: this runs on every request
        .where(ApiToken.token_hash == token_digest(token))
    )
    if row is None or row.revoked or row.expires_at < utcnow():
        return None
    return row.experimenter


def revoke_token(session: Session, token: str, *, actor: str) -> None:
    row = session.scalar(select(ApiToken).where(ApiToken.token_hash == token_digest(token)))
    if row is not None and not row.revoked:
        row.revoked = True
        audit.record(session, actor=actor, kind="token.revoked", token=row.id)
