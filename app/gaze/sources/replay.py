"""Replay a recorded trial as a live source, on the local clock from the first read."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from app.gaze.sources.base import GazeSample
from app.gaze.trial import Trial


class ReplaySource:
    """The recording's rows in real time; after its last row the source goes stale (as a lost tracker)."""

    def __init__(self, trial: Trial, *, clock: Callable[[], float] = time.monotonic) -> None:
        self.trial = trial
        self.clock = clock
        self._t0: float | None = None
        self._offsets = (trial.t_ms - trial.t_ms[0]) / 1000.0

    def latest(self) -> GazeSample | None:
        now = self.clock()
        if self._t0 is None:
            self._t0 = now
        i = int(np.searchsorted(self._offsets, now - self._t0, side="right")) - 1
        tr = self.trial
        return GazeSample(
            self._t0 + float(self._offsets[i]),
            tr.eye_left[i],
            tr.eye_right[i],
            bool(tr.valid_left[i]),
            bool(tr.valid_right[i]),
            tr.head[i],
        )

    def close(self) -> None:
        pass
