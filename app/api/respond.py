"""Mutating requests: one transaction, stored under the Idempotency-Key when one is sent."""

from __future__ import annotations

from collections.abc import Callable

from fastapi import Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.orm import Session

from app.db.idempotency import fingerprint, run_once


def commit_once(
    db: Session,
    *,
    actor: str,
    key: str | None,
    request: Request,
    body: BaseModel | None,
    action: Callable[[], tuple[int, BaseModel]],
) -> JSONResponse:
    def run() -> tuple[int, object]:
        code, out = action()
        return code, out.model_dump(mode="json")

    payload = body.model_dump(mode="json") if body is not None else None
    try:
        code, content = run_once(
            db,
            actor=actor,
            key=key,
            fingerprint=fingerprint(request.method, request.url.path, payload),
            action=run,
        )
    except Exception:
        db.rollback()
        raise
    return JSONResponse(content, status_code=code)
