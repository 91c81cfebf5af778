"""Build a task by its canonical name, and run one open-loop against a gaze sequence (batch scoring)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.gaze.trial import TASKS
from app.tasks.base import RandomSource, Task
from app.tasks.pursuit import ArcPursuit, LinearPursuit
from app.tasks.search import RapidSearch, RapidSearchAvoidance

DEFAULT_SEED = 43  # DC seeds Unity's RNG with 43 (spec A.8)
FRAME_DT = 1.0 / 90.0  # DC's Update rate

TASK_TYPES: dict[str, type[Task]] = {
    cls.name: cls for cls in (LinearPursuit, ArcPursuit, RapidSearch, RapidSearchAvoidance)
}
assert tuple(TASK_TYPES) == TASKS, "the engine must cover exactly the canonical tasks"


def make_task(name: str, seed: int | RandomSource = DEFAULT_SEED) -> Task:
    """A fresh trial of task `name` (one of `app.gaze.trial.TASKS`).

    Args:
        name: canonical task name.
        seed: an int seeds `numpy.random.default_rng`; a random source (a `Generator`, or
            `UnityRandom` to replay a DC session's stream) is used as is, so a session can share one.

    Raises:
        ValueError: unknown task name.
    """
    if name not in TASK_TYPES:
        raise ValueError(f"unknown task {name!r}; expected one of {TASKS}")
    rng = np.random.default_rng(seed) if isinstance(seed, int | np.integer) else seed
    return TASK_TYPES[name](rng)


@dataclass(frozen=True)
class TaskRun:
    """The outcome of an open-loop run, frame by frame."""

    score: int
    total: int
    positions: np.ndarray  # (N, K, 3) cube centres after each step
    focused: np.ndarray  # (N, K) bool focus state after each step
    scores: np.ndarray  # (N,) int score after each step


def run_task(
    name: str,
    gaze_origins: np.ndarray,
    gaze_dirs: np.ndarray,
    *,
    dt: float | np.ndarray = FRAME_DT,
    seed: int | RandomSource = DEFAULT_SEED,
) -> TaskRun:
    """Step a fresh task once per gaze row; the gaze does not react to the scene (open loop).

    Args:
        name: canonical task name.
        gaze_origins: (3,) or (N, 3) world ray origins.
        gaze_dirs: (N, 3) world ray directions; zero rows are closed eyes.
        dt: frame time in seconds, one value or (N,) per frame (e.g. a recording's frame clock).
        seed: as for `make_task`.
    """
    dirs = np.asarray(gaze_dirs, dtype=np.float64)
    if dirs.ndim != 2 or dirs.shape[1] != 3:
        raise ValueError(f"gaze_dirs must be (N, 3), got {dirs.shape}")
    n = dirs.shape[0]
    origins = np.broadcast_to(np.asarray(gaze_origins, dtype=np.float64), (n, 3))
    dts = np.broadcast_to(np.asarray(dt, dtype=np.float64), (n,))
    task = make_task(name, seed)
    k = len(task.kinds)
    positions = np.empty((n, k, 3))
    focused = np.empty((n, k), dtype=bool)
    scores = np.empty(n, dtype=np.int64)
    for i in range(n):
        task.step(float(dts[i]), origins[i], dirs[i])
        positions[i] = task.positions
        focused[i] = task.focused
        scores[i] = task.score
    return TaskRun(score=task.score, total=task.total, positions=positions, focused=focused, scores=scores)
