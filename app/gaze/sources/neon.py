"""Gaze from Pupil Labs Neon's own LSL stream (`<device>_Neon Gaze`).

Neon publishes gaze as scene-camera pixels `x`, `y` (1600x1200, origin top-left) and, with eye state
turned on, per-eye `optical_axis_{left,right}_{x,y,z}` (scene-camera frame) among other channels.
Pixels become a direction through the scene camera's intrinsics (configurable: every unit is
calibrated individually). The scene camera's frame is x right, y down, z forward; ours is y up.
With eye state, each eye gets its own optical axis; without it both eyes get the cyclopean ray.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.gaze.sources.base import GazeSample
from app.gaze.sources.lsl import InletReader, LslSourceError, resolve_inlet


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels; the defaults approximate Neon's 1600x1200 scene camera."""

    fx: float = 891.6
    fy: float = 891.6
    cx: float = 800.0
    cy: float = 600.0

    def direction(self, x_px: float, y_px: float) -> np.ndarray:
        """Unit gaze direction (internal frame) through pixel (x, y)."""
        d = np.array([(x_px - self.cx) / self.fx, -(y_px - self.cy) / self.fy, 1.0])
        return d / np.linalg.norm(d)


def channel_labels(reader: InletReader) -> list[str]:
    labels = []
    channel = reader.inlet.info(timeout=2.0).desc().child("channels").child("channel")
    while not channel.empty():
        labels.append(channel.child_value("label"))
        channel = channel.next_sibling()
    return labels


class NeonGazeSource:
    """Neon's LSL gaze converted to eye-in-head directions."""

    def __init__(
        self,
        *,
        name: str | None = None,
        stream_type: str | None = "Gaze",
        intrinsics: CameraIntrinsics | None = None,
        timeout: float = 5.0,
    ) -> None:
        self.intrinsics = intrinsics or CameraIntrinsics()
        self.reader = InletReader(resolve_inlet(name=name, stream_type=stream_type, timeout=timeout))
        labels = channel_labels(self.reader) or ["x", "y"]
        index = {label: i for i, label in enumerate(labels)}
        if "x" not in index or "y" not in index:
            self.reader.close()
            raise LslSourceError(f"not a Neon gaze stream: channels {labels} lack 'x' and 'y'")
        self._xy = (index["x"], index["y"])
        axes = [f"optical_axis_{eye}_{c}" for eye in ("left", "right") for c in "xyz"]
        self._axes = [index[a] for a in axes] if all(a in index for a in axes) else None

    def latest(self) -> GazeSample | None:
        newest = self.reader.newest()
        if newest is None:
            return None
        t, row = newest
        x, y = row[self._xy[0]], row[self._xy[1]]
        if not (np.isfinite(x) and np.isfinite(y)):
            zero = np.zeros(3)
            return GazeSample(t, zero, zero, False, False)
        if self._axes is not None:
            axes = row[self._axes].reshape(2, 3) * np.array([1.0, -1.0, 1.0])
            norms = np.linalg.norm(axes, axis=1)
            if np.all(norms > 1e-9):
                return GazeSample(t, axes[0] / norms[0], axes[1] / norms[1])
        d = self.intrinsics.direction(float(x), float(y))
        return GazeSample(t, d, d.copy())

    def close(self) -> None:
        self.reader.close()
