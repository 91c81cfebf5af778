"""Smooth-pursuit tasks (spec A.3, A.4, A.7): one cube on the z = 10 plane, scored per frame.

Every frame adds 1 to the total and, when the gaze ray's first hit is the cube, 1 to the score.
A miss clears focus (DC pursuit), and the colour switches instantly.
"""

from __future__ import annotations

import math

import numpy as np

from app.tasks.base import BLUE, GREEN, PURE_BLUE, TARGET, RandomSource, Task

START = (0.0, 5.0, 10.0)  # both pursuit cubes start here and stay on the z = 10 plane


def _range(rng: RandomSource, low: float, high: float) -> float:
    """Unity's `Random.Range(low, high)`, which also takes low > high (it interpolates); numpy does not.

    For low > high this returns the very number Unity gives for the same draw (Unity's Range is
    high - (high - low) * t, see `UnityRandom.uniform`), with numpy's uniform distribution.
    """
    if low <= high:
        return float(rng.uniform(low, high))
    return low + high - float(rng.uniform(high, low))


class _Pursuit(Task):
    """Per-frame pursuit scoring shared by the linear and the arc cube."""

    unfocused_colour: np.ndarray

    def __init__(self, rng: RandomSource) -> None:
        super().__init__(rng, (TARGET,))
        self._positions[0] = START
        self._colours[0] = self.unfocused_colour

    def _react(self, dt: float, hit: int) -> None:
        focused = hit == 0
        self._focused[0] = focused
        self.total += 1
        self.score += focused
        self._colours[0] = GREEN if focused else self.unfocused_colour


class LinearPursuit(_Pursuit):
    """Spec A.3: straight runs at 5 u/s between waypoints drawn x then y from U[-15, 15], z = 10."""

    name = "linear_pursuit"
    unfocused_colour = PURE_BLUE
    SPEED = 5.0  # units per second
    LIMIT = 15.0  # waypoint x, y ~ U[-LIMIT, LIMIT]
    ARRIVAL = 0.001  # within this of the waypoint, the next one is drawn on the following frame

    def __init__(self, rng: RandomSource) -> None:
        super().__init__(rng)
        self.waypoint = self._draw_waypoint()

    def _draw_waypoint(self) -> tuple[float, float]:
        x = self.rng.uniform(-self.LIMIT, self.LIMIT)
        y = self.rng.uniform(-self.LIMIT, self.LIMIT)
        return float(x), float(y)

    def _advance(self, dt: float) -> None:
        p = self._positions[0]
        px, py = float(p[0]), float(p[1])
        wx, wy = self.waypoint
        if math.hypot(wx - px, wy - py) < self.ARRIVAL:
            self.waypoint = wx, wy = self._draw_waypoint()
        # Vector3.MoveTowards: step at most speed*dt, never overshoot.
        dx, dy = wx - px, wy - py
        dist = math.hypot(dx, dy)
        reach = self.SPEED * dt
        if dist <= reach:
            p[0], p[1] = wx, wy
        else:
            p[0], p[1] = px + dx * reach / dist, py + dy * reach / dist


class ArcPursuit(_Pursuit):
    """Spec A.4: arcs at 1 rad/s around centres drawn near the cube; a new arc within 0.1 of its end.

    The next point's y is not clamped, so an arc can end beyond y = +-(10*sqrt(3) + 7); the next
    centre-y range is then inverted (and the radius can exceed 7*sqrt(2)), which Unity's Range
    accepts. Unfocused colour: DC's arc material is missing from its repository; we use DC's blue.
    """

    name = "arc_pursuit"
    unfocused_colour = BLUE
    OMEGA = 1.0  # rad/s
    LIMIT = 10.0 * math.sqrt(3.0)  # clamp of the centre and next-point x ranges
    CENTRE_SPAN = 7.0  # centre x, y ~ U[p - 7, p + 7] (clamped), so the radius is at most 7*sqrt(2)
    ARRIVAL = 0.1

    def __init__(self, rng: RandomSource) -> None:
        super().__init__(rng)
        self._new_arc()

    def _new_arc(self) -> None:
        """Draw centre x, y, next-point x, its side, the direction, in spec order; set the phase."""
        lim, span = self.LIMIT, self.CENTRE_SPAN
        px, py = float(self._positions[0, 0]), float(self._positions[0, 1])
        cx = _range(self.rng, max(-lim, px - span), min(lim, px + span))
        cy = _range(self.rng, max(-lim, py - span), min(lim, py + span))
        r = math.hypot(px - cx, py - cy)
        nx = _range(self.rng, max(-lim, cx - r), min(lim, cx + r))
        side = -1.0 if self.rng.uniform(0.0, 1.0) < 0.5 else 1.0
        ny = cy + side * math.sqrt(max(r * r - (nx - cx) ** 2, 0.0))  # y is not clamped
        self.direction = 1.0 if self.rng.uniform(0.0, 1.0) < 0.5 else -1.0  # +1 counter-clockwise
        self.centre = (cx, cy)
        self.radius = r
        self.next_point = (nx, ny)
        self.theta = math.atan2(py - cy, px - cx)

    def _advance(self, dt: float) -> None:
        self.theta += self.OMEGA * dt * self.direction
        cx, cy = self.centre
        x = cx + self.radius * math.cos(self.theta)
        y = cy + self.radius * math.sin(self.theta)
        self._positions[0, 0], self._positions[0, 1] = x, y
        nx, ny = self.next_point
        if math.hypot(x - nx, y - ny) < self.ARRIVAL:
            self._new_arc()
