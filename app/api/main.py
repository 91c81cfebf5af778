"""The FastAPI application: routers under /api/v1, error mapping, state built from Settings."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError

from app.api.routes import (
    auth,
    comparisons,
    exports,
    participant_view,
    participants,
    protocols,
    sessions,
    studies,
    trials,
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
        engine.dispose()

    app = FastAPI(title="neckstudy", version="0.1.0", lifespan=lifespan)
    app.state.settings = settings
    app.state.engine = engine
    app.state.session_factory = make_session_factory(engine)
    app.state.protocols = {p.name: p for p in bundled_protocols(settings.PROTOCOLS_DIR)}

    for exc_type, code in _STATUS.items():
        app.add_exception_handler(exc_type, _handler(code))
    app.add_exception_handler(IntegrityError, _handler(409))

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
    ):
        app.include_router(module.router, prefix=API_PREFIX)

    @app.get(f"{API_PREFIX}/health", tags=["health"])
    def health() -> dict[str, str]:
        return {"status": "ok"}

    return app


def _handler(code: int):  # type: ignore[no-untyped-def]
    async def handle(_request: Request, exc: Exception) -> JSONResponse:
        detail = str(exc) if not isinstance(exc, IntegrityError) else "conflicts with stored data"
        return JSONResponse({"detail": detail}, status_code=code)

    return handle
