"""What a running trial publishes each tick: the scene frame (viewers) and the prediction (stream)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.tasks.base import TaskState

if TYPE_CHECKING:  # the exo layer's types, for annotations only: the VR path imports none of it
    from app.brace.envelope import SafetyEvent
    from app.tasks.symbol_wall import WallLayout, WallState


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


@dataclass(frozen=True)
class ExoFrame:
    """Everything the exo experimenter view draws for one tick of the brace loop."""

    t: float  # task time, s
    time_left: float  # s
    pose: np.ndarray  # (3,) measured head angles (flexion, rotation, roll), rad
    actuators: np.ndarray  # (3,) measured actuator angles, rad
    command: np.ndarray  # (3,) safe head angle rates sent this tick, rad/s
    head_position: np.ndarray  # (3,) world, m
    head_forward: np.ndarray  # (3,) world unit vector
    gaze_origin: np.ndarray  # (3,)
    gaze_dir: np.ndarray | None  # (3,) world unit vector, None when the eyes are closed
    wall: WallState
    label: str | None  # blinded label "A"/"B"
    controller: str | None  # None when the experimenter is blinded
    kind: str  # "familiarization" | "comparison"
    stopped: bool  # the watchdog/e-stop holds the brace
    events: tuple[SafetyEvent, ...]  # events raised this tick (usually empty)
    sample_time: float | None  # the gaze sample's timestamp (for latency)
    layout: WallLayout | None = None  # this trial's wall arrangement (each trial has its own)
