"""The catalog: analyses per layer, clear reasons when one cannot run yet, and the report folder."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from app.analysis.catalog import AnalysisError, Inputs, NotAvailable, UnknownAnalysis, analyses_for, get, run
from app.analysis.records import StudyRecords
from app.analysis.report import write_study_report
from tests.analysis.data import exo_payload, exo_records, vr_records


def test_each_layer_has_its_analyses() -> None:
    assert [a.name for a in analyses_for("vr")] == [
        "points", "preferences", "agreement", "normalized_scores", "strengths", "order_effects", "screening"
    ]  # fmt: skip
    assert "exo_table" in [a.name for a in analyses_for("exo")] and "agreement" not in [
        a.name for a in analyses_for("exo")
    ]
    with pytest.raises(
        UnknownAnalysis, match=r"no analysis 'exo_table' for a vr study; analyses: \['points'"
    ):
        get("exo_table", Inputs(vr_records()))
    with pytest.raises(UnknownAnalysis, match="no analysis 'nonsense'"):
        get("nonsense", Inputs(exo_records()))


def test_what_is_missing_is_said() -> None:
    empty = StudyRecords.from_export({"study": exo_payload()["study"]})
    reasons = {a.name: a.missing(Inputs(empty)) for a in analyses_for("exo")}
    assert reasons == {
        "points": "study 'exo-small' has no finished task yet",
        "exo_table": "study 'exo-small' has no scored trial yet",
        "preferences": "study 'exo-small' has no finished task yet",
        "normalized_scores": "study 'exo-small' has no finished session yet (normalized scores come at a"
        " session's end)",
        "strengths": "study 'exo-small' has no answered comparison yet",
        "order_effects": "study 'exo-small' has no answered comparison yet",
        "screening": "no screening result (run `neckstudy screen`)",
    }
    with pytest.raises(NotAvailable, match="agreement: needs an exo study to compare with"):
        run(get("agreement", Inputs(vr_records())), Inputs(vr_records()))
    with pytest.raises(AnalysisError, match="study 'exo-small' is exo, expected vr"):
        Inputs(exo_records(), exo_records())


def test_the_report_writes_every_analysis_with_data_and_says_why_not_the_others(tmp_path: Path) -> None:
    index = write_study_report(Inputs(vr_records(), exo_records()), tmp_path, progress=False)
    # The VR study holds points only: the comparison and score analyses have nothing yet.
    assert list(index["written"]) == ["points", "preferences", "agreement"]
    assert set(index["skipped"]) == {"normalized_scores", "strengths", "order_effects", "screening"}
    assert json.loads((tmp_path / "index.json").read_text()) == index
    for name, files in index["written"].items():
        assert files == [f"{name}.json", f"{name}.csv", f"{name}.png", f"{name}.svg"]
        assert all((tmp_path / f).stat().st_size > 0 for f in files)
    agreement = json.loads((tmp_path / "agreement.json").read_text())
    assert agreement["groups"]["vr"] == {"participants": 3, "agree": 3, "unique": 1}
    table = list(csv.DictReader(io.StringIO((tmp_path / "points.csv").read_text())))
    assert len(table) == 4 * 3 and {r["task"] for r in table} == set(vr_records().study.tasks)
