"""The exo table (the paper's figure): one row per participant, the trials in presentation order.

Each cell is one scored trial, coloured by its controller and shaded by the participant's normalized
score of that controller (a controller tried twice, like the first comparison's survivor, has the same
shade in both cells); the cell is bold where that trial's controller was preferred in its comparison.
Aborted trials are left out (their replacement is the cell), so are trials withdrawn by an undo.
"""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from app.analysis.figures import controller_color, new_figure, shade
from app.analysis.preferences import favourites, points_by_participant
from app.analysis.records import StudyRecords


def exo_table(records: StudyRecords, task: str | None = None) -> dict[str, Any]:
    """The table for `task` (default: the study's first task, the symbol wall for an exo study).

    Returns:
        {"task", "controllers", "columns": most cells in a row, "rows": [{"participant", "winners":
        the controllers with the task's point (several when tied; empty while unfinished), "cells":
        [{"position", "controller", "comparison", "presentation", "score", "max_score", "fraction",
        "normalized" (None until the session finished), "preferred"}]}]}.
    """
    task = task if task is not None else (records.study.tasks[0] if records.study.tasks else "")
    preferred = {
        (c["participant"], c["comparison_index"]): c["preferred"] for c in records.shown_comparisons([task])
    }
    normalized = {
        (n["participant"], n["controller"]): n["normalized"] for n in records.normalized if n["task"] == task
    }
    won = points_by_participant(records, [task])
    cells: dict[str, list[dict[str, Any]]] = {}
    for t in sorted(records.scored_trials(), key=lambda t: t["sequence"]):
        if t["task"] != task:
            continue
        row = cells.setdefault(t["participant"], [])
        row.append(
            {
                "position": len(row) + 1,
                "controller": t["controller"],
                "comparison": t["comparison_index"],
                "presentation": t["presentation"],
                "score": t["score"],
                "max_score": t["max_score"],
                "fraction": t["fraction"],
                "normalized": normalized.get((t["participant"], t["controller"])),
                "preferred": preferred.get((t["participant"], t["comparison_index"])) == t["controller"],
            }
        )
    rows = []
    for code in records.participants():
        if code in cells:
            winners = favourites(won[code][1]) if code in won else []
            rows.append({"participant": code, "winners": winners, "cells": cells[code]})
    return {
        "task": task,
        "controllers": list(records.study.controllers),
        "columns": max((len(r["cells"]) for r in rows), default=0),
        "rows": rows,
    }


def exo_table_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        {"participant": r["participant"], "task": data["task"], **cell}
        for r in data["rows"]
        for cell in r["cells"]
    ]


def plot_exo_table(data: dict[str, Any]) -> Figure:
    rows, columns = data["rows"], max(data["columns"], 1)
    fig = new_figure(1.5 * columns + 2.6, 0.32 * len(rows) + 1.6)
    ax = fig.add_subplot()
    for i, row in enumerate(rows):
        y = len(rows) - 1 - i  # first participant on top
        for cell in row["cells"]:
            level = cell["normalized"]
            face = shade(controller_color(cell["controller"]), level if level is not None else 0.0)
            ax.add_patch(
                Rectangle(
                    (cell["position"] - 1, y),
                    1,
                    1,
                    facecolor=face,
                    edgecolor="white",
                    hatch=None if level is not None else "//",
                )
            )
            score = "" if cell["score"] is None else f" {cell['score']:g}"
            ax.text(
                cell["position"] - 0.5,
                y + 0.5,
                f"{cell['controller']}{score}",
                ha="center",
                va="center",
                fontsize=7,
                fontweight="bold" if cell["preferred"] else "normal",
            )
    ax.set_xlim(0, columns)
    ax.set_ylim(0, max(len(rows), 1))
    ax.set_xticks([c + 0.5 for c in range(columns)], [f"trial {c + 1}" for c in range(columns)])
    ax.set_yticks([len(rows) - 0.5 - i for i in range(len(rows))], [r["participant"] for r in rows])
    ax.tick_params(length=0)
    for side in ax.spines.values():
        side.set_visible(False)
    ax.set_title(
        f"{data['task']}: trials in presentation order; shade = normalized score, bold = preferred",
        fontsize=9,
    )
    handles = [Patch(facecolor=controller_color(c), label=c) for c in data["controllers"]]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    return fig
