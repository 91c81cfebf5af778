"""The online form of a synthetic participant, for the live runtime: it looks at the live task's
targets while a controller (not the participant) moves the head.

It is the batch model (`Participant`) advanced one sample at a time with `own_head=False`: the same
plan, perception delay, saccades, pursuit, vergence, VOR, noise, limits and blinks.

The target history is kept incrementally (a preallocated buffer, appended to and trimmed from the
front), so a sample costs the same whatever the history's length: each call perceives only its own
time, from views of the buffer.
"""

from __future__ import annotations

import numpy as np

from app.gaze.synthetic.model import ParticipantParams, draw_params
from app.gaze.synthetic.participant import Participant, Samples, perceive

HISTORY_S = 0.5  # target history kept for perception (longer than any perception delay)
_CAPACITY = 256  # history rows held before the kept ones are moved back to the buffer's start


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
        # History rows [_lo, _n) of the buffers are the kept target states, oldest first.
        self._hist_t = np.zeros(_CAPACITY)
        self._hist_pos: np.ndarray | None = None  # (capacity, K, 3), sized by the first sample
        self._lo = self._n = 0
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
        t = float(t)
        if self._hist_pos is None:
            self._hist_pos = np.zeros((_CAPACITY,) + pos.shape)
        elif pos.shape != self._hist_pos.shape[1:]:
            raise ValueError("the number of targets changed within a trial; call reset()")
        if self._n > self._lo and not t > self._hist_t[self._n - 1]:
            raise ValueError(f"sample times must increase: {t} after {self._hist_t[self._n - 1]}")
        self._append(t, pos)
        # Forget what is older than the history (at least the newest row stays).
        hist_t, lo = self._hist_t, self._lo
        while hist_t[lo] < t - HISTORY_S:
            lo += 1
        self._lo = lo
        now = np.array([t])
        seen = perceive(now, hist_t[lo : self._n], self._hist_pos[lo : self._n], self.params.perception_delay)
        mask = np.ones(pos.shape[0], dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
        forward = np.asarray(head_forward, dtype=np.float64).reshape(1, 3)
        self.last = self._who.advance(now, seen, mask, forward)
        return self.last.eye_left[0].copy(), self.last.eye_right[0].copy()

    def _append(self, t: float, pos: np.ndarray) -> None:
        assert self._hist_pos is not None
        if self._n == self._hist_t.shape[0]:  # full: move the kept rows back to the start
            kept = self._n - self._lo
            if kept == self._n:  # all still kept (a rate far above 500 Hz): grow instead
                self._hist_t = np.concatenate([self._hist_t, np.zeros_like(self._hist_t)])
                self._hist_pos = np.concatenate([self._hist_pos, np.zeros_like(self._hist_pos)])
            else:
                self._hist_t[:kept] = self._hist_t[self._lo : self._n]
                self._hist_pos[:kept] = self._hist_pos[self._lo : self._n]
                self._lo, self._n = 0, kept
        self._hist_t[self._n] = t
        self._hist_pos[self._n] = pos
        self._n += 1
