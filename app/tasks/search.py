"""Rapid visual search, with and without avoidance (spec A.5, A.6): cubes fly at the viewer.

Blue targets spawn at x, y ~ U[-20*sqrt(3), 20*sqrt(3)], z = 20, facing the origin, and move at
-0.15*spawn per second. A target respawns after more than 0.3 s of continuous focus or more than 7 s
alive; each respawn adds 1 to the total and, if the target is focused at that moment (a timeout
included), 1 to the score. The initial spawns are not counted. Yellow distractors move the same way,
turn red while focused, respawn after 7 s or within 3 m of the origin, and never touch the score.

Focus (DC): on a frame whose ray hits some cube, the hit cube is focused and every other unfocused;
on a frame that hits nothing every cube keeps its state. A respawned cube starts unfocused (its
target colour back to the base colour; the shown colour keeps fading). Colours fade toward their
target with Color.Lerp's factor dt/0.1 (clamped to 1).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from app.geometry import head_rotation
from app.tasks.base import BLUE, DISTRACTOR, GREEN, RED, TARGET, YELLOW, RandomSource, Task


class RapidSearch(Task):
    """Spec A.5: three blue targets; score = targets found over targets spawned."""

    name = "rapid_search"
    N_TARGETS = 3
    N_DISTRACTORS = 0
    SPAWN_RANGE = 20.0 * math.sqrt(3.0)  # spawn x, y ~ U[-SPAWN_RANGE, SPAWN_RANGE]
    SPAWN_Z = 20.0
    APPROACH = 0.15  # velocity = -APPROACH * spawn position, per second (origin after 6.67 s)
    DWELL = 0.3  # continuous focus longer than this finds a target
    LIFETIME = 7.0  # any cube alive longer than this respawns
    DISTRACTOR_MIN_DISTANCE = 3.0  # a distractor closer than this to the origin respawns
    FADE_TIME = 0.1  # Color.Lerp factor dt / FADE_TIME

    def __init__(self, rng: RandomSource) -> None:
        kinds = (TARGET,) * self.N_TARGETS + (DISTRACTOR,) * self.N_DISTRACTORS
        super().__init__(rng, kinds)
        k = len(kinds)
        is_target = np.array([kind == TARGET for kind in kinds])
        self._base = np.where(is_target[:, None], BLUE, YELLOW)  # (K, 3) unfocused colour
        self._highlight = np.where(is_target[:, None], GREEN, RED)  # (K, 3) focused colour
        self._target_colours = self._base.copy()  # (K, 3) what each colour fades toward
        self._colours[:] = self._base
        self._velocities = np.zeros((k, 3))
        self._spawn_times = [0.0] * k
        self._focus_times = [0.0] * k
        self._scratch = np.zeros((k, 3))
        self._current = -1  # index of the focused cube, -1 for none
        for i in range(k):  # targets first, then distractors (the order of DC's draws)
            self._spawn(i)

    def _spawn(self, i: int) -> None:
        """Draw x then y, place cube i at z = 20 facing the origin, unfocused."""
        x = float(self.rng.uniform(-self.SPAWN_RANGE, self.SPAWN_RANGE))
        y = float(self.rng.uniform(-self.SPAWN_RANGE, self.SPAWN_RANGE))
        p = self._positions[i]
        p[:] = x, y, self.SPAWN_Z
        self._velocities[i] = -self.APPROACH * p
        self._spawn_times[i] = self.time
        if self._current == i:
            self._set_focus(i, False)
        # LookRotation(origin - p): the path is radial, so the cube faces the origin all its life.
        rotation = head_rotation(-p)
        self._rotations[i] = rotation
        self._quaternions[i] = Rotation.from_matrix(rotation).as_quat(scalar_first=True)

    def _set_focus(self, i: int, focused: bool) -> None:
        self._focused[i] = focused
        self._target_colours[i] = self._highlight[i] if focused else self._base[i]
        self._current = i if focused else -1

    def _oriented(self) -> np.ndarray | None:
        return self._rotations

    def _advance(self, dt: float) -> None:
        np.multiply(self._velocities, dt, out=self._scratch)
        self._positions += self._scratch

    def _react(self, dt: float, hit: int) -> None:
        # At most one cube is focused at a time, so track its index; a miss keeps the state.
        if hit >= 0 and hit != self._current:
            if self._current >= 0:
                self._set_focus(self._current, False)
            self._set_focus(hit, True)
            self._focus_times[hit] = self.time  # dwell counts from the start of continuous focus
        np.subtract(self._target_colours, self._colours, out=self._scratch)
        self._scratch *= min(dt / self.FADE_TIME, 1.0)
        self._colours += self._scratch
        self._respawn_due()

    def _respawn_due(self) -> None:
        now = self.time
        # Python floats and lists: cheaper than numpy scalar access for six cubes.
        spawned = self._spawn_times
        for i in range(self.N_TARGETS):
            focused = self._current == i
            if (focused and now - self._focus_times[i] > self.DWELL) or now - spawned[i] > self.LIFETIME:
                self.total += 1
                self.score += focused
                self._spawn(i)
        for i in range(self.N_TARGETS, len(self.kinds)):
            x, y, z = self._positions[i].tolist()
            near = x * x + y * y + z * z < self.DISTRACTOR_MIN_DISTANCE**2
            if near or now - spawned[i] > self.LIFETIME:
                self._spawn(i)


class RapidSearchAvoidance(RapidSearch):
    """Spec A.6: the rapid-search targets plus three yellow distractors that can block the gaze."""

    name = "rapid_search_avoidance"
    N_DISTRACTORS = 3
