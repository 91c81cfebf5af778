"""Screen controllers: roll each out over the held-out trials, measure per task, apply the rejection rule."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from app.controllers.base import Controller
from app.controllers.checkpoint import ModelCard, load_controller, read_card
from app.controllers.registry import SHIPPED_DIR
from app.controllers.training import rate_divisor
from app.gaze.discover import load_all
from app.gaze.trial import Trial
from app.screening.metrics import TaskStats, judge, task_stats
from app.screening.protocol import ScreeningProtocol
from app.screening.rollout import RolloutResult, make_cases, rollout


@dataclass
class ControllerScreening:
    """One controller's screening: its rollout, per-task statistics and the verdict."""

    name: str
    hz: float
    card: ModelCard
    result: RolloutResult
    stats: dict[str, TaskStats]
    status: str  # "passed" | "rejected"
    reason: str
    seconds: float

    def as_dict(self) -> dict[str, object]:
        """The `screening_result.json` entry (what the study server shows as the funnel's first layer)."""
        return {
            "status": self.status,
            "reason": self.reason,
            "metrics": {
                "hz": self.hz,
                "training_mse": self.card.metrics.get("train", {}).get("mean"),
                "test_mse": self.card.metrics.get("test", {}).get("mean"),
                "autoregressive_mse": float(self.result.mse().mean()),
                "mean_angle_deg": float(self.result.mean_angle_deg().mean()),
                "per_task": {task: s.as_dict() for task, s in self.stats.items()},
            },
            "rollout_seconds": round(self.seconds, 3),
        }


class HoldStill(Controller):
    """Reference, not a candidate: a head that never moves. Its error is what doing nothing costs."""

    name = "hold-still"
    hz = 90.0
    stateful = False

    def reset(self, batch: int) -> None:
        pass

    def step(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((len(obs), 2))


@dataclass
class ScreeningResult:
    protocol: ScreeningProtocol
    held_out: list[str]
    controllers: list[ControllerScreening] = field(default_factory=list)
    reference: dict[str, TaskStats] = field(default_factory=dict)  # the hold-still head, per task
    seconds: float = 0.0

    def as_dict(self) -> dict[str, object]:
        return {
            "layer": "sim",
            "protocol": self.protocol.name,
            "protocol_version": self.protocol.version,
            "protocol_hash": self.protocol.digest(),
            "held_out_participants": self.held_out,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "seconds": round(self.seconds, 2),
            "controllers": {c.name: c.as_dict() for c in self.controllers},
            "reference_hold_still": {task: s.as_dict() for task, s in self.reference.items()},
        }


def held_out_participants(protocol: ScreeningProtocol, cards: list[ModelCard]) -> list[str]:
    """The protocol's list, or the real participants of the test split the cards agree on.

    Synthetic participants add training volume; screening judges controllers on real recordings
    only (their held-out synthetic participants still count in the cards' test MSE).
    """
    if protocol.held_out != "from_cards":
        return list(protocol.held_out)
    splits = {tuple(c.split.get("test", [])) for c in cards}
    if len(splits) != 1:
        raise ValueError(f"the controllers' model cards name different test splits: {sorted(splits)}")
    real = {p for c in cards for p in c.data.get("participants", {}).get("real", [])}
    held = [p for p in splits.pop() if p in real]
    if not held:
        raise ValueError(
            "the model cards name no real test participants; list them in the protocol's held_out"
        )
    return held


def held_out_trials(participants: list[str], recordings_dir: Path) -> list[Trial]:
    """The held-out participants' recorded trials (head-change rows, blinks left for the focal points)."""
    trials = [
        t for t in load_all(recordings_dir, rows="head", targets=False) if t.participant in participants
    ]
    missing = sorted(set(participants) - {t.participant for t in trials})
    if missing:
        raise ValueError(f"no recordings under {recordings_dir} for held-out participants {missing}")
    return trials


def screen(
    protocol: ScreeningProtocol,
    *,
    checkpoints: Path = SHIPPED_DIR,
    recordings_dir: Path,
    trials: list[Trial] | None = None,
    progress: bool = True,
) -> ScreeningResult:
    """Roll out every protocol controller over the held-out trials and judge it.

    Args:
        protocol: the screening protocol.
        checkpoints: folder with `{variant}.pt` + `{variant}.json` for every protocol controller.
        recordings_dir: the recordings the held-out participants come from.
        trials: the held-out trials to use instead of loading them (tests, benchmarks).
    """
    start = time.perf_counter()
    paths = {name: checkpoints / f"{name}.pt" for name in protocol.controllers}
    missing = [n for n, p in paths.items() if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"no checkpoints in {checkpoints} for {missing}")
    cards = [read_card(p) for p in paths.values()]
    if trials is None:
        held = held_out_participants(protocol, cards)
        trials = held_out_trials(held, recordings_dir)
    else:
        held = sorted({t.participant for t in trials})
    out = ScreeningResult(protocol=protocol, held_out=held)
    config = protocol.rollout.config()
    cases_by_rate = {}
    for name, card in tqdm(list(zip(paths, cards, strict=True)), desc="screen", disable=not progress):
        controller = load_controller(paths[name])
        k = rate_divisor(controller.hz)
        if k not in cases_by_rate:
            cases_by_rate[k] = make_cases(trials, k, config)
        t0 = time.perf_counter()
        result = rollout(controller, cases_by_rate[k], config)
        seconds = time.perf_counter() - t0
        stats = task_stats(result, protocol)
        status, reason = judge(stats, protocol)
        out.controllers.append(
            ControllerScreening(name, controller.hz, card, result, stats, status, reason, seconds)
        )
    cases = cases_by_rate.get(1) or make_cases(trials, 1, config)
    out.reference = task_stats(rollout(HoldStill(), cases, config), protocol)
    out.seconds = time.perf_counter() - start
    return out
