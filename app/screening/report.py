"""The screening report: `screening_result.json`, `report.md` and its PNG figures."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib
import numpy as np

from app.gaze.trial import TASKS
from app.geometry import pitch_yaw
from app.screening.metrics import per_trial
from app.screening.screen import ScreeningResult

matplotlib.use("Agg")
from matplotlib import pyplot as plt  # noqa: E402  (after choosing the headless backend)

RESULT_FILE = "screening_result.json"


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def write_result_json(result: ScreeningResult, out: Path) -> Path:
    path = out / RESULT_FILE
    path.write_text(json.dumps(result.as_dict(), indent=2) + "\n")
    return path


def plot_boxes(result: ScreeningResult, path: Path) -> None:
    """Per task: the distribution over held-out trials of the mean angle, one box per controller."""
    tasks = [t for t in TASKS if any(t in c.stats for c in result.controllers)]
    fig, axes = plt.subplots(1, len(tasks), figsize=(4 * len(tasks), 4.2), dpi=100, squeeze=False)
    names = [c.name for c in result.controllers]
    for ax, task in zip(axes[0], tasks, strict=True):
        data = [[v[0] for k, v in per_trial(c.result).items() if k[1] == task] for c in result.controllers]
        ax.boxplot(data, tick_labels=names)
        ax.axhline(
            result.protocol.thresholds_for(task).max_median_deg, color="r", ls="--", lw=1, label="max median"
        )
        ax.set(title=task, ylabel="mean angle to recorded head (°)")
        ax.tick_params(axis="x", rotation=60)
        ax.set_yscale("log")
    axes[0][0].legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_trajectories(result: ScreeningResult, task: str, path: Path) -> bool:
    """Pitch and yaw over time of the recorded head and every controller's simulated head, one trial."""
    first = result.controllers[0].result.cases
    keys = [c for c in first if c.task == task and c.shift == 0]
    if not keys:
        return False
    case = keys[0]
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), dpi=100, sharex=True)
    for c in result.controllers:
        i = next(j for j, k in enumerate(c.result.cases) if k.key == case.key)
        angles = np.degrees(pitch_yaw(c.result.heads[i]))  # (T, 2)
        t = np.arange(len(angles)) / c.hz
        for ax, j in zip(axes, (0, 1), strict=True):
            ax.plot(t, angles[:, j], lw=0.8, label=c.name)
    truth = np.degrees(pitch_yaw(case.head))
    t_true = np.arange(len(truth)) / result.controllers[0].hz
    for ax, j, label in zip(axes, (0, 1), ("pitch (°)", "yaw (°)"), strict=True):
        ax.plot(t_true, truth[:, j], color="k", lw=1.6, label="recorded")
        ax.set_ylabel(label)
        ax.set_ylim(-90, 90)
    axes[1].set_xlabel("time (s)")
    axes[0].set_title(f"{task}: participant {case.participant}, trial {case.index}")
    axes[0].legend(ncol=5, fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def write_report(result: ScreeningResult, out: Path) -> Path:
    """Write the JSON result, the figures and `report.md` into `out`; returns the Markdown path."""
    out.mkdir(parents=True, exist_ok=True)
    write_result_json(result, out)
    plot_boxes(result, out / "boxplots.png")
    trajectory_files = [
        f"trajectory_{task}.png"
        for task in TASKS
        if plot_trajectories(result, task, out / f"trajectory_{task}.png")
    ]
    p = result.protocol
    tasks = [t for t in TASKS if any(t in c.stats for c in result.controllers)]
    n_trials = len({(c.participant, c.task, c.index) for c in result.controllers[0].result.cases})
    lines = [
        "# Screening report (sim layer)",
        "",
        f"Protocol `{p.name}` v{p.version} (hash `{p.digest()[:12]}`); held-out participants:"
        f" {', '.join(result.held_out)} ({n_trials} trials). Rollout: aiming noise"
        f" {p.rollout.noise_deg:g}° per eye and axis, seed {p.rollout.seed}, head starts at the"
        f" {p.rollout.start} direction."
        f" Screening took {result.seconds:.1f} s.",
        "",
        "## Training MSE vs autoregressive MSE",
        "",
        "Training / test MSE: teacher-forced per-step (Δpitch, Δyaw) error on the training and held-out"
        " participants, rad² per step (mean over tasks). Autoregressive MSE: mean over held-out trials"
        " of the mean squared angle between simulated and recorded head, rad²; mean angle in degrees.",
        "",
        "| controller | Hz | training MSE | test MSE | autoregressive MSE | mean angle (°) | status"
        " | reason |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in result.controllers:
        d = c.as_dict()["metrics"]
        lines.append(
            f"| {c.name} | {c.hz:g} | {_fmt(d['training_mse'])} | {_fmt(d['test_mse'])} |"
            f" {_fmt(d['autoregressive_mse'])} | {d['mean_angle_deg']:.1f} | {c.status} | {c.reason} |"
        )
    lines += [
        "",
        "## Per task: median (IQR) of the per-trial mean angle, degrees",
        "",
        "| controller | " + " | ".join(tasks) + " |",
        "|---|" + "---|" * len(tasks),
    ]
    for c in result.controllers:
        cells = [
            f"{c.stats[t].median_deg:.1f} ({c.stats[t].iqr_deg:.1f})" if t in c.stats else "-" for t in tasks
        ]
        lines.append(f"| {c.name} | " + " | ".join(cells) + " |")
    if result.reference:
        cells = [
            f"{result.reference[t].median_deg:.1f} ({result.reference[t].iqr_deg:.1f})"
            if t in result.reference
            else "-"
            for t in tasks
        ]
        lines.append("| *hold still (reference)* | " + " | ".join(cells) + " |")
    thresholds = ", ".join(
        f"{t}: median ≤ {p.thresholds_for(t).max_median_deg:g}°, IQR ≤ {p.thresholds_for(t).max_iqr_deg:g}°"
        for t in tasks
    )
    lines += [
        "",
        f"Thresholds: {thresholds}.",
        "",
        "## Figures",
        "",
        "![per-task box plots](boxplots.png)",
        "",
    ]
    lines += [f"![{f}]({f})" for f in trajectory_files]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
