"""The simulated participant: one eye–head coordination model, advanced over chunks of sample times.

Batch generation advances it over long chunks (a whole pursuit trial at once, or a block at a time
when the task reacts to the gaze); the online form advances it one sample at a time. Both run this
same code, and a chunk's outputs do not depend on how time was cut into chunks.

Two layers:
- the *plan* (event-driven): a world gaze direction and a head direction, each a base that follows
  the attended target (pursuit gain) plus superposed shifts (minimum-jerk saccades, critically
  damped head movements).
  Events (saccade onsets, target loss, catch-up and head dead-zone crossings) are found by vectorized
  search inside windows of samples; between events everything is array arithmetic;
- the *render* (vectorized): vergence on the 3-D gaze point from eyes at ±IPD/2 in the head, the
  eye-in-head counter-rotation that keeps gaze on target while the head turns (VOR), fixation drift,
  tracker noise, calibration bias, oculomotor range limits, and per-eye blinks as exact zeros.

Angles are [pitch, yaw] pairs (radians, `app.geometry.pitch_yaw` convention); times in seconds.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from app.gaze.synthetic.model import (
    HEAD_TAIL,
    ParticipantParams,
    head_duration,
    head_profile,
    head_shift,
    min_jerk,
    saccade_duration,
)
from app.geometry import (
    direction_from_pitch_yaw,
    direction_one,
    head_axes,
    head_rotation,
    normalize,
    pitch_yaw,
    unit_one,
)

ROW_HZ = 120.0  # the eye tracker's rate: blink lengths are counted in its rows
WINDOW = 96  # samples per vectorized event search
JUMP = 0.5  # m: a target moving this much farther than MAX_SPEED allows between two samples jumped
VELOCITY_WINDOW = 0.06  # s of history over which a target's velocity is judged
MAX_SPEED = 15.0  # m/s: faster apparent motion is a jump (respawn), not motion to pursue or extrapolate
VIEW_LIMIT = np.radians(80.0)  # targets farther off the world forward than this are out of view
MIN_DISTANCE = 1.5  # m: cubes closer than this are about to pass the viewer
DEFAULT_DISTANCE = 15.0  # m: vergence distance when no target is attended
EXPLORE_PITCH = np.radians(20.0)  # exploratory looks land within these bounds (world)
EXPLORE_YAW = np.radians(35.0)
MAX_EXPLORE = 2  # exploratory looks in a row before the next cube
REFRACTORY = 0.03  # s after a saccade before a catch-up can be triggered
RETRY = 0.1  # s: with nothing to look at, look again this much later
SOFT_LIMIT = 0.8  # fraction of the eye's range beyond which it is compressed toward the limit
HEAD_RECHECK = 0.3  # the head moves again once the eye offset changed by this fraction of the dead zone


# Everything `plan` changes; `checkpoint` copies it.
_PLAN_STATE = (
    "started",
    "t_last",
    "att",
    "g_base",
    "g_anchor",
    "saccades",
    "sacc_end",
    "h_base",
    "h_anchor",
    "head_moves",
    "h_pending",
    "head_end",
    "head_left",
    "pending",
    "attend_since",
    "avoid",
    "explored",
    "fix_distance",
    "last_pos",
    "last_ang",
    "last_t",
)


def perceive(t: np.ndarray, hist_t: np.ndarray, hist_pos: np.ndarray, delay: float) -> np.ndarray:
    """Where the participant sees the targets at times `t`: the last state older than `delay`,
    extrapolated to `t` at the velocity seen over the `VELOCITY_WINDOW` before it.

    Pursuit is predictive (it makes up for the delay on steady motion); velocity changes enter
    gradually, over the window; respawns are seen `delay` late, as jumps (no velocity across them).

    Args:
        t: (n,) query times (s).
        hist_t: (m,) increasing times of the known target states.
        hist_pos: (m, K, 3) target positions, world.
        delay: perception delay (s).

    Returns:
        (n, K, 3) perceived positions.
    """
    if t.shape[0] == 1:
        return _perceive_one(float(t[0]), hist_t, hist_pos, delay)
    i = np.clip(np.searchsorted(hist_t, t - delay, side="right") - 1, 0, len(hist_t) - 1)
    j = np.clip(np.searchsorted(hist_t, hist_t[i] - VELOCITY_WINDOW, side="right") - 1, 0, len(hist_t) - 1)
    span = (hist_t[i] - hist_t[j])[:, None, None]
    v = np.where(span > 0, (hist_pos[i] - hist_pos[j]) / np.where(span > 0, span, 1.0), 0.0)
    v = np.where(np.linalg.norm(v, axis=-1, keepdims=True) > MAX_SPEED, 0.0, v)
    return hist_pos[i] + v * (t - hist_t[i])[:, None, None]


def _perceive_one(t: float, hist_t: np.ndarray, hist_pos: np.ndarray, delay: float) -> np.ndarray:
    """`perceive` at one time (the online participant's every sample): scalar indices, the same
    arithmetic on the two (K, 3) states it reads."""
    last = len(hist_t) - 1
    i = min(max(int(np.searchsorted(hist_t, t - delay, side="right")) - 1, 0), last)
    ti = float(hist_t[i])
    j = min(max(int(np.searchsorted(hist_t, ti - VELOCITY_WINDOW, side="right")) - 1, 0), last)
    span = ti - float(hist_t[j])
    if not span > 0:
        return hist_pos[i][None].copy()  # + 0 * (t - ti): no velocity to extrapolate with
    ahead = t - ti
    out = []
    for (x, y, z), (x0, y0, z0) in zip(hist_pos[i].tolist(), hist_pos[j].tolist(), strict=True):
        vx, vy, vz = (x - x0) / span, (y - y0) / span, (z - z0) / span
        if math.sqrt(vx * vx + vy * vy + vz * vz) > MAX_SPEED:
            vx = vy = vz = 0.0  # a jump (respawn), not motion to extrapolate
        out.append((x + vx * ahead, y + vy * ahead, z + vz * ahead))
    return np.array([out])


class _NoiseGrid:
    """Gaussian noise on a fixed-rate grid, drawn lazily and read by time: white (tau = 0, nearest
    grid point), or low-pass filtered white noise with `order` poles at exp(-1 / (rate·tau)) and
    stationary s.d. `sigma` (order 1: Ornstein–Uhlenbeck; order 2: smooth, for the head's sway),
    read by linear interpolation.

    Values depend only on the time read, never on how reads were chunked or repeated (draws happen
    in grid order from the grid's own generator), so a speculative chunk can be re-read later.
    """

    BLOCK = 64  # grid values drawn at least per refill (see `_draw`)

    def __init__(
        self, rng: np.random.Generator, dims: int, sigma: float, tau: float, rate: float, order: int = 1
    ) -> None:
        self.rng, self.dims, self.sigma, self.rate = rng, dims, sigma, rate
        self.a = float(np.exp(-1.0 / (rate * tau))) if tau > 0 else 0.0
        a = self.a
        if order == 1:
            self.num, self.den = [sigma * np.sqrt(1.0 - a * a)], [1.0, -a]
            self.zi = (a * sigma * rng.standard_normal(dims))[None, :]  # a stationary start
        else:  # b / (1 - a z^-1)^2 has variance b^2 (1 + a^2) / (1 - a^2)^3 for unit white input
            self.num, self.den = [sigma * np.sqrt((1.0 - a * a) ** 3 / (1.0 + a * a))], [1.0, -2.0 * a, a * a]
            warm = rng.standard_normal((int(5 * tau * rate) + 1, dims))  # run in to stationarity
            _, self.zi = lfilter(self.num, self.den, warm, axis=0, zi=np.zeros((2, dims)))
        self.first = 0  # grid index of values[0]
        self.values = np.zeros((0, dims))

    def _draw(self, need: int) -> None:
        """Extend the grid to hold `need` values from `first` on. Short reads (the online form's
        one sample) draw a block ahead: values depend only on their grid index, and one lfilter
        call per block instead of per sample is most of the saving."""
        have = self.values.shape[0]
        if need <= have:
            return
        eps = self.rng.standard_normal((max(need - have, self.BLOCK), self.dims))
        if self.a > 0:
            new, self.zi = lfilter(self.num, self.den, eps, axis=0, zi=self.zi)
        else:
            new = self.sigma * eps
        self.values = np.concatenate([self.values, new])

    def at(self, t: np.ndarray) -> np.ndarray:
        """(n, dims) values at times `t`; t[0] never precedes an earlier read's t[0]."""
        if self.sigma <= 0:
            return np.zeros((t.shape[0], self.dims))
        x = t * self.rate
        k = np.floor(x).astype(np.int64) if self.a > 0 else np.rint(x).astype(np.int64)
        self._draw(int(k[-1]) + 2 - self.first)
        drop = int(k[0]) - self.first  # reads never go back: forget what lies before this one
        k = k - self.first
        if self.a > 0:
            w = (x - np.floor(x))[:, None]
            out = self.values[k] * (1.0 - w) + self.values[k + 1] * w
        else:
            out = self.values[k]
        if drop > 1024:
            self.values = self.values[drop:]
            self.first += drop
        return out

    def one(self, t: float) -> list[float]:
        """`at` for one time, as plain floats (the same interpolation, in the same order)."""
        if self.sigma <= 0:
            return [0.0] * self.dims
        x = t * self.rate
        k = math.floor(x) if self.a > 0 else round(x)  # round() is half-to-even, as np.rint
        self._draw(k + 2 - self.first)
        i = k - self.first
        if self.a > 0:
            w = x - math.floor(x)
            lo, hi = self.values[i].tolist(), self.values[i + 1].tolist()
            out = [lo[d] * (1.0 - w) + hi[d] * w for d in range(self.dims)]
        else:
            out = self.values[i].tolist()
        if i > 1024:
            self.values = self.values[i:]
            self.first += i
        return out


class _Blinks:
    """Per-eye closed intervals (s): Poisson blinks (mostly both eyes, jittered per eye) and dropouts."""

    def __init__(self, rng: np.random.Generator, params: ParticipantParams) -> None:
        self.rng, self.p = rng, params
        self.next_blink = self._wait(params.blink_rate)
        self.next_dropout = self._wait(params.dropout_rate)
        self.intervals: list[list[tuple[float, float]]] = [[], []]

    def _wait(self, rate: float) -> float:
        return float(self.rng.exponential(1.0 / rate)) if rate > 0 else np.inf

    def _extend(self, t_end: float) -> None:
        p, rows = self.p, 1.0 / ROW_HZ
        while min(self.next_blink, self.next_dropout) <= t_end:
            if self.next_blink <= self.next_dropout:
                t0 = self.next_blink
                long = self.rng.random() < p.long_blink_probability
                n = (
                    self.rng.integers(25, 61)
                    if long
                    else self.rng.integers(p.blink_rows_min, p.blink_rows_max + 1)
                )
                eyes = (
                    (0, 1) if self.rng.random() < p.blink_both_probability else (int(self.rng.integers(2)),)
                )
                for e in eyes:
                    j0, j1 = self.rng.integers(0, p.blink_eye_jitter + 1, size=2)
                    self.intervals[e].append((t0 + j0 * rows, t0 + (n + j1) * rows))
                self.next_blink = t0 + n * rows + self._wait(p.blink_rate)
            else:
                t0 = self.next_dropout
                n = int(self.rng.integers(1, 4))
                self.intervals[int(self.rng.integers(2))].append((t0, t0 + n * rows))
                self.next_dropout = t0 + n * rows + self._wait(p.dropout_rate)

    def closed_one(self, t: float) -> tuple[bool, bool]:
        """`closed` at one time."""
        self._extend(t)
        out = []
        for e in (0, 1):
            keep = [iv for iv in self.intervals[e] if iv[1] > t]
            self.intervals[e] = keep
            out.append(any(a <= t < b for a, b in keep))
        return out[0], out[1]

    def closed(self, t: np.ndarray) -> np.ndarray:
        """(n, 2) bool: is each eye closed (or lost by the tracker) at times `t`?"""
        self._extend(float(t[-1]))
        out = np.zeros((t.shape[0], 2), dtype=bool)
        for e in (0, 1):
            keep = [iv for iv in self.intervals[e] if iv[1] > t[0]]  # reads never go back
            self.intervals[e] = keep
            for a, b in keep:
                out[:, e] |= (t >= a) & (t < b)
        return out


@dataclass
class _Move:
    """A shift of `delta` ([pitch, yaw]) from `t0`, nominal duration `dur`: minimum-jerk (saccades)
    or the head's profile (which runs on to HEAD_TAIL·dur)."""

    t0: float
    dur: float
    delta: np.ndarray
    head: bool = False

    @property
    def end(self) -> float:
        return self.t0 + (HEAD_TAIL if self.head else 1.0) * self.dur

    def at(self, t: np.ndarray) -> np.ndarray:
        tau = (t - self.t0) / self.dur
        return (head_profile(tau) if self.head else min_jerk(tau))[:, None] * self.delta


def _norm(v: np.ndarray) -> np.ndarray:
    """np.linalg.norm(v, axis=-1): the same sum and root, without its dispatch."""
    return np.sqrt(np.add.reduce(v * v, axis=-1))


def _first(mask: np.ndarray) -> int:
    """Index of the first True, or len(mask) if none."""
    if mask.shape[0] == 1:  # the online form's one-sample windows
        return 0 if mask[0] else 1
    return int(np.argmax(mask)) if mask.any() else mask.shape[0]


def _sum_moves(moves: list[_Move], t: np.ndarray) -> np.ndarray:
    out = np.zeros((t.shape[0], 2))
    for m in moves:
        out += m.at(t)
    return out


@dataclass(frozen=True)
class Plan:
    """Where gaze and head were meant to go at each sample time (before noise and limits)."""

    t: np.ndarray  # (n,) s
    gaze: np.ndarray  # (n, 2) world gaze [pitch, yaw]
    head: np.ndarray  # (n, 2) head [pitch, yaw] (zeros when the head is moved externally)
    distance: np.ndarray  # (n,) vergence distance (m) from the head origin
    attended: np.ndarray  # (n,) int: index of the target looked at, -1 for none
    choices: np.ndarray  # sample indices where the next target was chosen (from all targets seen)

    def first_use(self, start: int, targets: np.ndarray) -> int:
        """The first sample from `start` on whose plan depended on any of `targets` ((K,) bool):
        one attending such a target or choosing among all; len(t) if none."""
        n = self.t.shape[0]
        use = np.flatnonzero(targets[self.attended[start:]] & (self.attended[start:] >= 0))
        first = start + int(use[0]) if use.size else n
        later = self.choices[self.choices >= start]
        return min(first, int(later[0])) if later.size else first


@dataclass(frozen=True)
class Samples:
    """What the participant did at each sample time of a chunk."""

    t: np.ndarray  # (n,) s
    gaze: np.ndarray  # (n, 2) planned world gaze [pitch, yaw] (before drift and noise)
    head: np.ndarray  # (n, 3) head forward, world
    eye_left: np.ndarray  # (n, 3) eye-in-head unit vectors; exact zeros while closed
    eye_right: np.ndarray
    valid_left: np.ndarray  # (n,) bool
    valid_right: np.ndarray
    world_left: np.ndarray  # (n, 3) the eyes' directions in the world (head ∘ eye); zeros while closed
    world_right: np.ndarray
    attended: np.ndarray  # (n,) int: index of the target looked at, -1 for none
    distance: np.ndarray  # (n,) vergence distance (m) from the head origin


class Participant:
    """The eye–head model of one participant (see the module docstring).

    Args:
        params: the participant.
        seed: seeds decisions, tracker noise, drift, head sway and blinks (independent streams).
        own_head: the participant moves its head (batch recordings); False when a controller moves it
            and the head direction is passed to `advance` (the live runtime).
        start_on_target: at the first sample, already look at the nearest target (pursuit trials
            begin after a countdown with the cube in view); otherwise react to it after a latency.
    """

    def __init__(
        self, params: ParticipantParams, seed: int, *, own_head: bool = True, start_on_target: bool = False
    ) -> None:
        self.p = params
        self.own_head = own_head
        # One stream per process, so that chunking the time axis cannot reorder anyone's draws.
        events, white, drift, wander, blinks = map(
            np.random.default_rng, np.random.SeedSequence(seed).spawn(5)
        )
        self.rng = events
        self.white = _NoiseGrid(white, 4, params.tracker_noise, 0.0, ROW_HZ)
        self.drift = _NoiseGrid(drift, 2, params.drift, params.drift_tau, ROW_HZ)
        self.wander = _NoiseGrid(wander, 2, params.head_wander, params.head_wander_tau, ROW_HZ, order=2)
        self.blinks = _Blinks(blinks, params)
        self.origin = params.head_origin
        self.rest = params.eye_rest
        self.bias = np.asarray(params.eye_bias, dtype=np.float64).reshape(2, 2)
        # The same, as plain floats for the one-sample renderer.
        self._origin = tuple(self.origin.tolist())
        self._bias = self.bias.tolist()
        self._eye_offsets = params.eye_offsets.tolist()
        self.start_on_target = start_on_target
        self.started = False
        self.t_last = -np.inf
        # Gaze plan: base + pursuit_gain·(T_att − anchor) + saccades.
        self.att = -1
        self.g_base = self.rest.copy()
        self.g_anchor = np.zeros(2)
        self.saccades: list[_Move] = []
        self.sacc_end = -np.inf
        # Head plan: base + head_pursuit_gain·(T_att − anchor) + head moves.
        self.h_base = np.zeros(2)
        self.h_anchor = np.zeros(2)
        self.head_moves: list[_Move] = []
        self.h_pending = np.zeros(2)  # the head moves' total still to come
        self.head_end = -np.inf
        self.head_left = np.zeros(2)  # the eye offset the last head movement left (from its goal)
        # Pending saccade onsets: "select" (choose what to look at next) or "catch" (catch up).
        self.pending: list[tuple[float, str]] = []
        self.attend_since = 0.0
        self.avoid = -1  # the cube just given up on
        self.explored = 0
        self.fix_distance = DEFAULT_DISTANCE
        self.last_pos: np.ndarray | None = None  # (K, 3) last perceived positions
        self.last_ang: np.ndarray | None = None  # (K, 2)
        self.last_t = 0.0

    # --- public -------------------------------------------------------------------------------

    def advance(
        self,
        t: np.ndarray,
        seen: np.ndarray,
        eligible: np.ndarray | bool,
        head_forward: np.ndarray | None = None,
    ) -> Samples:
        """Simulate the samples at times `t`: `plan` then `render`."""
        return self.render(self.plan(t, seen, eligible), head_forward)

    def plan(self, t: np.ndarray, seen: np.ndarray, eligible: np.ndarray | bool) -> Plan:
        """Decide where gaze and head go at times `t` given the perceived target positions.

        Args:
            t: (n,) increasing times (s), later than any earlier call's.
            seen: (n, K, 3) perceived target positions, world (see `perceive`).
            eligible: (K,), (n, K) or scalar bool: the targets the participant wants to look at
                (search targets, not distractors).
        """
        t = np.asarray(t, dtype=np.float64)
        seen = np.asarray(seen, dtype=np.float64)
        if seen.ndim != 3 or seen.shape[2] != 3 or t.shape != seen.shape[:1] or t.shape[0] == 0:
            raise ValueError(f"need t (n,) and seen (n, K, 3) with n > 0, got {t.shape} and {seen.shape}")
        n, k = seen.shape[0], seen.shape[1]
        if t[0] <= self.t_last or (n > 1 and np.any(np.diff(t) <= 0)):
            raise ValueError("times must increase, and start after the previous call's")
        elig = np.asarray(eligible, dtype=bool)
        if n == 1 and elig.shape in ((), (k,), (1, k)):
            ang, dist, jump, ok = self._scene_one(float(t[0]), seen[0], elig.reshape(-1))
        else:
            ang, dist, jump, ok = self._scene(t, seen, np.broadcast_to(elig, (n, k)))
        if not self.started:
            self._start(t[0], ang[0], dist[0], ok[0])
        gaze, head, vdist, att, choices = self._plan(t, ang, dist, jump, ok)
        self.t_last = self.last_t = float(t[-1])
        self.last_pos, self.last_ang = seen[-1].copy(), ang[-1].copy()
        return Plan(t=t, gaze=gaze, head=head, distance=vdist, attended=att, choices=choices)

    def _scene(
        self, t: np.ndarray, seen: np.ndarray, elig: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The targets as the plan uses them: directions (n, K, 2) and distances (n, K) from the
        head origin, jumps (n, K) since the sample before, and which are eligible and in view."""
        rel = seen - self.origin
        ang = pitch_yaw(rel)  # (n, K, 2)
        dist = _norm(rel)
        # Each sample's change from the one before (the last call's for the first), as np.diff
        # of the joined arrays computes it, without joining them.
        moved = np.empty_like(seen)
        np.subtract(seen[0], seen[0] if self.last_pos is None else self.last_pos, out=moved[0])
        np.subtract(seen[1:], seen[:-1], out=moved[1:])
        step = _norm(moved)  # (n, K)
        dt = np.empty(t.shape[0])
        dt[0] = t[0] - (self.last_t if self.last_pos is not None else t[0])
        np.subtract(t[1:], t[:-1], out=dt[1:])
        jump = step > JUMP + MAX_SPEED * dt[:, None]
        ok = elig & (rel[..., 2] > 0.5) & (np.abs(ang).max(axis=-1) < VIEW_LIMIT) & (dist > MIN_DISTANCE)
        return ang, dist, jump, ok

    def _scene_one(
        self, t0: float, seen: np.ndarray, elig: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """`_scene` of one sample ((K, 3) seen, (K,) or (1,) eligible) in plain floats: the same
        operations in the same order, so the same bits; ~5x cheaper for a handful of targets."""
        ox, oy, oz = self._origin
        prev = seen if self.last_pos is None else self.last_pos
        reach = JUMP + MAX_SPEED * (t0 - (self.last_t if self.last_pos is not None else t0))
        k = seen.shape[0]
        eligible = elig.tolist() * (k if elig.shape[0] == 1 else 1)
        ang, dist, jump, ok = [], [], [], []
        for (x, y, z), (px, py, pz), e in zip(seen.tolist(), prev.tolist(), eligible, strict=True):
            rx, ry, rz = x - ox, y - oy, z - oz
            pitch, yaw = math.atan2(ry, rz), math.atan2(rx, rz)
            d = math.sqrt(rx * rx + ry * ry + rz * rz)
            mx, my, mz = x - px, y - py, z - pz
            ang.append((pitch, yaw))
            dist.append(d)
            jump.append(math.sqrt(mx * mx + my * my + mz * mz) > reach)
            ok.append(e and rz > 0.5 and max(abs(pitch), abs(yaw)) < VIEW_LIMIT and d > MIN_DISTANCE)
        return np.array([ang]), np.array([dist]), np.array([jump]), np.array([ok])

    def checkpoint(self) -> dict[str, object]:
        """The plan state (decision stream included), to `restore` after a speculative `plan`."""
        state = {name: copy.copy(getattr(self, name)) for name in _PLAN_STATE}
        state["rng"] = copy.deepcopy(self.rng.bit_generator.state)
        return state

    def restore(self, state: dict[str, object]) -> None:
        """Return to a `checkpoint`. Rendering needs no state: its noise is a function of time."""
        for name in _PLAN_STATE:
            setattr(self, name, copy.copy(state[name]))
        self.rng.bit_generator.state = copy.deepcopy(state["rng"])

    # --- plan ---------------------------------------------------------------------------------

    def _start(self, t0: float, ang: np.ndarray, dist: np.ndarray, ok: np.ndarray) -> None:
        self.started = True
        if self.start_on_target and ok.any():
            j = int(np.argmin(np.where(ok, np.hypot(*(ang - self.rest).T), np.inf)))
            self.att, self.g_base, self.g_anchor = j, ang[j].copy(), ang[j].copy()
            self.h_base = head_shift(ang[j] - self.rest, self.p)
            self.h_anchor = ang[j].copy()
            self.attend_since = t0
            self.fix_distance = float(dist[j])
        else:
            self.pending.append((t0 + self._latency(), "select"))

    def _latency(self) -> float:
        return float(self.rng.uniform(self.p.latency_min, self.p.latency_max))

    def _gaze(self, t: np.ndarray, ta: np.ndarray | None) -> np.ndarray:
        """Planned world gaze at times t (ta: the attended target's directions, None if none)."""
        g = _sum_moves(self.saccades, t) + self.g_base
        if ta is not None:
            g += self.p.pursuit_gain * (ta - self.g_anchor)
        return g

    def _head_goal(self, t: np.ndarray, ta: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(head now, head goal) at times t: the goal counts every head move as completed."""
        h = np.zeros((t.shape[0], 2)) + self.h_base
        if ta is not None:
            h += self.p.head_pursuit_gain * (ta - self.h_anchor)
        goal = h + self.h_pending
        return h + _sum_moves(self.head_moves, t), goal

    def _fold(self, t0: float) -> None:
        """Fold finished shifts into the bases so that only active ones are evaluated."""
        for moves, base in ((self.saccades, self.g_base), (self.head_moves, self.h_base)):
            for m in [m for m in moves if m.end <= t0]:
                base += m.delta
                moves.remove(m)
                if moves is self.head_moves:
                    self.h_pending = self.h_pending - m.delta

    def _plan(
        self, t: np.ndarray, ang: np.ndarray, dist: np.ndarray, jump: np.ndarray, ok: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Gaze and head plans, vergence distance, attended target, and the samples where a choice
        of target was made (the only other use of the scene besides the attended target)."""
        n, k = ang.shape[0], ang.shape[1]
        choices: list[int] = []
        gaze_out = np.empty((n, 2))
        head_out = np.empty((n, 2))
        dist_out = np.empty(n)
        att_out = np.empty(n, dtype=np.int64)
        p = self.p
        i = 0
        while i < n:
            j = min(n, i + WINDOW)
            tw = t[i:j]
            self._fold(float(tw[0]))
            a = self.att
            ta = ang[i:j, a] if a >= 0 else None
            g = self._gaze(tw, ta)
            h, hgoal = self._head_goal(tw, ta) if self.own_head else (np.zeros((j - i, 2)), None)
            # The earliest event in the window (offset into it; j - i: none). Ties go in this order.
            events: list[tuple[int, str]] = []
            if self.pending:
                events.append((int(np.searchsorted(tw, self.pending[0][0], side="left")), "pending"))
            if ta is not None:
                lost = jump[i:j, a] | ~ok[i:j, a]
                if k > 1:
                    lost |= tw >= self.attend_since + p.give_up
                events.append((_first(lost), "lost"))
                if not self.pending:
                    behind = (np.hypot(*(ta - g).T) > p.catch_up_threshold) & (
                        tw > self.sacc_end + REFRACTORY
                    )
                    events.append((_first(behind), "catch"))
            if hgoal is not None:
                off = self._head_wanted(g - self.rest - hgoal) & (tw >= self.head_end)
                events.append((_first(off), "head"))
            first, kind = min(events, default=(j - i, ""), key=lambda ev: ev[0])
            e = i + min(first, j - i)
            gaze_out[i:e] = g[: e - i]
            head_out[i:e] = h[: e - i]
            dist_out[i:e] = dist[i:e, a] if a >= 0 else self.fix_distance
            att_out[i:e] = a
            if e < j:
                f = e - i
                if kind == "pending" and self.pending[0][1] == "select":
                    choices.append(e)
                self._event(kind, e, t, ang, dist, jump, ok, g[f], None if hgoal is None else hgoal[f])
            i = e if e < j else j
        return gaze_out, head_out, dist_out, att_out, np.array(choices, dtype=np.int64)

    def _velocity(self, e: int, t: np.ndarray, ang: np.ndarray, jump: np.ndarray, j: int) -> np.ndarray:
        """Angular velocity of target j at sample e (zero across a respawn)."""
        if e > 0:
            a0, t0 = ang[e - 1, j], float(t[e - 1])
        elif self.last_ang is not None:
            a0, t0 = self.last_ang[j], self.last_t
        else:
            return np.zeros(2)
        if jump[e, j] or t[e] <= t0:
            return np.zeros(2)
        return (ang[e, j] - a0) / (t[e] - t0)

    def _event(
        self,
        kind: str,
        e: int,
        t: np.ndarray,
        ang: np.ndarray,
        dist: np.ndarray,
        jump: np.ndarray,
        ok: np.ndarray,
        g_now: np.ndarray,
        hgoal_now: np.ndarray | None,
    ) -> None:
        """Change the plan from sample e on, for the event `kind` found there."""
        te, a = float(t[e]), self.att
        if kind == "pending":
            _, what = self.pending.pop(0)
            if what == "select":
                self._select(e, t, ang, dist, jump, ok, g_now)
            elif a >= 0:  # a catch-up toward the attended target
                self._saccade(te, g_now, ang[e, a], self._velocity(e, t, ang, jump, a))
        elif kind == "lost":
            # Respawned, out of view or given up: hold the gaze at the target's last seen direction
            # (before any jump) and choose anew after a reaction time.
            seen_before = (
                ang[e - 1, a] if e > 0 else self.last_ang[a] if self.last_ang is not None else ang[e, a]
            )
            if not (jump[e, a] or not ok[e, a]):
                self.avoid = a  # given up: look elsewhere next
            self._release(seen_before if jump[e, a] else ang[e, a])
            self.pending = [(te + self._latency(), "select")]
        elif kind == "catch":
            self.pending.append((te + self._latency(), "catch"))
        else:  # "head": the gaze moved out of the head's dead zone
            assert hgoal_now is not None
            self._head_move(te, g_now - self.rest - hgoal_now)

    def _release(self, last_target: np.ndarray) -> None:
        """Stop pursuing: freeze the pursuit terms at the target's last seen direction."""
        self.g_base = self.g_base + self.p.pursuit_gain * (last_target - self.g_anchor)
        self.h_base = self.h_base + self.p.head_pursuit_gain * (last_target - self.h_anchor)
        self.att = -1

    def _select(
        self,
        e: int,
        t: np.ndarray,
        ang: np.ndarray,
        dist: np.ndarray,
        jump: np.ndarray,
        ok: np.ndarray,
        g_now: np.ndarray,
    ) -> None:
        """Choose what to look at next: a cube (nearer ones preferred) or, sometimes, a look around."""
        p, te, k = self.p, float(t[e]), ang.shape[1]
        assert self.att < 0, "a choice is only pending while nothing is pursued"
        cand = ok[e].copy()
        if self.avoid >= 0 and cand.sum() > 1:
            cand[self.avoid] = False
        if not cand.any() and k == 1:  # the one target is out of view: wait for it
            self.pending = [(te + RETRY, "select")]
            return
        explore = k > 1 and self.explored < MAX_EXPLORE and self.rng.random() < p.explore_probability
        if explore or not cand.any():
            aim = np.array(
                [self.rng.uniform(-EXPLORE_PITCH, EXPLORE_PITCH), self.rng.uniform(-EXPLORE_YAW, EXPLORE_YAW)]
            )
            land = self._saccade(te, g_now, aim, np.zeros(2))
            self.explored += 1
            self.pending = [(land + float(self.rng.exponential(p.explore_fixation)), "select")]
            return
        off = np.hypot(*(ang[e] - g_now).T)
        w = np.where(cand, np.exp(-(off - off[cand].min()) / p.search_scale), 0.0)
        j = int(self.rng.choice(k, p=w / w.sum()))
        self.att, self.attend_since = j, te
        self.g_anchor = ang[e, j].copy()
        self.h_anchor = ang[e, j].copy()
        self.explored, self.avoid = 0, -1
        self.fix_distance = float(dist[e, j])
        self._saccade(te, g_now, ang[e, j], self._velocity(e, t, ang, jump, j))

    def _saccade(self, te: float, g_now: np.ndarray, aim: np.ndarray, aim_velocity: np.ndarray) -> float:
        """Add a saccade at te toward `aim` (moving at `aim_velocity`); returns its landing time.

        The landing point is predicted (the target's motion during the saccade, the pursuit that
        continues under it), then undershot and scattered; the head joins if the eye would end
        outside its dead zone.
        """
        p = self.p
        d0 = float(saccade_duration(np.hypot(*(aim - g_now)), p))
        land = te + d0
        aim_land = aim + d0 * aim_velocity
        tl = np.array([land])
        plan_land = self._gaze(tl, aim_land[None] if self.att >= 0 else None)[0]
        err = aim_land - plan_land
        amp = float(np.hypot(*err))
        delta = p.undershoot * err + self.rng.normal(0.0, p.landing_scatter * amp + 1e-12, size=2)
        dur = float(saccade_duration(np.hypot(*delta), p))
        self.saccades.append(_Move(te, dur, delta))
        self.sacc_end = te + dur
        if self.own_head:
            _, goal = self._head_goal(tl, aim_land[None] if self.att >= 0 else None)
            self._head_move(te + p.head_lag, plan_land + delta - self.rest - goal[0])
        return te + dur

    def _head_wanted(self, offset: np.ndarray) -> np.ndarray:
        """Does an eye offset (n, 2) from the head goal call for a head movement?

        Outside the dead zone, and either changed by `HEAD_RECHECK` of it since the head last moved
        (the offset a movement leaves to the eye, g·r + (1 − g)·|E|, does not make the head creep
        on) or beyond what the eye comfortably reaches (then the head must bring the gaze there).
        """
        p, th = self.p, self.p.head_threshold
        moved = np.hypot(*(offset - self.head_left).T) > HEAD_RECHECK * th
        eye = offset + self.rest  # where the eye would sit in the head
        lim_p = np.where(eye[:, 0] > 0, p.eye_range_up, p.eye_range_down)
        far = np.hypot(eye[:, 0] / lim_p, eye[:, 1] / p.eye_range_yaw) > SOFT_LIMIT
        return (np.hypot(*offset.T) > th) & (moved | far)

    def _head_move(self, t0: float, offset: np.ndarray) -> None:
        if not self._head_wanted(offset[None])[0]:
            return
        shift = head_shift(offset, self.p)
        dur = float(head_duration(float(np.hypot(*shift)), self.p))
        self.head_moves.append(_Move(t0, dur, shift, head=True))
        self.h_pending = self.h_pending + shift
        self.head_end = max(self.head_end, t0 + dur)
        self.head_left = offset - shift

    # --- render -------------------------------------------------------------------------------

    def render(self, plan: Plan, head_forward: np.ndarray | None = None) -> Samples:
        """Eyes (and the participant's own head) at the plan's times; pure given the plan.

        Args:
            plan: from `plan`.
            head_forward: (n, 3) head directions when a controller moves the head (`own_head=False`).
        """
        p, t, n = self.p, plan.t, plan.t.shape[0]
        if (head_forward is None) == (not self.own_head):
            raise ValueError("pass head_forward exactly when the participant does not move its own head")
        if n == 1:
            return self._render_one(plan, head_forward)
        if head_forward is None:
            forward = direction_from_pitch_yaw(plan.head + self.wander.at(t))
        else:
            forward = normalize(np.asarray(head_forward, dtype=np.float64).reshape(n, 3))
        r = head_rotation(forward)  # (n, 3, 3) head -> world
        look = direction_from_pitch_yaw(plan.gaze + self.drift.at(t))  # (n, 3) world
        point = self.origin + look * plan.distance[:, None]  # the 3-D point both eyes converge on
        eyes_world = self.origin + np.matmul(r, p.eye_offsets.T).transpose(0, 2, 1)  # (n, 2, 3)
        d = normalize(point[:, None, :] - eyes_world)
        d_head = np.matmul(d, r)  # R^T d per eye: the VOR keeps the eyes on the point as the head turns
        a = pitch_yaw(d_head) + self.bias + self.white.at(t).reshape(n, 2, 2)
        # Oculomotor range: an ellipse with separate up and down limits, approached softly (the
        # eye slows into it) rather than hit like a wall.
        lim_p = np.where(a[..., 0] > 0, p.eye_range_up, p.eye_range_down)
        s = np.hypot(a[..., 0] / lim_p, a[..., 1] / p.eye_range_yaw)
        soft = np.where(
            s > SOFT_LIMIT, SOFT_LIMIT + (1 - SOFT_LIMIT) * np.tanh((s - SOFT_LIMIT) / (1 - SOFT_LIMIT)), s
        )
        a = a * (soft / np.maximum(s, 1e-12))[..., None]
        eyes = direction_from_pitch_yaw(a)  # (n, 2, 3)
        closed = self.blinks.closed(t)
        eyes[closed] = 0.0
        world = np.matmul(eyes, r.transpose(0, 2, 1))
        return Samples(
            t=t,
            gaze=plan.gaze,
            head=forward,
            eye_left=eyes[:, 0],
            eye_right=eyes[:, 1],
            valid_left=~closed[:, 0],
            valid_right=~closed[:, 1],
            world_left=world[:, 0],
            world_right=world[:, 1],
            attended=plan.attended,
            distance=plan.distance,
        )

    def _render_one(self, plan: Plan, head_forward: np.ndarray | None) -> Samples:
        """`render` of a one-sample plan (the online form at 90 Hz) in plain floats: numpy's
        per-call overhead on (1, ...) arrays was ~0.6 ms a sample. The same steps in the same
        order; sin, cos, atan2 and sqrt agree with numpy's to the bit, hypot and tanh to an ulp."""
        p, t0 = self.p, float(plan.t[0])
        if head_forward is None:
            hp, hy = plan.head[0].tolist()
            wp, wy = self.wander.one(t0)
            fwd = direction_one(hp + wp, hy + wy)
        else:
            fwd = unit_one(*np.asarray(head_forward, dtype=np.float64).reshape(3).tolist())
        axes = head_axes(*fwd)
        right, up, f = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)) if axes is None else axes
        gp, gy = plan.gaze[0].tolist()
        dp, dy = self.drift.one(t0)
        lx, ly, lz = direction_one(gp + dp, gy + dy)  # world gaze
        dist = float(plan.distance[0])
        ox, oy, oz = self._origin
        px, py, pz = ox + lx * dist, oy + ly * dist, oz + lz * dist  # the point both eyes converge on
        white = self.white.one(t0)
        closed = self.blinks.closed_one(t0)
        eyes, world = [], []
        for e in (0, 1):
            if closed[e]:  # exact zeros, in the head and in the world
                eyes.append((0.0, 0.0, 0.0))
                world.append((0.0, 0.0, 0.0))
                continue
            a, b, c = self._eye_offsets[e]
            ex = ox + (right[0] * a + up[0] * b + f[0] * c)  # the eye in the world
            ey = oy + (right[1] * a + up[1] * b + f[1] * c)
            ez = oz + (right[2] * a + up[2] * b + f[2] * c)
            dx, dy_, dz = unit_one(px - ex, py - ey, pz - ez)
            hx = right[0] * dx + right[1] * dy_ + right[2] * dz  # R^T d: the VOR
            hy_ = up[0] * dx + up[1] * dy_ + up[2] * dz
            hz = f[0] * dx + f[1] * dy_ + f[2] * dz
            bp, by = self._bias[e]
            ap = math.atan2(hy_, hz) + bp + white[2 * e]
            ay = math.atan2(hx, hz) + by + white[2 * e + 1]
            lim_p = p.eye_range_up if ap > 0 else p.eye_range_down
            r = math.hypot(ap / lim_p, ay / p.eye_range_yaw)
            soft = (
                SOFT_LIMIT + (1 - SOFT_LIMIT) * math.tanh((r - SOFT_LIMIT) / (1 - SOFT_LIMIT))
                if r > SOFT_LIMIT
                else r
            )
            scale = soft / max(r, 1e-12)
            qx, qy, qz = direction_one(ap * scale, ay * scale)
            eyes.append((qx, qy, qz))
            world.append(
                (
                    right[0] * qx + up[0] * qy + f[0] * qz,
                    right[1] * qx + up[1] * qy + f[1] * qz,
                    right[2] * qx + up[2] * qy + f[2] * qz,
                )
            )
        return Samples(
            t=plan.t,
            gaze=plan.gaze,
            head=np.array([fwd]),
            eye_left=np.array([eyes[0]]),
            eye_right=np.array([eyes[1]]),
            valid_left=np.array([not closed[0]]),
            valid_right=np.array([not closed[1]]),
            world_left=np.array([world[0]]),
            world_right=np.array([world[1]]),
            attended=plan.attended,
            distance=plan.distance,
        )
