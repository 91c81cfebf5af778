"""LSTM controller: 9 -> LSTM(h) [-> linear layers] -> 2, state carried across steps (spec C.5 `GazeLSTM`).

Variants by hidden sizes: [] is LSTM(9 -> 2) whose hidden output is the prediction; [h, ...] is
LSTM(9 -> h) followed by `dense_layers([h, ..., 2])`. The paper ran it at 45 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from app.controllers.base import OBS_DIM, OUT_DIM, Controller, State, check_obs, masked_mse
from app.controllers.mlp import NumpyDense, dense_layers, zero_output_layer


@dataclass(frozen=True)
class LSTMConfig:
    hz: float = 45.0
    hidden: tuple[int, ...] = ()  # () = LSTM(9 -> 2) alone; (h, ...) = LSTM(9 -> h) then linear layers


class LSTMModel(nn.Module):
    def __init__(self, config: LSTMConfig) -> None:
        super().__init__()
        self.config = config
        width = config.hidden[0] if config.hidden else OUT_DIM
        self.lstm = nn.LSTM(OBS_DIM, width, batch_first=True)
        self.head = dense_layers([*config.hidden, OUT_DIM]) if config.hidden else None
        if self.head is not None:
            zero_output_layer(self.head)

    def forward(
        self,
        x: torch.Tensor,
        targets: torch.Tensor | None = None,
        mask: torch.Tensor | None = None,
        state: State = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, State]:
        h, state = self.lstm(x, state)  # (B, T, H); state (1, B, H) x 2
        out = h if self.head is None else self.head(h)  # (B, T, 2)
        loss = None if targets is None else masked_mse(out, targets, mask)
        return out, loss, state


class LSTMController(Controller):
    """Numpy float32 LSTM cell with preallocated buffers.

    One matmul on [x, h] per step, and one tanh over all four gates: the sigmoid gates use
    sigmoid(z) = (tanh(z/2) + 1)/2, with the 1/2 folded into their weights. Gates are reordered from
    torch's (i, f, g, o) to (i, f, o, g) so the three sigmoid gates are one contiguous slice.
    """

    stateful = True

    def __init__(self, model: LSTMModel, name: str = "lstm") -> None:
        self.config = model.config
        self.name = name
        self.hz = model.config.hz
        lstm = model.lstm
        h = lstm.hidden_size
        w = torch.cat([lstm.weight_ih_l0, lstm.weight_hh_l0], dim=1).detach().numpy()  # (4H, 9 + H)
        b = (lstm.bias_ih_l0 + lstm.bias_hh_l0).detach().numpy()  # (4H,)
        order = np.r_[0 : 2 * h, 3 * h : 4 * h, 2 * h : 3 * h]  # i, f, o, g
        scale = np.r_[np.full(3 * h, 0.5), np.ones(h)][:, None]  # (4H, 1)
        self._w = np.ascontiguousarray((w[order] * scale).T, dtype=np.float32)  # (9 + H, 4H)
        self._b = (b[order] * scale[:, 0]).astype(np.float32)  # (4H,)
        self._w_t = torch.from_numpy(self._w)
        self._h = h
        self._head = NumpyDense(model.head) if model.head is not None else None
        self.reset(1)

    def reset(self, batch: int) -> None:
        self._xh = np.zeros((batch, OBS_DIM + self._h), dtype=np.float32)  # [x, h] input of the matmul
        self._z = np.zeros((batch, 4 * self._h), dtype=np.float32)  # gates
        self._c = np.zeros((batch, self._h), dtype=np.float32)  # cell state
        self._share()

    def narrow(self, n: int) -> None:
        # Row prefixes of C-contiguous arrays stay contiguous views: no copy.
        self._xh, self._z, self._c = self._xh[:n], self._z[:n], self._c[:n]
        self._share()

    def _share(self) -> None:
        # The gate matmul runs in torch on tensors that share the numpy buffers: at batch sizes above
        # one, torch's single-threaded GEMM is 1.5-2x faster than numpy's OpenBLAS on this class of
        # machine (see `single_thread`).
        self._xh_t, self._z_t = torch.from_numpy(self._xh), torch.from_numpy(self._z)

    def step(self, obs: np.ndarray) -> np.ndarray:
        obs = check_obs(obs)
        if obs.shape[0] != self._xh.shape[0]:
            raise ValueError(f"batch {obs.shape[0]} != reset batch {self._xh.shape[0]}")
        h = self._h
        xh, z, c = self._xh, self._z, self._c
        xh[:, :OBS_DIM] = obs
        if len(xh) == 1:
            np.matmul(xh, self._w, out=z)  # (1, 4H); numpy is cheaper per call at batch 1
        else:
            torch.mm(self._xh_t, self._w_t, out=self._z_t)  # (B, 4H), writes z
        z += self._b
        np.tanh(z, out=z)
        s = z[:, : 3 * h]  # (B, 3H) sigmoid gates i, f, o
        s *= 0.5
        s += 0.5
        c *= s[:, h : 2 * h]
        c += s[:, :h] * z[:, 3 * h :]
        hidden = xh[:, OBS_DIM:]  # (B, H), written in place: it is next step's input
        np.tanh(c, out=hidden)
        hidden *= s[:, 2 * h : 3 * h]
        out = hidden if self._head is None else self._head(hidden)  # (B, 2)
        return out.astype(np.float64)
