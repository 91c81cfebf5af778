"""The sim layer's table from a screening result; the published result wins over the shipped one."""

from __future__ import annotations

import json
from pathlib import Path

from app.analysis.screening import published_screening, screening_rows, screening_table
from app.controllers.registry import SHIPPED_DIR
from app.screening.report import RESULT_FILE


def test_the_table_carries_each_verdict_and_the_per_task_statistics() -> None:
    result = json.loads((SHIPPED_DIR / RESULT_FILE).read_text())
    data = screening_table(result)
    assert [c["name"] for c in data["controllers"]] == list(result["controllers"])
    for c in data["controllers"]:
        entry = result["controllers"][c["name"]]
        assert (c["status"], c["reason"]) == (entry["status"], entry["reason"])
        assert c["mean_angle_deg"] == entry["metrics"]["mean_angle_deg"]
        for task, stats in entry["metrics"]["per_task"].items():
            assert data["per_task"][task][c["name"]]["median_deg"] == stats["median_deg"]
    assert len(screening_rows(data)) == sum(len(per) for per in data["per_task"].values())


def test_the_published_result_comes_first(tmp_path: Path) -> None:
    path, shipped = published_screening(tmp_path) or (None, None)
    assert path == SHIPPED_DIR / RESULT_FILE and shipped
    (tmp_path / "screening").mkdir()
    (tmp_path / "screening" / RESULT_FILE).write_text(json.dumps({"controllers": {}, "protocol": "mine"}))
    path, published = published_screening(tmp_path) or (None, None)
    assert path == tmp_path / "screening" / RESULT_FILE and published == {
        "controllers": {},
        "protocol": "mine",
    }
