"""Shared fixtures: the real recordings in ../shared/data (fail, not skip, in CI when missing)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from app.config import get_settings


@pytest.fixture(scope="session")
def recordings_dir() -> Path:
    """The real VR eye-head recordings (../shared/data/vr_eye_head)."""
    path = get_settings().RECORDINGS_DIR
    if not (path / "Users").is_dir():
        message = f"real recordings not found at {path} (set NECKSTUDY_RECORDINGS_DIR)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return path


# ------------------------------------------------------------------------------------ databases
# Every database test runs on SQLite and, when NECKSTUDY_TEST_POSTGRES_URL is set (CI sets it), on
# PostgreSQL too. Each test process gets its own PostgreSQL schema, so parallel runs never collide.

POSTGRES_ENV = "NECKSTUDY_TEST_POSTGRES_URL"


def _backends() -> list[str]:
    return ["sqlite", "postgresql"]


@pytest.fixture(scope="session", params=_backends())
def migrated_url(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """A migrated, empty database URL per back end (created once per test session)."""
    from sqlalchemy import text

    from app.db.engine import make_engine
    from app.db.migrate import upgrade

    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path_factory.mktemp('db') / 'neckstudy.db'}"
        upgrade(url)
        yield url
        return
    base = os.environ.get(POSTGRES_ENV)
    if not base:
        if os.environ.get("CI"):
            pytest.fail(f"{POSTGRES_ENV} is not set: CI must test PostgreSQL too")
        pytest.skip(f"set {POSTGRES_ENV} to test PostgreSQL")
    schema = f"t_{os.getpid()}"
    admin = make_engine(base)
    with admin.begin() as conn:
        conn.execute(text(f"DROP SCHEMA IF EXISTS {schema} CASCADE"))
        conn.execute(text(f"CREATE SCHEMA {schema}"))
    sep = "&" if "?" in base else "?"
    url = f"{base}{sep}options=-csearch_path%3D{schema}"
    upgrade(url)
    yield url
    with admin.begin() as conn:
        conn.execute(text(f"DROP SCHEMA IF EXISTS {schema} CASCADE"))
    admin.dispose()


@pytest.fixture
def db_url(migrated_url: str):  # type: ignore[no-untyped-def]
    """The migrated database, emptied after the test."""
    from sqlalchemy import delete

    from app.db.engine import make_engine
    from app.db.models import Base

    yield migrated_url
    engine = make_engine(migrated_url)
    with engine.begin() as conn:
        for table in reversed(Base.metadata.sorted_tables):
            conn.execute(delete(table))
    engine.dispose()


@pytest.fixture
def settings(db_url: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    from app.config import Settings

    return Settings(DATABASE_URL=db_url, DATA_DIR=tmp_path / "data")


@pytest.fixture
def client(settings):  # type: ignore[no-untyped-def]
    from fastapi.testclient import TestClient

    from app.api.main import create_app

    with TestClient(create_app(settings)) as test_client:
        yield test_client
