"""Glue between the REST session flow and the exo runtime: a session's brace, an exo trial's spec, and
storing an exo trial's outcome (found count, recording, safety events) when it ends.

Scores: a simulated participant's finds (gaze dwell) are the trial's score. A real participant's
finds are counted by the experimenter's button; under the protocol's `entered` scoring that count
is the score proposal: the trial stays running (recording and safety events stored) until the
experimenter finishes it with the score over REST, and the count is in the audit log and the live
status meanwhile.
"""

from __future__ import annotations

import functools

from sqlalchemy.orm import Session, sessionmaker

from app.brace.fk_net import FkNet
from app.brace.kinematics import BraceGeometry, load_geometry
from app.brace.simulated import SimulatedBrace
from app.brace.stream import BraceOutlet
from app.db import audit
from app.db.errors import Conflict, Invalid
from app.db.models import StudySession, Trial
from app.db.safety import add_safety_events
from app.db.session_flow import abort_trial, finish_trial, get_trial
from app.db.studies import study_protocol
from app.runtime.exo_loop import SIMULATED_DWELL_S, Brace, ExoOutcome, ExoTrialSpec, TaskClock
from app.study.knockout import derive_seed

DEVICE_KINDS = ("simulated",)
WALL_SEARCHER = "simulated_wall"  # the exo layer's simulated participant (source kind)


@functools.cache
def _shared_models() -> tuple[BraceGeometry, FkNet]:
    """The brace geometry and the shipped FK network, read once per process."""
    return load_geometry(), FkNet.load()


def make_brace(kind: str, *, session_id: int, stream: bool = True) -> Brace:
    """A connected brace for one session; its pose and commands on LSL unless `stream` is False."""
    if kind not in DEVICE_KINDS:
        raise Invalid(f"unknown brace device {kind!r}; expected one of {DEVICE_KINDS}")
    geometry, shared = _shared_models()
    clock = TaskClock()  # the simulated brace moves on task time, so sped-up trials move it right
    device = SimulatedBrace(geometry, clock=clock)
    device.connect()
    outlet = BraceOutlet(f"neckstudy-brace-session{session_id}") if stream else None
    # Its own FkNet over the shared weights: the batch-1 path writes into per-instance buffers.
    return Brace(
        device=device, geometry=geometry, fk=FkNet(shared.model, shared.card), clock=clock, outlet=outlet
    )


def session_brace(ss: StudySession, device: str | None, source: str) -> Brace | None:
    """The brace of an exo session (a simulated one by default), None for a VR session; checks that
    the gaze source and the device suit the session's layer."""
    layer = ss.study.layer
    check_source(layer, source)
    if layer != "exo":
        if device is not None:
            raise Invalid(f"only an exo session has a brace device; this is a {layer} study")
        return None
    return make_brace(device or "simulated", session_id=ss.id)


def check_source(layer: str, source: str) -> None:
    """Each layer's simulated participant is its own: the VR one looks at cubes, this one at the wall."""
    if layer == "exo" and source == "simulated":
        raise Invalid(f"an exo session's simulated participant is {WALL_SEARCHER!r}")
    if layer != "exo" and source == WALL_SEARCHER:
        raise Invalid(f"{WALL_SEARCHER!r} is the exo layer's simulated participant; this is a {layer} study")


def exo_trial_spec(trial: Trial, *, simulated: bool) -> ExoTrialSpec:
    """What the brace loop needs. Every trial gets its own wall arrangement and request order (a
    replacement of an aborted trial the same one), so no trial profits from a wall learned before."""
    block = trial.block
    ss = block.session
    blinded = study_protocol(ss.study).blinding.experimenter_blinded
    return ExoTrialSpec(
        seed=derive_seed(block.seed, "wall", trial.sequence) % 2**32,
        duration_s=trial.duration_s,
        kind=trial.kind,
        participant=ss.participant.code,
        index=trial.id,
        label=trial.label,
        controller_name=None if blinded else trial.controller,
        dwell_s=SIMULATED_DWELL_S if simulated else None,
    )


def store_exo_outcome(
    factory: sessionmaker[Session], trial_id: int, outcome: ExoOutcome, *, actor: str
) -> None:
    """Runs on the trial's thread at its end: the safety events and the recording first, committed
    whatever happens next, then the score (or the abort, or for an entered score the proposal).

    If the experimenter finished or aborted the trial by hand meanwhile, the flow refuses the second
    result (Conflict) and the hand-entered one stands; the events and the recording are kept.
    """
    with factory() as db:
        trial = get_trial(db, trial_id, for_update=True)
        add_safety_events(db, trial, outcome.safety_events, actor=actor)
        if outcome.recording is not None:
            trial.recording_path = str(outcome.recording)
        db.commit()
        try:
            _settle(db, get_trial(db, trial_id, for_update=True), outcome, actor=actor)
            db.commit()
        except Conflict:
            db.rollback()


def _settle(db: Session, trial: Trial, outcome: ExoOutcome, *, actor: str) -> None:
    if outcome.status != "finished":
        abort_trial(db, trial=trial, reason=outcome.reason or "aborted", actor=actor)
        return
    scored = trial.kind == "comparison"
    ss = trial.block.session
    if scored and outcome.scored_by == "button" and study_protocol(ss.study).scoring.source == "entered":
        audit.record(
            db,
            actor=actor,
            kind="trial.score_proposed",
            study_id=ss.study_id,
            session_id=ss.id,
            trial=trial.id,
            found=outcome.found,
            max_score=outcome.symbols,
        )
        return
    finish_trial(
        db,
        trial=trial,
        score=float(outcome.found) if scored else None,
        max_score=float(outcome.symbols) if scored else None,
        actor=actor,
        recording_path=trial.recording_path,
    )
