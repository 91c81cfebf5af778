"""The funnel: each controller's status per layer (sim, vr, exo), with the reason.

The sim layer comes from the screening result (`neckstudy screen`); the vr and exo layers from the
studies' exported points and comparisons. Study names ("mlp") map to the screened variants
("mlp-h16_16") through the shipped `study.json`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from app.analysis.summary import points_per_task, preference_counts

Row = Mapping[str, Any]


def sim_layer(screening: Mapping[str, Any] | None, variants: Mapping[str, str]) -> dict[str, dict[str, Any]]:
    """Study controller -> {status, reason, variant} from a screening result (candidate if unscreened)."""
    screened = (screening or {}).get("controllers", {})
    layer: dict[str, dict[str, Any]] = {}
    names = set(variants) | set(screened)
    for name in sorted(names):
        variant = variants.get(name, name)
        entry = screened.get(variant)
        if entry is None:
            layer[name] = {"status": "candidate", "reason": "not screened", "variant": variant}
        else:
            layer[name] = {"status": entry["status"], "reason": entry["reason"], "variant": variant}
    return layer


def study_layer(points: Iterable[Row], comparisons: Iterable[Row]) -> dict[str, dict[str, Any]]:
    """Controller -> points and preference counts so far in one layer's studies (status: candidate)."""
    totals: dict[str, float] = {}
    for per_task in points_per_task(points).values():
        for controller, value in per_task.items():
            totals[controller] = totals.get(controller, 0.0) + value
    counts = preference_counts(comparisons)
    layer: dict[str, dict[str, Any]] = {}
    for controller in sorted(set(totals) | set(counts)):
        shown = counts.get(controller, {}).get("shown", 0)
        layer[controller] = {
            "status": "candidate",
            "reason": f"{totals.get(controller, 0.0):g} points over {shown} comparisons",
            "points": totals.get(controller, 0.0),
            "preferences": counts.get(controller, {}),
        }
    return layer
