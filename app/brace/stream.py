"""The brace's pose and commands on Lab Streaming Layer, so a lab's recorder captures them beside the gaze.

One stream per live session, name "neckstudy-brace", type "BracePose", float64, nominal 50 Hz, one
sample per loop tick stamped with the tick's time on the local LSL clock (`pylsl.local_clock()`, the
same clock as the gaze samples' timestamps). Channels, in order (angles in radians, rates in rad/s):

| # | label | meaning |
|---|---|---|
| 0-2 | flexion, rotation, roll | measured head pose (the FK network's estimate) |
| 3-5 | q1, q2, q3 | measured actuator angles |
| 6-8 | rate_flexion, rate_rotation, rate_roll | safe head-angle rates sent this tick (after the envelope) |
| 9-11 | qdot1, qdot2, qdot3 | actuator velocity commands sent to the device this tick |
| 12 | stopped | 1 while the watchdog or the emergency stop holds the brace, else 0 |
"""

from __future__ import annotations

import numpy as np
import pylsl

STREAM_NAME = "neckstudy-brace"
STREAM_TYPE = "BracePose"
NOMINAL_HZ = 50.0
# (label, unit, type) per channel, in sample order.
CHANNELS: tuple[tuple[str, str, str], ...] = (
    ("flexion", "radians", "Pose"),
    ("rotation", "radians", "Pose"),
    ("roll", "radians", "Pose"),
    ("q1", "radians", "Actuator"),
    ("q2", "radians", "Actuator"),
    ("q3", "radians", "Actuator"),
    ("rate_flexion", "radians/s", "Command"),
    ("rate_rotation", "radians/s", "Command"),
    ("rate_roll", "radians/s", "Command"),
    ("qdot1", "radians/s", "ActuatorCommand"),
    ("qdot2", "radians/s", "ActuatorCommand"),
    ("qdot3", "radians/s", "ActuatorCommand"),
    ("stopped", "boolean", "Flag"),
)


def stream_info(source_id: str, *, name: str = STREAM_NAME) -> pylsl.StreamInfo:
    """The stream's description, with every channel's label, unit and type in `desc/channels`."""
    info = pylsl.StreamInfo(name, STREAM_TYPE, len(CHANNELS), NOMINAL_HZ, pylsl.cf_double64, source_id)
    channels = info.desc().append_child("channels")
    for label, unit, kind in CHANNELS:
        channel = channels.append_child("channel")
        channel.append_child_value("label", label)
        channel.append_child_value("unit", unit)
        channel.append_child_value("type", kind)
    info.desc().append_child_value("manufacturer", "neckstudy")
    return info


class BraceOutlet:
    """Publishes one sample per loop tick; pushing never blocks the loop (LSL buffers for its readers)."""

    def __init__(self, source_id: str, *, name: str = STREAM_NAME) -> None:
        self.outlet: pylsl.StreamOutlet | None = pylsl.StreamOutlet(stream_info(source_id, name=name))
        self._row = [0.0] * len(CHANNELS)

    def push(
        self,
        t: float,
        pose: np.ndarray,
        actuators: np.ndarray,
        rates: np.ndarray,
        qdot: np.ndarray,
        stopped: bool,
    ) -> None:
        """One tick at local-clock time `t` (s): pose, actuators, rates, qdot (3,) each, the stop flag."""
        if self.outlet is None:
            return
        row = self._row
        row[0:3] = pose.tolist()
        row[3:6] = actuators.tolist()
        row[6:9] = rates.tolist()
        row[9:12] = qdot.tolist()
        row[12] = 1.0 if stopped else 0.0
        self.outlet.push_sample(row, t)

    def close(self) -> None:
        """Withdraw the stream (readers see it end); idempotent."""
        self.outlet = None  # liblsl destroys the outlet with its last reference
