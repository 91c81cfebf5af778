"""The one trial type every loader, generator and live recorder produces."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

# Canonical task names used everywhere inside (protocols, engine, database).
TASKS = ("linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance")


@dataclass(frozen=True)
class Targets:
    """Target positions over time, world frame (x right, y up, z forward), metres."""

    t_ms: np.ndarray  # (M,) float64, the app's millisecond stopwatch
    positions: np.ndarray  # (M, K, 3) float64
    names: tuple[str, ...]  # K column-group names, e.g. ("object1",) or ("AvoidObject1", ...)

    def __post_init__(self) -> None:
        if self.positions.ndim != 3 or self.positions.shape[2] != 3:
            raise ValueError(f"positions must be (M, K, 3), got {self.positions.shape}")
        if self.t_ms.shape != (self.positions.shape[0],):
            raise ValueError("t_ms and positions disagree in length")
        if len(self.names) != self.positions.shape[1]:
            raise ValueError("one name per target column group")


@dataclass(frozen=True)
class Trial:
    """One recorded trial in the internal frame (x un-mirrored), unit direction vectors.

    Invalid (blink) eye rows hold zeros in `eye_left`/`eye_right` until repaired; the validity
    masks always say what the tracker reported.
    """

    participant: str
    task: str  # one of TASKS
    index: int
    t_ms: np.ndarray  # (N,) float64, stopwatch milliseconds
    eye_left: np.ndarray  # (N, 3) float64, eye-in-head
    eye_right: np.ndarray  # (N, 3) float64, eye-in-head
    head: np.ndarray  # (N, 3) float64, head forward in world, renormalized
    valid_left: np.ndarray  # (N,) bool
    valid_right: np.ndarray  # (N,) bool
    targets: Targets | None = None
    source: Path | None = None

    def __post_init__(self) -> None:
        n = self.t_ms.shape[0]
        for name in ("eye_left", "eye_right", "head"):
            if getattr(self, name).shape != (n, 3):
                raise ValueError(f"{name} must be ({n}, 3), got {getattr(self, name).shape}")
        for name in ("valid_left", "valid_right"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"{name} must be ({n},)")
        if self.task not in TASKS:
            raise ValueError(f"unknown task {self.task!r}; expected one of {TASKS}")

    def __len__(self) -> int:
        return int(self.t_ms.shape[0])

    @property
    def observations(self) -> np.ndarray:
        """(N, 9) controller observation: left eye, right eye, head."""
        return np.concatenate([self.eye_left, self.eye_right, self.head], axis=1)
