"""`neckstudy db upgrade|downgrade|current`: Alembic migrations on the configured database."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

import typer
from alembic.util import CommandError
from sqlalchemy.exc import ArgumentError, DBAPIError

from app.config import get_settings
from app.db import migrate
from app.db.engine import make_engine

app = typer.Typer(no_args_is_help=True, help="Database migrations (NECKSTUDY_DATABASE_URL).")


@contextmanager
def reported() -> Iterator[None]:
    """A message and exit status 2 instead of a traceback for the ways a migration run goes wrong."""
    try:
        yield
    except CommandError as exc:  # an unknown revision, a broken migration history
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except (DBAPIError, ArgumentError) as exc:
        typer.echo(f"error: cannot use the database: {getattr(exc, 'orig', None) or exc}", err=True)
        raise typer.Exit(2) from None
    except RuntimeError as exc:  # a migration refusing the data it found (it says why)
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


@app.command()
def upgrade(revision: Annotated[str, typer.Argument(help="target revision")] = "head") -> None:
    """Apply migrations up to REVISION."""
    with reported():
        migrate.upgrade(get_settings().DATABASE_URL, revision)
    typer.echo(f"database at {revision}")


@app.command()
def downgrade(
    revision: Annotated[str, typer.Argument(help="target revision, e.g. -1 or base")] = "-1",
) -> None:
    """Revert migrations down to REVISION."""
    with reported():
        migrate.downgrade(get_settings().DATABASE_URL, revision)
    typer.echo(f"database downgraded to {revision}")


@app.command()
def current() -> None:
    """Print the database's revision."""
    engine = make_engine(get_settings().DATABASE_URL)
    try:
        with reported():
            typer.echo(migrate.current_revision(engine) or "empty (no migrations applied)")
    finally:
        engine.dispose()
