"""Glue between the REST session flow and the live runtime: start a stored trial on the runtime (for
a REST request or the experimenter view's Start) and store its outcome (score, recording, or the
abort reason) when it ends."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from app.api.live_exo import exo_trial_spec, store_exo_outcome
from app.controllers.registry import load
from app.db.errors import Conflict
from app.db.models import StudySession, Trial
from app.db.session_flow import abort_trial, finish_trial, get_session, get_trial, next_step, start_trial
from app.db.studies import study_protocol
from app.runtime.exo_loop import ExoOutcome, ExoTrialSpec, WallSearcher
from app.runtime.manager import RuntimeBusy, SessionRuntime
from app.runtime.trial_loop import TrialOutcome, TrialSpec
from app.study.blinding import find_leaks
from app.study.knockout import derive_seed

RUNTIME_ACTOR = "runtime"
VIEWER_ACTOR = "experimenter-view"  # the Start button of the experimenter's viser view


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
    if trial.block.session.study.layer == "exo":
        spec: TrialSpec | ExoTrialSpec = exo_trial_spec(
            trial, simulated=isinstance(runtime.source, WallSearcher)
        )
    else:
        spec = trial_spec(trial)
    start_trial(db, trial=trial, actor=actor)
    db.commit()
    runtime.start(
        trial.id, spec, controller, lambda trial_id, outcome: store_outcome(factory, trial_id, outcome)
    )
    return trial


def start_next_trial(factory: sessionmaker[Session], *, runtime: SessionRuntime, actor: str) -> str | None:
    """Start the session's next pending trial on its runtime, in a database session of its own.

    Returns:
        None when the trial started; otherwise why nothing was started (a trial runs, the session
        waits for a preference answer or is finished, the trial cannot start), for the
        experimenter's panel: a blinded experimenter's reason never names a controller.
    """
    if runtime.busy:
        return f"Trial {runtime.running_trial} is running."
    with factory() as db:
        ss = get_session(db, runtime.session_id)
        step = next_step(ss)
        if step.kind == "finished":
            return "The session is finished."
        if step.kind == "answer":
            assert step.comparison is not None
            labels = f"{step.comparison.first_label} or {step.comparison.second_label}"
            return f"Waiting for the participant's preference ({labels}): enter it, then Start."
        trial = step.trial
        assert trial is not None
        if trial.status != "pending":
            return f"Trial {trial.id} is {trial.status} but not on this runtime: abort it first."
        try:
            start_live_trial(db, runtime=runtime, trial=trial, actor=actor, factory=factory)
        except (Conflict, RuntimeBusy) as exc:
            db.rollback()
            protocol = study_protocol(ss.study)
            if protocol.blinding.experimenter_blinded and find_leaks(str(exc), protocol.controllers):
                return (
                    f"Trial {trial.id}, label {trial.label}, cannot start; the reason names its controller."
                )
            return f"Not started: {exc}"
    return None


def store_outcome(factory: sessionmaker[Session], trial_id: int, outcome: TrialOutcome | ExoOutcome) -> None:
    """Runs on the trial's thread: one transaction for the result (an exo trial's: see live_exo).

    If the experimenter finished or aborted the trial by hand meanwhile, the flow refuses the second
    result (Conflict) and the hand-entered one stands; the recording stays on disk either way.
    """
    if isinstance(outcome, ExoOutcome):
        store_exo_outcome(factory, trial_id, outcome, actor=RUNTIME_ACTOR)
        return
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
