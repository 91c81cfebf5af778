"""Loading exported rows: JSON round trips, dropped keys, what stands, task groups, clear errors."""

from __future__ import annotations

import json

import pytest

from app.analysis.records import StudyRecords
from tests.analysis.data import CONTROLLERS, WALL, exo_payload, vr_payload


def test_the_export_json_loads_as_it_is_served() -> None:
    payload = json.loads(json.dumps(exo_payload()))  # timestamps as strings, as over REST
    records = StudyRecords.from_export(payload)
    assert records.study.name == "exo-small" and records.study.layer == "exo" and records.study.id == 2
    assert records.participants() == ["P1", "P2", "P3", "P5"]
    assert "label" not in records.trials[0] and "answered_at" not in records.comparisons[0], (
        "unused keys dropped"
    )
    assert len(records.trials) == len(payload["trials"])


def test_only_standing_answers_and_scored_trials_count() -> None:
    records = StudyRecords.from_export(exo_payload())
    shown = records.shown_comparisons()
    # 9 rows: one withdrawn by an undo (P2's first c1) and one still open (P5's c1).
    assert len(shown) == 7
    assert not any(c["voided"] or c["answer"] is None for c in shown)
    scored = records.scored_trials()
    # 21 rows: 3 familiarizations, 2 aborted, 2 voided out.
    assert len(scored) == 15
    assert [t["score"] for t in scored if t["participant"] == "P2"] == [4, 2, 3, 8]


def test_the_study_is_read_off_the_rows_when_not_given() -> None:
    payload = exo_payload()
    del payload["study"]
    records = StudyRecords.from_export(payload)
    assert records.study.layer == "exo" and records.study.tasks == (WALL,)
    assert sorted(records.study.controllers) == sorted(CONTROLLERS)
    bare = vr_payload()
    del bare["study"]
    assert StudyRecords.from_export(bare).study.layer == "vr"


def test_task_groups() -> None:
    vr = StudyRecords.from_export(vr_payload())
    assert vr.task_groups() == {
        "pursuit": ("linear_pursuit", "arc_pursuit"),
        "search": ("rapid_search", "rapid_search_avoidance"),
        "vr": ("linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance"),
    }
    assert StudyRecords.from_export(exo_payload()).task_groups() == {"exo": (WALL,)}


def test_a_malformed_row_names_the_export_and_the_field() -> None:
    payload = exo_payload()
    del payload["points"][1]["points"]
    with pytest.raises(ValueError, match=r"export 'points': 1\.points: Field required"):
        StudyRecords.from_export(payload)
    payload = exo_payload()
    payload["comparisons"][0]["voided"] = "maybe"
    with pytest.raises(ValueError, match=r"export 'comparisons': 0\.voided"):
        StudyRecords.from_export(payload)
