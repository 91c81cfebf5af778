"""The preference distribution: each participant's points shared out over the controllers (a heatmap).

Per task group (pursuit tasks, search tasks, all VR tasks, the exo layer) a participant's distribution
is the points each controller got in the group's finished tasks divided by the number of those tasks,
so it sums to 1; the average is the mean over the participants who finished at least one of them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from app.analysis.figures import new_figure
from app.analysis.records import StudyRecords

GROUP_TITLES = {
    "pursuit": "pursuit tasks",
    "search": "search tasks",
    "vr": "all VR tasks",
    "exo": "exo layer",
}


def points_by_participant(
    records: StudyRecords, tasks: Iterable[str]
) -> dict[str, tuple[int, dict[str, float]]]:
    """participant -> (tasks of `tasks` they finished, points per controller over those tasks).

    Controllers come in the protocol's order (the export sorts them by name), so ties list that way.
    """
    keep = set(tasks)
    finished: dict[str, set[str]] = {}
    totals: dict[str, dict[str, float]] = {}
    for r in records.points:
        if r["task"] in keep:
            finished.setdefault(r["participant"], set()).add(r["task"])
            mine = totals.setdefault(r["participant"], {})
            mine[r["controller"]] = mine.get(r["controller"], 0.0) + r["points"]
    rank = {c: i for i, c in enumerate(records.study.controllers)}
    ordered = {
        code: dict(sorted(mine.items(), key=lambda item: rank.get(item[0], len(rank))))
        for code, mine in totals.items()
    }
    return {code: (len(finished[code]), ordered[code]) for code in records.participants() if code in finished}


def favourites(points: dict[str, float]) -> list[str]:
    """The controllers with the most points (a tie keeps all of them, in the given order); none if
    nobody has a point."""
    best = max(points.values(), default=0.0)
    if best <= 0:
        return []
    return [c for c, v in points.items() if math.isclose(v, best, rel_tol=0.0, abs_tol=1e-9)]


def _group(records: StudyRecords, tasks: tuple[str, ...]) -> dict[str, Any]:
    controllers = list(records.study.controllers)
    participants = []
    for code, (n, totals) in points_by_participant(records, tasks).items():
        share = {c: totals.get(c, 0.0) / n for c in controllers}
        participants.append({"participant": code, "tasks": n, "distribution": share})
    mean = {
        c: float(np.mean([p["distribution"][c] for p in participants])) if participants else 0.0
        for c in controllers
    }
    return {
        "study": records.study.name,
        "tasks": list(tasks),
        "controllers": controllers,
        "participants": participants,
        "mean": mean,
        "n": len(participants),
    }


def preference_distribution(records: StudyRecords, exo: StudyRecords | None = None) -> dict[str, Any]:
    """Per group: each participant's distribution and the mean (groups without finished tasks left out).

    Args:
        records: a VR study (pursuit, search and all-VR groups) or an exo study (the exo group).
        exo: an exo study to add as the exo group next to a VR study's groups.

    Returns:
        {"groups": {group: {"study", "tasks", "controllers", "participants": [{"participant",
        "tasks": finished, "distribution": {controller: share}}], "mean": {controller: share}, "n"}}}
    """
    groups = {name: _group(records, tasks) for name, tasks in records.task_groups().items()}
    if exo is not None:
        groups |= {name: _group(exo, tasks) for name, tasks in exo.task_groups().items()}
    return {"groups": {name: g for name, g in groups.items() if g["n"]}}


def preference_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for name, group in data["groups"].items():
        entries = [
            *group["participants"],
            {"participant": "mean", "tasks": None, "distribution": group["mean"]},
        ]
        for entry in entries:
            rows += [
                {
                    "group": name,
                    "participant": entry["participant"],
                    "tasks": entry["tasks"],
                    "controller": c,
                    "share": v,
                }
                for c, v in entry["distribution"].items()
            ]
    return rows


def plot_preferences(data: dict[str, Any]) -> Figure:
    """One heatmap per group: participants (and their mean, last) by controllers, share 0 to 1."""
    groups = data["groups"]
    tallest = max((g["n"] for g in groups.values()), default=0) + 1
    fig = new_figure(2.6 * max(len(groups), 1) + 1.2, 0.22 * tallest + 2.0)
    axes = fig.subplots(1, max(len(groups), 1), squeeze=False)[0]
    image = None
    for ax, (name, group) in zip(axes, groups.items(), strict=False):
        labels = [p["participant"] for p in group["participants"]] + ["mean"]
        values = np.array(
            [[p["distribution"][c] for c in group["controllers"]] for p in group["participants"]]
            + [[group["mean"][c] for c in group["controllers"]]]
        )
        image = ax.imshow(values, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto", interpolation="nearest")
        ax.axhline(len(labels) - 1.5, color="white", lw=2)  # the mean row apart from the participants
        ax.set_xticks(range(len(group["controllers"])), group["controllers"], rotation=45, ha="right")
        ax.set_yticks(range(len(labels)), labels, fontsize=6 if len(labels) > 15 else 8)
        ax.set_title(f"{GROUP_TITLES.get(name, name)} (n={group['n']})", fontsize=9)
        for j, c in enumerate(group["controllers"]):
            value = group["mean"][c]
            colour = "black" if value > 0.6 else "white"  # readable on viridis' yellow and purple ends
            ax.text(j, len(labels) - 1, f"{value:.2f}", ha="center", va="center", fontsize=7, color=colour)
    if image is not None:
        fig.colorbar(image, ax=list(axes), label="share of the group's points", shrink=0.8)
    else:
        axes[0].set_axis_off()
    fig.suptitle("Preference distribution per participant", fontsize=10)
    return fig
