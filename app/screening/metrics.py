"""Screening metrics per task and the pass/reject decision of the protocol's rule."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from app.screening.protocol import ScreeningProtocol
from app.screening.rollout import RolloutResult


@dataclass(frozen=True)
class TaskStats:
    """Autoregressive error over a task's held-out trials (one value per trial: mean over its shifts)."""

    trials: int
    median_deg: float  # median over trials of the per-trial mean angle
    iqr_deg: float  # interquartile range of the same
    mean_deg: float
    max_deg: float
    mse_rad2: float  # mean over trials of the per-trial mean squared angle
    diverged_fraction: float  # share of trials whose mean angle exceeds the protocol's diverged_deg

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def per_trial(result: RolloutResult) -> dict[tuple[str, str, int], tuple[float, float]]:
    """(participant, task, index) -> (mean angle in degrees, MSE in rad²), averaged over shifts."""
    angles = result.mean_angle_deg()
    mses = result.mse()
    groups: dict[tuple[str, str, int], list[int]] = {}
    for i, case in enumerate(result.cases):
        groups.setdefault((case.participant, case.task, case.index), []).append(i)
    return {k: (float(np.mean(angles[v])), float(np.mean(mses[v]))) for k, v in groups.items()}


def task_stats(result: RolloutResult, protocol: ScreeningProtocol) -> dict[str, TaskStats]:
    """Per-task statistics of a rollout; tasks without held-out trials are absent."""
    trials = per_trial(result)
    out = {}
    for task in sorted({k[1] for k in trials}):
        values = [v for k, v in trials.items() if k[1] == task]
        deg = np.array([v[0] for v in values])
        q1, med, q3 = np.percentile(deg, [25, 50, 75])
        out[task] = TaskStats(
            trials=len(deg),
            median_deg=float(med),
            iqr_deg=float(q3 - q1),
            mean_deg=float(deg.mean()),
            max_deg=float(deg.max()),
            mse_rad2=float(np.mean([v[1] for v in values])),
            diverged_fraction=float(np.mean(deg > protocol.thresholds_for(task).diverged_deg)),
        )
    return out


def judge(stats: dict[str, TaskStats], protocol: ScreeningProtocol) -> tuple[str, str]:
    """("passed" | "rejected", reason) under the protocol's per-task thresholds."""
    if not stats:
        return "rejected", "no held-out trials to screen on"
    failures = []
    for task, s in stats.items():
        t = protocol.thresholds_for(task)
        failed = []
        if s.median_deg > t.max_median_deg:
            failed.append(f"median {s.median_deg:.1f}° > {t.max_median_deg:g}°")
        if s.iqr_deg > t.max_iqr_deg:
            failed.append(f"IQR {s.iqr_deg:.1f}° > {t.max_iqr_deg:g}°")
        if s.diverged_fraction > t.max_diverged_fraction:
            failed.append(
                f"{s.diverged_fraction:.0%} of trials diverged (> {t.diverged_deg:g}°;"
                f" allowed {t.max_diverged_fraction:.0%})"
            )
        if failed:
            failures.append(f"{task}: " + ", ".join(failed))
    if failures:
        return "rejected", "; ".join(failures)
    worst = max(stats, key=lambda k: stats[k].median_deg)
    return "passed", (
        f"all {len(stats)} tasks within thresholds (worst median {stats[worst].median_deg:.1f}° on {worst})"
    )
