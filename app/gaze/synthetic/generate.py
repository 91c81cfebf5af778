"""Batch generation: synthetic participants doing the four VR tasks, written in the raw Unity layout.

Clocks (spec B.1, B.4): eye rows at 120 Hz, Unity frames at 90 Hz (the head column holds the last
frame's head, so it repeats on ~25% of rows), one Object row per frame. Both run on one integer
clock of 1/360 s so that rows and frames interleave exactly.

Pursuit targets do not depend on the gaze, so the task engine runs open-loop first and the
participant then follows the whole trajectory in one vectorized pass; the per-frame score is the
engine's own hit test over all frames at once.

Search targets respawn when found, so the engine runs closed-loop. The participant is planned a
block (`BLOCK_S`) ahead on the cube paths extrapolated from the last two frames (exact until a
respawn) and the engine is stepped frame by frame with each frame's gaze ray. When a cube leaves
its guessed path, the participant can only have seen that one perception delay later, so what it
planned before then, or without using that cube, is kept; the rest is planned again from the true
history. Frames whose ray cannot change the engine's focus state (a miss, or a hit on the cube
already focused) skip the engine's per-frame hit test: the same test runs once per block,
vectorized. Replaying `SyntheticTrial.rays` through a fresh engine reproduces the Object file
exactly (tests/gaze/test_synthetic.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from app.gaze.raw import (
    OBJECT_FILE_TASK,
    TARGET_GROUPS,
    USER_FILE_TASK,
    datetime_to_ticks,
    write_object_file,
    write_user_file,
)
from app.gaze.synthetic.model import ParticipantParams, draw_params
from app.gaze.synthetic.participant import MAX_SPEED, Participant, Samples, perceive
from app.gaze.trial import TASKS, Targets, Trial
from app.geometry import normalize
from app.tasks.base import TARGET, Task
from app.tasks.hits import first_hits, hit_distances
from app.tasks.run import make_task

TICKS_PER_S = 360  # lcm(120, 90): rows every 3 ticks, frames every 4
ROW_TICKS = 3
FRAME_TICKS = 4
PURSUIT_TASKS = ("linear_pursuit", "arc_pursuit")
FRAME_DT = FRAME_TICKS / TICKS_PER_S
BLOCK_S = 1.0  # the closed loop plans this far ahead, then keeps what no respawn invalidated
LOOK_BACK = 45  # frames of history a block's perception may need (> any perception delay)
# Synthetic sessions start at this wall-clock time (fixed, so files are reproducible byte for byte).
SESSION_START = datetime(2025, 1, 6, 9, 0, 0)
TRIAL_SPACING_S = 120.0  # stopwatch time between the starts of consecutive trials of a session


@dataclass(frozen=True)
class SyntheticTrial:
    """One generated trial: what the loader would read back, plus what the raw files need."""

    trial: Trial  # tracker rows (120 Hz), targets attached (the Object rows)
    frames: np.ndarray  # (N,) Unity frame counter per row
    score: int  # the task's score and total for this trial
    total: int
    samples: Samples  # the participant's model output at every row (continuous head, no holding)
    rays: np.ndarray  # (F, 3) the world gaze ray the task saw on each frame after the first (zero: closed)
    engine_seed: int  # `make_task(task, engine_seed)` replays the trial's targets from `rays`


def _trial_seed(seed: int, participant: int, task: str, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([seed, participant, TASKS.index(task), index])


def participant_id(number: int) -> str:
    """`synth000`, `synth001`, ...: the ID in synthetic file names."""
    return f"synth{number:03d}"


def draw_participant(seed: int, number: int) -> ParticipantParams:
    """The parameters of synthetic participant `number` of a population seeded with `seed`."""
    return draw_params(np.random.default_rng(np.random.SeedSequence([seed, number, 1_000_003])))


def _combined_ray(s: Samples, rows: np.ndarray) -> np.ndarray:
    """(F, 3) world gaze ray of each frame: the tracker's latest combined gaze, the mean direction of
    the open eyes (closed eyes are zeros), in the head pose of that tracker sample."""
    return normalize(s.world_left[rows] + s.world_right[rows])


class _Buffers:
    """Participant outputs for a whole trial, filled block by block."""

    def __init__(self, n: int) -> None:
        self.t = np.empty(n)
        self.gaze = np.empty((n, 2))
        self.head = np.empty((n, 3))
        self.eye_left = np.empty((n, 3))
        self.eye_right = np.empty((n, 3))
        self.valid_left = np.empty(n, dtype=bool)
        self.valid_right = np.empty(n, dtype=bool)
        self.world_left = np.empty((n, 3))
        self.world_right = np.empty((n, 3))
        self.attended = np.empty(n, dtype=np.int64)
        self.distance = np.empty(n)

    def put(self, lo: int, s: Samples) -> None:
        hi = lo + s.t.shape[0]
        for name in Samples.__dataclass_fields__:
            getattr(self, name)[lo:hi] = getattr(s, name)

    def view(self) -> Samples:
        return Samples(**{name: getattr(self, name) for name in Samples.__dataclass_fields__})


class _SearchLoop:
    """The search engine stepped frame by frame, with its history and the participant's guess of it.

    A frame's ray only matters to a search task when it hits a cube that is not focused yet (a miss
    and a hit on the focused cube leave every state alone, spec A.5). Cube paths are straight until
    a respawn, so a block's hits are computed at once, with the engine's own hit test, on the paths
    extrapolated from the last two frames; the engine runs its per-frame test only where the focus
    would change, or where a respawned cube (whose new path is not known yet) comes near the ray.
    """

    # A unit cube fits in a sphere of radius sqrt(3)/2; a search cube moves < 0.09 m per frame.
    NEAR = math.sqrt(3.0) / 2.0 + 0.1

    def __init__(self, task: Task, n_frames: int, origin: np.ndarray) -> None:
        self.task = task
        self.origin = origin
        self.hist_t = np.arange(n_frames + 1) * FRAME_DT
        self.hist = np.empty((n_frames + 1, len(task.kinds), 3))
        self.hist[0] = task.positions
        self.done = 0  # frames stepped so far (hist is actual up to here)

    def guess(self, upto: int) -> tuple[int, np.ndarray]:
        """Frames from `off` to `upto`, (upto + 1 - off, K, 3): actual up to `done`, then straight paths
        from the last two frames (held where a cube just respawned). `off` reaches back far enough
        for any perception delay."""
        d = self.done
        off = max(d - LOOK_BACK, 0)
        out = np.empty((upto + 1 - off,) + self.hist.shape[1:])
        out[: d + 1 - off] = self.hist[off : d + 1]
        v = self.hist[d] - self.hist[d - 1] if d > 0 else np.zeros(self.hist.shape[1:])
        v[np.linalg.norm(v, axis=-1) > MAX_SPEED * FRAME_DT] = 0.0
        out[d + 1 - off :] = self.hist[d] + np.arange(1, upto - d + 1)[:, None, None] * v
        return off, out

    def _near(self, d: np.ndarray, cube: np.ndarray) -> bool:
        """Can the ray (origin, d) hit a cube centred within a frame's motion of `cube`?"""
        v = cube - self.origin
        along = float(v @ d)
        return along > -self.NEAR and float(v @ v) - along * along < self.NEAR**2

    def step(
        self,
        upto: int,
        rays: np.ndarray,
        guess: tuple[int, np.ndarray],
        on_change: Callable[[int, np.ndarray], int],
    ) -> np.ndarray:
        """Step frames done+1..upto; when cubes first leave the guess at frame m, `on_change(m, cubes)`
        returns the (possibly lowered) last frame to step. Returns the (K,) cubes that left it.

        Args:
            upto: last frame to step.
            rays: (F, 3) world gaze direction per frame (zero: eyes closed).
            guess: from `guess` (the paths the hit test and the participant assumed).
            on_change: called once per frame where some cubes newly left the guess.
        """
        off, path = guess
        first = self.done + 1
        frames = slice(first, upto + 1)
        rotations = Rotation.from_quat(self.task.state().rotations, scalar_first=True).as_matrix()
        distances = hit_distances(self.origin, rays[frames], path[first - off :], rotations)
        hits = first_hits(distances).tolist()
        dist = distances.tolist()
        closed = (~rays[frames].any(axis=1)).tolist()
        sums = path[first - off :].sum(axis=(1, 2)).tolist()  # cheap per-frame respawn check
        k = len(self.task.kinds)
        stale = np.zeros(k, dtype=bool)
        fresh = list(range(k))  # cubes still on their guessed paths
        gone: list[int] = []
        while self.done < upto:
            m = self.done + 1
            q = m - first
            ray: np.ndarray | None = None
            if not closed[q]:
                d = rays[m]
                h = hits[q]
                if gone:  # the nearest hit among the cubes whose path is known
                    row = dist[q]
                    h = min(fresh, key=row.__getitem__, default=-1)
                    h = -1 if h < 0 or row[h] == math.inf else h
                    before = self.hist[m - 1]  # a respawned cube's path is unknown: test where it was
                    if any(self._near(d, before[c]) for c in gone):
                        h = -2
                if h == -2 or (h >= 0 and not self.task.focused[h]):
                    ray = d
            self.task.step(FRAME_DT, self.origin, ray)
            pos = self.task.positions
            self.hist[m] = pos
            self.done = m
            if abs(float(pos.sum()) - sums[q]) > 1e-6 or gone:
                left = ~stale & (np.abs(pos - path[m - off]).max(axis=-1) > 1e-6)
                if left.any():
                    stale |= left
                    fresh = [c for c in fresh if not left[c]]
                    gone = [c for c in range(k) if stale[c]]
                    upto = on_change(m, left)
        return stale


def _run_search(
    task: Task, who: Participant, ticks: np.ndarray, n_frames: int, origin: np.ndarray
) -> tuple[Samples, np.ndarray]:
    """Closed loop: plan the participant a block ahead on the guessed cube paths, step the engine per
    frame, and when a cube leaves its guessed path, keep only the samples whose plan could not have
    depended on it (before the participant saw the change, or not concerning that cube).
    """
    loop = _SearchLoop(task, n_frames, origin)
    eligible = np.array([kind == TARGET for kind in task.kinds])
    out = _Buffers(ticks.shape[0])
    frame_ticks = FRAME_TICKS * np.arange(n_frames + 1)
    row_sample = np.searchsorted(ticks, ROW_TICKS * (frame_ticks // ROW_TICKS))  # each frame's latest row
    rays = np.zeros((n_frames + 1, 3))
    delay = who.p.perception_delay
    horizon = int(BLOCK_S * TICKS_PER_S)

    def last_frame(sample: int) -> int:
        return min(int(np.searchsorted(frame_ticks, ticks[sample], side="right")) - 1, n_frames)

    def block(lo: int) -> int:
        """Simulate from sample `lo`; return the first sample not kept."""
        hi = int(np.searchsorted(ticks, ticks[lo] + horizon))
        upto = last_frame(hi - 1)
        guess = loop.guess(upto)
        t = ticks[lo:hi] / TICKS_PER_S
        state = who.checkpoint()
        plan = who.plan(t, perceive(t, loop.hist_t[guess[0] : upto + 1], guess[1], delay), eligible)
        out.put(lo, who.render(plan))
        first = loop.done + 1
        rays[first : upto + 1] = _combined_ray(out.view(), row_sample[first : upto + 1])
        end = hi

        def on_change(m: int, cubes: np.ndarray) -> int:
            # The participant sees frame m `delay` later; cut where its plan would have used it.
            nonlocal end
            end = min(end, lo + plan.first_use(int(np.searchsorted(t - delay, loop.hist_t[m])), cubes))
            return last_frame(end - 1)

        if loop.step(upto, rays, guess, on_change).any():
            # Re-plan what is kept on the true paths, so that the participant's state is exact.
            who.restore(state)
            kept = ticks[lo:end] / TICKS_PER_S
            hist = slice(max(loop.done - LOOK_BACK, 0), loop.done + 1)
            who.plan(kept, perceive(kept, loop.hist_t[hist], loop.hist[hist], delay), eligible)
        return end

    lo = 0
    while lo < ticks.shape[0]:
        lo = block(lo)
    return out.view(), loop.hist


def generate_trial(
    params: ParticipantParams,
    task: str,
    *,
    seed: int | np.random.SeedSequence,
    duration: float = 90.0,
    participant: str = "synth000",
    index: int = 0,
    start_ms: float = 0.0,
) -> SyntheticTrial:
    """Simulate one trial of `task` by the participant `params`.

    Args:
        params: the participant.
        task: canonical task name (`app.gaze.trial.TASKS`).
        seed: seeds the task engine and the participant (independent streams).
        duration: seconds of play (the DC trials last 90 s: 10801 rows).
        participant, index: the IDs written into the Trial.
        start_ms: stopwatch time of the first row (the app's stopwatch runs across a session).
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; expected one of {TASKS}")
    if not duration > 0:
        raise ValueError(f"duration must be positive, got {duration}")
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    engine_seed, who_seed = (int(s.generate_state(1)[0]) for s in ss.spawn(2))
    n_rows = int(round(duration * 120.0)) + 1
    n_frames = int(round(duration * 90.0))
    row_ticks = ROW_TICKS * np.arange(n_rows)
    frame_ticks = FRAME_TICKS * np.arange(n_frames + 1)
    ticks = np.union1d(row_ticks, frame_ticks)
    engine = make_task(task, engine_seed)
    origin = params.head_origin
    pursuit = task in PURSUIT_TASKS
    who = Participant(params, who_seed, start_on_target=pursuit)
    if pursuit:
        positions = np.empty((n_frames + 1, len(engine.kinds), 3))
        positions[0] = engine.positions
        for m in range(1, n_frames + 1):
            engine.step(FRAME_DT, origin, None)  # the cube's path ignores the gaze; scored below
            positions[m] = engine.positions
        t = ticks / TICKS_PER_S
        samples = who.advance(
            t, perceive(t, frame_ticks / TICKS_PER_S, positions, params.perception_delay), True
        )
    else:
        samples, positions = _run_search(engine, who, ticks, n_frames, origin)
    rows = np.searchsorted(ticks, row_ticks)
    frame_of_row = row_ticks // FRAME_TICKS  # the last Unity frame at or before each row
    head_frames = samples.head[np.searchsorted(ticks, frame_ticks)]
    rays = _combined_ray(samples, np.searchsorted(ticks, ROW_TICKS * (frame_ticks[1:] // ROW_TICKS)))
    if pursuit:
        # The pursuit score, frame by frame: the engine's hit test on every frame at once (spec A.7).
        hits = first_hits(hit_distances(origin, rays, positions[1:]))
        score, total = int(np.sum(hits == 0)), n_frames
    else:
        score, total = engine.score, engine.total
    t_ms = start_ms + row_ticks * (1000.0 / TICKS_PER_S)
    targets = Targets(
        t_ms=start_ms + frame_ticks * (1000.0 / TICKS_PER_S),
        positions=positions,
        names=TARGET_GROUPS[task],
    )
    vl, vr = samples.valid_left[rows], samples.valid_right[rows]
    trial = Trial(
        participant=participant,
        task=task,
        index=index,
        t_ms=t_ms,
        eye_left=samples.eye_left[rows],
        eye_right=samples.eye_right[rows],
        head=head_frames[frame_of_row],
        valid_left=vl,
        valid_right=vr,
        targets=targets,
    )
    row_samples = Samples(*(getattr(samples, name)[rows] for name in Samples.__dataclass_fields__))
    frames = np.round(start_ms * 0.09) + frame_of_row
    return SyntheticTrial(
        trial=trial,
        frames=frames,
        score=score,
        total=total,
        samples=row_samples,
        rays=rays,
        engine_seed=engine_seed,
    )


def write_trial(root: Path, synthetic: SyntheticTrial, *, start_ticks: int) -> tuple[Path, Path]:
    """Write `Users/User{ID}_{Task}_{t}.txt` and `Objects/Object{ID}_{ObjTask}_{t}.txt` under `root`."""
    tr = synthetic.trial
    assert tr.targets is not None
    users, objects = Path(root) / "Users", Path(root) / "Objects"
    users.mkdir(parents=True, exist_ok=True)
    objects.mkdir(parents=True, exist_ok=True)
    user_path = users / f"User{tr.participant}_{USER_FILE_TASK[tr.task]}_{tr.index}.txt"
    object_path = objects / f"Object{tr.participant}_{OBJECT_FILE_TASK[tr.task]}_{tr.index}.txt"
    write_user_file(user_path, tr, frames=synthetic.frames, start_ticks=start_ticks)
    write_object_file(object_path, tr.targets, tr.task, start_ticks=start_ticks)
    return user_path, object_path


def session_plan(tasks: tuple[str, ...], trials: int) -> list[tuple[str, int]]:
    """(task, trial index) in session order: each task's trials in a row, as DC runs them (spec A.1)."""
    return [(task, t) for task in TASKS if task in tasks for t in range(trials)]


def session_start_ticks(number: int) -> int:
    """.NET ticks at which synthetic participant `number`'s session starts (one day apart)."""
    return datetime_to_ticks(SESSION_START) + number * 86_400 * 10_000_000


def generate_session(
    root: Path,
    number: int,
    *,
    seed: int,
    tasks: tuple[str, ...] = TASKS,
    trials: int = 3,
    duration: float = 90.0,
    progress: Callable[[], None] | None = None,
) -> list[SyntheticTrial]:
    """Generate and write every trial of synthetic participant `number` (files as DC lays them out).

    The participant's parameters depend only on (seed, number); each trial's randomness only on
    (seed, number, task, trial), so adding participants or tasks never changes the others.

    Args:
        root: dataset folder; `Users/` and `Objects/` are created in it.
        number: the participant's number (its ID is `participant_id(number)`).
        seed: the population's seed.
        tasks: canonical task names, run in DC's order.
        trials: trials per task.
        duration: seconds per trial.
        progress: called after each trial (e.g. a progress bar's update).
    """
    params = draw_participant(seed, number)
    pid = participant_id(number)
    out = []
    spacing = max(TRIAL_SPACING_S, duration + 30.0)
    for ordinal, (task, index) in enumerate(session_plan(tasks, trials)):
        start_s = 5.0 + ordinal * spacing
        synthetic = generate_trial(
            params,
            task,
            seed=_trial_seed(seed, number, task, index),
            duration=duration,
            participant=pid,
            index=index,
            start_ms=1000.0 * start_s,
        )
        write_trial(root, synthetic, start_ticks=session_start_ticks(number) + int(start_s * 1e7))
        out.append(synthetic)
        if progress is not None:
            progress()
    return out


SCORE_TASK = {
    "linear_pursuit": "linear",
    "arc_pursuit": "arc",
    "rapid_search": "rapid",
    "rapid_search_avoidance": "avoid",
}


def write_score_record(path: Path, sessions: dict[int, list[SyntheticTrial]]) -> None:
    """Write DC's `ScoreRecord.txt`: one row per session, score and total per task and trial (spec B.3).

    Args:
        path: destination (overwritten).
        sessions: participant number -> its generated trials.

    The columns cover the tasks and trial indices generated, in DC's order; a session lacking one
    leaves its cells empty.
    """
    keys = sorted(
        {(t.trial.task, t.trial.index) for session in sessions.values() for t in session},
        key=lambda k: (TASKS.index(k[0]), k[1]),
    )
    header = ["time(100ns)", "User_ID"] + [
        f"{SCORE_TASK[task]}_{kind}_{i}" for task, i in keys for kind in ("score", "total_score")
    ]
    lines = [",".join(header)]
    for number, session in sorted(sessions.items()):
        if not session:
            continue
        got = {(t.trial.task, t.trial.index): t for t in session}
        cells = [
            str(session_start_ticks(number) + int(session[-1].trial.t_ms[-1] * 1e4)),
            session[0].trial.participant,
        ]
        for key in keys:
            cells += [str(got[key].score), str(got[key].total)] if key in got else ["", ""]
        lines.append(",".join(cells))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
