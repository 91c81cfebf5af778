"""What a running trial publishes each tick: the scene frame (viewers) and the prediction (stream)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.tasks.base import TaskState


@dataclass(frozen=True)
class Prediction:
    """One controller step, as the prediction stream sends it."""

    t: float  # seconds since the trial started
    gaze: np.ndarray  # (2, 3) filtered left and right eye-in-head directions fed to the controller
    delta: np.ndarray  # (2,) Δpitch, Δyaw in rad per controller step
    angular_velocity: np.ndarray  # (2,) rad/s (delta times the controller's rate)
    head: np.ndarray  # (3,) head forward in world after the step

    def as_dict(self, *, blinded: bool) -> dict[str, object]:
        """JSON fields; a blinded reader gets only time and head direction."""
        if blinded:
            return {"t": self.t, "head": self.head.tolist()}
        return {
            "t": self.t,
            "gaze": self.gaze.tolist(),
            "delta": self.delta.tolist(),
            "angular_velocity": self.angular_velocity.tolist(),
            "head": self.head.tolist(),
        }


@dataclass(frozen=True)
class LiveFrame:
    """Everything both viewers draw for one tick."""

    task: TaskState
    head_position: np.ndarray  # (3,) world
    head_forward: np.ndarray  # (3,) world, unit
    gaze_left: np.ndarray | None  # (3,) world direction, None when that eye is closed
    gaze_right: np.ndarray | None
    eye_positions: np.ndarray  # (2, 3) world
    focal_point: np.ndarray | None  # (3,) world
    time_left: float
    label: str | None  # blinded label of the trial (None in familiarization)
    controller: str | None  # None when the experimenter is blinded
    kind: str  # "familiarization" | "comparison"
    sample_time: float | None  # local clock of the gaze sample this frame used
    # True when a newer frame follows within a tick, so a viewer that draws at a lower rate may
    # skip this one. The live loop marks every frame but a trial's last.
    skippable: bool = False
