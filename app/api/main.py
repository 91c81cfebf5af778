"""The FastAPI application: routers under /api/v1, error mapping, state built from Settings."""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError, IntegrityError

from app.api.live_state import install_live
from app.api.routes import (
    analysis,
    auth,
    comparisons,
    demo,
    exo,
    exports,
    funnel,
    live,
    pages,
    participant_view,
    participants,
    protocols,
    sessions,
    studies,
    trials,
    viewers,
)
from app.config import Settings, get_settings
from app.db.engine import make_engine, make_session_factory
from app.db.errors import Conflict, Forbidden, Invalid, NotFound
from app.study.protocol import ProtocolError, bundled_protocols

API_PREFIX = "/api/v1"

_STATUS = {NotFound: 404, Conflict: 409, Invalid: 422, ProtocolError: 422, Forbidden: 403}


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    engine = make_engine(settings.DATABASE_URL)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        yield
        _app.state.runtimes.shutdown()
        engine.dispose()

    app = FastAPI(title="neckstudy", version="0.1.0", lifespan=lifespan)
    app.state.settings = settings
    app.state.engine = engine
    app.state.session_factory = make_session_factory(engine)
    app.state.write_session_factory = make_session_factory(engine, write=True)
    app.state.protocols = {p.name: p for p in bundled_protocols(settings.PROTOCOLS_DIR)}
    install_live(app)

    for exc_type, code in _STATUS.items():
        app.add_exception_handler(exc_type, _handler(code))
    app.add_exception_handler(IntegrityError, _handler(409))
    app.add_exception_handler(DataError, _handler(422))
    app.add_exception_handler(RequestValidationError, _invalid_request)

    for module in (
        auth,
        protocols,
        studies,
        participants,
        sessions,
        trials,
        comparisons,
        exports,
        participant_view,
        live,
        viewers,
        funnel,
        exo,
        analysis,
        demo,
    ):
        app.include_router(module.router, prefix=API_PREFIX)

    app.include_router(pages.router)

    @app.get(f"{API_PREFIX}/health", tags=["health"])
    def health() -> dict[str, str]:
        return {"status": "ok"}

    return app


# Database errors carry SQL and bound values: the client gets a reason, not the statement.
_DB_MESSAGES = {IntegrityError: "conflicts with stored data", DataError: "a value cannot be stored"}


def _handler(code: int):  # type: ignore[no-untyped-def]
    async def handle(_request: Request, exc: Exception) -> JSONResponse:
        detail = next((m for t, m in _DB_MESSAGES.items() if isinstance(exc, t)), None) or str(exc)
        return JSONResponse({"detail": detail}, status_code=code)

    return handle


async def _invalid_request(_request: Request, exc: Exception) -> JSONResponse:
    """FastAPI's 422, made JSON-safe: a rejected NaN or Infinity is echoed back as text."""
    assert isinstance(exc, RequestValidationError)
    return JSONResponse({"detail": _finite(jsonable_encoder(exc.errors()))}, status_code=422)


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
