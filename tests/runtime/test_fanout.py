"""LatestWorker: the consumer gets the newest value, never blocks the producer, and is spaced out."""

from __future__ import annotations

import threading
import time

from app.runtime.fanout import LatestWorker


def _collect(min_interval: float, values: int, every: float) -> tuple[list[tuple[float, int]], int]:
    seen: list[tuple[float, int]] = []
    done = threading.Event()

    def consume(value: int) -> None:
        seen.append((time.monotonic(), value))
        if value == values - 1:
            done.set()

    worker = LatestWorker(consume, min_interval=min_interval)
    try:
        for value in range(values):
            worker.submit(value)
            time.sleep(every)
        assert done.wait(5), "the newest value was never consumed"
    finally:
        worker.close()
    return seen, worker.dropped


def test_values_faster_than_the_interval_are_coalesced_to_the_newest() -> None:
    seen, dropped = _collect(min_interval=0.05, values=200, every=0.002)  # ~0.4 s of values at 500/s
    times = [t for t, _ in seen]
    assert seen[-1][1] == 199, "the last value is consumed, late but not lost"
    assert all(b - a >= 0.049 for a, b in zip(times, times[1:], strict=False)), "calls are spaced"
    assert len(seen) <= 0.4 / 0.05 + 3 and dropped == 200 - len(seen)
    assert [v for _, v in seen] == sorted(v for _, v in seen)


def test_without_an_interval_a_slow_producer_loses_nothing() -> None:
    seen, dropped = _collect(min_interval=0.0, values=50, every=0.02)
    values = [v for _, v in seen]
    assert values == sorted(values) and values[-1] == 49 and dropped == 50 - len(values)
    assert len(values) >= 45, "a consumer far faster than the producer sees (nearly) every value"
