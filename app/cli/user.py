"""`neckstudy user create`: experimenter accounts (argon2-hashed passwords)."""

from __future__ import annotations

from typing import Annotated

import typer

from app.config import get_settings
from app.db.accounts import create_experimenter
from app.db.engine import make_engine, make_session_factory
from app.db.errors import Conflict, Invalid
from app.db.migrate import upgrade

app = typer.Typer(no_args_is_help=True, help="Experimenter accounts.")


@app.command()
def create(
    username: str,
    password: Annotated[
        str, typer.Option(prompt=True, hide_input=True, confirmation_prompt=True, envvar="NECKSTUDY_PASSWORD")
    ],
    admin: Annotated[bool, typer.Option(help="may read demographics and consent")] = False,
) -> None:
    """Create an experimenter account."""
    settings = get_settings()
    upgrade(settings.DATABASE_URL)
    engine = make_engine(settings.DATABASE_URL)
    try:
        with make_session_factory(engine, write=True)() as session:
            create_experimenter(session, username=username, password=password, is_admin=admin)
            session.commit()
    except (Conflict, Invalid) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    finally:
        engine.dispose()
    typer.echo(f"created experimenter {username}{' (admin)' if admin else ''}")
