"""Order effects: is the controller presented first preferred more (or less) often than the second?

Under no order effect a decided comparison (first or second, not "no preference") goes to the first
presentation with probability 1/2, whatever the controllers: the exact two-sided binomial (sign) test
of that on the decided comparisons. No-preference answers carry no order information and are counted
apart.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from scipy.stats import binomtest

from app.analysis.figures import new_figure, wrap_labels
from app.analysis.preferences import GROUP_TITLES
from app.analysis.records import ComparisonRow, StudyRecords

_COLOURS = {"first": "#4c72b0", "no_preference": "#cccccc", "second": "#dd8452"}


def order_test(comparisons: Sequence[ComparisonRow]) -> dict[str, Any]:
    """Counts of first / second / no preference and the sign test's p (None without a decided answer)."""
    first = sum(c["answer"] == "first" for c in comparisons)
    second = sum(c["answer"] == "second" for c in comparisons)
    decided = first + second
    return {
        "comparisons": len(comparisons),
        "first": first,
        "second": second,
        "no_preference": sum(c["answer"] == "none" for c in comparisons),
        "decided": decided,
        "first_share": first / decided if decided else None,
        "p_value": float(binomtest(first, decided, 0.5, alternative="two-sided").pvalue) if decided else None,
    }


def order_effects(records: StudyRecords) -> dict[str, Any]:
    """The test per task group and per task, on the comparisons that stand (answered, not undone).

    Returns:
        {"test", "groups": {group: counts and p}, "tasks": {task: counts and p}} (empty ones left out).
    """
    groups = {
        name: order_test(records.shown_comparisons(tasks)) for name, tasks in records.task_groups().items()
    }
    tasks = {t: order_test(records.shown_comparisons([t])) for t in records.study.tasks}
    return {
        "test": "exact two-sided binomial test of P(first presentation preferred) = 1/2, decided answers",
        "groups": {k: v for k, v in groups.items() if v["comparisons"]},
        "tasks": {k: v for k, v in tasks.items() if v["comparisons"]},
    }


def order_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    return [{"scope": "group", "name": k, **v} for k, v in data["groups"].items()] + [
        {"scope": "task", "name": k, **v} for k, v in data["tasks"].items()
    ]


def plot_order_effects(data: dict[str, Any]) -> Figure:
    """Horizontal bars of first / no preference / second answers per task and group, with p."""
    scopes = {**data["tasks"], **{GROUP_TITLES.get(k, k): v for k, v in data["groups"].items()}}
    fig = new_figure(8.5, 0.5 * len(scopes) + 1.8)
    ax = fig.add_subplot()
    y = np.arange(len(scopes))[::-1]
    left = np.zeros(len(scopes))
    for key, label in (
        ("first", "first preferred"),
        ("no_preference", "no preference"),
        ("second", "second preferred"),
    ):
        counts = np.array([s[key] for s in scopes.values()], dtype=float)
        ax.barh(y, counts, left=left, color=_COLOURS[key], label=label)
        left += counts
    for yi, s, end in zip(y, scopes.values(), left, strict=True):
        p = "n/a" if s["p_value"] is None else f"{s['p_value']:.3g}"
        ax.text(end, yi, f"  p = {p}", va="center", fontsize=8)
    ax.set_yticks(y, wrap_labels(list(scopes)), fontsize=8)
    ax.set_xlim(0, max(left.max(initial=0.0), 1.0) * 1.3)
    ax.set_xlabel("comparisons")
    ax.set_title("Order effects: answers by presentation (sign test on decided answers)", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False, fontsize=8)
    return fig
