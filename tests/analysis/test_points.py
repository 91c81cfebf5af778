"""Points per controller per task: ties split, missing tasks add nothing, one point per participant."""

from __future__ import annotations

import pytest

from app.analysis.points import points_rows, points_table
from tests.analysis.data import exo_records, vr_records


def test_points_per_task_add_up_to_the_participants_who_finished_it() -> None:
    data = points_table(vr_records())
    assert data["tasks"] == ["linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance"]
    assert data["participants"] == {
        "linear_pursuit": 3,
        "arc_pursuit": 3,
        "rapid_search": 2,  # P3 never reached the search tasks
        "rapid_search_avoidance": 1,  # and P2 did not finish the last one
    }
    expected = {
        "linear_pursuit": {"quadrant": 1 / 3, "vector": 4 / 3, "mlp": 4 / 3},  # P2's three-way tie
        "arc_pursuit": {"quadrant": 0.0, "vector": 2.0, "mlp": 1.0},
        "rapid_search": {"quadrant": 0.0, "vector": 1.0, "mlp": 1.0},
        "rapid_search_avoidance": {"quadrant": 0.5, "vector": 0.0, "mlp": 0.5},  # P1's tie
    }
    for task, per in expected.items():
        assert data["points"][task] == pytest.approx(per), task
        assert sum(data["points"][task].values()) == pytest.approx(data["participants"][task])
    assert data["totals"] == pytest.approx({"quadrant": 5 / 6, "vector": 13 / 3, "mlp": 23 / 6})


def test_the_exo_task_and_its_rows() -> None:
    data = points_table(exo_records())
    assert data["points"] == {
        "symbol_wall": pytest.approx({"quadrant": 1 / 3, "vector": 4 / 3, "mlp": 4 / 3})
    }
    assert data["participants"] == {"symbol_wall": 3}, "P5 has not finished"
    rows = points_rows(data)
    assert len(rows) == 3 and {r["controller"] for r in rows} == {"quadrant", "vector", "mlp"}
