"""ORM rows to response bodies, applying experimenter blinding."""

from __future__ import annotations

from typing import Any, get_args

from app.api.deps import AUTH_MESSAGES
from app.api.schemas import AuditOut, ComparisonOut, ParticipantView, SessionOut, StepOut, TrialOut
from app.db.models import AuditEvent, Comparison, StudySession, Trial
from app.db.session_flow import next_step
from app.db.studies import study_protocol
from app.study.blinding import find_leaks
from app.study.protocol import Protocol

# Audit payload fields that name controllers (withheld from a blinded experimenter).
_CONTROLLER_FIELDS = ("winner", "points")
# Starlette's own error bodies, which any client can provoke.
_ERROR_WORDS = ("detail", "Not Found", "Method Not Allowed")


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


def audit_out(event: AuditEvent, *, blinded: bool) -> AuditOut:
    out = AuditOut.model_validate(event)
    if blinded:
        out.payload = {k: v for k, v in out.payload.items() if k not in _CONTROLLER_FIELDS}
    return out


def participant_vocabulary(protocol: Protocol) -> list[str]:
    """Every word a participant's client can receive in a study run under `protocol`.

    The participant view's field names and fixed values, the labels, the task names and the
    messages of a refused participant token: a controller named like any of them would be named
    to the participant.
    """
    words: list[Any] = list(ParticipantView.model_fields)
    for field in ParticipantView.model_fields.values():
        words += [a for a in get_args(field.annotation) if isinstance(a, str)]
    words += [*protocol.blinding.labels, *(t.name for t in protocol.tasks)]
    return [*words, *AUTH_MESSAGES, *_ERROR_WORDS]


def blinding_problems(protocol: Protocol) -> list[str]:
    """Controllers that a participant's client would see named (see `participant_vocabulary`)."""
    return [
        f"controllers: {name!r} also occurs in what the participant's page receives "
        "(a label, a task name or a fixed word of its view); rename the controller"
        for name in find_leaks(participant_vocabulary(protocol), protocol.controllers)
    ]
