"""One live VR trial: the paced loop source -> filter -> controller -> virtual head -> task -> frame.

At the task rate (90 Hz) each tick reads the newest gaze sample, smooths it, steps the controller at
its own rate (every k-th tick), rotates the virtual head (the participant's view) by the output,
steps the task engine with the combined gaze ray, records the row and publishes the frame and the
prediction. Familiarization runs the task without a controller; the view follows the source's head
if it has one. A stale source or a stop request ends the trial as aborted, with what was recorded.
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

from app.controllers.base import Controller
from app.gaze.filters import EmaFilter
from app.gaze.sources.base import GazeSample, GazeSource
from app.geometry import DEFAULT_EYE_OFFSETS, DEFAULT_HEAD_ORIGIN, focal_point, head_axes, normalize, unit_one
from app.runtime.frames import LiveFrame, Prediction
from app.runtime.pacing import Pacer
from app.runtime.recorder import TrialRecorder
from app.screening.rollout import advance
from app.tasks.run import make_task

TASK_HZ = 90.0
STRAIGHT_AHEAD = np.array([0.0, 0.0, 1.0])
STRAIGHT_AHEAD.setflags(write=False)  # handed out as a sample's eyes before the first sample
_ORIGIN = tuple(DEFAULT_HEAD_ORIGIN.tolist())
_OFFSETS = DEFAULT_EYE_OFFSETS.tolist()
_IDENTITY_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@runtime_checkable
class ClosedLoopSource(Protocol):
    """A source whose gaze depends on the live scene (the simulated participant)."""

    def observe(
        self, t: float, positions: np.ndarray, kinds: tuple[str, ...], head_forward: np.ndarray
    ) -> None:
        """Where the targets are (world) and the virtual head points at task time t (s since the start)."""
        ...


@dataclass(frozen=True)
class TrialSpec:
    task: str
    seed: int
    duration_s: float
    kind: str  # "familiarization" | "comparison"
    participant: str
    index: int  # trial index used in the recording's file names
    label: str | None = None
    controller_name: str | None = None  # shown to the experimenter unless blinded
    filter_alpha: float = 0.5  # EMA weight of a new gaze sample
    lost_after_s: float = 1.0  # no new gaze sample for this long aborts the trial
    # Wall-clock speed-up for simulated participants (task time still advances 1/90 s a tick).
    speed: float = 1.0


@dataclass
class TrialOutcome:
    status: str  # "finished" | "aborted"
    reason: str | None
    score: int
    total: int
    ticks: int
    missed: int
    recording: tuple[Path, Path] | None
    jitter_ms: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    latency_ms: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))


def gaze_in_world(
    head: np.ndarray, filtered: np.ndarray, valid: tuple[bool, bool]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Where the eyes are and look in the world, for the head forward (3,) and the filtered
    eye-in-head directions (2, 3).

    Eye positions are `DEFAULT_EYE_OFFSETS` in the head frame (`head_rotation(head)`, no roll) at
    `DEFAULT_HEAD_ORIGIN`; the gaze ray starts between them and runs along the sum of the open
    eyes' world directions (None when both are closed). Plain floats: this runs every tick, and
    the dozen small matrix products cost ~10x more in numpy.

    Returns:
        eye positions (2, 3), world eye directions (2, 3), gaze origin (3,), gaze direction (3,).
    """
    axes = head_axes(*head.tolist())
    right, up, f = _IDENTITY_AXES if axes is None else axes
    ox, oy, oz = _ORIGIN
    pos, world = [], []
    for (a, b, c), (x, y, z) in zip(_OFFSETS, filtered.tolist(), strict=True):
        pos.append(
            [
                right[0] * a + up[0] * b + f[0] * c + ox,
                right[1] * a + up[1] * b + f[1] * c + oy,
                right[2] * a + up[2] * b + f[2] * c + oz,
            ]
        )
        world.append(
            [
                right[0] * x + up[0] * y + f[0] * z,
                right[1] * x + up[1] * y + f[1] * z,
                right[2] * x + up[2] * y + f[2] * z,
            ]
        )
    (lx, ly, lz), (rx, ry, rz) = pos
    gaze_origin = np.array([(lx + rx) / 2, (ly + ry) / 2, (lz + rz) / 2])
    open_eyes = [world[e] for e in (0, 1) if valid[e]]
    gaze_dir = None
    if open_eyes:
        sx, sy, sz = open_eyes[0] if len(open_eyes) == 1 else [u + v for u, v in zip(*open_eyes, strict=True)]
        gaze_dir = np.array(unit_one(sx, sy, sz))
    return np.array(pos), np.array(world), gaze_origin, gaze_dir


def paced(hz: float, speed: float, stop: threading.Event) -> Pacer:
    """The pacer of a loop at `hz` task rate run `speed` times faster than real time.

    Sped-up simulations catch up on late ticks instead of skipping them: no person is waiting.
    """
    return Pacer(hz * speed, stop=stop, late_fraction=0.5 if speed == 1.0 else float("inf"))


def read_gaze(
    sample: GazeSample | None, ema: EmaFilter
) -> tuple[np.ndarray, np.ndarray, tuple[bool, bool], np.ndarray]:
    """A tick's gaze: the sample's raw eye-in-head directions (3,) each, their validity and the
    filtered pair (2, 3); straight ahead with closed eyes before the first sample."""
    if sample is None:
        return STRAIGHT_AHEAD, STRAIGHT_AHEAD, (False, False), np.tile(STRAIGHT_AHEAD, (2, 1))
    return sample.eye_left, sample.eye_right, (sample.valid_left, sample.valid_right), ema(sample)


def run_trial(
    spec: TrialSpec,
    *,
    source: GazeSource,
    controller: Controller | None,
    stop: threading.Event,
    recording_root: Path,
    on_frame: Callable[[LiveFrame], None] | None = None,
    on_prediction: Callable[[Prediction], None] = lambda _p: None,
    clock: Callable[[], float] = time.monotonic,
) -> TrialOutcome:
    """Run one trial to its end (or abort) and return its score; blocks for the trial's duration."""
    task = make_task(spec.task, spec.seed)
    n_ticks = int(round(spec.duration_s * TASK_HZ))
    dt = 1.0 / TASK_HZ
    every = 1
    if controller is not None:
        every = max(1, int(round(TASK_HZ / controller.hz)))
        controller.reset(1)
    ema = EmaFilter(spec.filter_alpha)
    recorder = TrialRecorder(
        task=spec.task,
        participant=spec.participant,
        index=spec.index,
        capacity=n_ticks,
        cubes=len(task.kinds),
    )
    pacer = paced(TASK_HZ, spec.speed, stop)
    head = STRAIGHT_AHEAD.copy()
    origin = DEFAULT_HEAD_ORIGIN
    obs = np.zeros((1, 9))
    latencies: list[float] = []
    status, reason = "finished", None
    closed_loop = isinstance(source, ClosedLoopSource)  # a runtime Protocol check: slow, so once
    if closed_loop:
        source.begin(spec.seed)
    start = clock()
    last_new, last_t = start, None
    try:
        for tick in pacer.ticks(n_ticks):
            now = clock()
            t = tick * dt
            if closed_loop:
                source.observe(t, task.positions, task.kinds, head)  # task time, also when sped up
            sample = source.latest()
            if sample is not None and sample.t != last_t:
                last_new, last_t = now, sample.t
            if now - last_new > spec.lost_after_s:
                status, reason = "aborted", f"gaze source lost: no sample for {now - last_new:.2f} s"
                break
            eye_left, eye_right, valid, filtered = read_gaze(sample, ema)
            if controller is not None:
                if tick % every == 0:
                    obs[0, :6] = filtered.reshape(6)
                    obs[0, 6:] = head
                    delta = controller.step(obs)[0]
                    if not all(math.isfinite(x) for x in delta.tolist()):
                        delta = np.zeros(2)  # a broken output never moves the view
                    head = normalize(advance(head[None], delta[None])[0])
                    on_prediction(
                        Prediction(
                            t=t, gaze=filtered, delta=delta, angular_velocity=delta * controller.hz, head=head
                        )
                    )
            elif sample is not None and sample.head is not None:
                head = sample.head  # familiarization: the view follows the tracked head
            eye_pos, world, gaze_origin, gaze_dir = gaze_in_world(head, filtered, valid)
            task.step(dt, gaze_origin, gaze_dir)
            recorder.add(t, eye_left, eye_right, valid, head, task.positions)
            if on_frame is not None:  # frames (and the focal point) only when someone watches
                focal = None
                if valid[0] and valid[1]:
                    point, ok = focal_point(eye_pos[0], world[0], eye_pos[1], world[1])
                    focal = point if bool(ok) else None
                on_frame(
                    LiveFrame(
                        task=task.state(),
                        head_position=origin,
                        head_forward=head,
                        gaze_left=world[0] if valid[0] else None,
                        gaze_right=world[1] if valid[1] else None,
                        eye_positions=eye_pos,
                        focal_point=focal,
                        time_left=spec.duration_s - t - dt,
                        label=spec.label,
                        controller=spec.controller_name,
                        kind=spec.kind,
                        sample_time=None if sample is None else sample.t,
                        skippable=tick < n_ticks - 1,
                    )
                )
            if sample is not None:
                latencies.append((clock() - sample.t) * 1000.0)
        if stop.is_set() and status == "finished":
            status, reason = "aborted", "stopped by the experimenter"
    except Exception as exc:  # noqa: BLE001 - any failure aborts the trial but keeps its rows
        status, reason = "aborted", f"runtime error: {exc!r}"
    finally:
        recording = recorder.write(recording_root)
    return TrialOutcome(
        status=status,
        reason=reason,
        score=task.score,
        total=task.total,
        ticks=recorder.n,
        missed=pacer.missed,
        recording=recording,
        jitter_ms=pacer.jitter_ms(),
        latency_ms=np.asarray(latencies),
    )
