"""`neckstudy serve --demo`: fill a database with a simulated VR study (30 participants) and exo study
(12), so that every page has data on a new user's first start.

Nothing is inserted as finished rows. Each session runs the path a lab's runs: the session is
created, a live runtime with the layer's simulated participant as its gaze source (and a simulated
brace for the exo layer) runs every trial on the session loop, unpaced, and stores its outcome; the
simulated participant's preference (`app.study.simulated_answer`) answers each comparison. One
background thread per study drives its sessions one after the other while the server serves.

Resumable: every step is committed as it happens, so a restart continues where the last run
stopped. Demo participants and sessions are the ones whose audit events name the `demo` actor, so
participants and sessions a user adds to a demo database are left alone. The exo participants are
the first VR ones (the analysis pairs the two studies by participant code).

The demo fills a database of its own (`DATABASE_URL` unless the environment names one): a database
that holds studies or participants but no demo study is a lab's, and the demo refuses it
(`DemoRefused`) rather than mix simulated participants among real ones.
"""

from __future__ import annotations

import asyncio
import logging
import random
import statistics
import threading
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from app.api.live import recording_root, start_next_trial
from app.api.live_exo import make_brace
from app.config import Settings
from app.db.errors import Conflict
from app.db.models import AuditEvent, Participant, Study, StudySession, utcnow
from app.db.session_flow import (
    abort_trial,
    answer_comparison,
    create_session,
    get_session,
    live_trials,
    next_step,
)
from app.db.studies import create_study, register_participant
from app.runtime.manager import RuntimeBusy, SessionRuntime
from app.study.knockout import Answer, derive_seed
from app.study.protocol import Protocol
from app.study.simulated_answer import simulated_answer

DEMO_ACTOR = "demo"
VR_PARTICIPANTS = 30
EXO_PARTICIPANTS = 12
# The loop's speed-up (task time per wall time). The runtime takes any value; REST allows 100. This
# one is out of the loop's reach on any machine, so trials run unpaced, as fast as the loop goes.
SPEED = 1000.0
# The demo's own database and data folder, used unless the environment names others.
DATABASE_URL = "sqlite:///./neckstudy-demo.db"
DATA_DIR = Path("./neckstudy-demo-data")
STOP_WAIT_S = 2.0  # on shutdown, how long running demo trials may take to end; then they are aborted

log = logging.getLogger("neckstudy.demo")


class DemoRefused(Exception):
    """The database is not one the demo may fill."""


@dataclass(frozen=True)
class DemoStudy:
    name: str
    protocol: str  # a bundled protocol
    participants: int
    source: str  # the layer's simulated participant (a gaze source kind)


def demo_plan(participants: int | None = None) -> tuple[DemoStudy, ...]:
    """The demo's studies; `participants` shrinks (or grows) the VR study, the exo one at most 12."""
    vr = VR_PARTICIPANTS if participants is None else participants
    return (
        DemoStudy("demo-vr", "vr_four_tasks", vr, "simulated"),
        DemoStudy("demo-exo", "exo_symbol_wall", min(vr, EXO_PARTICIPANTS), "simulated_wall"),
    )


# ------------------------------------------------------------------------------------ the database


def demo_settings(settings: Settings) -> Settings:
    """`settings` with the demo's own database and data folder where the environment names none,
    so that a lab's default database never receives simulated participants by accident."""
    update: dict[str, Any] = {}
    if "DATABASE_URL" not in settings.model_fields_set:
        update["DATABASE_URL"] = DATABASE_URL
    if "DATA_DIR" not in settings.model_fields_set:
        update["DATA_DIR"] = DATA_DIR
    return settings.model_copy(update=update)


def _by_demo(kind: str, column: Any, study_id: int | None = None) -> Any:
    """A subquery: `column` of the demo's audit events of `kind` (what the demo created)."""
    query = select(column).where(AuditEvent.actor == DEMO_ACTOR, AuditEvent.kind == kind)
    return query if study_id is None else query.where(AuditEvent.study_id == study_id)


def demo_participants(db: Session) -> list[Participant]:
    """The participants the demo registered, in registration order."""
    codes = _by_demo("participant.registered", AuditEvent.payload["code"].as_string())
    return list(db.scalars(select(Participant).where(Participant.code.in_(codes)).order_by(Participant.id)))


def demo_sessions(db: Session, study_id: int) -> list[StudySession]:
    """The study's sessions the demo created, in creation order."""
    ids = _by_demo("session.created", AuditEvent.session_id, study_id)
    return list(db.scalars(select(StudySession).where(StudySession.id.in_(ids)).order_by(StudySession.id)))


def prepare(
    factory: sessionmaker[Session], protocols: dict[str, Protocol], plan: tuple[DemoStudy, ...]
) -> dict[str, int]:
    """Check that the database may hold the demo, then create what is missing of its studies and
    participants, in one transaction.

    Returns:
        demo study name -> study id.

    Raises:
        DemoRefused: the database holds a lab's studies or participants, or a protocol is missing.
    """
    with factory() as db:
        names = [demo.name for demo in plan]
        studies = {s.name: s for s in db.scalars(select(Study).where(Study.name.in_(names)))}
        ours = set(db.scalars(_by_demo("study.created", AuditEvent.study_id)))
        if any(s.id not in ours for s in studies.values()):
            raise DemoRefused(f"a study named one of {names} exists but was not created by the demo")
        if not studies:
            n_studies = db.scalar(select(func.count()).select_from(Study)) or 0
            n_participants = db.scalar(select(func.count()).select_from(Participant)) or 0
            if n_studies or n_participants:
                raise DemoRefused(
                    f"this database holds {n_studies} studies and {n_participants} participants and no demo;"
                    " the demo registers simulated participants, so it fills a database of its own: unset"
                    f" NECKSTUDY_DATABASE_URL (the demo's is {DATABASE_URL}) or name a new database"
                )
        for demo in plan:
            if demo.name in studies:
                continue
            protocol = protocols.get(demo.protocol)
            if protocol is None:
                raise DemoRefused(f"the demo needs the bundled protocol {demo.protocol!r}; it is not loaded")
            studies[demo.name] = create_study(
                db,
                name=demo.name,
                title=f"Demo - {protocol.title}"[:200],
                protocol=protocol,
                actor=DEMO_ACTOR,
                created_by=None,
            )
        registered = len(demo_participants(db))
        for ordinal in range(registered, max((d.participants for d in plan), default=0)):
            _register(db, ordinal)
        db.commit()
        return {name: study.id for name, study in studies.items()}


def _register(db: Session, ordinal: int) -> Participant:
    """A simulated participant with plausible, seeded demographics and a consent record."""
    rng = random.Random(derive_seed(0, "demo-participant", ordinal))
    return register_participant(
        db,
        actor=DEMO_ACTOR,
        age=rng.randint(19, 64),
        sex=rng.choice(("female", "male")),
        vr_experience=rng.choice(("none", "some", "regular")),
        glasses=rng.random() < 0.4,
        consent_version="demo",
        consent_given_at=utcnow(),
    )


def answer_for(ss: StudySession) -> Answer:
    """The simulated participant's answer to the session's open comparison, from its trials' scores."""
    step = next_step(ss)
    assert step.kind == "answer" and step.block is not None and step.comparison is not None
    comparison = step.comparison
    fractions: dict[int, list[float]] = {1: [], 2: []}
    for t in live_trials(step.block):
        if t.comparison_id == comparison.id and t.status == "finished" and t.presentation in fractions:
            fractions[t.presentation].append(float(t.score or 0.0) / float(t.max_score or 1.0))
    first, second = (statistics.fmean(fractions[p]) for p in (1, 2))
    seed = derive_seed(ss.study.seed, ss.participant.code, "demo-answer", step.block.task, comparison.index)
    return simulated_answer(first, second, seed=seed)


# ------------------------------------------------------------------------------------- the seeding


@dataclass
class StudyProgress:
    name: str
    study_id: int
    total: int
    done: int = 0
    state: str = "waiting"  # waiting | seeding | done | stopped | failed
    error: str | None = None


@dataclass
class DemoSeeder:
    """One thread per demo study, each running the study's sessions one after the other on the app's
    live runtimes (no viewers: nobody watches a demo trial that runs unpaced)."""

    app: FastAPI
    plan: tuple[DemoStudy, ...]
    study_ids: dict[str, int]
    speed: float = SPEED
    progress: list[StudyProgress] = field(default_factory=list)
    _stop: threading.Event = field(default_factory=threading.Event)
    _threads: list[threading.Thread] = field(default_factory=list)
    _started: float = 0.0

    def start(self) -> None:
        self._started = time.monotonic()
        for demo in self.plan:
            progress = StudyProgress(demo.name, self.study_ids[demo.name], demo.participants)
            self.progress.append(progress)
            thread = threading.Thread(
                target=self._seed, args=(demo, progress), name=f"demo-{demo.name}", daemon=True
            )
            self._threads.append(thread)
        plan = ", ".join(f"{d.name} ({d.participants} participants)" for d in self.plan)
        log.info(
            "demo: seeding %s through the live runtime at %gx; the pages fill as sessions end",
            plan,
            self.speed,
        )
        for thread in self._threads:
            thread.start()

    def stop(self, timeout: float = STOP_WAIT_S) -> None:
        """Start no more trials; let the running ones end and be stored, for up to `timeout` s."""
        self._stop.set()
        if any(thread.is_alive() for thread in self._threads):
            status = self.status()
            log.info(
                "demo: stopping with %d of %d sessions done; the next `neckstudy serve --demo` resumes",
                status["participants_done"],
                status["total"],
            )
        deadline = time.monotonic() + timeout
        for thread in self._threads:
            thread.join(max(0.0, deadline - time.monotonic()))

    def status(self) -> dict[str, Any]:
        studies = [vars(p).copy() for p in self.progress]
        return {
            "participants_done": sum(p.done for p in self.progress),
            "total": sum(p.total for p in self.progress),
            "running": any(p.state in ("waiting", "seeding") for p in self.progress),
            "studies": studies,
        }

    # A study's thread ---------------------------------------------------------------------------
    def _seed(self, demo: DemoStudy, progress: StudyProgress) -> None:
        state = self.app.state
        progress.state = "seeding"
        skipped: set[int] = set()
        try:
            while not self._stop.is_set():
                with state.write_session_factory() as db:
                    session_id, seed, done, total = self._next_session(db, demo, progress.study_id, skipped)
                progress.done, progress.total = done, total
                if session_id is None:
                    break
                began = time.monotonic()
                finished = self._run_session(session_id, demo.source, seed)
                if finished:
                    progress.done += 1
                    log.info(
                        "demo: %s participant %d/%d finished (%.0f s)",
                        demo.name,
                        progress.done,
                        progress.total,
                        time.monotonic() - began,
                    )
                elif not self._stop.is_set():
                    skipped.add(session_id)  # taken over by hand: the experimenter's now
        except Exception as exc:  # noqa: BLE001 - a failed demo must not take the server down
            progress.state, progress.error = "failed", f"{type(exc).__name__}: {exc}"
            log.exception("demo: seeding %s failed; restart with --demo to continue", demo.name)
            return
        progress.state = "stopped" if self._stop.is_set() else "done"
        if progress.state == "done":
            log.info("demo: %s complete: %d participants", demo.name, progress.done)
        if all(p.state == "done" for p in self.progress):
            minutes = (time.monotonic() - self._started) / 60
            log.info("demo: every demo study is complete (%.1f min)", minutes)

    def _next_session(
        self, db: Session, demo: DemoStudy, study_id: int, skipped: set[int]
    ) -> tuple[int | None, int, int, int]:
        """The next demo session to run (an unfinished one first, else a new one for the next demo
        participant), its simulated participant's seed, and the sessions finished and planned."""
        sessions = demo_sessions(db, study_id)
        done = sum(ss.status == "finished" for ss in sessions)
        total = max(demo.participants, len(sessions))
        study = db.get(Study, study_id)
        assert study is not None
        ss = next((s for s in sessions if s.status == "active" and s.id not in skipped), None)
        if ss is None and len(sessions) < demo.participants:
            taken = {s.participant_id for s in sessions}
            participant = next(p for p in demo_participants(db) if p.id not in taken)
            ss, _token = create_session(db, study=study, participant=participant, actor=DEMO_ACTOR)
            db.commit()
        if ss is None:
            return None, 0, done, total
        return ss.id, derive_seed(study.seed, ss.participant.code, "demo-source") % 2**31, done, total

    def _run_session(self, session_id: int, source_kind: str, seed: int) -> bool:
        """Run a demo session's trials and answers on a runtime of its own until it is finished (True),
        the demo stops, or the experimenter took the session over (False)."""
        state = self.app.state
        with state.session_factory() as db:
            ss = get_session(db, session_id)
            source = state.source_factory(source_kind, {"seed": seed}, ss)
            root = recording_root(state.settings.DATA_DIR, ss)
            exo = ss.study.layer == "exo"
        # No LSL stream of a demo brace: nobody records it, and each would be a network listener.
        brace = make_brace("simulated", session_id=session_id, stream=False) if exo else None
        runtime = SessionRuntime(
            session_id=session_id, source=source, recording_root=root, speed=self.speed, brace=brace
        )
        try:
            state.runtimes.add(runtime)
        except RuntimeBusy:
            runtime.close()
            return False
        try:
            while not self._stop.is_set() and state.runtimes.get(session_id) is runtime:
                step = self._settle(session_id)
                if step == "finished":
                    return True
                if step == "trial":
                    problem = start_next_trial(state.write_session_factory, runtime=runtime, actor=DEMO_ACTOR)
                    if problem is not None:
                        log.warning("demo: session %d left to the experimenter: %s", session_id, problem)
                        return False
                    runtime.wait()
            return False
        finally:
            if state.runtimes.get(session_id) is runtime:
                state.runtimes.remove(session_id)

    def _settle(self, session_id: int) -> str:
        """Answer the session's open comparison, or abort a trial a stopped server left running.

        Returns:
            "settled" after either (or when the experimenter did it first), "trial" when a pending
            trial is next, "finished" when the session is.
        """
        with self.app.state.write_session_factory() as db:
            ss = get_session(db, session_id, for_update=True)
            step = next_step(ss)
            try:
                if step.kind == "answer":
                    assert step.comparison is not None
                    answer = answer_for(ss)
                    answer_comparison(db, comparison=step.comparison, answer=answer, actor=DEMO_ACTOR)
                elif step.trial is not None and step.trial.status == "running":
                    reason = "the server stopped during the trial"
                    abort_trial(db, trial=step.trial, reason=reason, actor=DEMO_ACTOR)
                else:
                    return step.kind
            except Conflict:  # the experimenter answered or aborted it meanwhile: read again
                db.rollback()
                return "settled"
            db.commit()
            return "settled"


def install_demo(app: FastAPI, seeder: DemoSeeder) -> None:
    """Seed in the background from the server's start; on shutdown, let the running trials end first
    (the app's own shutdown then closes every runtime)."""
    app.state.demo = seeder
    serve_lifespan = app.router.lifespan_context

    @asynccontextmanager
    async def lifespan(app_: FastAPI) -> AsyncIterator[Any]:
        async with serve_lifespan(app_) as state:
            seeder.start()
            try:
                yield state
            finally:
                await asyncio.to_thread(seeder.stop)

    app.router.lifespan_context = lifespan
