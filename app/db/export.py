"""Study records as plain rows (de-identified unless asked and allowed), for JSON/CSV export."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload

from app.db.models import (
    Comparison,
    NormalizedScore,
    Participant,
    Point,
    SafetyEvent,
    Study,
    StudySession,
    TaskBlock,
    Trial,
)
from app.db.studies import consents_of, demographics_of, study_protocol

Row = dict[str, Any]


def _blocks(session: Session, study_id: int, participant: str | None, task: str | None):  # type: ignore[no-untyped-def]
    """The study's task blocks with their sessions and participants; trials and comparisons are
    loaded in two more queries, not one per block (a 30-participant study has 120 blocks)."""
    query = (
        select(TaskBlock, StudySession, Participant)
        .join(StudySession, TaskBlock.session_id == StudySession.id)
        .join(Participant, StudySession.participant_id == Participant.id)
        .where(StudySession.study_id == study_id)
        .order_by(StudySession.id, TaskBlock.position)
        .options(selectinload(TaskBlock.trials), selectinload(TaskBlock.comparisons))
    )
    if participant is not None:
        query = query.where(Participant.code == participant)
    if task is not None:
        query = query.where(TaskBlock.task == task)
    return session.execute(query).all()


def trials(
    session: Session, study_id: int, *, participant: str | None = None, task: str | None = None
) -> list[Row]:
    rows: list[Row] = []
    for block, ss, p in _blocks(session, study_id, participant, task):
        index = {c.id: c.index for c in block.comparisons}
        for t in sorted(block.trials, key=lambda t: (t.sequence, t.id)):
            rows.append(
                {
                    "participant": p.code,
                    "session_id": ss.id,
                    "task": block.task,
                    "block": block.position,
                    "trial_id": t.id,
                    "sequence": t.sequence,
                    "kind": t.kind,
                    "comparison_index": index.get(t.comparison_id) if t.comparison_id else None,
                    "presentation": t.presentation,
                    "repeat": t.repeat,
                    "controller": t.controller,
                    "label": t.label,
                    "duration_s": t.duration_s,
                    "status": t.status,
                    "score": t.score,
                    "max_score": t.max_score,
                    "fraction": (t.score / t.max_score) if t.score is not None and t.max_score else None,
                    "started_at": t.started_at,
                    "finished_at": t.finished_at,
                    "abort_reason": t.abort_reason,
                    "voided": t.voided_at is not None,
                    "recording_path": t.recording_path,
                }
            )
    return rows


def comparisons(
    session: Session, study_id: int, *, participant: str | None = None, task: str | None = None
) -> list[Row]:
    rows: list[Row] = []
    for block, ss, p in _blocks(session, study_id, participant, task):
        for c in block.comparisons:
            rows.append(_comparison_row(p, ss, block, c))
    return rows


def _comparison_row(p: Participant, ss: StudySession, block: TaskBlock, c: Comparison) -> Row:
    preferred = {"first": c.first, "second": c.second}.get(c.answer or "")
    return {
        "participant": p.code,
        "session_id": ss.id,
        "task": block.task,
        "comparison_index": c.index,
        "incumbent": c.incumbent,
        "challenger": c.challenger,
        "first": c.first,
        "second": c.second,
        "first_label": c.first_label,
        "second_label": c.second_label,
        "answer": c.answer,
        "preferred": preferred,
        "winner": c.winner,
        "drawn": c.drawn,
        "answered_at": c.answered_at,
        "voided": c.voided_at is not None,
    }


def points(
    session: Session, study_id: int, *, participant: str | None = None, task: str | None = None
) -> list[Row]:
    blocks = _blocks(session, study_id, participant, task)
    of_block: dict[int, list[Point]] = {}
    query = select(Point).where(Point.block_id.in_([b.id for b, _, _ in blocks])).order_by(Point.controller)
    for pt in session.scalars(query):
        of_block.setdefault(pt.block_id, []).append(pt)
    rows: list[Row] = []
    for block, ss, p in blocks:
        for pt in of_block.get(block.id, []):
            rows.append(
                {
                    "participant": p.code,
                    "session_id": ss.id,
                    "task": block.task,
                    "controller": pt.controller,
                    "points": pt.points,
                }
            )
    return rows


def normalized_scores(
    session: Session, study_id: int, *, participant: str | None = None, task: str | None = None
) -> list[Row]:
    query = (
        select(NormalizedScore, StudySession, Participant)
        .join(StudySession, NormalizedScore.session_id == StudySession.id)
        .join(Participant, StudySession.participant_id == Participant.id)
        .where(StudySession.study_id == study_id)
        .order_by(StudySession.id, NormalizedScore.task, NormalizedScore.controller)
    )
    if participant is not None:
        query = query.where(Participant.code == participant)
    if task is not None:
        query = query.where(NormalizedScore.task == task)
    return [
        {
            "participant": p.code,
            "session_id": ss.id,
            "task": n.task,
            "controller": n.controller,
            "trials": n.trials,
            "mean_score": n.mean_score,
            "normalized": n.normalized,
            "method": n.method,
        }
        for n, ss, p in session.execute(query).all()
    ]


def safety_events(
    session: Session, study_id: int, *, participant: str | None = None, task: str | None = None
) -> list[Row]:
    """Every safety event of the study's trials, with the trial it happened in."""
    query = (
        select(SafetyEvent, Trial, TaskBlock, StudySession, Participant)
        .join(Trial, SafetyEvent.trial_id == Trial.id)
        .join(TaskBlock, Trial.block_id == TaskBlock.id)
        .join(StudySession, TaskBlock.session_id == StudySession.id)
        .join(Participant, StudySession.participant_id == Participant.id)
        .where(StudySession.study_id == study_id)
        .order_by(
            StudySession.id, TaskBlock.position, Trial.sequence, Trial.id, SafetyEvent.t, SafetyEvent.id
        )
    )
    if participant is not None:
        query = query.where(Participant.code == participant)
    if task is not None:
        query = query.where(TaskBlock.task == task)
    return [
        {
            "participant": p.code,
            "session_id": ss.id,
            "task": block.task,
            "block": block.position,
            "trial_id": trial.id,
            "trial_kind": trial.kind,
            "controller": trial.controller,
            "label": trial.label,
            "t": e.t,
            "kind": e.kind,
            "detail": e.detail,
            "at": e.at,
        }
        for e, trial, block, ss, p in session.execute(query).all()
    ]


def participants(session: Session, study_id: int, *, participant: str | None = None) -> list[Row]:
    """Identifying rows: only for callers allowed to see demographics."""
    query = (
        select(Participant)
        .join(StudySession, StudySession.participant_id == Participant.id)
        .where(StudySession.study_id == study_id)
        .order_by(Participant.id)
    )
    if participant is not None:
        query = query.where(Participant.code == participant)
    rows: list[Row] = []
    for p in session.scalars(query):
        d = demographics_of(session, p)
        consents = consents_of(session, p)
        rows.append(
            {
                "participant": p.code,
                "age": d.age if d else None,
                "sex": d.sex if d else None,
                "vr_experience": d.vr_experience if d else None,
                "glasses": d.glasses if d else None,
                "consent_version": consents[-1].version if consents else None,
                "consent_given_at": consents[-1].given_at if consents else None,
            }
        )
    return rows


def analysis_payload(session: Session, study: Study) -> dict[str, Any]:
    """A study and its de-identified rows, as `app.analysis.records.StudyRecords.from_export` reads them."""
    protocol = study_protocol(study)
    return {
        "study": {
            "id": study.id,
            "name": study.name,
            "layer": study.layer,
            "controllers": list(protocol.controllers),
            "tasks": [t.name for t in protocol.tasks],
        },
        "trials": trials(session, study.id),
        "comparisons": comparisons(session, study.id),
        "points": points(session, study.id),
        "normalized_scores": normalized_scores(session, study.id),
    }
