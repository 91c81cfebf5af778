"""ORM rows to response bodies, applying experimenter blinding."""

from __future__ import annotations

from app.api.schemas import ComparisonOut, SessionOut, StepOut, TrialOut
from app.db.models import Comparison, StudySession, Trial
from app.db.session_flow import next_step
from app.db.studies import study_protocol


def experimenter_blinded(ss: StudySession) -> bool:
    return study_protocol(ss.study).blinding.experimenter_blinded


def trial_out(trial: Trial, *, blinded: bool) -> TrialOut:
    return TrialOut(
        id=trial.id,
        kind=trial.kind,
        sequence=trial.sequence,
        presentation=trial.presentation,
        repeat=trial.repeat,
        label=trial.label,
        controller=None if blinded else trial.controller,
        duration_s=trial.duration_s,
        status=trial.status,
        score=trial.score,
        max_score=trial.max_score,
    )


def comparison_out(c: Comparison, *, blinded: bool) -> ComparisonOut:
    return ComparisonOut(
        id=c.id,
        index=c.index,
        first_label=c.first_label,
        second_label=c.second_label,
        answer=c.answer,
        first=None if blinded else c.first,
        second=None if blinded else c.second,
        winner=None if blinded else c.winner,
        drawn=c.drawn,
    )


def step_out(ss: StudySession) -> StepOut:
    blinded = experimenter_blinded(ss)
    step = next_step(ss)
    if step.block is None:
        return StepOut(kind="finished")
    comparison = step.comparison
    if comparison is None and step.trial is not None and step.trial.comparison_id is not None:
        comparison = next(c for c in step.block.comparisons if c.id == step.trial.comparison_id)
    return StepOut(
        kind=step.kind,
        task=step.block.task,
        block=step.block.position,
        trial=trial_out(step.trial, blinded=blinded) if step.trial is not None else None,
        comparison=comparison_out(comparison, blinded=blinded) if comparison is not None else None,
    )


def session_out(ss: StudySession) -> SessionOut:
    return SessionOut(
        id=ss.id,
        study_id=ss.study_id,
        participant=ss.participant.code,
        status=ss.status,
        created_at=ss.created_at,
        finished_at=ss.finished_at,
        next=step_out(ss),
    )
