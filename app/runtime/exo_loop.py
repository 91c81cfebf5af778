"""One live exo trial: the 50 Hz brace loop gaze -> filter -> controller -> envelope -> brace -> task.

Each tick reads the actuators and estimates the head pose with the learned forward model (the
paper's), reads the newest gaze sample and smooths it (EMA, factor 0.1 as the paper), steps the
symbol wall with the gaze ray from that pose, steps the controller at its own rate on the eyes and
the measured head, turns its (Δpitch, Δyaw) into head angle rates, passes them through the safety
envelope, maps them to actuator velocities through the inverse kinematics and commands the device;
then it publishes the frame, the prediction, the brace stream sample and the recording row. The pose
is read first, so the envelope limits from where the head is now, not from a tick ago.

The watchdog stops the brace on stale gaze (> 100 ms), a non-finite controller output or a device
fault; the experimenter's emergency stop does the same. A stop is latched: from then on only zero
velocities reach the device, for `stop_hold_s`, and the trial ends as aborted with the reason (its
replacement is queued by the study flow). Every intervention is a `SafetyEvent` in the outcome.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from app.brace.device import BraceDevice
from app.brace.envelope import SafetyEnvelope, SafetyEvent
from app.brace.fk_net import FkNet
from app.brace.kinematics import BraceGeometry, head_forward, inverse
from app.brace.limits import Limits
from app.brace.stream import BraceOutlet
from app.brace.watchdog import Watchdog
from app.controllers.base import Controller
from app.gaze.filters import EmaFilter
from app.gaze.sources.base import GazeSource
from app.geometry import DEFAULT_HEAD_ORIGIN
from app.runtime.exo_recorder import ExoRecorder
from app.runtime.frames import ExoFrame, Prediction
from app.runtime.trial_loop import gaze_in_world, paced, read_gaze
from app.tasks.symbol_wall import SymbolWall, WallLayout

EXO_HZ = 50.0
# Worst seen over 2000 adversarial sequences (tests/runtime/test_exo_loop.py run long): the measured
# pose 0.08° past a limit it slides along, the FK network's error 0.16° at most (its model card), the
# true speed 0.1% over the commanded one. The margins cover them with room to spare.
CONTROL_MARGIN_DEG = 0.5
SPEED_MARGIN = 0.02
SIMULATED_DWELL_S = 0.5  # a simulated participant's "found": the gaze rests this long on the request
ZERO3 = np.zeros(3)
ZERO3.setflags(write=False)


@runtime_checkable
class WallSearcher(Protocol):
    """A source whose gaze depends on the live wall and head (the simulated wall searcher)."""

    def begin(self, seed: int) -> None: ...

    def observe_wall(self, t: float, layout: WallLayout, request: int, head_forward: np.ndarray) -> None:
        """The wall, the current request and the head's forward (world) at task time t."""
        ...


@dataclass(frozen=True)
class ExoTrialSpec:
    seed: int  # the wall's arrangement and request order
    duration_s: float
    kind: str  # "familiarization" | "comparison"
    participant: str
    index: int  # trial index used in the recording's file name
    label: str | None = None
    controller_name: str | None = None  # shown to the experimenter unless blinded
    filter_alpha: float = 0.1  # EMA weight of a new gaze sample (the paper's factor at the exo loop)
    # A find by gaze dwell (simulated participants); None: only the experimenter's button counts.
    dwell_s: float | None = None
    stop_hold_s: float = 0.5  # zero velocity is commanded this long after a stop, then the trial ends
    # Wall-clock speed-up for simulated participants (task time still advances 1/50 s a tick).
    speed: float = 1.0


@dataclass
class ExoOutcome:
    status: str  # "finished" | "aborted"
    reason: str | None
    found: int  # symbols found: the score
    requests: int  # requests shown (the current one included)
    symbols: int  # symbols on the wall (the most that can be found)
    scored_by: str  # "dwell" (simulated) | "button" (the experimenter's)
    ticks: int
    missed: int
    recording: Path | None
    safety_events: list[SafetyEvent] = field(default_factory=list)
    jitter_ms: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    latency_ms: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))  # gaze -> command

    @property
    def score(self) -> int:
        return self.found


class TaskClock:
    """The time a simulated brace integrates to: the loop sets it to task time every tick, so the
    simulated brace moves as in real time whatever the speed-up (a real device ignores it)."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@dataclass
class Brace:
    """A session's brace: the connected device, the models the loop drives it with, its stream."""

    device: BraceDevice
    geometry: BraceGeometry
    fk: FkNet  # the learned forward model that estimates the pose from the actuators
    limits: Limits = field(default_factory=Limits)
    clock: TaskClock | None = None  # a simulated device's clock, advanced to task time by the loop
    outlet: BraceOutlet | None = None

    def close(self) -> None:
        self.device.stop()
        self.device.close()
        if self.outlet is not None:
            self.outlet.close()


class BraceControl:
    """What the API thread may do to a running exo trial: press the emergency stop or count a find.

    `lock` serializes every device call of the loop with `estop`, so no velocity command but zero
    reaches the device once the stop was pressed, not even one already being computed.
    """

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.estop_by: str | None = None
        self.wall: SymbolWall | None = None  # set by the loop while its trial runs

    def estop(self, who: str, device: BraceDevice | None) -> None:
        with self.lock:
            if self.estop_by is None:
                self.estop_by = who
            if device is not None:
                device.stop()

    def found_count(self) -> int | None:
        """The running trial's found count (None: no trial runs)."""
        wall = self.wall
        return None if wall is None else wall.state().found

    def request_text(self) -> str | None:
        """What the running trial asks for, for the experimenter to read aloud (None: no trial runs)."""
        wall = self.wall
        return None if wall is None else wall.state().request_text

    def found(self) -> int | None:
        """Count a find in the running trial; the found count after it (None: no trial runs)."""
        wall = self.wall
        if wall is None:
            return None
        wall.found()
        return wall.state().found


def _finite(values: list[float]) -> bool:
    return all(math.isfinite(v) for v in values)


def run_exo_trial(
    spec: ExoTrialSpec,
    *,
    source: GazeSource,
    controller: Controller | None,
    brace: Brace,
    stop: threading.Event,
    recording_root: Path,
    control: BraceControl | None = None,
    on_frame: Callable[[ExoFrame], None] | None = None,
    on_prediction: Callable[[Prediction], None] = lambda _p: None,
    clock: Callable[[], float] = time.monotonic,
) -> ExoOutcome:
    """Run one exo trial to its end (or a stop) on a connected brace; blocks for the trial's duration.

    Args:
        control: the e-stop and found button the API thread presses (a fresh one if None).
        clock: the local monotonic clock of the gaze samples' stamps and the LSL stream's.
    """
    control = control or BraceControl()
    device, fk = brace.device, brace.fk
    n_ticks = int(round(spec.duration_s * EXO_HZ))
    dt = 1.0 / EXO_HZ
    wall = SymbolWall(spec.seed, dwell_s=spec.dwell_s)
    every, hz = 1, 0.0
    if controller is not None:
        every, hz = max(1, int(round(EXO_HZ / controller.hz))), controller.hz
        controller.reset(1)
    ema = EmaFilter(spec.filter_alpha)
    # The envelope's look-ahead covers the device's lag (its time constant), so a lagging brace stays inside.
    # The loop controls the measured (FK-network) pose to limits inset by CONTROL_MARGIN_DEG, so the
    # true pose stays inside the brace's own limits despite the network's error and the creep.
    limits = brace.limits.inset(math.radians(CONTROL_MARGIN_DEG), SPEED_MARGIN)
    envelope = SafetyEnvelope(limits, lookahead_s=max(0.1, float(getattr(device, "lag_s", 0.0))))
    bounds, horizon = limits.as_bounds(), max(dt, envelope.lookahead_s)
    watchdog = Watchdog()
    recorder = ExoRecorder(participant=spec.participant, index=spec.index, capacity=n_ticks)
    pacer = paced(EXO_HZ, spec.speed, stop)
    searcher = source if isinstance(source, WallSearcher) else None  # a runtime Protocol check: once
    if searcher is not None:
        searcher.begin(spec.seed)
    t_base = brace.clock.now if brace.clock is not None else 0.0
    # Actuator velocities are mapped at the pose where the device, lagging by lag_s, will execute
    # them: pose + lag * (the head's rate, modelled as the device's lag of the rates sent), not at
    # the pose now. Mapped at the pose now, the lagged device runs through poses the mapping did not
    # assume, and the 3-RRS mechanism's Jacobian changes fast enough that the head turned 2% faster
    # than the envelope allowed and rolled 0.3° (30 ms lag, 1 rad/s reversals); mapped ahead, 0.01%
    # and 0.01°. (Ahead by the rates sent rather than their lag overshot limits it slid along.)
    lag = float(getattr(device, "lag_s", 0.0))  # a device that declares no lag: mapped at the pose
    follow = 1.0 - math.exp(-dt / lag) if lag > 0 else 1.0  # one tick of that lag
    moving = np.zeros(3)  # the modelled head rate; the brace is at rest when a trial starts
    to_qdot = np.array([1.0, -1.0]) / dt  # (IK(ahead + rates dt) - IK(ahead)) / dt
    events: list[SafetyEvent] = []
    latencies: list[float] = []
    obs = np.zeros((1, 9))
    desired = np.zeros(3)
    delta = np.zeros(2)
    controller_ok = True
    stop_event: SafetyEvent | None = None
    estop_logged = False
    stopped_at = 0.0
    status, reason = "finished", None
    control.wall = wall
    try:
        for tick in pacer.ticks(n_ticks):
            t = tick * dt
            if brace.clock is not None:
                brace.clock.now = t_base + t
            # The pose is read first, so the envelope limits from where the head is now.
            with control.lock:
                q = device.read_actuators()
                fault = device.fault
            pose = fk.predict(q)
            head = head_forward(pose)
            if searcher is not None:
                searcher.observe_wall(t, wall.layout, wall.request, head)  # task time, also when sped up
            sample = source.latest()
            now = clock()  # after the read: a sample is never younger than the tick's time
            eye_left, eye_right, valid, filtered = read_gaze(sample, ema)
            _eyes, _world, gaze_origin, gaze_dir = gaze_in_world(head, filtered, valid)
            wall.step(dt, gaze_origin, gaze_dir)
            stepped = False
            if controller is not None and tick % every == 0:
                obs[0, :6] = filtered.reshape(6)
                obs[0, 6:] = head
                delta = controller.step(obs)[0]
                # Pitch up is flexion's opposite; rotation is yaw exactly (app/brace/kinematics.py).
                desired = np.array([-delta[0] * hz, delta[1] * hz, 0.0])
                controller_ok, stepped = _finite(delta.tolist()), True
            asked = desired if controller_ok else ZERO3  # held between controller steps
            rates = envelope.limit(t, pose, _back_inside(pose, asked, bounds, horizon), dt)
            ahead = pose + moving * lag
            qdot = to_qdot @ inverse(brace.geometry, np.stack([ahead + rates * dt, ahead]))
            # A non-finite mapping (a pose the IK cannot reach) stops the brace like a broken controller.
            ok = controller_ok and _finite(qdot.tolist())
            # Gaze matters only while a controller drives the brace; its age is the sample's on the
            # local clock (None before the first sample: stale 100 ms into the trial). A simulated
            # searcher computes its sample in this tick: fresh by construction, also when a sped-up
            # run's process is held up by the machine.
            if controller is None or searcher is not None:
                gaze_t: float | None = t
            else:
                gaze_t = None if sample is None else t - (now - sample.t)
            tick_events = envelope.drain_events()
            with control.lock:
                tripped = watchdog.check(t, gaze_t, ok, fault)
                if tripped is not None:
                    tick_events.append(tripped)
                if control.estop_by is not None and not estop_logged:
                    tick_events.append(watchdog.estop(t, control.estop_by))
                    estop_logged = True
                if watchdog.stopped:
                    if stop_event is None:
                        device.stop()
                        stop_event, stopped_at = tick_events[-1], t
                    rates = qdot = ZERO3
                device.command_velocities(qdot)
                sent = clock()
            moving = moving + (rates - moving) * follow  # the lagged device's head rate, modelled
            state = wall.state()
            events += tick_events
            stopped = watchdog.stopped
            if stepped and controller_ok:
                on_prediction(
                    Prediction(t=t, gaze=filtered, delta=delta, angular_velocity=delta * hz, head=head)
                )
            if brace.outlet is not None:
                brace.outlet.push(now, pose, q, rates, qdot, stopped)
            recorder.add(
                t=t,
                sample_t=math.nan if sample is None else sample.t,
                eye_left=eye_left,
                eye_right=eye_right,
                valid=valid,
                head=head,
                pose=pose,
                actuators=q,
                desired=desired,
                command=rates,
                qdot=qdot,
                stopped=stopped,
                request=state.request,
                looked_at=state.looked_at,
                found=state.found,
            )
            if on_frame is not None:
                on_frame(
                    ExoFrame(
                        t=t,
                        time_left=spec.duration_s - t - dt,
                        pose=pose,
                        actuators=q,
                        command=rates,
                        head_position=DEFAULT_HEAD_ORIGIN,
                        head_forward=head,
                        gaze_origin=gaze_origin,
                        gaze_dir=gaze_dir,
                        wall=state,
                        label=spec.label,
                        controller=spec.controller_name,
                        kind=spec.kind,
                        stopped=stopped,
                        events=tuple(tick_events),
                        sample_time=None if sample is None else sample.t,
                        layout=wall.layout,
                    )
                )
            if sample is not None and not stopped:
                latencies.append((sent - sample.t) * 1000.0)
            if stop_event is not None and t - stopped_at >= spec.stop_hold_s - 1e-9:
                break
        if stop_event is not None:
            status, reason = "aborted", _stop_reason(stop_event)
        elif stop.is_set():
            status, reason = "aborted", "stopped by the experimenter"
    except Exception as exc:  # noqa: BLE001 - any failure stops the brace, aborts, keeps the rows
        status, reason = "aborted", f"runtime error: {exc!r}"
    finally:
        control.wall = None
        with control.lock:
            device.stop()  # the brace never keeps moving after its loop
        recording = recorder.write(recording_root)
    state = wall.state()
    return ExoOutcome(
        status=status,
        reason=reason,
        found=state.found,
        requests=state.total,
        symbols=len(wall.layout.shapes),
        scored_by="button" if spec.dwell_s is None else "dwell",
        ticks=recorder.n,
        missed=pacer.missed,
        recording=recording,
        safety_events=events,
        jitter_ms=pacer.jitter_ms(),
        latency_ms=np.asarray(latencies),
    )


def _back_inside(
    pose: np.ndarray, rates: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], horizon: float
) -> np.ndarray:
    """`rates` (3,), but a flexion or rotation beyond its bound moves back to it within `horizon`.

    The rates the envelope passes are mapped to actuator velocities open loop, so nothing holds the
    measured pose itself: sliding along one limit while moving on the other axis, it creeps past the
    limit, because the FK network's error changes along the way (~0.25°/s at 0.2 rad/s) and a
    lagging device executes the commands only nearly. The envelope stops outward motion but makes
    none inward; here the outward part of the command on that axis is replaced by a return, so the
    creep stays within what it adds over the horizon. Roll is the envelope's (it holds roll itself).
    """
    lower, upper = bounds
    out = rates.copy()
    for axis in (0, 1):
        if pose[axis] < lower[axis]:
            out[axis] = max(out[axis], (lower[axis] - pose[axis]) / horizon)
        elif pose[axis] > upper[axis]:
            out[axis] = min(out[axis], (upper[axis] - pose[axis]) / horizon)
    return out


def _stop_reason(event: SafetyEvent) -> str:
    if event.kind == "estop":
        return f"emergency stop: {event.detail}"
    return f"brace stopped by the watchdog ({event.kind}): {event.detail}"
