"""What every VR task shares: the per-frame scene state, the DC colours, and the stepping interface.

A task is a seeded simulation stepped once per rendered frame (spec A): it moves its cubes, runs the
DC gaze hit test (`app.tasks.hits`) and applies the task's focus, colour and scoring rules. The live
runtime steps it at 90 Hz and draws `state()`; batch scoring runs it open-loop (`app.tasks.run`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from app.tasks.hits import first_hit


def _rgb(r: float, g: float, b: float) -> np.ndarray:
    colour = np.array([r, g, b])
    colour.setflags(write=False)  # shared constants: nobody may repaint them in place
    return colour


# Spec A.2 colours (RGB, 0..1).
BLUE = _rgb(0.0, 0.145, 1.0)  # DC "Blue" material: search targets (and, by choice, the arc cube)
PURE_BLUE = _rgb(0.0, 0.0, 1.0)  # the unfocused linear cube
YELLOW = _rgb(1.0, 0.911, 0.0)  # avoidance distractors
GREEN = _rgb(0.0, 1.0, 0.0)  # a focused target
RED = _rgb(1.0, 0.0, 0.0)  # a focused distractor

TARGET = "target"
DISTRACTOR = "distractor"


class RandomSource(Protocol):
    """The draws the tasks make, in spec order: numpy's `Generator` and `UnityRandom` both fit."""

    def uniform(self, low: float, high: float) -> float: ...


@dataclass(frozen=True)
class TaskState:
    """Everything a 3D scene needs for one frame (world frame: x right, y up, z forward, metres)."""

    task: str
    time: float  # seconds since the trial started
    positions: np.ndarray  # (K, 3) float64 cube centres
    rotations: np.ndarray  # (K, 4) float64 wxyz; search cubes face the origin, pursuit cubes identity
    colours: np.ndarray  # (K, 3) float64 RGB
    kinds: tuple[str, ...]  # K x "target" | "distractor"
    focused: np.ndarray  # (K,) bool, the task's focus state (not just this frame's hit)
    score: int
    total: int


class Task(ABC):
    """One trial of a VR task; `step` once per frame, read `score`/`total` and `state()`."""

    name: ClassVar[str]

    def __init__(self, rng: RandomSource, kinds: tuple[str, ...]) -> None:
        k = len(kinds)
        self.rng = rng
        self.kinds = kinds
        self.time = 0.0
        self.score = 0
        self.total = 0
        self._positions = np.zeros((k, 3))
        self._rotations = np.tile(np.eye(3), (k, 1, 1))  # (K, 3, 3) cube-to-world, for the hit test
        self._quaternions = np.tile([1.0, 0.0, 0.0, 0.0], (k, 1))  # (K, 4) wxyz, the same rotations
        self._colours = np.zeros((k, 3))
        self._focused = np.zeros(k, dtype=bool)

    def step(self, dt: float, gaze_origin: np.ndarray, gaze_dir: np.ndarray | None) -> None:
        """Advance one frame of `dt` seconds with this frame's world gaze ray.

        Frame order: move the cubes, hit-test the gaze against their new poses, then apply focus,
        colour, scoring and respawns (a respawned cube is logged at its spawn point, as in DC's
        object files). `gaze_dir` None or zero means the eyes are closed: the ray hits nothing.
        """
        if not dt >= 0.0:
            raise ValueError(f"dt must be a non-negative number of seconds, got {dt}")
        self.time += dt
        self._advance(dt)
        hit = -1 if gaze_dir is None else first_hit(gaze_origin, gaze_dir, self._positions, self._oriented())
        self._react(dt, hit)

    def state(self) -> TaskState:
        """A snapshot (copies), safe to hand to another thread."""
        return TaskState(
            task=self.name,
            time=self.time,
            positions=self._positions.copy(),
            rotations=self._quaternions.copy(),
            colours=self._colours.copy(),
            kinds=self.kinds,
            focused=self._focused.copy(),
            score=self.score,
            total=self.total,
        )

    @property
    def positions(self) -> np.ndarray:
        """(K, 3) current cube centres: a live view, cheap for per-frame loops; copy to keep."""
        return self._positions

    @property
    def focused(self) -> np.ndarray:
        """(K,) current focus state: a live view; copy to keep."""
        return self._focused

    def _oriented(self) -> np.ndarray | None:
        """Cube rotations for the hit test, or None for axis-aligned cubes (the cheaper slab test)."""
        return None

    @abstractmethod
    def _advance(self, dt: float) -> None:
        """Move the cubes by one frame."""

    @abstractmethod
    def _react(self, dt: float, hit: int) -> None:
        """Apply this frame's hit (index of the first cube hit, -1 for none) to focus, colour, score."""
