"""A simulated brace: velocity-controlled actuators with lag, damping, saturation and injectable faults.

Each actuator's velocity v follows the saturated command u = clip(command, ±max_actuator_speed) as a
first-order lag, lag_s dv/dt = u / (1 + damping) - v: a velocity-controlled drive (time constant
lag_s) pushing the wearer's viscous neck (`damping`, relative to the drive's gain; 0 = the command is
reached exactly). The state is integrated in closed form up to `clock()` on every call, so results do
not depend on how often the brace is read:
    v(t) = u' + (v0 - u') e^(-t/lag_s),  q(t) = q0 + u' t + (v0 - u') lag_s (1 - e^(-t/lag_s)).
Stopping: with a zero command the speed decays as e^(-t/lag_s) until it falls below `rest_speed`,
where static friction holds the actuator still. So an actuator moving at |v0| is at rest after
`time_to_rest(v0)` = lag_s ln(|v0| / rest_speed) (defaults: 0.14 s from 1 rad/s, 0.17 s from the
3 rad/s maximum), having coasted lag_s (|v0| - rest_speed) rad (at most ~0.09 rad).
A fault (injected now or at a clock time, or a non-finite command) is latched: the drives brake as
on `stop` and ignore commands until `connect` re-enables them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from app.brace.kinematics import BraceGeometry, inverse, load_geometry

# rad/s. The workspace needs up to ~1.8 rad/s of an actuator per rad/s of head speed (the envelope's
# 1 rad/s limit); 3 rad/s (~170°/s) leaves headroom, like the brace's geared motors.
MAX_ACTUATOR_SPEED = 3.0
REST_SPEED = 0.01  # rad/s: below this with a zero command, static friction holds an actuator


class SimulatedBrace:
    """A `BraceDevice` in software; `clock` (seconds) is injectable so tests control time exactly."""

    def __init__(
        self,
        geometry: BraceGeometry | None = None,
        *,
        lag_s: float = 0.03,
        max_actuator_speed: float = MAX_ACTUATOR_SPEED,
        damping: float = 0.0,
        rest_speed: float = REST_SPEED,
        start: np.ndarray | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """`start`: (3,) actuator angles (rad) to start from; default `inverse(geometry, zero pose)`."""
        if not (lag_s >= 0 and max_actuator_speed > 0 and damping >= 0 and rest_speed > 0):
            raise ValueError("lag_s, damping >= 0 and max_actuator_speed, rest_speed > 0 required")
        self.geometry = geometry or load_geometry()
        self.lag_s = lag_s
        self.max_actuator_speed = max_actuator_speed
        self.damping = damping
        self.rest_speed = rest_speed
        self._clock = clock
        q0 = inverse(self.geometry, np.zeros(3)) if start is None else np.asarray(start, dtype=np.float64)
        if q0.shape != (3,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"start must be 3 finite actuator angles, got {q0}")
        self._q = q0.copy()
        self._v = np.zeros(3)
        self._command = np.zeros(3)  # saturated target velocity
        self._t = clock()
        self._connected = False
        self._fault: str | None = None
        self._scheduled: list[tuple[float, str]] = []  # (clock time, reason), sorted

    # ---- BraceDevice ----

    def connect(self) -> None:
        """Enable the drives at rest, clearing a latched fault (scheduled faults stay)."""
        self._advance()
        self._connected = True
        self._fault = None
        self._command = np.zeros(3)

    def read_actuators(self) -> np.ndarray:
        """(3,) actuator angles now, rad."""
        self._require_connected()
        self._advance()
        return self._q.copy()

    def command_velocities(self, qdot: np.ndarray) -> None:
        """Target (3,) velocities (rad/s), clipped to ±max_actuator_speed; a non-finite one is a fault."""
        self._require_connected()
        qdot = np.asarray(qdot, dtype=np.float64)
        if qdot.shape != (3,):
            raise ValueError(f"expected 3 actuator velocities, got shape {qdot.shape}")
        self._advance()
        if self._fault is not None:
            return
        if not np.all(np.isfinite(qdot)):
            self._trip(f"non-finite velocity command {qdot.tolist()}")
            return
        self._command = np.clip(qdot, -self.max_actuator_speed, self.max_actuator_speed)

    def stop(self) -> None:
        """Zero velocity command now; see the module docstring for how fast the actuators come to rest."""
        self._advance()
        self._command = np.zeros(3)

    @property
    def fault(self) -> str | None:
        self._advance()
        return self._fault

    def close(self) -> None:
        self.stop()
        self._connected = False

    # ---- Simulation ----

    def inject_fault(self, reason: str, at: float | None = None) -> None:
        """Latch a fault now, or when the clock reaches `at` (seconds of `clock`)."""
        if at is None:
            self._advance()
            self._trip(reason)
        else:
            self._scheduled = sorted([*self._scheduled, (at, reason)])

    def read_velocities(self) -> np.ndarray:
        """(3,) actuator velocities now, rad/s (a real brace's encoders give these too)."""
        self._advance()
        return self._v.copy()

    def time_to_rest(self, speed: float) -> float:
        """Seconds from a zero command until an actuator moving at `speed` rad/s is held at rest."""
        speed = abs(speed)
        if speed <= self.rest_speed or self.lag_s == 0:
            return 0.0
        return self.lag_s * math.log(speed / self.rest_speed)

    def _require_connected(self) -> None:
        if not self._connected:
            raise RuntimeError("the simulated brace is not connected; call connect() first")

    def _trip(self, reason: str) -> None:
        if self._fault is None:
            self._fault = reason
        self._command = np.zeros(3)

    def _advance(self) -> None:
        """Integrate from the last call up to clock(), stopping at scheduled faults on the way."""
        now = self._clock()
        while self._scheduled and self._scheduled[0][0] <= now:
            at, reason = self._scheduled.pop(0)
            self._integrate(at)
            self._trip(reason)
        self._integrate(now)

    def _integrate(self, until: float) -> None:
        dt = until - self._t
        if dt <= 0:
            return
        self._t = until
        target = self._command / (1.0 + self.damping)
        if self.lag_s == 0:
            self._q += target * dt
            self._v = target.copy()
            return
        decay = math.exp(-dt / self.lag_s)
        q = self._q + target * dt + (self._v - target) * self.lag_s * (1.0 - decay)
        v = target + (self._v - target) * decay
        # Zero command: static friction catches an actuator once its speed falls below rest_speed.
        speed = np.abs(self._v)
        rests = (target == 0) & (speed * decay <= self.rest_speed)
        if np.any(rests):
            coast = self.lag_s * (self._v - np.sign(self._v) * np.minimum(speed, self.rest_speed))
            q = np.where(rests, self._q + coast, q)
            v = np.where(rests, 0.0, v)
        self._q, self._v = q, v
