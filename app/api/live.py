"""Glue between the REST session flow and the live runtime: start a stored trial on the runtime and
store its outcome (score, recording, or the abort reason) when it ends."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from app.controllers.registry import load
from app.db.errors import Conflict
from app.db.models import StudySession, Trial
from app.db.session_flow import abort_trial, finish_trial, get_trial, start_trial
from app.db.studies import study_protocol
from app.runtime.manager import SessionRuntime
from app.runtime.trial_loop import TrialOutcome, TrialSpec
from app.study.knockout import derive_seed

RUNTIME_ACTOR = "runtime"


def recording_root(data_dir: Path, ss: StudySession) -> Path:
    return data_dir / "recordings" / f"study{ss.study_id}" / f"session{ss.id}"


def trial_spec(trial: Trial) -> TrialSpec:
    """What the loop needs; the targets' seed is per task block, so both trials of a comparison (and
    every repeat) see the same target sequence, as the paper's assisted trials did."""
    block = trial.block
    ss = block.session
    protocol = study_protocol(ss.study)
    blinded = protocol.blinding.experimenter_blinded
    return TrialSpec(
        task=block.task,
        seed=derive_seed(block.seed, "targets") % 2**32,
        duration_s=trial.duration_s,
        kind=trial.kind,
        participant=ss.participant.code,
        index=trial.id,
        label=trial.label,
        controller_name=None if blinded else trial.controller,
    )


def start_live_trial(
    db: Session, *, runtime: SessionRuntime, trial: Trial, actor: str, factory: sessionmaker[Session]
) -> Trial:
    """Mark the trial started (committed) and run it on the session's runtime."""
    controlled = trial.kind == "comparison" or (
        trial.kind == "familiarization"
        and study_protocol(trial.block.session.study).task(trial.block.task).control_during_familiarization
    )
    controller = None
    if controlled and trial.controller:
        try:
            controller = load(trial.controller)
        except (FileNotFoundError, KeyError, ValueError) as exc:
            raise Conflict(f"controller {trial.controller!r} cannot be loaded: {exc}") from None
    spec = trial_spec(trial)
    start_trial(db, trial=trial, actor=actor)
    db.commit()
    runtime.start(
        trial.id, spec, controller, lambda trial_id, outcome: store_outcome(factory, trial_id, outcome)
    )
    return trial


def store_outcome(factory: sessionmaker[Session], trial_id: int, outcome: TrialOutcome) -> None:
    """Runs on the trial's thread: one transaction for the result.

    If the experimenter finished or aborted the trial by hand meanwhile, the flow refuses the second
    result (Conflict) and the hand-entered one stands; the recording stays on disk either way.
    """
    with factory() as db:
        try:
            _store(db, get_trial(db, trial_id), outcome)
        except Conflict:
            db.rollback()


def _store(db: Session, trial: Trial, outcome: TrialOutcome) -> None:
    recording = str(outcome.recording[0]) if outcome.recording else None
    if outcome.status == "finished":
        scored = trial.kind == "comparison"
        finish_trial(
            db,
            trial=trial,
            score=float(outcome.score) if scored else None,
            max_score=float(max(outcome.total, 1)) if scored else None,
            actor=RUNTIME_ACTOR,
            recording_path=recording,
        )
    else:
        trial.recording_path = recording
        abort_trial(db, trial=trial, reason=outcome.reason or "aborted", actor=RUNTIME_ACTOR)
    db.commit()
