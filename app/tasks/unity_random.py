"""UnityEngine.Random re-implemented (xorshift128), so a DC session's draws can be replayed exactly.

The app seeds it with 43 once, before Linear trial 0, and every task draws from the same stream
(spec A.8). With this stream the shipped recordings' waypoints and spawn points are reproduced to
the logged precision (e.g. Linear trial 0 starts (2.054, -9.668), (3.998, 14.359)), which lets the
replay reconstruct what the object files did not log (arc paths, avoid-task blue cubes).
Unity computes in float32; float64 here differs by ~1e-7 relative, far below the logged digits.
"""

from __future__ import annotations

_MASK = 0xFFFFFFFF
_MULTIPLIER = 1812433253  # Unity's InitState seeding constant (the Mersenne-Twister init multiplier)


class UnityRandom:
    """`Random.InitState(seed)`, `Random.value` and `Random.Range(float, float)`; counts its draws."""

    def __init__(self, seed: int = 43) -> None:
        x = seed & _MASK
        y = (x * _MULTIPLIER + 1) & _MASK
        z = (y * _MULTIPLIER + 1) & _MASK
        w = (z * _MULTIPLIER + 1) & _MASK
        self._state = (x, y, z, w)
        self.draws = 0

    def next_uint(self) -> int:
        """One xorshift128 step (Marsaglia 2003, the (11, 8, 19) triple Unity uses)."""
        x, y, z, w = self._state
        t = (x ^ (x << 11)) & _MASK
        w_new = (w ^ (w >> 19) ^ t ^ (t >> 8)) & _MASK
        self._state = (y, z, w, w_new)
        self.draws += 1
        return w_new

    def value(self) -> float:
        """`Random.value`: 23 random bits scaled to [0, 1] (both ends included)."""
        return (self.next_uint() & 0x7FFFFF) / 8388607.0

    def uniform(self, low: float, high: float) -> float:
        """`Random.Range(low, high)` for floats: Unity interpolates from `high` toward `low` by `value`."""
        t = self.value()
        return high - (high - low) * t

    def skip(self, n: int) -> None:
        """Discard n draws (e.g. those a trial made before the one being replayed)."""
        for _ in range(n):
            self.next_uint()
