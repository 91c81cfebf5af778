"""The 50 Hz brace loop with the real envelope, watchdog, IK, simulated brace (with lag) and FK network.

Time is the loop's task time throughout: the simulated brace and the scripted gaze run on a
`TaskClock` the loop advances, and the loop's own clock reads it too, so the trials run sped up and
every timing below is exact in task time.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.brace.envelope import angular_speed
from app.brace.fk_net import FkNet
from app.brace.kinematics import BraceGeometry, forward, head_matrix, load_geometry
from app.brace.simulated import SimulatedBrace
from app.controllers.registry import load
from app.gaze.sources.base import GazeSample
from app.gaze.sources.simulated_wall import SimulatedWallSearcher
from app.runtime.exo_loop import (
    EXO_HZ,
    Brace,
    BraceControl,
    ExoOutcome,
    ExoTrialSpec,
    TaskClock,
    run_exo_trial,
)
from app.runtime.exo_recorder import read_exo_recording
from app.runtime.frames import ExoFrame
from app.runtime.manager import SessionRuntime
from tests.utils.exo import LIMITS, assert_within_limits

DT = 1.0 / EXO_HZ


@pytest.fixture(scope="module")
def geometry() -> BraceGeometry:
    return load_geometry()


@pytest.fixture(scope="module")
def fk() -> FkNet:
    return FkNet.load()


def _brace(geometry: BraceGeometry, fk: FkNet, **device: object) -> tuple[Brace, SimulatedBrace]:
    clock = TaskClock()
    sim = SimulatedBrace(geometry, clock=clock, **device)  # type: ignore[arg-type]
    sim.connect()
    return Brace(device=sim, geometry=geometry, fk=fk, clock=clock), sim


class ScriptedGaze:
    """Fresh samples on the task clock, both eyes `direction`, until `stall_at` (task s): then the
    last sample stays (a tracker that stopped sending)."""

    def __init__(self, clock: TaskClock, direction: np.ndarray, stall_at: float = math.inf) -> None:
        self.clock, self.stall_at = clock, stall_at
        self.direction = direction / np.linalg.norm(direction)
        self._last: GazeSample | None = None

    def latest(self) -> GazeSample | None:
        if self.clock.now < self.stall_at or self._last is None:
            self._last = GazeSample(self.clock.now, self.direction, self.direction)
        return self._last

    def close(self) -> None:
        pass


class Scripted:
    """A controller replaying (Δpitch, Δyaw) per step from a list (its last value held)."""

    name, hz, stateful = "scripted", 50.0, False

    def __init__(self, outputs: list[tuple[float, float]]) -> None:
        self.outputs = outputs
        self.i = 0

    def reset(self, batch: int) -> None:
        self.i = 0

    def step(self, obs: np.ndarray) -> np.ndarray:
        out = self.outputs[min(self.i, len(self.outputs) - 1)]
        self.i += 1
        return np.array([out], dtype=np.float64)


def _run(
    brace: Brace,
    source: object,
    controller: object,
    tmp_path: Path,
    *,
    duration_s: float = 4.0,
    dwell_s: float | None = None,
    control: BraceControl | None = None,
    on_tick=None,  # type: ignore[no-untyped-def]
) -> tuple[ExoOutcome, list[ExoFrame], list[np.ndarray]]:
    """Run a sped-up trial; returns the outcome, every frame, and the device's velocity each tick."""
    frames: list[ExoFrame] = []
    velocities: list[np.ndarray] = []
    device = brace.device
    assert isinstance(device, SimulatedBrace) and brace.clock is not None

    def on_frame(frame: ExoFrame) -> None:
        frames.append(frame)
        velocities.append(device.read_velocities())
        if on_tick is not None:
            on_tick(len(frames) - 1)

    spec = ExoTrialSpec(
        seed=3,
        duration_s=duration_s,
        kind="comparison",
        participant="E1",
        index=0,
        dwell_s=dwell_s,
        speed=1e4,
    )
    outcome = run_exo_trial(
        spec,
        source=source,  # type: ignore[arg-type]
        controller=controller,  # type: ignore[arg-type]
        brace=brace,
        stop=threading.Event(),
        recording_root=tmp_path,
        control=control,
        on_frame=on_frame,
        clock=brace.clock,
    )
    return outcome, frames, velocities


def _stopped_at(outcome: ExoOutcome, kind: str) -> float:
    (event,) = [e for e in outcome.safety_events if e.kind == kind]
    return event.t


def _assert_stops(
    outcome: ExoOutcome, frames: list[ExoFrame], velocities: list[np.ndarray], kind: str, sim: SimulatedBrace
) -> float:
    """The stop: zero commanded from the tick of the event, the actuators at rest soon after, the
    trial aborted with its rows written. Returns the time from the event to zero velocity (s)."""
    assert outcome.status == "aborted"
    t_stop = _stopped_at(outcome, kind)
    stop_tick = int(round(t_stop / DT))
    # Read at the stop tick, before it acts (an e-stop pressed between ticks acts a tick earlier).
    moving = float(np.abs(velocities[stop_tick - 1 : stop_tick + 1]).max())
    assert moving > 0.05, "the brace was moving when it was stopped"
    rec = read_exo_recording(outcome.recording)  # type: ignore[arg-type]
    assert len(rec) == outcome.ticks == len(frames)
    assert np.all(rec["qdot"][stop_tick:] == 0.0) and np.all(rec["command"][stop_tick:] == 0.0)
    assert np.all(rec["stopped"][stop_tick:] == 1.0) and not rec["stopped"][:stop_tick].any()
    assert all(f.stopped for f in frames[stop_tick:])
    at_rest = next(i for i in range(stop_tick, len(velocities)) if not velocities[i].any())
    to_rest = (at_rest - stop_tick) * DT
    # The drives' own deceleration (first-order lag to static friction), plus one tick of sampling.
    assert to_rest <= sim.time_to_rest(moving) + DT + 1e-9
    assert all(not v.any() for v in velocities[at_rest:])  # and it stays still
    return to_rest


def test_a_simulated_participant_drives_the_brace_finds_symbols_and_is_recorded(
    geometry, fk, tmp_path
) -> None:  # type: ignore[no-untyped-def]
    brace, _sim = _brace(geometry, fk)
    predictions = []
    spec = ExoTrialSpec(
        seed=11, duration_s=30.0, kind="comparison", participant="E2", index=0, dwell_s=0.5, speed=1e4
    )
    frames: list[ExoFrame] = []
    outcome = run_exo_trial(
        spec,
        source=SimulatedWallSearcher(seed=2),
        controller=load("vector"),
        brace=brace,
        stop=threading.Event(),
        recording_root=tmp_path,
        on_frame=frames.append,
        on_prediction=predictions.append,
    )
    assert outcome.status == "finished", outcome.reason
    assert outcome.ticks == 1500 and outcome.missed == 0 and len(frames) == 1500
    assert outcome.found >= 3 and outcome.scored_by == "dwell"  # the searcher finds symbols with its gaze
    assert outcome.found == frames[-1].wall.found and outcome.requests == outcome.found + 1
    rec = read_exo_recording(outcome.recording)  # type: ignore[arg-type]
    assert len(rec) == 1500
    np.testing.assert_allclose(rec["pose"][-1], frames[-1].pose, atol=1e-6)
    assert np.ptp(rec["pose"][:, 1]) > math.radians(10)  # the controller turned the head
    true = forward(geometry, rec["actuators"], guess=rec["pose"])
    assert_within_limits(rec["pose"], true)
    # The learned FK agrees with the exact solve along the whole trajectory.
    assert np.degrees(np.abs(true - rec["pose"])).max() < 0.5
    assert len(predictions) == 1500 and np.allclose(predictions[-1].head, frames[-1].head_forward)
    assert {e.kind for e in outcome.safety_events} <= {
        "limit_slide",
        "outside_limits",
        "roll_hold",
        "speed_limited",
    }


def test_stale_gaze_stops_the_brace(geometry, fk, tmp_path) -> None:  # type: ignore[no-untyped-def]
    brace, sim = _brace(geometry, fk)
    assert brace.clock is not None
    source = ScriptedGaze(brace.clock, np.array([0.5, 0.0, 1.0]), stall_at=1.0)  # quadrant: turn right
    outcome, frames, velocities = _run(brace, source, load("quadrant"), tmp_path)
    t_stop = _stopped_at(outcome, "stale_gaze")
    last_fresh = max(f.sample_time for f in frames if f.sample_time is not None)
    assert last_fresh == pytest.approx(0.98)
    # Stale once older than 100 ms, seen within a tick.
    assert last_fresh + 0.1 - 1e-9 <= t_stop <= last_fresh + 0.1 + DT + 1e-9
    assert (outcome.reason or "").startswith("brace stopped by the watchdog (stale_gaze): gaze ")
    to_rest = _assert_stops(outcome, frames, velocities, "stale_gaze", sim)
    assert to_rest < 0.25


def test_a_non_finite_controller_output_stops_the_brace(geometry, fk, tmp_path) -> None:  # type: ignore[no-untyped-def]
    brace, sim = _brace(geometry, fk)
    assert brace.clock is not None
    controller = Scripted([(0.0, 0.004)] * 60 + [(math.nan, 0.004)])  # 0.2 rad/s right, then NaN
    outcome, frames, velocities = _run(
        brace, ScriptedGaze(brace.clock, np.array([0.0, 0, 1])), controller, tmp_path
    )
    assert _stopped_at(outcome, "non_finite") == pytest.approx(60 * DT)  # the very tick of the NaN
    assert (outcome.reason or "").startswith("brace stopped by the watchdog (non_finite)")
    assert _assert_stops(outcome, frames, velocities, "non_finite", sim) < 0.25


def test_a_device_fault_stops_the_brace(geometry, fk, tmp_path) -> None:  # type: ignore[no-untyped-def]
    brace, sim = _brace(geometry, fk)
    assert brace.clock is not None
    sim.inject_fault("encoder 2 lost", at=1.01)
    controller = Scripted([(0.0, -0.004)])  # 0.2 rad/s to the left
    outcome, frames, velocities = _run(
        brace, ScriptedGaze(brace.clock, np.array([0.0, 0, 1])), controller, tmp_path
    )
    t_stop = _stopped_at(outcome, "device_fault")
    assert 1.01 <= t_stop <= 1.01 + DT
    assert outcome.reason == "brace stopped by the watchdog (device_fault): device fault: encoder 2 lost"
    assert _assert_stops(outcome, frames, velocities, "device_fault", sim) < 0.25


def test_the_emergency_stop_stops_the_brace(geometry, fk, tmp_path) -> None:  # type: ignore[no-untyped-def]
    brace, sim = _brace(geometry, fk)
    assert brace.clock is not None
    control = BraceControl()

    def press(tick: int) -> None:
        if tick == 40:
            control.estop("alice", brace.device)  # as the API thread would, between two ticks

    outcome, frames, velocities = _run(
        brace,
        ScriptedGaze(brace.clock, np.array([0.0, 0, 1])),
        Scripted([(0.0, 0.004)]),
        tmp_path,
        control=control,
        on_tick=press,
    )
    assert _stopped_at(outcome, "estop") == pytest.approx(41 * DT)
    assert outcome.reason == "emergency stop: emergency stop by alice"
    assert _assert_stops(outcome, frames, velocities, "estop", sim) < 0.25
    # The press itself zeroed the command: the tick after it already decelerates.
    assert np.abs(velocities[41]).max() < np.abs(velocities[40]).max()


def test_the_runtime_estop_from_another_thread_stops_a_real_time_trial(geometry, fk, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Wall-clock path: SessionRuntime at 50 Hz, the e-stop pressed from the test's thread."""
    brace, sim = _brace(geometry, fk)
    runtime = SessionRuntime(
        session_id=1, source=SimulatedWallSearcher(seed=1), recording_root=tmp_path, brace=brace
    )
    done: list[ExoOutcome] = []
    spec = ExoTrialSpec(seed=1, duration_s=10.0, kind="comparison", participant="E3", index=0, dwell_s=0.5)
    assert runtime.found() is None  # no trial runs
    runtime.start(1, spec, load("quadrant"), lambda _id, o: done.append(o))
    time.sleep(1.0)
    pressed = time.monotonic()
    runtime.estop("bob")
    assert runtime.wait(timeout=5.0)
    ended = time.monotonic()
    (outcome,) = done
    assert outcome.status == "aborted" and outcome.reason == "emergency stop: emergency stop by bob"
    assert ended - pressed < 0.5 + 1.5  # the hold (stop_hold_s) plus a tolerant margin for this machine
    rec = read_exo_recording(outcome.recording)  # type: ignore[arg-type]
    stop_tick = int(np.argmax(rec["stopped"]))
    assert rec["stopped"][stop_tick] and np.all(rec["qdot"][stop_tick:] == 0.0)
    assert [e.kind for e in outcome.safety_events if e.kind == "estop"] == ["estop"]
    assert not sim.read_velocities().any()  # at rest by the trial's end (the hold outlasts the stop)
    runtime.close()


def test_the_experimenters_button_counts_finds(geometry, fk, tmp_path) -> None:  # type: ignore[no-untyped-def]
    brace, _sim = _brace(geometry, fk)
    assert brace.clock is not None
    control = BraceControl()
    counts: list[int | None] = []
    presses = {10, 50, 51, 120}

    def press(tick: int) -> None:
        if tick in presses:
            counts.append(control.found())

    outcome, frames, _v = _run(
        brace,
        ScriptedGaze(brace.clock, np.array([0.0, 0, 1])),
        None,
        tmp_path,
        duration_s=3.0,
        control=control,
        on_tick=press,
    )
    assert outcome.status == "finished" and outcome.scored_by == "button"
    assert counts == [1, 2, 3, 4] and outcome.found == 4 and outcome.requests == 5
    assert control.found() is None  # the trial is over: nothing to count
    requests = [f.wall.request for f in frames]
    assert len(set(requests)) == 5  # a new request after every find
    # Familiarization-style (no controller): the brace holds still.
    rec = read_exo_recording(outcome.recording)  # type: ignore[arg-type]
    assert np.degrees(np.ptp(rec["pose"][:, :2], axis=0)).max() < 0.01


# ------------------------------------------------------------------------------ property test
# Controller outputs per step, radians per 1/50 s step: plain values, huge ones, infinities and NaN,
# held for bursts of steps (a stall is a held zero, limit-hugging a held push outward).
_value = st.one_of(
    st.floats(-0.05, 0.05),
    st.sampled_from([0.0, 0.02, -0.02, 0.1, -0.1, 1e3, -1e3, 1e300, math.inf, -math.inf, math.nan]),
)
_segments = st.lists(st.tuples(_value, _value, st.integers(1, 60)), min_size=1, max_size=12)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(segments=_segments, lag=st.sampled_from([0.0, 0.03, 0.08]))
def test_no_controller_output_drives_the_brace_outside_its_limits_or_too_fast(
    geometry, fk, tmp_path, segments, lag
) -> None:  # type: ignore[no-untyped-def]
    """The whole loop (envelope, IK, simulated brace with lag, FK network) under adversarial outputs.

    25 sequences of up to 12 bursts (up to 150 ticks each, 3 s) at three device lags. Checked: every
    command sent within speed_max at the measured pose; the measured and the true pose (the exact
    FK of the recorded actuators) inside the limits (roll within its hold's tolerance,
    tests/utils/exo.py); the true angular speed between ticks at most speed_max (the loop commands
    2% under it: the FK network's error and the lagged device's blend of commands add ~0.1%).
    """
    outputs = [(p, y) for p, y, n in segments for _ in range(n)]
    brace, _sim = _brace(geometry, fk, lag_s=lag)
    assert brace.clock is not None
    outcome, _frames, _v = _run(
        brace, ScriptedGaze(brace.clock, np.array([0.0, 0, 1])), Scripted(outputs), tmp_path, duration_s=3.0
    )
    rec = read_exo_recording(outcome.recording)  # type: ignore[arg-type]
    for pose, rates in zip(rec["pose"], rec["command"], strict=True):
        assert angular_speed(pose, rates) <= LIMITS.speed_max + 1e-9
    true = forward(geometry, rec["actuators"], guess=rec["pose"])
    assert_within_limits(rec["pose"], true)
    r = head_matrix(true)
    cos = (np.einsum("nij,nij->n", r[:-1], r[1:]) - 1.0) / 2.0
    speed = np.arccos(np.clip(cos, -1.0, 1.0)) / DT
    assert speed.max() <= LIMITS.speed_max, speed.max()
    if any(not (math.isfinite(p) and math.isfinite(y)) for p, y in outputs[: outcome.ticks]):
        assert outcome.status == "aborted" and "non_finite" in (outcome.reason or "")
