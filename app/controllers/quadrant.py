"""Quadrant baseline: a dead zone, then a constant speed along the gaze's dominant axis only.

After the Unity baseline (spec C.2) with the issue's numbers: outside a dead zone of 10° diameter
the head turns at 20°/s up, down, left or right, whichever axis the gaze is further out on, so a
diagonal gaze makes the head zig-zag. Acts on g = normalize(L + R), the eye-in-head gaze.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.controllers.base import Controller, check_obs


@dataclass(frozen=True)
class QuadrantConfig:
    hz: float = 90.0  # outputs are per step at this rate
    dead_zone_deg: float = 10.0  # diameter of the cone around head forward where nothing moves
    speed_deg_s: float = 20.0  # constant head speed outside the dead zone


class QuadrantController(Controller):
    """Stateless; the per-step angle is speed / hz."""

    stateful = False

    def __init__(self, config: QuadrantConfig, name: str = "quadrant") -> None:
        self.config = config
        self.name = name
        self.hz = config.hz
        self._cos_radius = math.cos(math.radians(config.dead_zone_deg) / 2.0)
        self._step = math.radians(config.speed_deg_s) / config.hz

    def reset(self, batch: int) -> None:
        pass

    def step(self, obs: np.ndarray) -> np.ndarray:
        obs = check_obs(obs)
        g = obs[:, 0:3] + obs[:, 3:6]  # (B, 3), direction of normalize(L + R)
        # angle(g, head forward) > radius  <=>  g_z < cos(radius)·|g| (no arccos on the live path)
        outside = g[:, 2] < self._cos_radius * np.sqrt(np.einsum("bi,bi->b", g, g))  # (B,)
        # The dominant axis on g's (x, y), i.e. which side of the diagonals y = ±x it is on (spec
        # C.2); for a forward gaze that is the larger of |yaw| and |pitch|. Ties go to yaw, as
        # Unity's x >= y -> right.
        a = np.abs(g[:, :2])  # (B, 2) |x|, |y|
        yaw_axis = a[:, 0] >= a[:, 1]  # (B,)
        out = np.empty((len(g), 2))  # (B, 2) Δpitch, Δyaw
        np.multiply(np.sign(g[:, 1::-1]), self._step * outside[:, None], out=out)  # y -> pitch, x -> yaw
        out[yaw_axis, 0] = 0.0
        out[~yaw_axis, 1] = 0.0
        return out
