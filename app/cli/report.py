"""`neckstudy report STUDY --out DIR`: every analysis of a study as figures (PNG, SVG) and tables."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from sqlalchemy import select
from sqlalchemy.exc import ArgumentError, DBAPIError
from sqlalchemy.orm import Session

from app.analysis.catalog import AnalysisError, Inputs
from app.analysis.records import StudyRecords
from app.analysis.report import write_study_report
from app.analysis.screening import published_screening
from app.cli.screen import screen
from app.config import get_settings
from app.db import export
from app.db.engine import make_engine, make_session_factory
from app.db.models import Study
from app.db.studies import list_studies


class _NoStudy(LookupError):
    pass


def _find(session: Session, ref: str) -> Study:
    """A study by name, else by id; the error lists the studies there are."""
    study = session.scalar(select(Study).where(Study.name == ref))
    if study is None and ref.isdigit():
        study = session.get(Study, int(ref))
    if study is None:
        known = ", ".join(f"{s.id} {s.name} ({s.layer})" for s in list_studies(session)) or "none"
        raise _NoStudy(f"no study {ref!r} (by name or id) in the database; studies: {known}")
    return study


def _records(session: Session, ref: str) -> StudyRecords:
    return StudyRecords.from_export(export.analysis_payload(session, _find(session, ref)))


def report(
    study: Annotated[str, typer.Argument(help="the study: its name or id")],
    out: Annotated[Path, typer.Option(help="folder for {analysis}.png/.svg/.csv/.json and index.json")],
    exo: Annotated[
        str | None, typer.Option(help="an exo study (name or id) to pair with a VR STUDY: agreement and more")
    ] = None,
    sim: Annotated[
        bool, typer.Option(help="first run the sim-layer screening (`neckstudy screen`) into DIR/sim")
    ] = False,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
) -> None:
    """Write every analysis of STUDY that has data; says which were skipped and why."""
    settings = get_settings()
    if sim:
        # The screening command itself: its full report (box plots, trajectories) and the published
        # result that the sim-layer table of this report then shows.
        screen(out=out / "sim", quiet=quiet)
    engine = make_engine(settings.DATABASE_URL)
    try:
        with make_session_factory(engine)() as session:
            records = _records(session, study)
            exo_records = _records(session, exo) if exo is not None else None
    except _NoStudy as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except (DBAPIError, ArgumentError) as exc:
        typer.echo(f"error: cannot read the database: {getattr(exc, 'orig', None) or exc}", err=True)
        raise typer.Exit(2) from None
    finally:
        engine.dispose()
    found = published_screening(settings.DATA_DIR)
    try:
        inputs = Inputs(records, exo_records, found[1] if found else None)
    except AnalysisError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    index = write_study_report(inputs, out, progress=not quiet)
    for name, files in index["written"].items():
        typer.echo(f"{name:18s} {' '.join(files)}")
    for name, reason in index["skipped"].items():
        typer.echo(f"{name:18s} skipped: {reason}")
    typer.echo(f"wrote {len(index['written'])} analyses of study {records.study.name!r} to {out}", err=True)
