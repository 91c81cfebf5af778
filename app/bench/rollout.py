"""Bench section "rollout": batched autoregressive rollouts against a naive loop, and a full screening.

Batched: `app.screening.rollout.rollout`, every case of the batch advanced together, numpy inference
controllers. Naive: one trial at a time and one torch call per step (the family's torch model in
eager mode at batch 1, state carried by hand; the quadrant, which has no torch model, steps its
controller at batch 1), with the same eye-aiming and head-update code. Throughput is in
controller-steps per second; the batch is every real recording (39 trials, 90 or 45 Hz).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from app.bench.figures import Figure
from app.config import get_settings
from app.controllers.base import State, single_thread
from app.controllers.checkpoint import load_checkpoint, load_controller
from app.controllers.registry import PAPER_VARIANTS, SHIPPED_DIR, build_controller
from app.controllers.training import rate_divisor
from app.gaze.discover import load_all
from app.gaze.resample import take_rows
from app.screening.protocol import load_screening_protocol
from app.screening.rollout import Case, RolloutConfig, advance, make_cases, observe, rollout
from app.screening.screen import screen

SECTION = "rollout"
TARGET_RATIO = 30.0
TARGET_SCREEN_S = 60.0


def naive_rollout(name: str, cases: list[Case], config: RolloutConfig, max_steps: int) -> int:
    """One case at a time, one torch (or batch-1 controller) call per step; returns steps done."""
    _, model_config, model = load_checkpoint(SHIPPED_DIR / f"{name}.pt")
    controller = build_controller(model_config, model, name)
    offsets = np.asarray(config.eye_offsets)
    origin = np.asarray(config.head_origin)
    steps = 0
    for case in cases:
        head = case.head[:1].copy()  # (1, 3)
        noise = np.zeros((1, 2, 2))
        state: State = None
        controller.reset(1)
        for t in range(min(len(case) - 1, max_steps)):
            obs = observe(head, case.targets[t : t + 1], noise, offsets, origin, config)  # (1, 9)
            if model is None:
                out = controller.step(obs)
            else:
                with torch.inference_mode():
                    y, _, state = model(torch.as_tensor(obs[None], dtype=torch.float32), state=state)
                out = y[0].numpy().astype(np.float64)  # (1, 2)
            head = advance(head, out)
            steps += 1
    return steps


def run(quick: bool) -> list[Figure]:
    """Throughput of every shipped variant, batched vs naive, and the time of a full screening."""
    settings = get_settings()
    protocol = load_screening_protocol(settings.PROTOCOLS_DIR / "screening.yaml")
    config = protocol.rollout.config()
    trials = load_all(settings.RECORDINGS_DIR, rows="head", targets=False)
    if quick:
        trials = [take_rows(t, np.arange(min(len(t), 400))) for t in trials]
    naive_steps = 150 if quick else 1500
    figures = []
    with single_thread():
        for name in PAPER_VARIANTS:
            controller = load_controller(SHIPPED_DIR / f"{name}.pt")
            cases = make_cases(trials, rate_divisor(controller.hz), config)
            t0 = time.perf_counter()
            rollout(controller, cases, config)
            batched = sum(len(c) - 1 for c in cases) / (time.perf_counter() - t0)
            t0 = time.perf_counter()
            done = naive_rollout(name, cases[:2], config, naive_steps)
            naive = done / (time.perf_counter() - t0)
            figures.append(
                Figure(
                    SECTION,
                    f"{name} rollout ({len(cases)} cases)",
                    batched,
                    "steps/s",
                    baseline=naive,
                    target=f">= {TARGET_RATIO:g}x",
                    met=batched / naive >= TARGET_RATIO,
                )
            )
    t0 = time.perf_counter()
    held = None if not quick else [t for t in trials if t.participant in ("116", "115")]
    result = screen(protocol, recordings_dir=settings.RECORDINGS_DIR, trials=held, progress=False)
    seconds = time.perf_counter() - t0
    figures.append(
        Figure(
            SECTION,
            f"screen all {len(result.controllers)} variants ({', '.join(result.held_out)})",
            seconds,
            "s",
            target=f"< {TARGET_SCREEN_S:g} s",
            met=seconds < TARGET_SCREEN_S,
        )
    )
    return figures
