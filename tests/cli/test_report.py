"""`neckstudy report`: every analysis of a study as PNG, SVG, CSV and JSON files; clear refusals."""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.config import Settings
from tests.utils.cli import invoke
from tests.utils.study import create_study, login, make_experimenter, register, run_session, start_session

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def seeded(module_db_url: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A finished VR study `cli-vr` of two participants and an exo study `cli-exo` of the same two.

    Seeded once per back end: the commands only read them (`--sim` publishes to its own data folder).
    """
    db_url, data = module_db_url, tmp_path_factory.mktemp("data")
    make_experimenter(db_url, "alice")
    with TestClient(create_app(Settings(DATABASE_URL=db_url, DATA_DIR=data))) as client:
        auth = login(client, "alice")
        vr = create_study(client, auth, "vr_four_tasks", name="cli-vr")["id"]
        exo = create_study(client, auth, "exo_symbol_wall", name="cli-exo")["id"]
        for i in range(2):
            code = register(client, auth)
            run_session(client, auth, start_session(client, auth, vr, code)["id"], random.Random(i))
            run_session(
                client, auth, start_session(client, auth, exo, code)["id"], random.Random(i), max_score=24
            )
    return {"url": db_url, "vr": vr, "exo": exo, "data": str(data)}


def report(seeded: dict[str, Any], *args: str, data: Path | None = None):  # type: ignore[no-untyped-def]
    data_dir = str(data) if data is not None else seeded["data"]
    return invoke(["report", *args], database_url=seeded["url"], NECKSTUDY_DATA_DIR=data_dir)


def test_a_vr_study_with_its_exo_study_writes_every_figure_and_table(seeded, tmp_path: Path) -> None:
    out = tmp_path / "report"
    result = report(seeded, "cli-vr", "--out", str(out), "--exo", "cli-exo")
    assert result.exit_code == 0, result.output
    assert "report: 100%" in result.output, "a progress bar"
    index = json.loads((out / "index.json").read_text())
    names = [
        "points",
        "preferences",
        "agreement",
        "normalized_scores",
        "strengths",
        "order_effects",
        "screening",
    ]
    assert list(index["written"]) == names and index["skipped"] == {}
    for name in names:
        assert (out / f"{name}.png").read_bytes().startswith(PNG)
        assert (out / f"{name}.svg").read_text().rstrip().endswith("</svg>")
        assert (out / f"{name}.csv").read_text().count("\n") >= 2, "a header and rows"
        assert json.loads((out / f"{name}.json").read_text())
        assert f"{name} " in result.output
    agreement = json.loads((out / "agreement.json").read_text())
    assert agreement["vr_study"] == "cli-vr" and agreement["groups"]["vr"]["participants"] == 2
    preferences = json.loads((out / "preferences.json").read_text())
    assert list(preferences["groups"]) == ["pursuit", "search", "vr", "exo"]


def test_an_exo_study_by_id_gets_its_table_and_says_what_it_skipped(seeded, tmp_path: Path) -> None:
    out = tmp_path / "exo"
    result = report(seeded, str(seeded["exo"]), "--out", str(out), "--quiet")
    assert result.exit_code == 0, result.output
    assert (out / "exo_table.png").read_bytes().startswith(PNG)
    table = json.loads((out / "exo_table.json").read_text())
    assert len(table["rows"]) == 2 and all(len(r["cells"]) == 4 for r in table["rows"])
    assert "report:" not in result.output


def test_unknown_or_mismatched_studies_are_refused_by_name(seeded, tmp_path: Path) -> None:
    result = report(seeded, "nope", "--out", str(tmp_path / "x"))
    assert result.exit_code == 2
    assert (
        "no study 'nope'" in result.output
        and "cli-vr (vr)" in result.output
        and "cli-exo (exo)" in result.output
    )
    result = report(seeded, "cli-vr", "--out", str(tmp_path / "x"), "--exo", "cli-missing")
    assert result.exit_code == 2 and "no study 'cli-missing'" in result.output
    result = report(seeded, "cli-vr", "--out", str(tmp_path / "x"), "--exo", "cli-vr")
    assert result.exit_code == 2 and "study 'cli-vr' is vr, expected exo" in result.output
    assert not (tmp_path / "x").exists(), "nothing written"


@pytest.mark.slow
def test_sim_runs_the_screening_and_reports_it(seeded, tmp_path: Path, recordings_dir: Path) -> None:
    out = tmp_path / "with-sim"
    data = tmp_path / "data"
    result = report(seeded, "cli-exo", "--out", str(out), "--sim", "--quiet", data=data)
    assert result.exit_code == 0, result.output
    assert (out / "sim" / "report.md").is_file() and (out / "sim" / "boxplots.png").read_bytes().startswith(
        PNG
    )
    published = json.loads((data / "screening" / "screening_result.json").read_text())
    table = json.loads((out / "screening.json").read_text())
    assert [c["name"] for c in table["controllers"]] == list(published["controllers"])
    assert [c["status"] for c in table["controllers"]] == [
        c["status"] for c in published["controllers"].values()
    ]
