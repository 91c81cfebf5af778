"""A scripted random source: the engine's draws, in order, with the ranges it asked for."""

from __future__ import annotations

from collections.abc import Iterable

import pytest


class ScriptedRandom:
    """Returns the given values in order (then `fill`) and records every (low, high) requested."""

    def __init__(self, values: Iterable[float], fill: float | None = None) -> None:
        self.values = list(values)
        self.fill = fill
        self.calls: list[tuple[float, float]] = []

    def uniform(self, low: float, high: float) -> float:
        self.calls.append((low, high))
        if self.values:
            return self.values.pop(0)
        if self.fill is None:
            raise AssertionError("the engine drew more values than the test scripted")
        return self.fill


@pytest.fixture
def scripted() -> type[ScriptedRandom]:
    return ScriptedRandom
