"""Score real DC recordings by replaying their gaze against their logged targets (spec A, B, E, F).

One Object row is one Unity frame (~90 Hz); User rows come from the eye tracker (~120 Hz). Each
frame takes the newest User row at or before it on the shared millisecond stopwatch. The gaze ray is
the one DC raycast as far as the files allow: origin = the head position (not logged; (0, 1.35, 0)
by default, spec A.2), direction = the head rotation (from the logged forward, no roll: the files
hold no quaternion) applied to the combined eye direction normalize(left + right) (the open eye
alone during a one-eyed blink, no ray when both are closed). Hits use the task engine's test.

- Pursuit: score = frames whose ray's first hit is the cube, total = frames (spec A.7).
- Search: the DC focus rule replayed on the logged cubes; a respawn is a cube whose z jumps back
  up (z falls monotonically during a life); each scores if the cube is focused then (spec A.5).
- What the files cannot give (spec F.1): arc files log a constant position, avoid files do not log
  the blue targets. For avoid totals, the seed-43 Unity stream is searched for the logged yellow
  spawns; the draws between them are the blue spawns (`avoid_totals_from_stream`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal, get_args

import numpy as np

from app.gaze.trial import Trial
from app.geometry import DEFAULT_HEAD_ORIGIN, head_rotation, normalize
from app.tasks.hits import first_hits, hit_distances
from app.tasks.run import DEFAULT_SEED
from app.tasks.search import RapidSearch
from app.tasks.unity_random import UnityRandom

EyeChoice = Literal["combined", "left", "right"]

N_TARGETS = RapidSearch.N_TARGETS  # avoid files: object1-3 (stale targets), then AvoidObject1-3
_RESPAWN_JUMP = 1e-6  # metres of z increase that mark a respawn
_SPAWN_TOLERANCE = 2e-3  # logged coordinates carry ~7 significant digits
# A timeout respawn is logged 7.00-7.01 s after its spawn; dwell finds come sooner.
_TIMEOUT_S = RapidSearch.LIFETIME - 0.01
_STREAM_DRAWS = 100_000  # how far into the seed-43 stream to look for a session's spawns


@dataclass(frozen=True)
class GazeModel:
    """How the replay stands in for DC's raycast, whose inputs the files do not log (docs/scoring.md)."""

    head_origin: tuple[float, float, float] = tuple(DEFAULT_HEAD_ORIGIN)  # world, metres
    eye_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ray origin in the head frame
    eye: EyeChoice = "combined"  # which eye direction stands in for SRanipal's combined ray
    lag: int = 0  # shift the eye-tracker rows against the frames (sensitivity studies)

    def __post_init__(self) -> None:
        if self.eye not in get_args(EyeChoice):
            raise ValueError(f"eye must be one of {get_args(EyeChoice)}, got {self.eye!r}")
        if len(self.head_origin) != 3 or len(self.eye_offset) != 3:
            raise ValueError("head_origin and eye_offset are (x, y, z)")


DEFAULT_GAZE = GazeModel()


@dataclass(frozen=True)
class ReplayScore:
    """One trial's reproduced score, with what could not be reproduced and why."""

    participant: str
    task: str
    index: int
    frames: int  # Object rows replayed
    score: int | None  # None: the recording cannot give it (see note)
    total: int | None
    total_at_least: bool = False  # total is a lower bound (the stream after the last spawn is unseen)
    gaze_score: int | None = None  # search: respawns with the replayed gaze focus on the cube
    note: str = ""

    @property
    def fraction(self) -> float | None:
        if self.score is None or not self.total:
            return None
        return self.score / self.total


def eye_direction(trial: Trial, eye: EyeChoice = "combined") -> np.ndarray:
    """(N, 3) eye-in-head gaze direction per User row; zero when no chosen eye is open.

    "combined" approximates SRanipal's combined gaze as normalize(left + right); with one eye
    closed that is the open eye. "left"/"right" take that eye, the other one during its blinks.
    """
    left = np.where(trial.valid_left[:, None], trial.eye_left, 0.0)
    right = np.where(trial.valid_right[:, None], trial.eye_right, 0.0)
    if eye == "combined":
        return normalize(left + right)
    if eye == "left":
        return np.where(trial.valid_left[:, None], left, right)
    if eye == "right":
        return np.where(trial.valid_right[:, None], right, left)
    raise ValueError(f"eye must be 'combined', 'left' or 'right', got {eye!r}")


def frame_rows(user_t_ms: np.ndarray, frame_t_ms: np.ndarray, lag: int = 0) -> np.ndarray:
    """(M,) index of the newest User row at or before each frame (plus `lag` rows); -1 if none."""
    rows = np.searchsorted(user_t_ms, frame_t_ms, side="right") - 1 + lag
    return np.where((rows >= 0) & (rows < len(user_t_ms)), rows, -1)


def frame_gaze(trial: Trial, gaze: GazeModel = DEFAULT_GAZE) -> tuple[np.ndarray, np.ndarray]:
    """World gaze ray per Object row (frame): origins (M, 3) and directions (M, 3), zero = no ray."""
    if trial.targets is None:
        raise ValueError(f"{trial.participant} {trial.task} {trial.index}: no targets to replay against")
    rows = frame_rows(trial.t_ms, trial.targets.t_ms, gaze.lag)
    rotations = head_rotation(trial.head[np.maximum(rows, 0)])  # (M, 3, 3)
    eyes = eye_direction(trial, gaze.eye)[np.maximum(rows, 0)]
    dirs = np.where(rows[:, None] >= 0, np.einsum("mij,mj->mi", rotations, eyes), 0.0)
    origins = np.asarray(gaze.head_origin) + rotations @ np.asarray(gaze.eye_offset, dtype=np.float64)
    return origins, dirs


def facing_origin(positions: np.ndarray) -> np.ndarray:
    """(..., 3) search-cube centres -> (..., 3, 3) rotations that face the origin (LookRotation(-p))."""
    return head_rotation(-positions)


def respawns(positions: np.ndarray) -> np.ndarray:
    """(M, K, 3) logged search cubes -> (M, K) bool: the cube respawned on that frame (z jumped up)."""
    z = positions[..., 2]
    out = np.zeros(z.shape, dtype=bool)
    out[1:] = z[1:] > z[:-1] + _RESPAWN_JUMP
    return out


def _is_constant(positions: np.ndarray) -> bool:
    return positions.shape[0] < 2 or bool(np.all(positions == positions[:1]))


def replay_pursuit(trial: Trial, gaze: GazeModel = DEFAULT_GAZE) -> ReplayScore:
    """Spec A.7 on a recording: frames whose ray's first hit is the logged cube, over all frames."""
    assert trial.targets is not None
    positions = trial.targets.positions  # (M, 1, 3)
    frames = positions.shape[0]
    base = ReplayScore(trial.participant, trial.task, trial.index, frames, None, frames)
    if _is_constant(positions):
        return replace(
            base,
            note="cube path not logged: the Object file holds one constant position (the inactive linear "
            "cube, spec F.1); total = frames",
        )
    origins, dirs = frame_gaze(trial, gaze)
    hits = first_hits(hit_distances(origins, dirs, positions)) == 0
    return replace(base, score=int(hits.sum()), note="frames on target / frames")


def replay_focus(hits: np.ndarray, spawned: np.ndarray) -> np.ndarray:
    """DC's rapid focus rule on logged frames (spec A.5): which cubes are focused as they respawn.

    A frame that hits a cube focuses it (and unfocuses the others); a frame that hits nothing keeps
    the state; a respawned cube starts unfocused.

    Args:
        hits: (M,) first cube hit per frame, -1 for none.
        spawned: (M, K) respawn flags.

    Returns:
        (M, K) bool, True where a cube respawned while focused.
    """
    focused_at = np.zeros(spawned.shape, dtype=bool)
    current = -1
    for i in range(spawned.shape[0]):
        if hits[i] >= 0:
            current = int(hits[i])
        if current >= 0 and spawned[i, current]:
            focused_at[i, current] = True
            current = -1
    return focused_at


def lifetimes(t_ms: np.ndarray, spawned: np.ndarray) -> np.ndarray:
    """(M, K) seconds since the cube's previous spawn, on its respawn frames (NaN elsewhere).

    A cube's first life starts at the first logged frame (the trial's initial spawns).
    """
    out = np.full(spawned.shape, np.nan)
    for k in range(spawned.shape[1]):
        ends = np.flatnonzero(spawned[:, k])
        starts = np.r_[0, ends[:-1]]
        out[ends, k] = (t_ms[ends] - t_ms[starts]) / 1000.0
    return out


def replay_search(trial: Trial, gaze: GazeModel = DEFAULT_GAZE) -> ReplayScore:
    """Rapid search scored on the logged cubes; avoid trials report what their files hold.

    Score: a respawn sooner than the 7 s timeout can only be DC's dwell rule firing, which needs the
    cube focused, so it scores; a timeout scores if the replayed focus is on the cube then. The
    gaze-only score (focus replay at every respawn) is kept as `gaze_score`.
    """
    assert trial.targets is not None
    positions = trial.targets.positions  # (M, K, 3)
    frames = positions.shape[0]
    spawned = respawns(positions)
    base = ReplayScore(trial.participant, trial.task, trial.index, frames, None, None)
    origins, dirs = frame_gaze(trial, gaze)
    # The hit test of frame i sees a respawning cube where it was, not at its new spawn point.
    seen = positions.copy()
    seen[1:][spawned[1:]] = positions[:-1][spawned[1:]]
    targets_logged = not _is_constant(positions[:, :N_TARGETS])
    if not targets_logged:
        seen = seen[:, N_TARGETS:]  # stale, inactive cubes have no colliders
    hits = first_hits(hit_distances(origins, dirs, seen, facing_origin(seen)))
    if not targets_logged:
        return replace(
            base,
            note=f"blue targets not logged (spec F.1); {int(spawned[:, N_TARGETS:].sum())} yellow respawns, "
            f"gaze on a yellow cube in {np.mean(hits >= 0):.1%} of frames",
        )
    focused_at = replay_focus(hits, spawned)[:, :N_TARGETS]
    life = lifetimes(trial.targets.t_ms, spawned)[:, :N_TARGETS]
    targets = spawned[:, :N_TARGETS]
    found = targets & (life < _TIMEOUT_S)
    timed_out_focused = targets & ~found & focused_at
    return replace(
        base,
        score=int(found.sum() + timed_out_focused.sum()),
        total=int(targets.sum()),
        gaze_score=int(focused_at.sum()),
        note=f"{int(found.sum())} respawns before the 7 s timeout (finds) + {int(timed_out_focused.sum())} "
        f"timeouts with the replayed focus on the cube; gaze-only replay {int(focused_at.sum())}",
    )


def replay_trial(trial: Trial, gaze: GazeModel = DEFAULT_GAZE) -> ReplayScore:
    """Replay one trial with targets (see the module docstring)."""
    if trial.task in ("linear_pursuit", "arc_pursuit"):
        return replay_pursuit(trial, gaze)
    return replay_search(trial, gaze)


def _stream_spawns(draws: int = _STREAM_DRAWS, seed: int = DEFAULT_SEED) -> np.ndarray:
    """(draws,) spawn coordinates Random.Range(-20*sqrt(3), 20*sqrt(3)) of each draw of the stream."""
    rng = UnityRandom(seed)
    return np.array([rng.uniform(-RapidSearch.SPAWN_RANGE, RapidSearch.SPAWN_RANGE) for _ in range(draws)])


def _locate(stream: np.ndarray, xy: np.ndarray, start: int) -> int | None:
    """First index >= start where two consecutive draws reproduce a logged spawn (x, y)."""
    hit = np.abs(stream[start:-1] - xy[0]) < _SPAWN_TOLERANCE
    hit &= np.abs(stream[start + 1 :] - xy[1]) < _SPAWN_TOLERANCE
    found = np.flatnonzero(hit)
    return None if found.size == 0 else start + int(found[0])


def avoid_totals_from_stream(trials: Sequence[Trial]) -> dict[int, tuple[int, bool]]:
    """Blue-target totals of a session's avoid trials, from the seed-43 Unity stream (spec A.8).

    Every spawn draws x then y from the one session stream; blue targets spawn before the yellow
    cubes. Locating each logged yellow spawn in the stream leaves the blue spawns as the draws in
    between, so a trial's blue respawns = (draws until the next trial's first spawn - 12 initial
    - 2 per yellow respawn) / 2. The last trial's draws after its last yellow spawn are unseen: its
    total is a lower bound.

    Args:
        trials: one participant's avoid trials with targets (any order).

    Returns:
        trial index -> (total, is_lower_bound); trials whose spawns are not in the stream are absent.
    """
    ordered = sorted((t for t in trials if t.targets is not None), key=lambda t: t.index)
    stream = _stream_spawns()
    located: list[tuple[int, int, int, int]] = []  # (index, first blue draw, draws after spawns, yellows)
    cursor = 0
    for trial in ordered:
        assert trial.targets is not None
        yellow = trial.targets.positions[:, N_TARGETS:]  # (M, 3, 3)
        spawned = respawns(yellow)
        spawned[0] = True  # the initial spawns
        events = [(i, k) for i in range(len(yellow)) for k in np.flatnonzero(spawned[i])]
        indices = []
        for i, k in events:
            at = _locate(stream, yellow[i, k, :2], cursor)
            if at is None:
                break
            indices.append(at)
            cursor = at + 2
        if len(indices) != len(events) or indices[:3] != [indices[0], indices[0] + 2, indices[0] + 4]:
            continue
        located.append((trial.index, indices[0] - 2 * N_TARGETS, indices[-1] + 2, len(events) - 3))
    out: dict[int, tuple[int, bool]] = {}
    for n, (index, first, end_seen, n_yellow) in enumerate(located):
        nxt = located[n + 1] if n + 1 < len(located) else None
        exact = nxt is not None and nxt[0] == index + 1
        end = nxt[1] if exact and nxt is not None else end_seen
        blue_draws = end - first - 4 * N_TARGETS - 2 * n_yellow
        out[index] = (blue_draws // 2, not exact)
    return out


def replay_session(trials: Sequence[Trial], gaze: GazeModel = DEFAULT_GAZE) -> list[ReplayScore]:
    """Replay one participant's trials; avoid totals come from the stream when it reproduces them."""
    scores = [replay_trial(t, gaze) for t in trials if t.targets is not None]
    avoid = [t for t in trials if t.task == "rapid_search_avoidance" and t.targets is not None]
    totals = avoid_totals_from_stream(avoid) if avoid else {}
    out = []
    for s in scores:
        if s.task == "rapid_search_avoidance" and s.total is None and s.index in totals:
            total, at_least = totals[s.index]
            where = "at least (draws after the last yellow spawn unseen)" if at_least else "exact"
            s = replace(
                s,
                total=total,
                total_at_least=at_least,
                note=f"{s.note}; total from the seed-43 Unity stream, {where}",
            )
        out.append(s)
    return out


def estimate_head_origin(trials: Sequence[Trial], gaze: GazeModel = DEFAULT_GAZE) -> np.ndarray:
    """Least-squares head position from which the gaze rays pass closest to the pursuit cubes.

    The files do not log the head position; this estimates it from geometry alone (never from the
    recorded scores): minimize sum |(I - g g^T)(c - o)|^2 over o, trimmed to the best 70% of frames
    (saccades and catch-up) over 5 rounds. Pool a participant's linear trials for one estimate.
    Only the ray directions of `gaze` matter (its eye and lag), not its origin.

    Returns:
        (3,) origin, world metres.
    """
    dirs, centres = [], []
    for trial in trials:
        if trial.targets is None or _is_constant(trial.targets.positions):
            continue
        _, d = frame_gaze(trial, gaze)
        keep = np.any(d != 0, axis=1)
        dirs.append(d[keep])
        centres.append(trial.targets.positions[keep, 0])
    if not dirs:
        raise ValueError("no pursuit trial with a logged cube path to estimate the head position from")
    g = np.concatenate(dirs)
    c = np.concatenate(centres)
    use = np.ones(len(g), dtype=bool)
    origin = np.asarray(gaze.head_origin, dtype=np.float64)
    for _ in range(5):
        proj = np.eye(3) - g[use, :, None] * g[use, None, :]  # (n, 3, 3) projection off each ray
        origin = np.linalg.solve(proj.sum(0), np.einsum("nij,nj->i", proj, c[use]))
        rel = c - origin
        off_ray = np.linalg.norm(rel - np.sum(rel * g, axis=1)[:, None] * g, axis=1)
        use = off_ray < np.percentile(off_ray, 70)
    return origin
