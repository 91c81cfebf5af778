"""Alembic environment: the app's metadata, the URL from the caller's config."""

from __future__ import annotations

from alembic import context

from app.db.engine import make_engine
from app.db.models import Base

config = context.config
target_metadata = Base.metadata


def run_migrations_online() -> None:
    connectable = config.attributes.get("connection")
    if connectable is not None:
        _run(connectable)
        return
    engine = make_engine(config.get_main_option("sqlalchemy.url"))
    with engine.connect() as connection:
        _run(connection)
    engine.dispose()


def _run(connection) -> None:  # type: ignore[no-untyped-def]
    sqlite = connection.dialect.name == "sqlite"
    # SQLite batch migrations copy and drop tables; with foreign keys on, dropping a parent table
    # cascade-deletes its children's rows. Foreign keys are off while migrating (a pragma that only
    # works outside a transaction) and every reference is checked afterwards.
    pragmas = sqlite and not connection.in_transaction()
    if pragmas:
        connection.connection.driver_connection.execute("PRAGMA foreign_keys=OFF")
    try:
        context.configure(
            connection=connection,
            target_metadata=target_metadata,
            compare_type=True,
            render_as_batch=sqlite,
        )
        with context.begin_transaction():
            context.run_migrations()
        if pragmas:
            broken = connection.exec_driver_sql("PRAGMA foreign_key_check").all()
            connection.rollback()
            if broken:
                raise RuntimeError(f"the migration left rows with dangling foreign keys: {broken[:10]}")
    finally:
        if pragmas:
            connection.connection.driver_connection.execute("PRAGMA foreign_keys=ON")


run_migrations_online()
