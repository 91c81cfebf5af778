"""Synthetic live frames for the viewer tests: a real task stepped with a fixed gaze ray."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from app.geometry import DEFAULT_EYE_OFFSETS, DEFAULT_HEAD_ORIGIN, head_rotation, normalize
from app.runtime.frames import LiveFrame
from app.tasks.run import FRAME_DT, make_task

CONTROLLER_NAMES = ("quadrant", "vector", "mlp", "lstm")
GAZE = normalize(np.array([0.05, 0.1, 1.0]))  # the fixed world gaze direction of every frame


def frames(
    n: int | None = None,
    *,
    controller: str | None = "quadrant",
    task: str = "rapid_search_avoidance",
    head_sway: float = 0.3,
) -> Iterator[LiveFrame]:
    """`n` frames (forever if None) of `task` seen by a head swaying in yaw by +-`head_sway` rad.

    Every third second of frames has the left eye closed, and the focal point is missing with it.
    """
    engine = make_task(task, 1)
    i = 0
    while n is None or i < n:
        t = i * FRAME_DT
        yaw = head_sway * np.sin(2 * np.pi * 0.25 * t)
        forward = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
        eyes = DEFAULT_EYE_OFFSETS @ head_rotation(forward).T + DEFAULT_HEAD_ORIGIN
        engine.step(FRAME_DT, eyes.mean(axis=0), GAZE)
        closed = int(t) % 3 == 2
        yield LiveFrame(
            task=engine.state(),
            head_position=DEFAULT_HEAD_ORIGIN,
            head_forward=forward,
            gaze_left=None if closed else GAZE,
            gaze_right=GAZE,
            eye_positions=eyes,
            focal_point=None if closed else DEFAULT_HEAD_ORIGIN + 10.0 * GAZE,
            time_left=30.0 - t,
            label="A",
            controller=controller,
            kind="comparison",
            sample_time=t,
        )
        i += 1
