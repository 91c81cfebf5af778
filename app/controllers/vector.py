"""Vector baseline, parameterized: a soft dead zone and a gain per axis on the eye-in-head angle.

Spec C.5 (`GazeVectorParameterized`): g = normalize(L + R); p = pitch(g) - c_p, w = yaw(g) - c_w;
output (sign(p)·D_p(|p|), sign(w)·D_w(|w|)) with D(x) = v·x / (1 + e^{a(b - x)}). Since
sign(p)·|p| = p this is v·p·sigmoid(a(|p| - b)), odd-symmetric in p. (v, a, b, c) per axis are
learned with Adam on the MSE of the per-step head change. Ignores the head input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from app.controllers.base import Controller, State, check_obs, masked_mse
from app.geometry import pitch_yaw


@dataclass(frozen=True)
class VectorConfig:
    hz: float = 90.0
    # Initial values per axis (pitch, yaw): spec C.5's defaults; training moves them.
    v: tuple[float, float] = (1.0, 1.0)  # gain, output per radian of offset
    a: tuple[float, float] = (2.0, 2.0)  # dead-zone sharpness, 1/rad
    b: tuple[float, float] = (math.radians(5.0), math.radians(5.0))  # dead-zone half width, rad
    c: tuple[float, float] = (math.asin(-0.08), 0.0)  # resting gaze offset, rad


def gaze_angles(obs: np.ndarray) -> np.ndarray:
    """(B, 9) observations -> (B, 2) [pitch, yaw] of the cyclopean gaze g = normalize(L + R) in the head.

    The vector law acts on this eye-in-head angle (spec C.5). atan2 ignores the length of L + R,
    so it is not normalized (both eyes closed gives (0, 0)).
    """
    return pitch_yaw(obs[:, 0:3] + obs[:, 3:6])


def vector_law(angles: np.ndarray, v: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(B, 2) gaze [pitch, yaw] -> (B, 2) per-step (Δpitch, Δyaw); parameters are (2,) per axis."""
    p = angles - c  # (B, 2)
    return v * p / (1.0 + np.exp(a * (b - np.abs(p))))


class VectorModel(nn.Module):
    """The trainable form; `VectorController(model)` turns it into the numpy controller."""

    def __init__(self, config: VectorConfig) -> None:
        super().__init__()
        self.config = config
        self.v = nn.Parameter(torch.tensor(config.v, dtype=torch.float32))  # (2,)
        self.a = nn.Parameter(torch.tensor(config.a, dtype=torch.float32))
        self.b = nn.Parameter(torch.tensor(config.b, dtype=torch.float32))
        self.c = nn.Parameter(torch.tensor(config.c, dtype=torch.float32))

    def forward(
        self,
        x: torch.Tensor,
        targets: torch.Tensor | None = None,
        mask: torch.Tensor | None = None,
        state: State = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, State]:
        g = x[..., 0:3] + x[..., 3:6]  # (B, T, 3); atan2 ignores the norm, so no normalize needed
        angles = torch.stack([torch.atan2(g[..., 1], g[..., 2]), torch.atan2(g[..., 0], g[..., 2])], -1)
        p = angles - self.c  # (B, T, 2)
        out = self.v * p * torch.sigmoid(self.a * (p.abs() - self.b))  # (B, T, 2)
        loss = None if targets is None else masked_mse(out, targets, mask)
        return out, loss, None


class VectorController(Controller):
    """Numpy inference of the vector law (float64; a handful of ops per step)."""

    stateful = False

    def __init__(self, model: VectorModel, name: str = "vector") -> None:
        self.config = model.config
        self.name = name
        self.hz = model.config.hz
        self.params = {k: getattr(model, k).detach().double().numpy().copy() for k in "vabc"}  # (2,) each

    def reset(self, batch: int) -> None:
        pass

    def step(self, obs: np.ndarray) -> np.ndarray:
        p = self.params
        return vector_law(gaze_angles(check_obs(obs)), p["v"], p["a"], p["b"], p["c"])
