"""`neckstudy screen`: the sim layer — roll controllers out on held-out trials, judge, report."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Annotated

import typer

from app.config import get_settings
from app.controllers.registry import SHIPPED_DIR
from app.gaze.raw import RecordingError
from app.screening.protocol import load_screening_protocol
from app.screening.report import RESULT_FILE, write_report
from app.screening.screen import screen as run_screening
from app.study.protocol import ProtocolError

DEFAULT_PROTOCOL = "screening.yaml"


def screen(
    out: Annotated[Path, typer.Option(help="folder for report.md, figures and screening_result.json")],
    protocol: Annotated[Path | None, typer.Option(help="screening protocol (default: bundled)")] = None,
    checkpoints: Annotated[Path, typer.Option(help="folder of {variant}.pt + .json")] = SHIPPED_DIR,
    recordings: Annotated[Path | None, typer.Option(help="recordings folder (default: settings)")] = None,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
) -> None:
    """Screen every controller of the protocol and write the report; prints pass/reject per controller."""
    settings = get_settings()
    try:
        proto = load_screening_protocol(protocol or settings.PROTOCOLS_DIR / DEFAULT_PROTOCOL)
        result = run_screening(
            proto,
            checkpoints=checkpoints,
            recordings_dir=recordings or settings.RECORDINGS_DIR,
            progress=not quiet,
        )
    except (ProtocolError, ValueError, FileNotFoundError, RecordingError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    report = write_report(result, out)
    # The server shows the latest result as the funnel's first layer.
    published = settings.DATA_DIR / "screening"
    published.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / RESULT_FILE, published / RESULT_FILE)
    for c in result.controllers:
        typer.echo(f"{c.name:12s} {c.status:8s} {c.reason}")
    typer.echo(f"wrote {report} ({result.seconds:.1f} s)", err=True)
