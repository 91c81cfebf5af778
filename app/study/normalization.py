"""Per-participant score normalization: average a controller's repeats, then scale the score vector.

The exo layer (DESIGN.md, "Scores") averages a controller's repeated trials, then scales each
participant's score vector to unit length so that participants who find many symbols and those who
find few weigh the same in the pooled comparison. Max and sum scaling are the selectable alternatives.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Literal

Method = Literal["l2", "max", "sum", "none"]
METHODS: tuple[str, ...] = ("l2", "max", "sum", "none")


def _check(controller: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"score for {controller!r} is not finite: {value}")
    if value < 0:
        raise ValueError(f"score for {controller!r} is negative: {value}")
    return value


def average_repeats(scores: Mapping[str, Sequence[float]]) -> dict[str, float]:
    """Mean of each controller's trial scores (a knockout survivor is tried more than once).

    Args:
        scores: controller -> its trial scores in one task for one participant.

    Returns:
        controller -> mean score, keys in the input order.

    Raises:
        ValueError: if a controller has no scores, or a score is negative or not finite.
    """
    averaged: dict[str, float] = {}
    for controller, values in scores.items():
        checked = [_check(controller, v) for v in values]
        if not checked:
            raise ValueError(f"no scores for {controller!r}")
        averaged[controller] = math.fsum(checked) / len(checked)
    return averaged


def normalize(scores: Mapping[str, float], method: Method) -> dict[str, float]:
    """Scale one participant's score vector.

    Args:
        scores: controller -> score (already averaged over repeats).
        method: "l2" (unit Euclidean length), "max" (best = 1), "sum" (scores sum to 1), or "none".

    Returns:
        controller -> scaled score, keys in the input order. An all-zero vector stays all zeros.

    Raises:
        ValueError: on an unknown method, or a negative or non-finite score.
    """
    if method not in METHODS:
        raise ValueError(f"unknown normalization {method!r}; expected one of {list(METHODS)}")
    checked = {c: _check(c, v) for c, v in scores.items()}
    values = list(checked.values())
    if method == "none" or not values:
        return checked
    if method == "l2":
        scale = math.hypot(*values)  # no overflow for large scores, unlike sqrt(sum(x**2))
    elif method == "max":
        scale = max(values)
    else:
        scale = math.fsum(values)
    if scale == 0.0:
        # Nothing scored for anyone: no preference information, not NaN.
        return {c: 0.0 for c in checked}
    return {c: v / scale for c, v in checked.items()}
