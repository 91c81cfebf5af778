"""The brace's software limits: the allowed box of head angles and the head's angular-speed limit.

Head angles are (flexion, rotation, roll), radians (app/brace/kinematics.py). The limits are a box in
those angles: flexion in [-extension_max, flexion_max], rotation in [-rotation_max, rotation_max], and
roll held at `roll` (a box of zero width).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Limits:
    """Software limits of the brace (issue 6: 25° flexion, 3° extension, 30° rotation, roll 0, 1 rad/s)."""

    flexion_max: float = math.radians(25.0)  # head down
    extension_max: float = math.radians(3.0)  # head up (flexion >= -extension_max)
    rotation_max: float = math.radians(30.0)  # each way
    roll: float = 0.0  # held
    speed_max: float = 1.0  # rad/s, the head's true angular speed

    def __post_init__(self) -> None:
        values = (self.flexion_max, self.extension_max, self.rotation_max, self.roll, self.speed_max)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"limits must be finite, got {self}")
        # Every limit must contain the neutral pose, or the envelope could only ever stop the head.
        if min(self.flexion_max, self.extension_max, self.rotation_max) < 0.0:
            raise ValueError(f"limits must contain the neutral pose, got {self}")
        if self.speed_max <= 0.0:
            raise ValueError(f"speed_max must be positive, got {self.speed_max}")

    def inset(self, angle: float, speed_fraction: float = 0.0) -> Limits:
        """These limits narrowed by `angle` (rad) on flexion, extension and rotation and the speed by
        `speed_fraction`: what a loop controls to, so that the errors of its pose estimate and of the
        device's tracking stay inside these limits instead of crossing them."""
        return replace(
            self,
            flexion_max=self.flexion_max - angle,
            extension_max=self.extension_max - angle,
            rotation_max=self.rotation_max - angle,
            speed_max=self.speed_max * (1.0 - speed_fraction),
        )

    def as_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) head angles (3,) each; roll's lower and upper bound are both `roll`."""
        lower = np.array([-self.extension_max, -self.rotation_max, self.roll], dtype=np.float64)
        upper = np.array([self.flexion_max, self.rotation_max, self.roll], dtype=np.float64)
        return lower, upper


def inside(angles: np.ndarray, limits: Limits, tol: float = 0.0) -> bool:
    """True if the head angles (3,) are finite and within `tol` (rad) of the limit box on every axis."""
    a = np.asarray(angles, dtype=np.float64)
    assert a.shape == (3,), f"expected (3,), got {a.shape}"
    lower, upper = limits.as_bounds()
    return bool(np.all(np.isfinite(a)) and np.all(a >= lower - tol) and np.all(a <= upper + tol))
