"""Gaze pushed by a VR app over the WebSocket ingest endpoint: the newest sample wins."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import numpy as np

from app.gaze.sources.base import GazeSample, sample_from_row


class PushedGazeSource:
    """Holds the newest pushed sample; `push` is called from the web server's thread."""

    def __init__(self, *, mirrored_x: bool = False) -> None:
        self.mirrored_x = mirrored_x
        self._lock = threading.Lock()
        self._sample: GazeSample | None = None
        self.received = 0

    def push(self, values: Sequence[float], t: float | None = None) -> None:
        """6 or 9 numbers (eyes, optional head), in the same layout as the LSL source."""
        row = np.asarray(values, dtype=np.float64)
        if row.shape not in ((6,), (9,)) or not np.all(np.isfinite(row)):
            raise ValueError("a gaze sample is 6 or 9 finite numbers: left eye, right eye[, head]")
        sample = sample_from_row(time.monotonic() if t is None else t, row, mirrored_x=self.mirrored_x)
        with self._lock:
            self._sample = sample
            self.received += 1

    def latest(self) -> GazeSample | None:
        with self._lock:
            return self._sample

    def close(self) -> None:
        pass
