"""The safety envelope: every head-rate command passes here on its way to the brace (issue 6 item 2).

Each tick, with `pose` the measured head angles and `rates` the commanded angle rates (rad/s):
1. Non-finite or implausible input (time, pose, rates) -> zero command, event `non_finite`.
2. Roll is held: the commanded roll rate is replaced by the one that brings roll back to `limits.roll`
   within the horizon H = max(dt, lookahead_s), never past it (`roll_hold`).
3. Limits with look-ahead, per axis of the angle box: a rate towards a bound passes only as far as the
   head's reach (pose + what the device's lag still carries it, below) plus rate * H stays within the
   bound; a rate away from the bound always passes. So at a bound the outward component is removed and
   the tangential ones are kept (the faces are axis-aligned, so the outward normal is the axis), and
   from outside the box only motion back inward passes (`limit_slide`, `outside_limits`).
4. Speed: the rates are scaled, direction kept, so that `angular_speed` stays <= speed_max at every
   pose the head can pass through (`speed_limited`).

Why the reach and not the pose (docs/safety.md): a device whose velocity v follows the command u with a
first-order lag of time constant tau has the stopping point z = x + tau * v with dz/dt = u exactly, and
its pose x is a first-order lag of z, so x never crosses a bound z never crosses. The envelope does not
see v, but for tau <= lookahead_s, tau * v <= lookahead_s * carry, with carry the lag (time constant
lookahead_s) of the positive parts of its own past outputs (negative parts for lower bounds). Limiting
pose + rate * H instead lets the lagged head overshoot: by ~3° from 1 rad/s at tau = lookahead_s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.brace.limits import Limits

# A commanded rate beyond this is a numerical blow-up, not a command: ~57 000°/s, where saccades of
# the eyes peak near 12 rad/s. It gets a zero command, not a scaled one.
IMPLAUSIBLE_RATE = 1e3  # rad/s
IMPLAUSIBLE_ANGLE = math.pi  # rad: a measured head angle beyond ±180° is no pose
# An intervention this soon after the last one of its kind continues that episode: one event, so a
# command flipping into and out of a limit every tick logs one event, not 25 a second.
EPISODE_GAP_S = 0.5
RATE_TOL = 1e-9  # rad/s: a smaller change to a command is rounding, not an intervention
# rad/s: a smaller roll correction is the hold tracking the pose estimate's noise (the FK network's
# roll wavers by hundredths of a degree): applied like any other, but not logged as an intervention.
ROLL_EVENT_TOL = math.radians(0.5)
POSE_TOL = 1e-9  # rad: a pose this far over a bound is at the bound (rounding), not outside
_DEFAULT_LIMITS = Limits()

_AXES = ("flexion", "rotation", "roll")
_BOUND_NAMES = (("extension", "flexion"), ("left rotation", "right rotation"))  # (lower, upper) per axis


@dataclass(frozen=True)
class SafetyEvent:
    """One intervention of the safety layer (envelope, watchdog, emergency stop), stored on its trial."""

    t: float  # seconds since the trial started
    kind: str  # speed_limited | limit_slide | roll_hold | non_finite | stale_gaze | device_fault | estop
    # | outside_limits
    detail: str  # human-readable, numbers in degrees


def angular_speed(pose: np.ndarray, rates: np.ndarray) -> float:
    """The head's true angular speed (rad/s) for head-angle rates (3,) at a pose (3,).

    With R = Ry(rotation) Rx(flexion) Rz(roll), the angular velocity is
    w = rotation' e_y + flexion' Ry e_x - roll' Ry Rx e_z (kinematics.py's Rz turns by -roll about e_z).
    The flexion axis is perpendicular to both others, while the rotation and roll axes meet at
    90° - flexion, so |w|^2 = f'^2 + r'^2 + roll'^2 + 2 r' roll' sin(f), here as a sum of squares.
    """
    f = float(pose[0])
    df, dr, droll = (float(v) for v in rates)
    return math.sqrt(df * df + (dr + droll * math.sin(f)) ** 2 + (droll * math.cos(f)) ** 2)


def _speed_bound(rates: np.ndarray) -> float:
    """max over all poses of `angular_speed`: sqrt(f'^2 + (|r'| + |roll'|)^2) (|sin f| <= 1).

    A norm, so a device velocity that blends past commands (a lag) obeys it too, at whatever pose the
    head has moved to; it equals the true speed whenever roll' = 0, as in every undisturbed tick.
    """
    df, dr, droll = (abs(float(v)) for v in rates)
    return math.hypot(df, dr + droll)


def _deg(radians: float) -> str:
    """Degrees for event details; implausible values stay readable."""
    d = math.degrees(radians)
    if abs(d) < 1e6:
        return f"{d:.1f}"
    if math.isfinite(d) or not math.isfinite(radians):
        return f"{d:.3g}"  # also nan, inf
    return f"{radians:.3g} rad"  # finite radians whose degrees overflow


def _deg3(v: np.ndarray) -> str:
    return "(" + ", ".join(_deg(float(x)) for x in v) + ")"


class SafetyEnvelope:
    """Turns any head-rate command into a safe one for the brace, and logs its interventions.

    One envelope per trial, created while the brace is at rest (its look-ahead starts from "not
    moving"); `t` comes from a monotonic clock, and each output is held until the next call.
    """

    def __init__(self, limits: Limits = _DEFAULT_LIMITS, lookahead_s: float = 0.1) -> None:
        """Args:
        limits: the software limits.
        lookahead_s: the look-ahead horizon, >= the device's actuator lag (its time constant)."""
        if not (math.isfinite(lookahead_s) and lookahead_s > 0.0):
            raise ValueError(f"lookahead_s must be positive and finite, got {lookahead_s}")
        self.limits = limits
        self.lookahead_s = lookahead_s
        self._lower, self._upper = limits.as_bounds()
        # The lag (time constant lookahead_s) of the positive / negative parts of past outputs; times
        # lookahead_s they bound from above / below how far the lagged device still moves (module doc).
        self._carry_up = np.zeros(3)
        self._carry_down = np.zeros(3)
        self._last = np.zeros(3)  # the output in force since `_last_t`
        self._last_t: float | None = None  # None: when it started is unknown
        self._clock = 0.0  # the last finite t, the time of events raised at a non-finite t
        self._seen: dict[str, float] = {}  # episode key -> time of its last intervention
        self._events: list[SafetyEvent] = []

    def limit(self, t: float, pose: np.ndarray, rates: np.ndarray, dt: float) -> np.ndarray:
        """Safe angle rates (3,) rad/s for the commanded `rates` (3,) at the measured `pose` (3,).

        Always finite, with angular speed <= speed_max at any pose, roll driven back to limits.roll,
        pose + rates * max(dt, lookahead_s) inside the limits (the device's lag included), and from
        outside the limits only motion back inward. `dt` is how long the output will be held.
        """
        pose = np.asarray(pose, dtype=np.float64)
        rates = np.asarray(rates, dtype=np.float64)
        if pose.shape != (3,) or rates.shape != (3,):
            raise ValueError(f"pose and rates must have shape (3,), got {pose.shape} and {rates.shape}")
        t, dt = float(t), float(dt)
        self._carry_forward(t)
        if math.isfinite(t):
            self._clock = t
        out = self._safe_rates(self._clock, t, pose, rates, dt)
        self._last = out
        return out.copy()

    def drain_events(self) -> list[SafetyEvent]:
        """The interventions logged since the last drain: one per episode, at its onset."""
        events, self._events = self._events, []
        return events

    def _carry_forward(self, t: float) -> None:
        """Advance the carry lags over the time the last output was held."""
        up, down = np.maximum(self._last, 0.0), np.minimum(self._last, 0.0)
        last_t = self._last_t
        if last_t is not None and math.isfinite(t) and t >= last_t:
            keep = math.exp(-(t - last_t) / self.lookahead_s)
            self._carry_up = up + (self._carry_up - up) * keep
            self._carry_down = down + (self._carry_down - down) * keep
            self._last_t = t
            return
        # Unknown hold (first call, non-finite or backward clock): after any hold the lag lies between
        # its value and the output, so the bound is the larger of the two. The next call starts afresh.
        self._carry_up = np.maximum(self._carry_up, up)
        self._carry_down = np.minimum(self._carry_down, down)
        self._last_t = t if last_t is None and math.isfinite(t) else None

    def _safe_rates(
        self, when: float, t: float, pose: np.ndarray, rates: np.ndarray, dt: float
    ) -> np.ndarray:
        lim = self.limits
        bad = _implausible(t, pose, rates, dt)
        if bad is not None:
            if self._onset(when, "non_finite"):
                self._log(when, "non_finite", f"{bad}: zero command")
            return np.zeros(3)
        horizon = max(dt, self.lookahead_s)
        u = rates.copy()

        hold = (lim.roll - pose[2]) / horizon  # closes the roll error within the horizon
        if abs(u[2] - hold) > ROLL_EVENT_TOL and self._onset(when, "roll_hold"):
            self._log(
                when,
                "roll_hold",
                f"roll {_deg(pose[2])}° held at {_deg(lim.roll)}°: commanded roll rate {_deg(u[2])}°/s "
                f"replaced by {_deg(hold)}°/s",
            )
        u[2] = hold

        reach_up = pose + self.lookahead_s * self._carry_up
        reach_down = pose + self.lookahead_s * self._carry_down
        hi = np.maximum((self._upper - reach_up) / horizon, 0.0)
        lo = np.minimum((self._lower - reach_down) / horizon, 0.0)
        clipped = np.clip(u, lo, hi)

        safe = clipped
        bound = _speed_bound(clipped)
        if bound > lim.speed_max:
            if self._onset(when, "speed_limited"):
                self._log(
                    when,
                    "speed_limited",
                    f"angular speed {_deg(angular_speed(pose, clipped))}°/s "
                    f"limited to {_deg(lim.speed_max)}°/s",
                )
            safe = clipped * (lim.speed_max / bound)
        self._note_limits(when, pose, u, clipped, safe)
        return safe

    def _note_limits(
        self, when: float, pose: np.ndarray, u: np.ndarray, clipped: np.ndarray, safe: np.ndarray
    ) -> None:
        """Log `outside_limits` for a pose outside the box, `limit_slide` for each rate a bound cut.

        A cut counts only where the bound still binds after the speed clamp: a command slowed to the
        speed limit anyway was not changed by a limit it no longer reaches.
        """
        for axis in (0, 1):  # roll's bounds are its hold, logged as roll_hold
            for side, bound in enumerate((self._lower[axis], self._upper[axis])):
                name = _BOUND_NAMES[axis][side]
                over = pose[axis] - bound if side else bound - pose[axis]
                if over > POSE_TOL and self._onset(when, "outside_limits"):
                    self._log(
                        when,
                        "outside_limits",
                        f"pose {_deg3(pose)}° is {_deg(over)}° beyond the {name} limit "
                        f"{_deg(abs(bound))}°: only motion back inward",
                    )
                cut = u[axis] - clipped[axis] if side else clipped[axis] - u[axis]
                binds = cut > RATE_TOL and abs(safe[axis] - clipped[axis]) <= RATE_TOL
                if binds and self._onset(when, f"limit_slide {name}"):
                    self._log(
                        when,
                        "limit_slide",
                        f"{name} limit {_deg(abs(bound))}° at {_deg(pose[axis])}°: {_AXES[axis]} "
                        f"rate {_deg(u[axis])}°/s reduced to {_deg(safe[axis])}°/s",
                    )

    def _onset(self, when: float, key: str) -> bool:
        """Note an intervention of `key`; True if it starts an episode (none within EPISODE_GAP_S)."""
        last = self._seen.get(key)
        self._seen[key] = when
        return last is None or not 0.0 <= when - last < EPISODE_GAP_S

    def _log(self, when: float, kind: str, detail: str) -> None:
        self._events.append(SafetyEvent(when, kind, detail))


def _implausible(t: float, pose: np.ndarray, rates: np.ndarray, dt: float) -> str | None:
    """What makes the input unusable, or None."""
    if not (math.isfinite(t) and math.isfinite(dt)):
        return f"non-finite time t={t} s, dt={dt} s"
    # abs(nan) <= x and abs(inf) <= x are False: one comparison rejects both.
    if not all(abs(v) <= IMPLAUSIBLE_ANGLE for v in pose.tolist()):
        return f"non-finite or implausible pose {_deg3(pose)}°"
    if not all(abs(v) <= IMPLAUSIBLE_RATE for v in rates.tolist()):
        return f"non-finite or implausible command {_deg3(rates)}°/s"
    return None
