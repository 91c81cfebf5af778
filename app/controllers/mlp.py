"""MLP controller: 9 -> hidden layers (ReLU) -> 2, one step at a time, no state (spec C.5 `GazeMLP`).

Variants by hidden sizes: [] is a single Linear(9 -> 2), [16, 16] the paper's small net.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from app.controllers.base import OBS_DIM, OUT_DIM, Controller, State, check_obs, masked_mse


@dataclass(frozen=True)
class MLPConfig:
    hz: float = 90.0
    hidden: tuple[int, ...] = ()  # hidden layer sizes; () = one linear map


def dense_layers(sizes: list[int]) -> nn.Sequential:
    """Linear layers between consecutive `sizes` with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        if i:
            layers.append(nn.ReLU())
        layers.append(nn.Linear(n_in, n_out))
    return nn.Sequential(*layers)


def zero_output_layer(net: nn.Sequential) -> None:
    """Start the last layer at zero: the untrained net predicts "no head motion".

    Per-step head changes are ~1e-3 rad; PyTorch's default init predicts ~0.3 rad steps, so the first
    epochs would only unlearn the init.
    """
    nn.init.zeros_(net[-1].weight)
    nn.init.zeros_(net[-1].bias)


class MLPModel(nn.Module):
    def __init__(self, config: MLPConfig) -> None:
        super().__init__()
        self.config = config
        self.net = dense_layers([OBS_DIM, *config.hidden, OUT_DIM])
        zero_output_layer(self.net)

    def forward(
        self,
        x: torch.Tensor,
        targets: torch.Tensor | None = None,
        mask: torch.Tensor | None = None,
        state: State = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, State]:
        out = self.net(x)  # (B, T, 2)
        loss = None if targets is None else masked_mse(out, targets, mask)
        return out, loss, None


class NumpyDense:
    """Precomputed numpy (float32) forward of a `dense_layers` stack: the fast inference path."""

    def __init__(self, net: nn.Sequential) -> None:
        linears = [m for m in net if isinstance(m, nn.Linear)]
        self.weights = [m.weight.detach().numpy().T.astype(np.float32).copy() for m in linears]  # (in, out)
        self.biases = [m.bias.detach().numpy().astype(np.float32).copy() for m in linears]  # (out,)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """(B, in) float32 -> (B, out) float32."""
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ w  # (B, out_i)
            x += b
            if i < last:
                np.maximum(x, 0.0, out=x)
        return x


class MLPController(Controller):
    stateful = False

    def __init__(self, model: MLPModel, name: str = "mlp") -> None:
        self.config = model.config
        self.name = name
        self.hz = model.config.hz
        self._net = NumpyDense(model.net)

    def reset(self, batch: int) -> None:
        pass

    def step(self, obs: np.ndarray) -> np.ndarray:
        return self._net(check_obs(obs).astype(np.float32)).astype(np.float64)
