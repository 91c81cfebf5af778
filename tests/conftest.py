"""Shared fixtures: the real recordings in ../shared/data (fail, not skip, in CI when missing)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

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


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """One headless Chromium (Debian's, through Playwright) for the whole run: Playwright's sync API
    allows one instance at a time, so every browser test shares this one."""
    from tests.viewer.browser import chromium

    with chromium() as launched:
        yield launched


# ------------------------------------------------------------------------------------ databases
# Every database test runs on SQLite and, when NECKSTUDY_TEST_POSTGRES_URL is set (CI sets it), on
# PostgreSQL too. Each test process gets its own PostgreSQL schema, so parallel runs never collide.

POSTGRES_ENV = "NECKSTUDY_TEST_POSTGRES_URL"


def _backends() -> list[str]:
    return ["sqlite", "postgresql"]


@contextmanager
def _empty_database(backend: str, directory: Path, name: str) -> Iterator[str]:
    """The URL of a database with no tables: a SQLite file, or a fresh PostgreSQL schema."""
    from sqlalchemy import text

    from app.db.engine import make_engine

    if backend == "sqlite":
        yield f"sqlite:///{directory / f'{name}.db'}"
        return
    base = os.environ.get(POSTGRES_ENV)
    if not base:
        if os.environ.get("CI"):
            pytest.fail(f"{POSTGRES_ENV} is not set: CI must test PostgreSQL too")
        pytest.skip(f"set {POSTGRES_ENV} to test PostgreSQL")
    schema = f"t_{os.getpid()}_{name}"
    admin = make_engine(base)
    with admin.begin() as conn:
        conn.execute(text(f"DROP SCHEMA IF EXISTS {schema} CASCADE"))
        conn.execute(text(f"CREATE SCHEMA {schema}"))
    sep = "&" if "?" in base else "?"
    try:
        yield f"{base}{sep}options=-csearch_path%3D{schema}"
    finally:
        with admin.begin() as conn:
            conn.execute(text(f"DROP SCHEMA IF EXISTS {schema} CASCADE"))
        admin.dispose()


@pytest.fixture(scope="session", params=_backends())
def migrated_url(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A migrated, empty database URL per back end (created once per test session)."""
    from app.db.migrate import upgrade

    with _empty_database(request.param, tmp_path_factory.mktemp("db"), "main") as url:
        upgrade(url)
        yield url


@pytest.fixture(params=_backends())
def empty_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A database without any tables, per back end and per test (for migration tests)."""
    with _empty_database(request.param, tmp_path, "empty") as url:
        yield url


def _empty_tables(url: str) -> None:
    from sqlalchemy import delete

    from app.db.engine import make_engine
    from app.db.models import Base

    engine = make_engine(url)
    with engine.begin() as conn:
        for table in reversed(Base.metadata.sorted_tables):
            conn.execute(delete(table))
    engine.dispose()


@pytest.fixture
def db_url(migrated_url: str) -> Iterator[str]:
    """The migrated database, emptied after the test."""
    yield migrated_url
    _empty_tables(migrated_url)


@pytest.fixture(scope="module")
def module_db_url(migrated_url: str) -> Iterator[str]:
    """The migrated database shared by one module's tests (data seeded once), emptied after them."""
    yield migrated_url
    _empty_tables(migrated_url)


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
