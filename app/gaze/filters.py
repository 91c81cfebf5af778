"""Live gaze smoothing: the exponential moving average the paper applied before the controller."""

from __future__ import annotations

import numpy as np

from app.gaze.sources.base import GazeSample


class EmaFilter:
    """Per-eye EMA of unit vectors, renormalized; a closed eye holds its last filtered direction.

    `alpha` is the weight of the new sample (the paper's factor 0.1 at the exo loop).
    """

    def __init__(self, alpha: float) -> None:
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {alpha}")
        self.alpha = alpha
        self._state: np.ndarray | None = None  # (2, 3) left, right

    def reset(self) -> None:
        self._state = None

    def __call__(self, sample: GazeSample) -> np.ndarray:
        """(2, 3) filtered left and right eye directions."""
        new = np.stack([sample.eye_left, sample.eye_right])
        valid = np.array([sample.valid_left, sample.valid_right])
        if self._state is None:
            if not valid.any():
                return np.tile([0.0, 0.0, 1.0], (2, 1))  # nothing seen yet: straight ahead
            # Seed a closed eye from the open one so both start from a real direction.
            self._state = np.where(valid[:, None], new, new[valid][0])
            return self._state.copy()
        blended = (1.0 - self.alpha) * self._state + self.alpha * new
        blended /= np.linalg.norm(blended, axis=1, keepdims=True)
        self._state = np.where(valid[:, None], blended, self._state)
        return self._state.copy()
