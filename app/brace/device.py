"""The brace device interface: what the exo loop needs from the real brace or the simulated one."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class BraceDevice(Protocol):
    """A velocity-controlled 3-actuator brace. Angles in rad, measured from each actuator's position in
    the zero head pose (`app.brace.kinematics`' convention); velocities in rad/s; times from the
    device's clock. Calls never block for long: the exo loop calls them every 20 ms tick."""

    def connect(self) -> None:
        """Open the link and enable the drives (actuators at rest); raises RuntimeError on failure."""
        ...

    def read_actuators(self) -> np.ndarray:
        """(3,) float64 actuator angles now, rad."""
        ...

    def command_velocities(self, qdot: np.ndarray) -> None:
        """Set the (3,) actuator velocity targets, rad/s; held until the next command or `stop`.
        A faulted device ignores commands (its drives are braking)."""
        ...

    def stop(self) -> None:
        """Command zero velocity now; the actuators decelerate with the drives' response."""
        ...

    @property
    def fault(self) -> str | None:
        """Why the device cannot move (latched), or None when it is healthy."""
        ...

    def close(self) -> None:
        """Stop and release the link (idempotent)."""
        ...
