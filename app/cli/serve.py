"""`neckstudy serve`: apply pending migrations, load the bundled protocols, serve the API."""

from __future__ import annotations

import secrets
from typing import Annotated

import typer
import uvicorn
from sqlalchemy import select

from app.config import Settings, get_settings
from app.db.accounts import create_experimenter
from app.db.engine import make_engine, make_session_factory
from app.db.migrate import upgrade
from app.db.models import Experimenter
from app.study.protocol import ProtocolError


def ensure_first_account(settings: Settings) -> str | None:
    """On an empty database, create `admin` with a random password so the lab can sign in at once."""
    engine = make_engine(settings.DATABASE_URL)
    try:
        with make_session_factory(engine, write=True)() as session:
            if session.scalar(select(Experimenter).limit(1)) is not None:
                return None
            password = secrets.token_urlsafe(12)
            create_experimenter(session, username="admin", password=password, is_admin=True)
            # The file first: a crash between the two must not leave an account nobody can sign in to.
            settings.DATA_DIR.mkdir(parents=True, exist_ok=True)
            path = settings.DATA_DIR / "initial-admin-password.txt"
            path.touch(mode=0o600)
            path.chmod(0o600)
            path.write_text(password + "\n")
            session.commit()
    finally:
        engine.dispose()
    return password


def serve(
    host: Annotated[str | None, typer.Option(help="bind address (default NECKSTUDY_HOST, 127.0.0.1)")] = None,
    port: Annotated[int | None, typer.Option(help="HTTP port (default NECKSTUDY_PORT, 8000)")] = None,
) -> None:
    """Run the study server on the configured database (a SQLite file by default)."""
    settings = get_settings()
    upgrade(settings.DATABASE_URL)
    password = ensure_first_account(settings)
    if password is not None:
        typer.echo(f"created account 'admin', password {password} (also in {settings.DATA_DIR})", err=True)
    from app.api.main import create_app  # after migrating: the app reads the schema it expects

    try:
        app = create_app(settings)
    except ProtocolError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    uvicorn.run(app, host=host or settings.HOST, port=port or settings.PORT, log_level="info")
