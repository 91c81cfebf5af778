"""Engine and session factory for SQLite (default) and PostgreSQL."""

from __future__ import annotations

from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker

# Execution option marking the connections of a writing request (see `make_session_factory`).
WRITE_OPTION = "neckstudy_write"


def make_engine(url: str, **kwargs: Any) -> Engine:
    """An engine with the settings each back end needs for a multi-threaded server."""
    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30}, **kwargs)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
            # pysqlite's own transaction handling issues BEGIN only before the first INSERT/UPDATE, so
            # the reads that decide a change ran outside its transaction (two concurrent answers both
            # saw an open comparison). Transactions are begun explicitly in `_sqlite_begin` instead.
            dbapi_conn.isolation_level = None
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=FULL")  # a SIGKILL must not lose a committed answer
            cur.close()

        @event.listens_for(engine, "begin")
        def _sqlite_begin(conn: Any) -> None:
            # A writing request takes SQLite's single write lock before its first read, so its checks
            # and its change see the same state; SQLite has no row locks to do this more finely.
            immediate = conn.get_execution_options().get(WRITE_OPTION, False)
            conn.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")

        return engine
    return create_engine(url, pool_pre_ping=True, **kwargs)


def make_session_factory(engine: Engine, *, write: bool = False) -> sessionmaker[Session]:
    """Sessions for reading, or (write=True) for requests that change state.

    On SQLite a writing session begins with `BEGIN IMMEDIATE`; on PostgreSQL the persistence
    functions lock the rows they change (`session_flow.lock_session`), so the option is unused there.
    """
    bind = engine.execution_options(**{WRITE_OPTION: True}) if write else engine
    return sessionmaker(bind, expire_on_commit=False)
