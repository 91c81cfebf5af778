"""The closed-loop (autoregressive) rollout of spec D.3, batched over trials.

Per held-out trial: the gaze target point of every row (spec D.2, blinks filled), a virtual head
started at the recorded first head direction, and at each step both eyes aimed at the target from
the simulated head (eye origins offset in the head frame, a little seeded Gaussian aiming noise,
the eye-in-head direction clamped as in D.3); the controller's (Δpitch, Δyaw) rotates the head.

Decisions (spec D.3 / F.9):
- The updated head is compared with the recorded head at t + 1 (the step it predicts), not at t.
- The head frame is `geometry.head_rotation(h)` (no roll), the frame the target points were built
  in. The head update adds the output to the head's pitch/yaw (see `advance`), not D.3's rotation
  by the rotation vector (-Δpitch, Δyaw, 0), so a controller that outputs the recorded changes
  reproduces the recorded head exactly.
- All trials run as one batch per controller. Trials are sorted longest first; at step t only the
  leading trials that are still running are stepped, and `Controller.narrow` drops the state of
  finished ones, so no step is wasted on padding and no trial is truncated.
- Noise is drawn per trial from its own seeded stream, so a trial's rollout does not depend on which
  other trials share its batch.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from app.controllers.base import Controller, single_thread
from app.gaze.resample import downsample
from app.gaze.trial import Trial
from app.geometry import (
    DEFAULT_EYE_OFFSETS,
    DEFAULT_HEAD_ORIGIN,
    angle_between,
    focal_points_for_trial,
)


@dataclass(frozen=True)
class RolloutConfig:
    eye_offsets: tuple[tuple[float, float, float], ...] = tuple(map(tuple, DEFAULT_EYE_OFFSETS))  # (2, 3) m
    head_origin: tuple[float, float, float] = tuple(DEFAULT_HEAD_ORIGIN)  # m, world
    noise_deg: float = 0.5  # std of the aiming noise per eye and axis
    seed: int = 0
    start: Literal["recorded", "forward"] = "recorded"  # first head direction; D.3 used (0, 0, 1)
    # D.3's eye-in-head clamp: a circle of radius 0.5 around (0, -0.1) in (x, y), and z >= 0.825.
    clamp_radius: float = 0.5
    clamp_center_y: float = -0.1
    clamp_min_z: float = 0.825


@dataclass(frozen=True)
class Case:
    """One sequence to roll out: a held-out trial at one shift s of rows[s::k]."""

    participant: str
    task: str
    index: int
    shift: int
    targets: np.ndarray  # (T, 3) world gaze target per step
    head: np.ndarray  # (T, 3) recorded head direction per step

    @property
    def key(self) -> str:
        return f"{self.participant}/{self.task}/{self.index}/{self.shift}"

    def __len__(self) -> int:
        return int(self.head.shape[0])


def make_cases(trials: Sequence[Trial], rate_divisor: int, config: RolloutConfig) -> list[Case]:
    """Cases for a controller running at 90 / rate_divisor Hz from trials on the head-change rows."""
    out = []
    for trial in trials:
        points, _ = focal_points_for_trial(
            trial, np.asarray(config.eye_offsets), np.asarray(config.head_origin)
        )
        if not np.isfinite(points).all():
            continue  # no row with both eyes open: nothing to aim at
        for s in range(rate_divisor):
            rows = downsample(trial, rate_divisor, s)
            if len(rows) < 2:
                continue
            idx = np.arange(s, len(trial), rate_divisor)
            out.append(Case(trial.participant, trial.task, trial.index, s, points[idx], rows.head))
    return out


@dataclass
class RolloutResult:
    """Per case: the simulated head and its angle to the recorded head, steps 1..T-1."""

    cases: list[Case]
    heads: list[np.ndarray] = field(default_factory=list)  # (T, 3) each; row 0 is the start
    angles: list[np.ndarray] = field(default_factory=list)  # (T - 1,) radians each

    def mse(self) -> np.ndarray:
        """(cases,) mean squared angle between simulated and recorded head, rad²."""
        return np.array([float(np.mean(a**2)) for a in self.angles])

    def mean_angle_deg(self) -> np.ndarray:
        """(cases,) mean angle between simulated and recorded head, degrees."""
        return np.degrees([float(np.mean(a)) for a in self.angles])


def _noise(case: Case, config: RolloutConfig) -> np.ndarray:
    """(T, 2, 2) aiming noise (rad) for both eyes' x, y; a stream per case key and seed."""
    rng = np.random.default_rng([config.seed, zlib.crc32(case.key.encode())])
    return rng.normal(0.0, np.radians(config.noise_deg), size=(len(case), 2, 2))


def clamp_eye(d: np.ndarray, config: RolloutConfig) -> np.ndarray:
    """(..., 3) eye-in-head directions -> clamped and renormalized (spec D.3 "ellipse"), in place.

    a = x, b = y - c_y, n = |(a, b)|, m = min(r, n)/n; x = m·a, y = m·b + c_y, z = max(z_min, z).
    """
    a = d[..., 0]
    b = d[..., 1]
    b -= config.clamp_center_y
    n = np.sqrt(a * a + b * b)
    m = np.minimum(config.clamp_radius, n) / np.maximum(n, 1e-12)  # n = 0: nothing to scale
    a *= m
    b *= m
    b += config.clamp_center_y
    np.maximum(d[..., 2], config.clamp_min_z, out=d[..., 2])
    d /= np.sqrt(np.einsum("...i,...i->...", d, d))[..., None]
    return d


class _Batch:
    """The cases of one rollout, longest first, as arrays padded to the longest case."""

    def __init__(self, cases: Sequence[Case], config: RolloutConfig) -> None:
        self.order = sorted(range(len(cases)), key=lambda i: -len(cases[i]))
        ordered = [cases[i] for i in self.order]
        self.lengths = np.array([len(c) for c in ordered])
        t_max = int(self.lengths.max())
        b = len(ordered)
        self.targets = np.zeros((t_max, b, 3))  # time-major: each step reads one contiguous slab
        self.truth = np.zeros((t_max, b, 3))
        self.noise = np.zeros((t_max, b, 2, 2))
        for j, c in enumerate(ordered):
            n = len(c)
            self.targets[:n, j] = c.targets
            self.truth[:n, j] = c.head
            self.noise[:n, j] = _noise(c, config)
        # active[t] = how many leading cases still have a step t -> t + 1
        self.active = (self.lengths[None, :] > np.arange(1, t_max)[:, None]).sum(axis=1)  # (T - 1,)


def observe(
    head: np.ndarray,
    targets: np.ndarray,
    noise: np.ndarray,
    offsets: np.ndarray,
    origin: np.ndarray,
    config: RolloutConfig,
) -> np.ndarray:
    """(B, 9) observation of both eyes aimed at `targets` (B, 3) from heads `head` (B, 3, unit).

    This is the rollout's hot loop (a few dozen numpy calls per step for the whole batch), so it
    builds `geometry.head_rotation` for unit forwards directly: right = normalize(world_up x f) =
    (f_z, 0, -f_x)/|.|, up = f x right. Tests check it against the geometry functions.

    Args:
        noise: (B, 2, 2) aiming noise in radians, added to each eye's head-frame (x, y).
    """
    b = head.shape[0]
    fx, fy, fz = head[:, 0], head[:, 1], head[:, 2]
    inv = 1.0 / np.maximum(np.sqrt(fx * fx + fz * fz), 1e-12)
    r = np.zeros((b, 3, 3))  # head -> world, columns right, up, forward
    r[:, 0, 0] = fz * inv
    r[:, 2, 0] = -fx * inv
    r[:, 0, 1] = fy * r[:, 2, 0]
    r[:, 1, 1] = fz * r[:, 0, 0] - fx * r[:, 2, 0]
    r[:, 2, 1] = -fy * r[:, 0, 0]
    r[:, :, 2] = head
    eyes = np.matmul(offsets, r.transpose(0, 2, 1))  # (B, 2, 3) = R·offset per eye
    d = targets[:, None, :] - origin - eyes  # (B, 2, 3) eye -> target, world
    d = np.matmul(d, r)  # (B, 2, 3) = R^T d per eye: into the head frame
    d /= np.sqrt(np.einsum("bei,bei->be", d, d))[..., None]
    d[:, :, :2] += noise
    obs = np.empty((b, 9))
    obs[:, :6] = clamp_eye(d, config).reshape(b, 6)
    obs[:, 6:] = head
    return obs


def advance(head: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Heads (B, 3) turned by controller outputs (B, 2) = (Δpitch, Δyaw), the exact inverse of the targets.

    Training targets are differences of pitch = atan2(y, z) and yaw = atan2(x, z), so the head moves
    to the direction whose pitch/yaw are the old ones plus the output. D.3 instead rotates the
    vector by the rotation vector (-Δpitch, Δyaw, 0), which agrees only near straight ahead (a
    turn about world x changes atan2(y, z) by less than its angle once the head is yawed):
    replaying recorded changes through it drifts ~2° in 1.3 s, through this not at all.

    Same numbers as `direction_from_pitch_yaw(pitch_yaw(head) + out)`, written out for the hot loop
    (tests compare the two). One head (the live loop) takes plain floats: the same operations in
    the same order (einsum sums x² + z² first, then y²), ~10x cheaper than numpy on (1, 3).
    """
    if head.shape == (1, 3) and out.shape == (1, 2):
        hx, hy, hz = head[0].tolist()
        dp, dw = out[0].tolist()
        p1 = math.atan2(hy, hz) + dp
        w1 = math.atan2(hx, hz) + dw
        cp1, cw1 = math.cos(p1), math.cos(w1)
        vx, vy, vz = math.sin(w1) * cp1, math.sin(p1) * cw1, cp1 * cw1
        n = math.sqrt((vx * vx + vz * vz) + vy * vy)
        return np.array([[vx / n, vy / n, vz / n]])
    p = np.arctan2(head[:, 1], head[:, 2]) + out[:, 0]  # (B,)
    w = np.arctan2(head[:, 0], head[:, 2]) + out[:, 1]
    cp, cw = np.cos(p), np.cos(w)
    v = np.stack([np.sin(w) * cp, np.sin(p) * cw, cp * cw], axis=1)  # (B, 3)
    v /= np.sqrt(np.einsum("bi,bi->b", v, v))[:, None]
    return v


def rollout(controller: Controller, cases: Sequence[Case], config: RolloutConfig) -> RolloutResult:
    """Run all cases as one batch through `controller` (see the module docstring)."""
    if not cases:
        return RolloutResult(cases=[])
    with single_thread():
        return _rollout(controller, cases, config)


def _rollout(controller: Controller, cases: Sequence[Case], config: RolloutConfig) -> RolloutResult:
    batch = _Batch(cases, config)
    offsets = np.asarray(config.eye_offsets, dtype=np.float64)
    origin = np.asarray(config.head_origin, dtype=np.float64)
    t_max, b = batch.truth.shape[:2]
    heads = np.zeros((t_max, b, 3))
    heads[0] = batch.truth[0] if config.start == "recorded" else np.array([0.0, 0.0, 1.0])
    controller.reset(b)
    held = b
    for t, n in enumerate(batch.active):
        if n < held:
            controller.narrow(n)
            held = n
        h = heads[t, :n]
        obs = observe(h, batch.targets[t, :n], batch.noise[t, :n], offsets, origin, config)
        heads[t + 1, :n] = advance(h, controller.step(obs))
    angles = angle_between(heads[1:], batch.truth[1:])  # (T - 1, B); padding rows are never read
    result = RolloutResult(cases=list(cases), heads=[np.empty(0)] * b, angles=[np.empty(0)] * b)
    for j, i in enumerate(batch.order):
        n = int(batch.lengths[j])
        result.heads[i] = heads[:n, j].copy()
        result.angles[i] = angles[: n - 1, j].copy()
    return result
