"""`neckstudy db upgrade|downgrade|current`: Alembic migrations on the configured database."""

from __future__ import annotations

from typing import Annotated

import typer

from app.config import get_settings
from app.db import migrate
from app.db.engine import make_engine

app = typer.Typer(no_args_is_help=True, help="Database migrations (NECKSTUDY_DATABASE_URL).")


@app.command()
def upgrade(revision: Annotated[str, typer.Argument(help="target revision")] = "head") -> None:
    """Apply migrations up to REVISION."""
    migrate.upgrade(get_settings().DATABASE_URL, revision)
    typer.echo(f"database at {revision}")


@app.command()
def downgrade(
    revision: Annotated[str, typer.Argument(help="target revision, e.g. -1 or base")] = "-1",
) -> None:
    """Revert migrations down to REVISION."""
    migrate.downgrade(get_settings().DATABASE_URL, revision)
    typer.echo(f"database downgraded to {revision}")


@app.command()
def current() -> None:
    """Print the database's revision."""
    engine = make_engine(get_settings().DATABASE_URL)
    typer.echo(migrate.current_revision(engine) or "empty (no migrations applied)")
    engine.dispose()
