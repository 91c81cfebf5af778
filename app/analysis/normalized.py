"""Normalized scores per controller: mean and population SD over participants, per task and over all.

The values are the stored per-session normalized scores (repeats averaged, then the protocol's scaling,
see `app.study.normalization`); a session has them once it is finished.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from app.analysis.figures import controller_color, new_figure, wrap_labels
from app.analysis.records import StudyRecords
from app.analysis.summary import normalized_score_stats


def normalized_scores(records: StudyRecords) -> dict[str, Any]:
    """Stats per controller over all tasks and per task.

    Returns:
        {"methods", "controllers", "overall": {controller: {n, mean, sd}}, "per_task": {task: {...}}}.
    """
    tasks = [t for t in records.study.tasks if any(n["task"] == t for n in records.normalized)]
    return {
        "methods": sorted({n["method"] for n in records.normalized}),
        "controllers": [
            c for c in records.study.controllers if any(n["controller"] == c for n in records.normalized)
        ],
        "overall": normalized_score_stats(records.normalized),
        "per_task": {
            t: normalized_score_stats(n for n in records.normalized if n["task"] == t) for t in tasks
        },
    }


def normalized_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    scopes = {"all": data["overall"], **data["per_task"]}
    return [
        {"task": scope, "controller": c, **stats} for scope, per in scopes.items() for c, stats in per.items()
    ]


def plot_normalized(data: dict[str, Any]) -> Figure:
    """Bars of the mean with population-SD whiskers, grouped by task (and all tasks when several)."""
    scopes = dict(data["per_task"])
    if len(scopes) > 1:
        scopes["all tasks"] = data["overall"]
    controllers = data["controllers"]
    # At least wide enough for the title (a single-task exo study has one group of bars).
    fig = new_figure(max(8.0, 0.35 * len(scopes) * max(len(controllers), 1) + 3.0), 4.0)
    ax = fig.add_subplot()
    width = 0.8 / max(len(controllers), 1)
    x = np.arange(len(scopes))
    for k, c in enumerate(controllers):
        stats = [per.get(c) for per in scopes.values()]
        means = [s["mean"] if s else 0.0 for s in stats]
        sds = [s["sd"] if s else 0.0 for s in stats]
        offset = (k - (len(controllers) - 1) / 2) * width
        ax.bar(x + offset, means, width, yerr=sds, capsize=3, color=controller_color(c), label=c)
    ax.set_xticks(x, wrap_labels(list(scopes)))
    ax.set_ylabel(f"normalized score ({', '.join(data['methods'])})")
    ax.set_title("Normalized scores: mean ± population SD over participants")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    return fig
