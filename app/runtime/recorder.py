"""Trial recordings in the Unity raw layout, so the loaders read them back and they can train the
next controllers. Rows are preallocated; whatever was recorded is written even on abort."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.gaze.raw import OBJECT_FILE_TASK, TARGET_GROUPS, USER_FILE_TASK, write_object_file, write_user_file
from app.gaze.trial import Targets, Trial


def recording_paths(root: Path, participant: str, task: str, index: int) -> tuple[Path, Path]:
    """Where a trial's User and Object files live under a session's recording folder."""
    user = root / "Users" / f"User{participant}_{USER_FILE_TASK[task]}_{index}.txt"
    objects = root / "Objects" / f"Object{participant}_{OBJECT_FILE_TASK[task]}_{index}.txt"
    return user, objects


class TrialRecorder:
    """One row per tick: the gaze sample used, the head, and every cube's position."""

    def __init__(self, *, task: str, participant: str, index: int, capacity: int, cubes: int) -> None:
        self.task, self.participant, self.index = task, participant, index
        self.n = 0
        self.t_ms = np.zeros(capacity)
        self.eyes = np.zeros((capacity, 2, 3))
        self.valid = np.zeros((capacity, 2), dtype=bool)
        self.head = np.zeros((capacity, 3))
        self.targets = np.zeros((capacity, cubes, 3))

    def add(
        self,
        t_s: float,
        eye_left: np.ndarray,
        eye_right: np.ndarray,
        valid: tuple[bool, bool],
        head: np.ndarray,
        cubes: np.ndarray,
    ) -> None:
        """One tick: the sample's eye-in-head directions (3,) each, validity, head (3,), cubes (K, 3)."""
        if self.n == self.t_ms.shape[0]:
            return  # a late tick past the planned length: keep the planned rows
        i = self.n
        self.t_ms[i] = t_s * 1000.0
        self.eyes[i, 0] = eye_left
        self.eyes[i, 1] = eye_right
        self.valid[i] = valid
        self.head[i] = head
        self.targets[i] = cubes
        self.n += 1

    def write(self, root: Path) -> tuple[Path, Path] | None:
        """Users/ and Objects/ files under `root`; None if nothing was recorded."""
        n = self.n
        if n == 0:
            return None
        trial = Trial(
            participant=self.participant,
            task=self.task,
            index=self.index,
            t_ms=self.t_ms[:n].copy(),
            eye_left=self.eyes[:n, 0].copy(),
            eye_right=self.eyes[:n, 1].copy(),
            head=self.head[:n].copy(),
            valid_left=self.valid[:n, 0].copy(),
            valid_right=self.valid[:n, 1].copy(),
        )
        user, objects = recording_paths(root, self.participant, self.task, self.index)
        user.parent.mkdir(parents=True, exist_ok=True)
        objects.parent.mkdir(parents=True, exist_ok=True)
        write_user_file(user, trial, frames=np.arange(n))
        # The live avoid task logs its blue targets as object1-3, where DC logged stale cubes.
        targets = Targets(
            t_ms=self.t_ms[:n].copy(), positions=self.targets[:n].copy(), names=TARGET_GROUPS[self.task]
        )
        write_object_file(objects, targets, self.task)
        return user, objects
