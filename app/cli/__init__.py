"""The `neckstudy` command: one sub-application per module of this package."""

from __future__ import annotations

import typer

from app.cli import bench, brace, data, db, report, screen, serve, train, user

cli = typer.Typer(
    no_args_is_help=True, add_completion=False, help="neckstudy: gaze-driven neck-exoskeleton studies"
)
cli.command("serve")(serve.serve)
cli.add_typer(db.app, name="db")
cli.add_typer(user.app, name="user")
cli.add_typer(data.app, name="data")
cli.command("train")(train.train)
cli.command("screen")(screen.screen)
cli.command("bench")(bench.bench)
cli.add_typer(brace.app, name="brace")
cli.command("report")(report.report)


def main() -> None:
    cli()
