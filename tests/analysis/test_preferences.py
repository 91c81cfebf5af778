"""The preference distribution per participant and on average, per task group and for the exo layer."""

from __future__ import annotations

import pytest

from app.analysis.preferences import preference_distribution, preference_rows
from tests.analysis.data import exo_records, vr_records


def shares(group: dict) -> dict[str, dict[str, float]]:  # type: ignore[type-arg]
    return {p["participant"]: p["distribution"] for p in group["participants"]}


def test_each_group_shares_out_the_points_of_the_tasks_finished_in_it() -> None:
    groups = preference_distribution(vr_records(), exo_records())["groups"]
    assert list(groups) == ["pursuit", "search", "vr", "exo"]
    pursuit = groups["pursuit"]
    assert shares(pursuit) == {
        "P1": pytest.approx({"quadrant": 0.0, "vector": 0.5, "mlp": 0.5}),
        "P2": pytest.approx({"quadrant": 1 / 6, "vector": 1 / 6, "mlp": 2 / 3}),
        "P3": pytest.approx({"quadrant": 0.0, "vector": 1.0, "mlp": 0.0}),
    }
    assert pursuit["mean"] == pytest.approx({"quadrant": 1 / 18, "vector": 5 / 9, "mlp": 7 / 18})
    search = groups["search"]
    # P2 finished one search task (its share is of that one); P3 none (left out of the mean).
    assert [(p["participant"], p["tasks"]) for p in search["participants"]] == [("P1", 2), ("P2", 1)]
    assert shares(search)["P2"] == pytest.approx({"quadrant": 0.0, "vector": 1.0, "mlp": 0.0})
    assert (
        search["mean"] == pytest.approx({"quadrant": 0.125, "vector": 0.5, "mlp": 0.375}) and search["n"] == 2
    )
    assert shares(groups["vr"])["P1"] == pytest.approx({"quadrant": 0.125, "vector": 0.25, "mlp": 0.625})
    assert groups["vr"]["mean"] == pytest.approx({"quadrant": 17 / 216, "vector": 61 / 108, "mlp": 77 / 216})
    exo = groups["exo"]
    assert exo["study"] == "exo-small" and exo["n"] == 3, "P5 has not finished"
    assert exo["mean"] == pytest.approx({"quadrant": 1 / 9, "vector": 4 / 9, "mlp": 4 / 9})
    for group in groups.values():
        for distribution in [*shares(group).values(), group["mean"]]:
            assert sum(distribution.values()) == pytest.approx(1.0)


def test_an_exo_study_alone_has_the_exo_group_and_rows_include_the_mean() -> None:
    data = preference_distribution(exo_records())
    assert list(data["groups"]) == ["exo"]
    rows = preference_rows(data)
    assert len(rows) == (3 + 1) * 3 and rows[-1]["participant"] == "mean"
