"""Analyses of a study as JSON data, CSV tables and PNG/SVG figures (`app.analysis.catalog`)."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any

from fastapi import APIRouter, Path, Query, Request, Response
from fastapi.responses import JSONResponse

from app.analysis.catalog import AnalysisError, Inputs, UnknownAnalysis, analyses_for, figure, get, run
from app.analysis.figures import FORMATS
from app.analysis.records import StudyRecords
from app.analysis.report import csv_text
from app.analysis.screening import published_screening
from app.api.deps import CurrentExperimenter, DbId, SessionDep, SettingsDep
from app.config import Settings
from app.db import export
from app.db.errors import Invalid, NotFound
from app.db.studies import get_study

router = APIRouter(prefix="/studies/{study_id}/analysis", tags=["analysis"])

ExoStudy = Annotated[
    int | None,
    Query(ge=1, le=2**31 - 1, description="an exo study to pair with this VR study (agreement, preferences)"),
]
AnalysisName = Annotated[str, Path(max_length=64, description="an analysis of the study's index")]


class Format(StrEnum):
    json = "json"
    csv = "csv"
    png = "png"
    svg = "svg"


_ERRORS = {404: {"description": "no such study or analysis"}, 422: {"description": "not available yet"}}


def _inputs(db: SessionDep, settings: Settings, study_id: int, exo_study: int | None) -> Inputs:
    records = StudyRecords.from_export(export.analysis_payload(db, get_study(db, study_id)))
    exo = None
    if exo_study is not None:
        exo = StudyRecords.from_export(export.analysis_payload(db, get_study(db, exo_study)))
    found = published_screening(settings.DATA_DIR)
    try:
        return Inputs(records, exo, found[1] if found else None)
    except AnalysisError as exc:
        raise Invalid(str(exc)) from None


@router.get("", responses=_ERRORS)
def read_analyses(
    study_id: DbId,
    request: Request,
    db: SessionDep,
    settings: SettingsDep,
    _user: CurrentExperimenter,
    exo_study: ExoStudy = None,
) -> dict[str, Any]:
    """The study's analyses: whether each can be shown yet (else why) and the URLs of its views."""
    inputs = _inputs(db, settings, study_id, exo_study)
    base = request.url.path.rstrip("/")
    query = f"?exo_study={exo_study}" if exo_study is not None else ""
    study = inputs.records.study
    return {
        "study": {"id": study.id, "name": study.name, "layer": study.layer},
        "exo_study": exo_study,
        "analyses": [
            {
                "name": a.name,
                "title": a.title,
                "available": (reason := a.missing(inputs)) is None,
                "reason": reason,
                "urls": {
                    fmt.value: f"{base}/{a.name}" + ("" if fmt is Format.json else f".{fmt.value}") + query
                    for fmt in Format
                },
            }
            for a in analyses_for(study.layer)
        ],
    }


def _view(inputs: Inputs, name: str, fmt: Format) -> Response:
    try:
        analysis = get(name, inputs)
        data = run(analysis, inputs)
    except UnknownAnalysis as exc:
        raise NotFound(str(exc)) from None
    except AnalysisError as exc:
        raise Invalid(str(exc)) from None
    filename = f"{inputs.records.study.name}_{name}.{fmt.value}"
    if fmt is Format.json:
        return JSONResponse(data, headers={"Content-Disposition": f'inline; filename="{filename}"'})
    if fmt is Format.csv:
        return Response(
            csv_text(analysis.table(data)),
            media_type="text/csv; charset=utf-8",
            headers={"Content-Disposition": f'attachment; filename="{filename}"'},
        )
    return Response(
        figure(analysis, data, fmt.value),
        media_type=FORMATS[fmt.value],
        headers={"Content-Disposition": f'inline; filename="{filename}"'},
    )


_CONTENT = {"content": {"application/json": {}, "text/csv": {}, **{t: {} for t in FORMATS.values()}}}


# Before "/{name}": that pattern would also match "points.png".
@router.get("/{name}.{fmt}", responses={200: _CONTENT | {"description": "the view"}, **_ERRORS})
def read_analysis_view(
    study_id: DbId,
    name: AnalysisName,
    fmt: Format,
    db: SessionDep,
    settings: SettingsDep,
    _user: CurrentExperimenter,
    exo_study: ExoStudy = None,
) -> Response:
    """One analysis as JSON data, a CSV table, or its PNG or SVG figure."""
    return _view(_inputs(db, settings, study_id, exo_study), name, fmt)


@router.get("/{name}", responses={200: {"description": "the analysis' data"}, **_ERRORS})
def read_analysis(
    study_id: DbId,
    name: AnalysisName,
    db: SessionDep,
    settings: SettingsDep,
    _user: CurrentExperimenter,
    exo_study: ExoStudy = None,
) -> Response:
    """One analysis' data (JSON)."""
    return _view(_inputs(db, settings, study_id, exo_study), name, Format.json)
