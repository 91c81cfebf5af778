"""Exports per study as JSON or CSV, filterable by participant and task; de-identified by default."""

from __future__ import annotations

import csv
import io
from datetime import datetime
from enum import StrEnum
from typing import Annotated, Any

from fastapi import APIRouter, Query, Response
from fastapi.responses import JSONResponse

from app.analysis.summary import summarize
from app.api.deps import CurrentExperimenter, DbId, SessionDep
from app.api.routes.participants import require_admin
from app.api.schemas import Code, TaskName
from app.db import export
from app.db.errors import NotFound
from app.db.studies import get_participant, get_study, study_protocol

router = APIRouter(prefix="/studies/{study_id}/export", tags=["export"])


class Kind(StrEnum):
    trials = "trials"
    comparisons = "comparisons"
    points = "points"
    normalized_scores = "normalized_scores"
    safety_events = "safety_events"
    participants = "participants"
    summary = "summary"


class Format(StrEnum):
    json = "json"
    csv = "csv"


def _cell(value: Any) -> Any:
    return value.isoformat() if isinstance(value, datetime) else value


def _csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: _cell(v) for k, v in r.items()} for r in rows)
    return buffer.getvalue()


def _summary_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The summary flattened to one row per (section, task, controller) for CSV."""
    rows = []
    for task, per in summary["points_per_task"].items():
        rows += [
            {"section": "points", "task": task, "controller": c, "metric": "points", "value": v}
            for c, v in per.items()
        ]
    for c, counts in summary["preference_counts"].items():
        rows += [
            {"section": "preferences", "task": "", "controller": c, "metric": k, "value": v}
            for k, v in counts.items()
        ]
    for c, stats in summary["normalized_scores"].items():
        rows += [
            {"section": "normalized", "task": "", "controller": c, "metric": k, "value": v}
            for k, v in stats.items()
        ]
    return rows


@router.get(
    "/{kind}",
    responses={
        200: {"content": {"application/json": {}, "text/csv": {}}, "description": "the records"},
        403: {},
        404: {},
    },
)
def export_records(
    study_id: DbId,
    kind: Kind,
    db: SessionDep,
    user: CurrentExperimenter,
    format: Annotated[Format, Query()] = Format.json,
    participant: Annotated[Code | None, Query()] = None,
    task: Annotated[TaskName | None, Query()] = None,
    include_demographics: Annotated[bool, Query()] = False,
) -> Response:
    """Trials, comparisons, points, normalized scores, safety events, participants (admins) or the summary."""
    study = get_study(db, study_id)
    # A misspelt filter would otherwise look like "no data yet".
    if participant is not None:
        get_participant(db, participant)
    tasks = [t.name for t in study_protocol(study).tasks]
    if task is not None and task not in tasks:
        raise NotFound(f"study {study.id} has no task {task!r}; its tasks: {tasks}")
    filters = {"participant": participant, "task": task}
    body: Any
    if kind is Kind.participants or include_demographics:
        require_admin(user)
    if kind is Kind.summary:
        body = summarize(
            export.points(db, study.id, **filters),
            export.comparisons(db, study.id, **filters),
            export.normalized_scores(db, study.id, **filters),
        )
        rows = _summary_rows(body)
    elif kind is Kind.participants:
        rows = body = export.participants(db, study.id, participant=participant)
    else:
        rows = body = getattr(export, kind.value)(db, study.id, **filters)
        if include_demographics:
            people = {r["participant"]: r for r in export.participants(db, study.id, participant=participant)}
            rows = body = [
                r | {k: v for k, v in people[r["participant"]].items() if k != "participant"} for r in rows
            ]
    name = f"{study.name}_{kind.value}"
    if format is Format.csv:
        return Response(
            _csv(rows),
            media_type="text/csv; charset=utf-8",
            headers={"Content-Disposition": f'attachment; filename="{name}.csv"'},
        )
    content = body if kind is Kind.summary else [{k: _cell(v) for k, v in r.items()} for r in rows]
    return JSONResponse(content, headers={"Content-Disposition": f'inline; filename="{name}.json"'})
