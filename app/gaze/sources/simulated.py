"""The simulated participant as a live source: it looks at the live task's targets while the
controller moves the head, so a whole study can run with nobody present."""

from __future__ import annotations

import time

import numpy as np

from app.gaze.sources.base import GazeSample
from app.gaze.synthetic.online import OnlineParticipant

TARGET = "target"


class SimulatedParticipantSource:
    """Closed-loop source: `begin` each trial, `observe` the scene each tick, then `latest`."""

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self.participant = OnlineParticipant(seed=seed, start_on_target=False)
        self._t0: float | None = None
        self._sample: GazeSample | None = None
        self._trials = 0
        self._kinds: tuple[tuple[str, ...], np.ndarray] | None = None

    def begin(self, seed: int) -> None:
        """A new trial: fresh behaviour (seeded from the source's seed and the trial's)."""
        self._trials += 1
        self.participant.reset(self.seed * 1_000_003 + seed + self._trials)
        self._t0 = None
        self._sample = None

    def observe(
        self, t: float, positions: np.ndarray, kinds: tuple[str, ...], head_forward: np.ndarray
    ) -> None:
        if self._t0 is None:
            self._t0 = t - 1e-3
        if self._kinds is None or self._kinds[0] is not kinds:  # one task's kinds: converted once
            self._kinds = (kinds, np.array([k == TARGET for k in kinds]))
        who = self.participant
        left, right = who.sample(t - self._t0, positions, head_forward, eligible=self._kinds[1])
        assert who.last is not None
        # A closed eye is an exact zero vector, an open one a unit vector: the validity is the model's.
        valid_l, valid_r = bool(who.last.valid_left[0]), bool(who.last.valid_right[0])
        # Stamped on the local clock like every live sample; the model itself runs on task time.
        self._sample = GazeSample(time.monotonic(), left, right, valid_l, valid_r)

    def latest(self) -> GazeSample | None:
        return self._sample

    def close(self) -> None:
        pass
