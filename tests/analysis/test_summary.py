"""The study summary from exported rows: points per task, preference counts, normalized-score stats."""

from __future__ import annotations

import math

from app.analysis.summary import normalized_score_stats, points_per_task, preference_counts, summarize


def comparison(first: str, second: str, answer: str | None, *, voided: bool = False) -> dict:  # type: ignore[type-arg]
    preferred = {"first": first, "second": second}.get(answer or "")
    return {"first": first, "second": second, "answer": answer, "preferred": preferred, "voided": voided}


def test_points_add_up_per_task_and_controller() -> None:
    rows = [
        {"task": "arc", "controller": "b", "points": 0.5},
        {"task": "arc", "controller": "a", "points": 0.5},
        {"task": "arc", "controller": "a", "points": 1.0},
        {"task": "linear", "controller": "a", "points": 0.0},
    ]
    assert points_per_task(rows) == {"arc": {"a": 1.5, "b": 0.5}, "linear": {"a": 0.0}}


def test_preferences_count_answers_and_skip_open_and_voided_comparisons() -> None:
    counts = preference_counts(
        [
            comparison("a", "b", "first"),
            comparison("b", "c", "none"),
            comparison("c", "a", "second"),
            comparison("a", "c", None),  # still open
            comparison("a", "b", "second", voided=True),  # withdrawn by an undo
        ]
    )
    assert counts == {
        "a": {"shown": 2, "preferred": 2, "not_preferred": 0, "no_preference": 0},
        "b": {"shown": 2, "preferred": 0, "not_preferred": 1, "no_preference": 1},
        "c": {"shown": 2, "preferred": 0, "not_preferred": 1, "no_preference": 1},
    }


def test_normalized_scores_get_their_mean_and_population_sd() -> None:
    values = {"a": [0.6, 0.8, 1.0], "b": [0.5]}
    stats = normalized_score_stats(
        [{"controller": c, "normalized": v} for c, vs in values.items() for v in vs]
    )
    assert stats["a"]["n"] == 3 and math.isclose(stats["a"]["mean"], 0.8)
    assert math.isclose(stats["a"]["sd"], math.sqrt(((0.2) ** 2 + 0 + (0.2) ** 2) / 3)), (
        "population, not sample"
    )
    assert stats["b"] == {"n": 1, "mean": 0.5, "sd": 0.0}


def test_an_empty_study_has_an_empty_summary() -> None:
    assert summarize([], [], []) == {"points_per_task": {}, "preference_counts": {}, "normalized_scores": {}}
