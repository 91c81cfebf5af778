"""The controller interface shared by every family, plus the few helpers all families need.

A controller maps the observation [left eye-in-head, right eye-in-head, head-in-world] (three unit
vectors, 9 numbers, internal frame) to (Δpitch, Δyaw) in radians per step at its declared rate `hz`
(DESIGN.md "Controllers"). The interface is batched: batch 1 is the live path, large batches are the
screening path. Inference runs in numpy (float32 for the networks) because torch eager costs
~20-50 µs per op at batch 1, which would blow the live path's 100 µs budget.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

OBS_DIM = 9  # left eye (3), right eye (3), head (3)
OUT_DIM = 2  # Δpitch, Δyaw in radians per step
# A trainable model's recurrent state between forward calls: LSTM (h, c), None for stateless ones.
State = tuple[torch.Tensor, torch.Tensor] | None


class Controller(ABC):
    """A batched gaze-to-head-motion controller; see the module docstring for the contract."""

    name: str  # the variant name, e.g. "lstm-h16"
    hz: float  # the rate its outputs are per-step at
    stateful: bool  # True if outputs depend on earlier steps since `reset`

    @abstractmethod
    def reset(self, batch: int) -> None:
        """Start `batch` independent sequences (state zeroed, buffers sized)."""

    @abstractmethod
    def step(self, obs: np.ndarray) -> np.ndarray:
        """(B, 9) observations -> (B, 2) float64 (Δpitch, Δyaw), advancing the state one step."""

    def narrow(self, n: int) -> None:
        """Keep only the first `n` sequences' state (the rollout drops finished trials this way)."""
        del n  # stateless controllers have nothing to drop


def check_obs(obs: np.ndarray) -> np.ndarray:
    """Validate a (B, 9) observation batch and return it as float64 (the baselines' dtype)."""
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim != 2 or obs.shape[1] != OBS_DIM:
        raise ValueError(f"observations must be (B, {OBS_DIM}), got {obs.shape}")
    return obs


def masked_mse(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Mean squared error over the valid steps; `mask` (B, T) marks real (not padded) steps.

    Trials of unequal length are padded to a batch; padded steps must not count.
    """
    sq = (pred - target).pow(2).mean(dim=-1)  # (B, T)
    if mask is None:
        return sq.mean()
    m = mask.to(sq.dtype)
    return (sq * m).sum() / m.sum().clamp_min(1.0)


@contextmanager
def single_thread() -> Iterator[None]:
    """Run torch single-threaded inside the block (restored after).

    On a small shared machine (2 cores) multi-threaded GEMM at rollout batch sizes (10-100 rows)
    spends milliseconds synchronising threads for microseconds of work; one thread is 10-50x faster.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
