"""Live sessions: one runtime per active session, each running at most one trial at a time on its
own thread, fanning frames out to viewers and predictions out to stream subscribers. An exo session's
runtime also owns its brace (device, stream) and takes the emergency stop and the found button."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from app.controllers.base import Controller
from app.gaze.sources.base import GazeSource
from app.runtime.exo_loop import Brace, BraceControl, ExoOutcome, ExoTrialSpec, run_exo_trial
from app.runtime.frames import ExoFrame, LiveFrame, Prediction
from app.runtime.trial_loop import TrialOutcome, TrialSpec, run_trial

FrameSink = Callable[[LiveFrame], None] | Callable[[ExoFrame], None]
PredictionSink = Callable[[Prediction], None]


class RuntimeBusy(RuntimeError):
    """The session already runs a trial."""


@dataclass
class SessionRuntime:
    """The live side of one session: its gaze source, viewers, stream subscribers and running trial."""

    session_id: int
    source: GazeSource
    recording_root: Path
    speed: float = 1.0  # >1 only for simulated participants
    brace: Brace | None = None  # exo sessions: the connected brace, its models and its LSL stream
    frame_sinks: list[FrameSink] = field(default_factory=list)
    idle_sinks: list[Callable[[str], None]] = field(default_factory=list)
    on_close: list[Callable[[], None]] = field(default_factory=list)
    _subscribers: dict[int, PredictionSink] = field(default_factory=dict)
    _next_subscriber: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _thread: threading.Thread | None = None
    _stop: threading.Event = field(default_factory=threading.Event)
    _stop_reason: str | None = None
    _control: BraceControl = field(default_factory=BraceControl)
    running_trial: int | None = None
    last_outcome: TrialOutcome | ExoOutcome | None = None

    # Subscribers -----------------------------------------------------------------------------
    def subscribe(self, sink: PredictionSink) -> int:
        with self._lock:
            key = self._next_subscriber
            self._next_subscriber += 1
            self._subscribers[key] = sink
            return key

    def unsubscribe(self, key: int) -> None:
        with self._lock:
            self._subscribers.pop(key, None)

    def _publish(self, prediction: Prediction) -> None:
        with self._lock:
            sinks = list(self._subscribers.values())
        for sink in sinks:
            sink(prediction)

    def _show(self, frame: LiveFrame | ExoFrame) -> None:
        for sink in self.frame_sinks:
            sink(frame)  # type: ignore[arg-type]  # a session's sinks take its layer's frames

    def _idle(self, message: str) -> None:
        for sink in self.idle_sinks:
            sink(message)

    # Trials ----------------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(
        self,
        trial_id: int,
        spec: TrialSpec | ExoTrialSpec,
        controller: Controller | None,
        on_done: Callable[[int, TrialOutcome], None] | Callable[[int, ExoOutcome], None],
    ) -> None:
        """Run the trial on a new thread; `on_done(trial_id, outcome)` runs on that thread at the end.

        An `ExoTrialSpec` runs the brace loop on the session's device; a `TrialSpec` the VR loop.
        """
        if self.busy:
            raise RuntimeBusy(f"session {self.session_id} is running trial {self.running_trial}")
        if isinstance(spec, ExoTrialSpec) and self.brace is None:
            raise ValueError(f"session {self.session_id} has no brace device for an exo trial")
        self._stop = threading.Event()
        self._stop_reason = None
        self._control = BraceControl()
        self.running_trial = trial_id

        if self.speed != 1.0:
            spec = replace(spec, speed=self.speed)

        # Frames (and the focal point) are built only when a viewer watches: ~10% of a tick otherwise.
        show = self._show if self.frame_sinks else None

        def run() -> TrialOutcome | ExoOutcome:
            if isinstance(spec, ExoTrialSpec):
                assert self.brace is not None
                return run_exo_trial(
                    spec,
                    source=self.source,
                    controller=controller,
                    brace=self.brace,
                    stop=self._stop,
                    recording_root=self.recording_root,
                    control=self._control,
                    on_frame=show,
                    on_prediction=self._publish,
                )
            return run_trial(
                spec,
                source=self.source,
                controller=controller,
                stop=self._stop,
                recording_root=self.recording_root,
                on_frame=show,
                on_prediction=self._publish,
            )

        def work() -> None:
            outcome = run()
            if self._stop_reason is not None and outcome.status == "aborted":
                outcome.reason = self._stop_reason
            self.last_outcome = outcome
            try:
                on_done(trial_id, outcome)  # type: ignore[arg-type]  # the outcome of the spec's loop
            finally:
                self.running_trial = None
                self._idle("trial finished" if outcome.status == "finished" else "trial stopped")

        self._thread = threading.Thread(
            target=work, name=f"session-{self.session_id}-trial-{trial_id}", daemon=True
        )
        self._thread.start()

    def stop(self, reason: str = "stopped by the experimenter", wait: float | None = 5.0) -> None:
        self._stop_reason = reason
        self._stop.set()
        if wait and self._thread is not None:
            self._thread.join(timeout=wait)

    def estop(self, who: str) -> None:
        """Stop the brace now, from any thread: zero velocity at once, and the running trial (if any)
        holds it, logs the stop and ends aborted."""
        self._control.estop(who, None if self.brace is None else self.brace.device)

    def found(self) -> int | None:
        """The experimenter's "found" button: the running exo trial's found count after this find, or
        None when no exo trial runs."""
        return self._control.found() if self.busy else None

    @property
    def found_count(self) -> int | None:
        """Symbols found in the running exo trial, else in the last one (None: no exo trial yet)."""
        running = self._control.found_count()
        if running is not None:
            return running
        return self.last_outcome.found if isinstance(self.last_outcome, ExoOutcome) else None

    @property
    def request_text(self) -> str | None:
        """The running exo trial's request ("green X"), for the experimenter to read aloud."""
        return self._control.request_text()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the running trial (if any) has ended and its outcome was handled."""
        if self._thread is not None:
            self._thread.join(timeout=timeout)
        return not self.busy

    def close(self) -> None:
        self.stop(reason="session runtime closed")
        self.source.close()
        if self.brace is not None:
            self.brace.close()
        for callback in self.on_close:
            callback()


class RuntimeManager:
    """All live session runtimes of this server process."""

    def __init__(self) -> None:
        self._runtimes: dict[int, SessionRuntime] = {}
        self._lock = threading.Lock()

    def get(self, session_id: int) -> SessionRuntime | None:
        with self._lock:
            return self._runtimes.get(session_id)

    def add(self, runtime: SessionRuntime) -> SessionRuntime:
        """Register a runtime, replacing (and closing) an idle one of the same session."""
        with self._lock:
            old = self._runtimes.get(runtime.session_id)
            if old is not None and old.busy:
                raise RuntimeBusy(f"session {runtime.session_id} is running trial {old.running_trial}")
            self._runtimes[runtime.session_id] = runtime
        if old is not None:
            old.close()
        return runtime

    def remove(self, session_id: int) -> None:
        with self._lock:
            runtime = self._runtimes.pop(session_id, None)
        if runtime is not None:
            runtime.close()

    def all(self) -> list[SessionRuntime]:
        with self._lock:
            return list(self._runtimes.values())

    def shutdown(self) -> None:
        for runtime in self.all():
            self.remove(runtime.session_id)
