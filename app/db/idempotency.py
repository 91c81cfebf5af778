"""Idempotent POSTs: the first response to (actor, key) is stored in the change's own transaction."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.errors import Conflict
from app.db.models import IdempotencyRecord


def fingerprint(method: str, path: str, body: Any) -> str:
    canonical = json.dumps([method, path, body], sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(canonical.encode()).hexdigest()


def run_once(
    session: Session,
    *,
    actor: str,
    key: str | None,
    fingerprint: str,
    action: Callable[[], tuple[int, Any]],
) -> tuple[int, Any]:
    """Run `action` and commit, or return the stored response of an earlier identical request."""
    if key:
        earlier = _lookup(session, actor, key)
        if earlier is not None:
            return _replay(earlier, fingerprint)
    try:
        status, body = action()
    except Conflict:
        # The state may have changed under us because an identical request (same key) committed
        # while this one waited for the session lock: then its response is the answer.
        if not key:
            raise
        session.rollback()
        earlier = _lookup(session, actor, key)
        if earlier is None:
            raise
        return _replay(earlier, fingerprint)
    if key:
        session.add(
            IdempotencyRecord(
                actor=actor, key=key, fingerprint=fingerprint, status_code=status, response={"body": body}
            )
        )
    try:
        session.commit()
    except IntegrityError:
        # A concurrent request with the same key won the race: ours is rolled back whole.
        session.rollback()
        earlier = _lookup(session, actor, key) if key else None
        if earlier is None:
            raise
        return _replay(earlier, fingerprint)
    return status, body


def _lookup(session: Session, actor: str, key: str) -> IdempotencyRecord | None:
    return session.scalar(
        select(IdempotencyRecord).where(IdempotencyRecord.actor == actor, IdempotencyRecord.key == key)
    )


def _replay(record: IdempotencyRecord, fingerprint: str) -> tuple[int, Any]:
    if record.fingerprint != fingerprint:
        raise Conflict("Idempotency-Key was already used for a different request")
    return record.status_code, record.response["body"]
