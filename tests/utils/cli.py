"""Run the `neckstudy` command in-process on a given database (CliRunner, environment as in a shell)."""

from __future__ import annotations

from click.testing import Result
from typer.testing import CliRunner

from app.config import get_settings


def invoke(args: list[str], *, database_url: str, input: str | None = None, **env: str) -> Result:
    """`neckstudy ARGS` with NECKSTUDY_DATABASE_URL (and any NECKSTUDY_* in `env`) set for the call."""
    from app.cli import cli  # imports every sub-command: only when a test runs one

    get_settings.cache_clear()  # settings are read once per process; this call has its own
    try:
        return CliRunner().invoke(cli, args, input=input, env={"NECKSTUDY_DATABASE_URL": database_url, **env})
    finally:
        get_settings.cache_clear()
