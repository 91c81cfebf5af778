"""Bench section "fk": the learned FK network against the exact numerical solve, accuracy and latency.

Accuracy: the shipped `FkNet` on the test grid of its model card (cells' centres of the 0.1° lattice
over the allowed workspace, roll every 0.5°; ~2 M poses, none trained on; quick: a 0.5° lattice),
errors in degrees against `kinematics.forward`. Latency at batch 1 of one actuator reading -> head
angles: `FkNet.predict` (numpy, folded normalisation, preallocated buffers) and the same net's torch
model in eager mode under `torch.inference_mode` (with the numpy <-> tensor conversions), each
against the naive path, the exact `forward` (damped Newton on the closed-form inverse) at batch 1.
Per-call times in µs; p50 / p99 of the best burst (`app.bench.live_step`'s method).
"""

from __future__ import annotations

import numpy as np
import torch

from app.bench.figures import Figure
from app.bench.live_step import BURSTS, _latencies, _percentile
from app.brace.fk_net import FkNet, Workspace, labelled, score
from app.brace.kinematics import forward, load_geometry
from app.controllers.base import single_thread

SECTION = "fk"
TARGET_RMS_DEG = 0.1
TARGET_MAX_DEG = 0.5
TARGET_LATENCY_US = 50.0


def _readings(n: int) -> np.ndarray:
    """(n, 3) actuator angles of random poses in the allowed workspace."""
    box = Workspace()
    lo, hi = np.radians([box.flexion, box.rotation, box.roll]).T
    return labelled(load_geometry(), np.random.default_rng(0).uniform(lo, hi, size=(n, 3)))


def run(quick: bool) -> list[Figure]:
    """Accuracy on the test grid; batch-1 latency of the numpy and torch paths vs the exact solve."""
    net = FkNet.load()
    g = load_geometry()
    acc = score(net, g, step=0.5 if quick else 0.1)
    grid = f"test grid, {acc['points']} poses"
    figures = [
        Figure(
            SECTION,
            f"FK net {what} error ({grid})",
            acc[key],
            "deg",
            target=f"<= {aim:g} deg",
            met=acc[key] <= aim,
        )
        for what, key, aim in (("RMS", "rms_deg", TARGET_RMS_DEG), ("max", "max_deg", TARGET_MAX_DEG))
    ]
    q = _readings(1000 if quick else 20000)
    model = net.model

    def eager(x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            y, _ = model(torch.as_tensor(x[None], dtype=torch.float32))
        return y[0].numpy().astype(np.float64)

    with single_thread():  # the exo loop runs on one core
        fast = _latencies(net.predict, q, 200, BURSTS)
        slow = _latencies(eager, q, 200, BURSTS)
        n_exact = 100 if quick else 1000  # ~1.5 ms a call
        exact = _latencies(lambda x: forward(g, x), q[: n_exact - n_exact % BURSTS], 20, BURSTS)
    for label, samples in (("numpy", fast), ("torch eager", slow)):
        for p in (50, 99):
            value = _percentile(samples, p)
            figures.append(
                Figure(
                    SECTION,
                    f"FK net batch-1 {label} p{p} (baseline: exact forward)",
                    value,
                    "us",
                    baseline=_percentile(exact, p),
                    target=f"< {TARGET_LATENCY_US:g} us" if label == "numpy" else None,
                    met=value < TARGET_LATENCY_US if label == "numpy" else None,
                )
            )
    return figures
