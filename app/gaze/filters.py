"""Live gaze smoothing: the exponential moving average the paper applied before the controller."""

from __future__ import annotations

import math

import numpy as np

from app.gaze.sources.base import GazeSample


class EmaFilter:
    """Per-eye EMA of unit vectors, renormalized; a closed eye holds its last filtered direction.

    `alpha` is the weight of the new sample (the paper's factor 0.1 at the exo loop). One sample of
    two eyes is six numbers: the arithmetic runs on plain floats (numpy's per-call overhead on
    (2, 3) arrays was most of the filter's cost at 90 Hz), with numpy's operations and order.
    """

    def __init__(self, alpha: float) -> None:
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {alpha}")
        self.alpha = alpha
        self._state: list[list[float]] | None = None  # left, right: [x, y, z]

    def reset(self) -> None:
        self._state = None

    def __call__(self, sample: GazeSample) -> np.ndarray:
        """(2, 3) filtered left and right eye directions."""
        new = [np.asarray(sample.eye_left, dtype=np.float64).tolist()]
        new.append(np.asarray(sample.eye_right, dtype=np.float64).tolist())
        valid = (bool(sample.valid_left), bool(sample.valid_right))
        if self._state is None:
            if not (valid[0] or valid[1]):
                return np.tile([0.0, 0.0, 1.0], (2, 1))  # nothing seen yet: straight ahead
            # Seed a closed eye from the open one so both start from a real direction.
            seed = new[0] if valid[0] else new[1]
            self._state = [new[e] if valid[e] else list(seed) for e in (0, 1)]
            return np.array(self._state)
        a, b = 1.0 - self.alpha, self.alpha
        for e in (0, 1):
            if not valid[e]:
                continue  # a closed eye holds its state
            s, v = self._state[e], new[e]
            x, y, z = a * s[0] + b * v[0], a * s[1] + b * v[1], a * s[2] + b * v[2]
            n = math.sqrt(x * x + y * y + z * z)
            # Opposite unit vectors can cancel exactly: numpy's 0/0 is NaN, and so is this.
            self._state[e] = [x / n, y / n, z / n] if n > 0.0 else [math.nan] * 3
        return np.array(self._state)
