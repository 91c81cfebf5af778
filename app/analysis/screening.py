"""The sim layer next to a study's results: the screening result (`screening_result.json`) as a table.

`neckstudy screen` writes the full screening report (box plots and trajectories need the rollouts, see
`app.screening.report`) and publishes the result JSON to the server's data folder; this module reads
that JSON only: a verdict and the metrics per controller, the median and IQR per task.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from app.analysis.figures import controller_color, new_figure, shade, wrap_labels

_METRICS = ("hz", "training_mse", "test_mse", "autoregressive_mse", "mean_angle_deg")


def published_screening(data_dir: Path) -> tuple[Path, dict[str, Any]] | None:
    """The latest screening result: the one `neckstudy screen` published under `data_dir`, else the
    shipped controllers' (None if neither exists)."""
    # Imported here: both modules load torch (seconds), which the rest of the analysis never needs.
    from app.controllers.registry import SHIPPED_DIR
    from app.screening.report import RESULT_FILE

    published = data_dir / "screening" / RESULT_FILE
    path = published if published.is_file() else SHIPPED_DIR / RESULT_FILE
    return (path, json.loads(path.read_text())) if path.is_file() else None


def screening_table(result: Mapping[str, Any]) -> dict[str, Any]:
    """{"protocol", "held_out", "controllers": [{"name", "status", "reason", metrics...}],
    "tasks": [...], "per_task": {task: {controller: {median_deg, iqr_deg, mean_deg, max_deg,
    diverged_fraction, trials}}}}."""
    controllers = []
    per_task: dict[str, dict[str, Any]] = {}
    for name, entry in result.get("controllers", {}).items():
        metrics = entry.get("metrics", {})
        controllers.append(
            {"name": name, "status": entry["status"], "reason": entry["reason"]}
            | {k: metrics.get(k) for k in _METRICS}
        )
        for task, stats in metrics.get("per_task", {}).items():
            per_task.setdefault(task, {})[name] = dict(stats)
    return {
        "protocol": result.get("protocol"),
        "held_out": result.get("held_out_participants", []),
        "controllers": controllers,
        "tasks": list(per_task),
        "per_task": per_task,
    }


def screening_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    verdicts = {c["name"]: c for c in data["controllers"]}
    return [
        {"task": task, "controller": name, "status": verdicts[name]["status"], **stats}
        for task, per in data["per_task"].items()
        for name, stats in per.items()
    ]


def plot_screening(data: dict[str, Any]) -> Figure:
    """Per task: each controller's median angle to the recorded head, IQR as whiskers; rejected hatched."""
    tasks, controllers = data["tasks"], data["controllers"]
    fig = new_figure(2.2 * max(len(tasks), 1) + 3.4, 4.2)
    ax = fig.add_subplot()
    width = 0.8 / max(len(controllers), 1)
    x = np.arange(len(tasks))
    # Variants of one family ("lstm", "lstm-h16") share its colour, each a lighter shade than the last.
    seen: dict[str, int] = {}
    for k, c in enumerate(controllers):
        family = c["name"].split("-")[0]
        seen[family] = seen.get(family, -1) + 1
        stats = [data["per_task"][t].get(c["name"]) for t in tasks]
        medians = [s["median_deg"] if s else 0.0 for s in stats]
        iqrs = [s["iqr_deg"] / 2 if s else 0.0 for s in stats]
        ax.bar(
            x + (k - (len(controllers) - 1) / 2) * width,
            medians,
            width,
            yerr=iqrs,
            capsize=2,
            color=shade(controller_color(family), 0.65 ** seen[family]),
            edgecolor="black" if c["status"] == "rejected" else "none",
            hatch="//" if c["status"] == "rejected" else None,
            label=f"{c['name']} ({c['status']})",
        )
    ax.set_xticks(x, wrap_labels(tasks))
    ax.set_ylabel("median per-trial mean angle (°), ± IQR/2")
    ax.set_title(f"Sim layer: screening on held-out {', '.join(data['held_out']) or 'trials'}")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False, fontsize=7)
    return fig
