"""A participant's session as stored state: blocks per task, knockout comparisons, trials, points.

The knockout tree is never stored as such: it is replayed from the block's seed and its answers, so a
restarted server resumes exactly, and undo is "drop the last answer and replay".
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Select, delete, select
from sqlalchemy.orm import Session, joinedload

from app.db import audit
from app.db.accounts import token_digest
from app.db.errors import Conflict, Invalid, NotFound
from app.db.models import (
    Comparison,
    NormalizedScore,
    Participant,
    Point,
    Study,
    StudySession,
    TaskBlock,
    Trial,
    utcnow,
)
from app.db.studies import study_protocol
from app.study.knockout import Answer, Knockout, KnockoutError, derive_seed, new_knockout, replay
from app.study.normalization import average_repeats, normalize
from app.study.protocol import Protocol


@dataclass(frozen=True)
class Step:
    """What the session needs next: run a trial, take an answer, or nothing (finished)."""

    kind: str  # "trial" | "answer" | "finished"
    block: TaskBlock | None = None
    trial: Trial | None = None
    comparison: Comparison | None = None


# ---------------------------------------------------------------------------------------------- reads

# Every request that reads one row of a session walks up to the session and its study (for the
# protocol): one query with joins instead of one lazy load per step.
_WITH_STUDY = (joinedload(StudySession.study),)
_BLOCK_UP = joinedload(TaskBlock.session).joinedload(StudySession.study)


def get_session(session: Session, session_id: int, *, for_update: bool = False) -> StudySession:
    """A session; `for_update` first locks it for a change (call it before reading its rows)."""
    if for_update:
        owner = select(StudySession.id).where(StudySession.id == session_id)
        _lock(session, owner, f"no session {session_id}")
    row = session.get(StudySession, session_id, options=_WITH_STUDY)
    if row is None:
        raise NotFound(f"no session {session_id}")
    return row


def session_for_participant_token(session: Session, token: str) -> StudySession | None:
    return session.scalar(
        select(StudySession).where(StudySession.participant_token_hash == token_digest(token))
    )


def list_sessions(session: Session, *, study_id: int | None = None) -> list[StudySession]:
    query = select(StudySession).order_by(StudySession.id)
    if study_id is not None:
        query = query.where(StudySession.study_id == study_id)
    return list(session.scalars(query))


def _owner(block_id: Any) -> Select[tuple[int]]:
    """The id of the session that owns a block (a value or a scalar subquery), as a query to lock."""
    return (
        select(StudySession.id)
        .join(TaskBlock, TaskBlock.session_id == StudySession.id)
        .where(TaskBlock.id == block_id)
    )


def get_trial(session: Session, trial_id: int, *, for_update: bool = False) -> Trial:
    """A trial; `for_update` first locks its session for a change (see `get_session`)."""
    if for_update:
        block = select(Trial.block_id).where(Trial.id == trial_id).scalar_subquery()
        _lock(session, _owner(block), f"no trial {trial_id}")
    row = session.get(Trial, trial_id, options=(joinedload(Trial.block).options(_BLOCK_UP),))
    if row is None:
        raise NotFound(f"no trial {trial_id}")
    return row


def get_comparison(session: Session, comparison_id: int, *, for_update: bool = False) -> Comparison:
    """A comparison; `for_update` first locks its session for a change (see `get_session`)."""
    if for_update:
        block = select(Comparison.block_id).where(Comparison.id == comparison_id).scalar_subquery()
        _lock(session, _owner(block), f"no comparison {comparison_id}")
    row = session.get(Comparison, comparison_id, options=(joinedload(Comparison.block).options(_BLOCK_UP),))
    if row is None:
        raise NotFound(f"no comparison {comparison_id}")
    return row


def live_trials(block: TaskBlock) -> list[Trial]:
    return sorted((t for t in block.trials if t.voided_at is None), key=lambda t: (t.sequence, t.id))


def live_comparisons(block: TaskBlock) -> list[Comparison]:
    return [c for c in block.comparisons if c.voided_at is None]


def active_block(ss: StudySession) -> TaskBlock | None:
    return next((b for b in ss.blocks if b.status == "active"), None)


def next_step(ss: StudySession) -> Step:
    block = active_block(ss)
    if block is None:
        return Step(kind="finished")
    trial = next((t for t in live_trials(block) if t.status in ("pending", "running")), None)
    if trial is not None:
        return Step(kind="trial", block=block, trial=trial)
    comparison = live_comparisons(block)[-1]
    return Step(kind="answer", block=block, comparison=comparison)


# session.info key: (the transaction, ids of the sessions it has locked).
_LOCKS = "neckstudy_locked_sessions"


def _lock(session: Session, owner: Select[tuple[int]], missing: str) -> int:
    """Lock the session row that `owner` selects, for the rest of the transaction."""
    session_id = session.scalar(owner.with_for_update(of=StudySession))
    if session_id is None:
        raise NotFound(missing)
    txn = session.get_transaction()
    held = session.info.get(_LOCKS)
    ids = held[1] if held is not None and held[0] is txn else set()
    session.info[_LOCKS] = (txn, ids | {session_id})
    return session_id


def lock_session(session: Session, ss: StudySession) -> None:
    """Serialize changes to one session: lock its row, then re-read everything loaded before.

    Two concurrent requests (a double click, a retry racing the original) must not both see the
    comparison open and both answer it. PostgreSQL locks the row until the transaction ends; on
    SQLite a writing session already holds the database's write lock (`engine.make_session_factory`)
    and FOR UPDATE is not rendered. A no-op when a `for_update` getter took the lock before any of
    the session's rows were read, which spares the re-reads.
    """
    held = session.info.get(_LOCKS)
    if held is not None and held[0] is session.get_transaction() and ss.id in held[1]:
        return
    _lock(session, select(StudySession.id).where(StudySession.id == ss.id), f"no session {ss.id}")
    # Rows read before the lock may be stale; the lock's query flushed pending changes first.
    session.expire_all()


def knockout_of(block: TaskBlock, protocol: Protocol) -> Knockout:
    answers = [c.answer for c in live_comparisons(block) if c.answer is not None]
    return replay(
        protocol.controllers,
        block.seed,
        answers,
        labels=protocol.blinding.labels,
        allow_no_preference=protocol.comparison.allow_no_preference,
    )


# -------------------------------------------------------------------------------------------- changes


def create_session(
    session: Session, *, study: Study, participant: Participant, actor: str
) -> tuple[StudySession, str]:
    """A new session with every task block laid out; returns it and the participant's token."""
    if session.scalar(
        select(StudySession).where(
            StudySession.study_id == study.id, StudySession.participant_id == participant.id
        )
    ):
        raise Conflict(f"participant {participant.code} already has a session in study {study.id}")
    protocol = study_protocol(study)
    token = secrets.token_urlsafe(32)
    ss = StudySession(study=study, participant=participant, participant_token_hash=token_digest(token))
    session.add(ss)
    for position, task in enumerate(protocol.tasks):
        seed = derive_seed(study.seed, participant.code, task.name)
        ko = new_knockout(
            protocol.controllers,
            seed,
            labels=protocol.blinding.labels,
            allow_no_preference=protocol.comparison.allow_no_preference,
        )
        ss.blocks.append(
            TaskBlock(position=position, task=task.name, seed=seed, controller_order=list(ko.order))
        )
    session.flush()
    _open_block(session, ss.blocks[0], protocol)
    audit.record(
        session,
        actor=actor,
        kind="session.created",
        study_id=study.id,
        session_id=ss.id,
        participant=participant.code,
    )
    return ss, token


def _open_block(session: Session, block: TaskBlock, protocol: Protocol) -> None:
    block.status = "active"
    spec = protocol.task(block.task)
    if spec.familiarization_s > 0:
        block.trials.append(
            Trial(kind="familiarization", sequence=_next_sequence(block), duration_s=spec.familiarization_s)
        )
    current = knockout_of(block, protocol).current
    assert current is not None
    _open_comparison(session, block, protocol, current)


def _next_sequence(block: TaskBlock) -> int:
    return max((t.sequence for t in block.trials), default=-1) + 1


def _open_comparison(session: Session, block: TaskBlock, protocol: Protocol, current) -> None:  # type: ignore[no-untyped-def]
    spec = protocol.task(block.task)
    row = Comparison(
        index=current.index,
        incumbent=current.incumbent,
        challenger=current.challenger,
        first=current.first,
        second=current.second,
        first_label=current.first_label,
        second_label=current.second_label,
    )
    block.comparisons.append(row)
    session.flush()
    for presentation, controller, label in (
        (1, current.first, current.first_label),
        (2, current.second, current.second_label),
    ):
        for repeat in range(spec.trials_per_controller_presentation):
            block.trials.append(
                Trial(
                    comparison_id=row.id,
                    kind="comparison",
                    sequence=_next_sequence(block),
                    presentation=presentation,
                    repeat=repeat,
                    controller=controller,
                    label=label,
                    duration_s=spec.trial_s,
                )
            )
    session.flush()


def _require_active(ss: StudySession) -> None:
    if ss.status != "active":
        raise Conflict(f"session {ss.id} is {ss.status}")


def start_trial(session: Session, *, trial: Trial, actor: str) -> Trial:
    ss = trial.block.session
    lock_session(session, ss)
    _require_active(ss)
    if trial.voided_at is not None:
        raise Conflict(f"trial {trial.id} was withdrawn by an undo")
    if trial.status != "pending":
        raise Conflict(f"trial {trial.id} is {trial.status}, not pending")
    step = next_step(ss)
    if step.trial is None or step.trial.id != trial.id:
        expected = f"trial {step.trial.id}" if step.trial is not None else f"a {step.kind} step"
        raise Conflict(f"trial {trial.id} is out of order: the session expects {expected}")
    trial.status = "running"
    trial.started_at = utcnow()
    audit.record(
        session, actor=actor, kind="trial.started", study_id=ss.study_id, session_id=ss.id, trial=trial.id
    )
    return trial


def finish_trial(
    session: Session,
    *,
    trial: Trial,
    score: float | None,
    max_score: float | None,
    actor: str,
    recording_path: str | None = None,
) -> Trial:
    ss = trial.block.session
    lock_session(session, ss)
    _require_active(ss)
    if trial.voided_at is not None:
        raise Conflict(f"trial {trial.id} was withdrawn by an undo")
    if trial.status != "running":
        raise Conflict(f"trial {trial.id} is {trial.status}, not running")
    if trial.kind == "comparison" and (score is None or max_score is None):
        raise Invalid("a comparison trial needs a score and a max_score")
    if max_score is not None and not max_score > 0:
        raise Invalid("max_score must be positive")
    if score is not None:
        if score < 0:
            raise Invalid("score must not be negative")
        if max_score is None:
            raise Invalid("a score needs its max_score")
        if score > max_score:
            raise Invalid(f"score {score} exceeds max_score {max_score}")
    trial.status = "finished"
    trial.score, trial.max_score = score, max_score
    trial.finished_at = utcnow()
    if recording_path is not None:  # a score entered over REST keeps the live loop's recording
        trial.recording_path = recording_path
    audit.record(
        session,
        actor=actor,
        kind="trial.finished",
        study_id=ss.study_id,
        session_id=ss.id,
        trial=trial.id,
        score=score,
        max_score=max_score,
    )
    return trial


def abort_trial(session: Session, *, trial: Trial, reason: str, actor: str) -> Trial:
    """Mark a trial aborted (its data kept) and queue an identical replacement."""
    ss = trial.block.session
    lock_session(session, ss)
    _require_active(ss)
    if trial.voided_at is not None or trial.status not in ("pending", "running"):
        raise Conflict(f"trial {trial.id} is {trial.status}; only a pending or running trial can be aborted")
    trial.status = "aborted"
    trial.abort_reason = reason
    trial.finished_at = utcnow()
    replacement = Trial(
        comparison_id=trial.comparison_id,
        kind=trial.kind,
        sequence=trial.sequence,
        presentation=trial.presentation,
        repeat=trial.repeat,
        controller=trial.controller,
        label=trial.label,
        duration_s=trial.duration_s,
    )
    trial.block.trials.append(replacement)
    session.flush()
    audit.record(
        session,
        actor=actor,
        kind="trial.aborted",
        study_id=ss.study_id,
        session_id=ss.id,
        trial=trial.id,
        reason=reason,
        replacement=replacement.id,
    )
    return replacement


def answer_comparison(session: Session, *, comparison: Comparison, answer: str, actor: str) -> Comparison:
    block = comparison.block
    ss = block.session
    lock_session(session, ss)
    try:
        parsed = Answer(answer)
    except ValueError:
        raise Invalid(f"answer must be one of {[a.value for a in Answer]}") from None
    if comparison.answer is not None and comparison.voided_at is None:
        if comparison.answer == parsed.value:
            return comparison  # a repeated click changes nothing
        raise Conflict(
            f"comparison {comparison.id} was already answered {comparison.answer!r}; undo it first"
        )
    _require_active(ss)
    if comparison.voided_at is not None or block.status != "active":
        raise Conflict(f"comparison {comparison.id} is not open")
    if live_comparisons(block)[-1].id != comparison.id:
        raise Conflict(f"comparison {comparison.id} is not the current comparison")
    trials = [t for t in live_trials(block) if t.comparison_id == comparison.id]
    # An aborted trial was replaced by a new one: only pending and running trials are missing.
    unfinished = [t.id for t in trials if t.status in ("pending", "running")]
    if unfinished:
        raise Conflict(f"comparison {comparison.id} has unfinished trials {unfinished}")
    protocol = study_protocol(ss.study)
    try:
        ko = knockout_of(block, protocol).answer(parsed)
    except KnockoutError as exc:
        raise Invalid(str(exc)) from None
    decided = ko.comparisons[comparison.index]
    comparison.answer = parsed.value
    comparison.winner = decided.winner
    comparison.drawn = decided.drawn
    comparison.answered_at = utcnow()
    audit.record(
        session,
        actor=actor,
        kind="comparison.answered",
        study_id=ss.study_id,
        session_id=ss.id,
        comparison=comparison.id,
        answer=parsed.value,
        winner=decided.winner,
        drawn=decided.drawn,
    )
    if ko.current is not None:
        _open_comparison(session, block, protocol, ko.current)
    else:
        _finish_block(session, block, ko, protocol, actor)
    return comparison


def _finish_block(session: Session, block: TaskBlock, ko: Knockout, protocol: Protocol, actor: str) -> None:
    block.status = "finished"
    for controller, points in ko.points().items():
        session.add(Point(block_id=block.id, controller=controller, points=points))
    ss = block.session
    audit.record(
        session,
        actor=actor,
        kind="block.finished",
        study_id=ss.study_id,
        session_id=ss.id,
        block=block.id,
        task=block.task,
        points=ko.points(),
    )
    following = next((b for b in ss.blocks if b.status == "pending" and b.position > block.position), None)
    if following is not None:
        _open_block(session, following, protocol)
        return
    _finish_session(session, ss, protocol, actor)


def _finish_session(session: Session, ss: StudySession, protocol: Protocol, actor: str) -> None:
    method = protocol.scoring.normalization
    for block in ss.blocks:
        fractions: dict[str, list[float]] = {}
        for t in live_trials(block):
            if t.kind == "comparison" and t.status == "finished" and t.controller is not None:
                fractions.setdefault(t.controller, []).append(float(t.score) / float(t.max_score))  # type: ignore[arg-type]
        if not protocol.scoring.average_repeats:  # a repeated controller counts by its latest trial
            fractions = {controller: values[-1:] for controller, values in fractions.items()}
        means = average_repeats(fractions)
        for controller, value in normalize(means, method).items():
            session.add(
                NormalizedScore(
                    session_id=ss.id,
                    task=block.task,
                    controller=controller,
                    trials=len(fractions[controller]),
                    mean_score=means[controller],
                    normalized=value,
                    method=method,
                )
            )
    ss.status = "finished"
    ss.finished_at = utcnow()
    audit.record(session, actor=actor, kind="session.finished", study_id=ss.study_id, session_id=ss.id)


def undo_last_answer(
    session: Session, *, ss: StudySession, actor: str, expected: int | None = None
) -> Comparison:
    """Withdraw the session's last answer: later comparisons and trials are voided, never deleted.

    Args:
        expected: the comparison the caller means to reopen; if another answer is the last one
            (a double-clicked undo already withdrew it), nothing changes and Conflict is raised.
    """
    lock_session(session, ss)
    answered = [(b, c) for b in ss.blocks for c in live_comparisons(b) if c.answer is not None]
    if not answered:
        raise Conflict(f"session {ss.id} has no answer to undo")
    block, comparison = answered[-1]
    if expected is not None and comparison.id != expected:
        raise Conflict(f"the last answer of session {ss.id} is comparison {comparison.id}, not {expected}")
    now = utcnow()
    for c in live_comparisons(block):
        if c.index > comparison.index:
            c.voided_at = now
    for t in block.trials:
        if (
            t.voided_at is None
            and t.comparison_id is not None
            and t.comparison_id not in {c.id for c in live_comparisons(block)}
        ):
            t.voided_at = now
    for later in ss.blocks:
        if later.position > block.position and later.status != "pending":
            later.status = "pending"
            for c in later.comparisons:
                c.voided_at = c.voided_at or now
            for t in later.trials:
                t.voided_at = t.voided_at or now
    if block.status == "finished":
        session.execute(delete(Point).where(Point.block_id == block.id))
        block.status = "active"
    if ss.status == "finished":
        session.execute(delete(NormalizedScore).where(NormalizedScore.session_id == ss.id))
        ss.status = "active"
        ss.finished_at = None
    previous = comparison.answer
    comparison.answer = None
    comparison.winner = None
    comparison.drawn = False
    comparison.answered_at = None
    audit.record(
        session,
        actor=actor,
        kind="comparison.undone",
        study_id=ss.study_id,
        session_id=ss.id,
        comparison=comparison.id,
        previous_answer=previous,
    )
    session.flush()
    return comparison
