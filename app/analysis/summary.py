"""Study summary from exported rows: points per task and controller, preference counts, and the mean
and population standard deviation of normalized scores per controller."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping
from statistics import fmean, pstdev
from typing import Any

Row = Mapping[str, Any]


def points_per_task(points: Iterable[Row]) -> dict[str, dict[str, float]]:
    table: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    for r in points:
        table[r["task"]][r["controller"]] += float(r["points"])
    return {task: dict(sorted(per.items())) for task, per in sorted(table.items())}


def preference_counts(comparisons: Iterable[Row]) -> dict[str, dict[str, int]]:
    """Per controller: comparisons shown, preferred, not preferred, no-preference answers."""
    counts: dict[str, dict[str, int]] = defaultdict(
        lambda: {"shown": 0, "preferred": 0, "not_preferred": 0, "no_preference": 0}
    )
    for c in comparisons:
        if c["voided"] or c["answer"] is None:
            continue
        for controller in (c["first"], c["second"]):
            entry = counts[controller]
            entry["shown"] += 1
            if c["answer"] == "none":
                entry["no_preference"] += 1
            elif c["preferred"] == controller:
                entry["preferred"] += 1
            else:
                entry["not_preferred"] += 1
    return dict(sorted(counts.items()))


def normalized_score_stats(normalized: Iterable[Row]) -> dict[str, dict[str, float | int]]:
    """Mean and population SD of each controller's normalized scores over participants and tasks."""
    values: dict[str, list[float]] = defaultdict(list)
    for r in normalized:
        values[r["controller"]].append(float(r["normalized"]))
    return {
        controller: {"n": len(v), "mean": fmean(v), "sd": pstdev(v)}
        for controller, v in sorted(values.items())
    }


def summarize(points: Iterable[Row], comparisons: Iterable[Row], normalized: Iterable[Row]) -> dict[str, Any]:
    return {
        "points_per_task": points_per_task(points),
        "preference_counts": preference_counts(comparisons),
        "normalized_scores": normalized_score_stats(normalized),
    }
