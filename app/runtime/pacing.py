"""A paced loop on absolute deadlines: late ticks are counted as missed, never bunched up."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Pacer:
    """Yields tick indices at `hz` until `stop` is set; records when each tick actually ran."""

    hz: float
    stop: threading.Event = field(default_factory=threading.Event)
    # A tick that starts later than this fraction of a period is missed: its slot is skipped.
    late_fraction: float = 0.5
    starts: list[float] = field(default_factory=list)
    missed: int = 0

    def ticks(self, n: int) -> Iterator[int]:
        period = 1.0 / self.hz
        t0 = time.perf_counter()
        tick = 0
        while tick < n and not self.stop.is_set():
            deadline = t0 + tick * period
            delay = deadline - time.perf_counter()
            if delay > 0:
                # Sleep all the way: the wake-up comes ~0.1 ms late, alike on every tick. No spin
                # for a tighter start: a spinning thread holds the GIL, which every other session,
                # viewer and viser thread of the process then waits on.
                self.stop.wait(delay)
            now = time.perf_counter()
            if now - deadline > self.late_fraction * period:
                skipped = int((now - deadline) / period)
                self.missed += skipped
                tick += skipped
                if tick >= n:
                    break
            self.starts.append(time.perf_counter())
            yield tick
            tick += 1

    def jitter_ms(self) -> np.ndarray:
        """|actual period - nominal period| per tick, in ms."""
        if len(self.starts) < 2:
            return np.zeros(0)
        return np.abs(np.diff(self.starts) - 1.0 / self.hz) * 1000.0
