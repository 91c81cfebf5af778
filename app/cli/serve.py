"""`neckstudy serve`: apply pending migrations, load the bundled protocols, serve the API."""

from __future__ import annotations

import logging
import secrets
from typing import TYPE_CHECKING, Annotated

import typer
import uvicorn
from fastapi import FastAPI
from sqlalchemy import select

from app.cli.logs import log_config
from app.config import Settings, get_settings
from app.db.accounts import create_experimenter
from app.db.engine import make_engine, make_session_factory
from app.db.migrate import upgrade
from app.db.models import Experimenter
from app.study.protocol import ProtocolError

if TYPE_CHECKING:
    from app.api.demo import DemoSeeder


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
    demo: Annotated[
        bool,
        typer.Option(
            "--demo",
            help="first look: seed a simulated VR study (30 participants) and exo study (12), run live in"
            " the background, on a database of their own (neckstudy-demo.db unless NECKSTUDY_DATABASE_URL"
            " is set); the next --demo start resumes it",
        ),
    ] = False,
    demo_participants: Annotated[
        int | None, typer.Option(min=1, max=1000, hidden=True, help="shrink the demo (tests)")
    ] = None,
) -> None:
    """Run the study server on the configured database (a SQLite file by default)."""
    settings = get_settings()
    if demo:
        from app.api.demo import demo_settings

        settings = demo_settings(settings)
    upgrade(settings.DATABASE_URL)
    from app.api.main import create_app  # after migrating: the app reads the schema it expects

    try:
        app = create_app(settings)
    except ProtocolError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    seeder = _prepare_demo(app, demo_participants) if demo else None  # refused before any write
    password = ensure_first_account(settings)
    if password is not None:
        typer.echo(f"created account 'admin', password {password} (also in {settings.DATA_DIR})", err=True)
    host, port = host or settings.HOST, port or settings.PORT
    if seeder is not None:
        _install_demo(app, seeder, settings, f"http://{host}:{port}/", first_start=password is not None)
    uvicorn.run(app, host=host, port=port, log_level="info", log_config=log_config())


def _prepare_demo(app: FastAPI, participants: int | None) -> DemoSeeder:
    """Create what is missing of the demo's studies and participants, or exit if the database is a lab's."""
    from app.api.demo import DemoRefused, DemoSeeder, demo_plan, prepare

    plan = demo_plan(participants)
    try:
        study_ids = prepare(app.state.write_session_factory, app.state.protocols, plan)
    except DemoRefused as exc:
        typer.echo(f"error: --demo: {exc}", err=True)
        raise typer.Exit(2) from None
    return DemoSeeder(app, plan, study_ids)


def _install_demo(
    app: FastAPI, seeder: DemoSeeder, settings: Settings, url: str, *, first_start: bool
) -> None:
    """Seed from the server's start, progress in the log; say where to sign in."""
    from app.api.demo import install_demo

    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s:     %(message)s"))
    logger = logging.getLogger("neckstudy")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    install_demo(app, seeder)
    password = settings.DATA_DIR / "initial-admin-password.txt"
    where = "the password above" if first_start else f"the password printed on its first start ({password})"
    typer.echo(f"demo: the dashboard is at {url}; sign in as 'admin' with {where}", err=True)
