"""Hand the newest value to a slow consumer on its own thread, so the paced loop never waits on it."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class LatestWorker(Generic[T]):
    """Calls `consume(value)` on a worker thread with the newest submitted value; older ones are dropped.

    `min_interval` (s) spaces the calls: values that arrive faster are coalesced to the newest, which
    is still consumed once the interval has passed (a sped-up simulated trial would otherwise render
    thousands of scene updates a second for a browser that shows 60).
    """

    def __init__(
        self, consume: Callable[[T], None], name: str = "latest-worker", min_interval: float = 0.0
    ) -> None:
        self._consume = consume
        self._min_interval = min_interval
        self._value: T | None = None
        self._has_value = False
        self._cond = threading.Condition()
        self._closed = False
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, value: T) -> None:
        with self._cond:
            if self._has_value:
                self.dropped += 1
            self._value, self._has_value = value, True
            self._cond.notify()

    def _run(self) -> None:
        ready_at = 0.0
        while True:
            with self._cond:
                while not self._closed:
                    if not self._has_value:
                        self._cond.wait()
                    elif (wait := ready_at - time.monotonic()) > 0:
                        self._cond.wait(wait)
                    else:
                        break
                if self._closed:
                    return
                value, self._has_value = self._value, False
            self._consume(value)  # type: ignore[arg-type]
            ready_at = time.monotonic() + self._min_interval

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout=2.0)
