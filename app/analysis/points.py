"""Points per controller per task (the paper's stacked bar plot).

Each participant's finished task gives one point, split evenly on ties, so a task's bar adds up to the
number of participants who finished it (30 for 30 participants). Unfinished tasks have no points yet.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from app.analysis.figures import controller_color, new_figure, wrap_labels
from app.analysis.records import StudyRecords
from app.analysis.summary import points_per_task


def points_table(records: StudyRecords) -> dict[str, Any]:
    """Points per task and controller, with the number of participants who finished each task.

    Returns:
        {"tasks": [...], "controllers": [...], "participants": {task: n},
         "points": {task: {controller: points}}, "totals": {controller: points over all tasks}}
        in the protocol's order, zeros included.
    """
    summed = points_per_task(records.points)
    tasks = [t for t in records.study.tasks if t in summed]
    controllers = list(records.study.controllers)
    finished: dict[str, set[str]] = {t: set() for t in tasks}
    for r in records.points:
        if r["task"] in finished:
            finished[r["task"]].add(r["participant"])
    points = {t: {c: summed[t].get(c, 0.0) for c in controllers} for t in tasks}
    return {
        "tasks": tasks,
        "controllers": controllers,
        "participants": {t: len(finished[t]) for t in tasks},
        "points": points,
        "totals": {c: sum(points[t][c] for t in tasks) for c in controllers},
    }


def points_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        {"task": t, "controller": c, "points": data["points"][t][c], "participants": data["participants"][t]}
        for t in data["tasks"]
        for c in data["controllers"]
    ]


def plot_points(data: dict[str, Any]) -> Figure:
    """One bar per task, stacked by controller (bottom to top in the protocol's order)."""
    tasks, controllers = data["tasks"], data["controllers"]
    fig = new_figure(1.6 * len(tasks) + 3.0, 4.2)
    ax = fig.add_subplot()
    x = np.arange(len(tasks))
    bottom = np.zeros(len(tasks))
    for c in controllers:
        heights = np.array([data["points"][t][c] for t in tasks])
        ax.bar(x, heights, bottom=bottom, color=controller_color(c), label=c, width=0.6)
        bottom += heights
    for xi, t in zip(x, tasks, strict=True):
        ax.text(xi, bottom[xi], f"n={data['participants'][t]}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, wrap_labels(tasks))
    ax.set_ylabel("points (one per participant and task)")
    ax.set_ylim(0, max(bottom.max(initial=0.0), 1.0) * 1.12)
    ax.set_title("Points per controller per task")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    return fig
