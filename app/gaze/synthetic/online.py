"""The online form of a synthetic participant, for the live runtime: it looks at the live task's
targets while a controller (not the participant) moves the head.

It is the batch model (`Participant`) advanced one sample at a time with `own_head=False`: the same
plan, perception delay, saccades, pursuit, vergence, VOR, noise, limits and blinks.
"""

from __future__ import annotations

import numpy as np

from app.gaze.synthetic.model import ParticipantParams, draw_params
from app.gaze.synthetic.participant import Participant, Samples, perceive

HISTORY_S = 0.5  # target history kept for perception (longer than any perception delay)


class OnlineParticipant:
    """A simulated participant answering one gaze sample per call.

    Args:
        params: the participant; default: drawn from `PARAM_RANGES` with the seed.
        seed: seeds the parameters (when not given) and the participant's behaviour.
        start_on_target: look at the nearest eligible target from the first sample on (as after a
            countdown); otherwise the first look comes after a reaction time.
    """

    def __init__(
        self, params: ParticipantParams | None = None, *, seed: int = 0, start_on_target: bool = False
    ) -> None:
        self._fixed_params = params
        self._start_on_target = start_on_target
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Start a new trial: fresh state and history, behaviour seeded with `seed`."""
        self.params = self._fixed_params or draw_params(np.random.default_rng(seed))
        self._who = Participant(self.params, seed, own_head=False, start_on_target=self._start_on_target)
        self._t: list[float] = []
        self._pos: list[np.ndarray] = []
        self.last: Samples | None = None

    def sample(
        self,
        t: float,
        targets_world: np.ndarray,
        head_forward: np.ndarray,
        *,
        eligible: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The eyes at time `t` (s, increasing across calls) for the scene as it is now.

        Args:
            t: time of this sample, seconds since the trial started.
            targets_world: (K, 3) target centres, world frame (K fixed within a trial).
            head_forward: (3,) the head's forward direction in the world (moved by the controller).
            eligible: (K,) bool, the targets the participant wants to look at (default: all);
                distractors are not eligible.

        Returns:
            (eye_left, eye_right): (3,) eye-in-head unit vectors, exact zeros while that eye is closed.
        """
        pos = np.asarray(targets_world, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ValueError(f"targets_world must be (K, 3), got {pos.shape}")
        if self._pos and pos.shape != self._pos[-1].shape:
            raise ValueError("the number of targets changed within a trial; call reset()")
        if self._t and not t > self._t[-1]:
            raise ValueError(f"sample times must increase: {t} after {self._t[-1]}")
        self._t.append(float(t))
        self._pos.append(pos.copy())
        while self._t[0] < t - HISTORY_S:
            self._t.pop(0)
            self._pos.pop(0)
        now = np.array([float(t)])
        seen = perceive(now, np.array(self._t), np.stack(self._pos), self.params.perception_delay)
        mask = np.ones(pos.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
        forward = np.asarray(head_forward, dtype=np.float64).reshape(1, 3)
        self.last = self._who.advance(now, seen, mask, forward)
        return self.last.eye_left[0].copy(), self.last.eye_right[0].copy()
