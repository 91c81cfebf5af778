"""Analyses over REST: a VR and an exo study run through the session flow, then every view of each."""

from __future__ import annotations

import csv
import io
import random
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.analysis.catalog import Inputs, get, run
from app.analysis.records import StudyRecords
from app.analysis.screening import published_screening
from app.api.main import create_app
from app.config import Settings
from tests.utils.study import (
    API,
    Auth,
    answer,
    create_study,
    export,
    finish_trial,
    login,
    make_experimenter,
    next_step,
    register,
    run_session,
    start_session,
    start_trial,
)

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def client(module_db_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = Settings(DATABASE_URL=module_db_url, DATA_DIR=tmp_path_factory.mktemp("data"))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def auth(client: TestClient, module_db_url: str) -> Auth:
    make_experimenter(module_db_url, "analyst")
    return login(client, "analyst")


def undo(client: TestClient, auth: Auth, session_id: int, comparison_id: int) -> None:
    r = client.post(f"{API}/sessions/{session_id}/undo", json={"comparison_id": comparison_id}, headers=auth)
    assert r.status_code == 200, r.text


@pytest.fixture(scope="module")
def studies(client: TestClient, auth: Auth) -> dict[str, Any]:
    """A finished VR study of three, an exo study of two of them (an undo, an abort), an empty study."""
    vr = create_study(client, auth, "vr_four_tasks", name="ana-vr")["id"]
    exo = create_study(client, auth, "exo_symbol_wall", name="ana-exo")["id"]
    empty = create_study(client, auth, "vr_four_tasks", name="ana-empty")["id"]
    codes = [register(client, auth) for _ in range(3)]
    for i, code in enumerate(codes):
        run_session(client, auth, start_session(client, auth, vr, code)["id"], random.Random(i))

    # First exo participant: answers comparison 0, starts comparison 1, then the answer is undone.
    sid = start_session(client, auth, exo, codes[0])["id"]
    run_session(client, auth, sid, random.Random(5), until=lambda s: s["kind"] == "answer", max_score=24)
    first = next_step(client, auth, sid)["comparison"]
    answer(client, auth, first["id"], "first")
    opened = next_step(client, auth, sid)
    start_trial(client, auth, opened["trial"]["id"])
    finish_trial(client, auth, opened["trial"]["id"], {"score": 5, "max_score": 24})
    undo(client, auth, sid, first["id"])
    answer(client, auth, first["id"], "second")
    run_session(client, auth, sid, random.Random(6), max_score=24)

    # Second: the first comparison trial is aborted and replaced.
    sid = start_session(client, auth, exo, codes[1])["id"]
    run_session(
        client, auth, sid, random.Random(7), until=lambda s: s["trial"] and s["trial"]["kind"] == "comparison"
    )
    trial = next_step(client, auth, sid)["trial"]
    start_trial(client, auth, trial["id"])
    r = client.post(f"{API}/trials/{trial['id']}/abort", json={"reason": "strap loose"}, headers=auth)
    assert r.status_code == 200, r.text
    run_session(client, auth, sid, random.Random(8), max_score=24)
    return {"vr": vr, "exo": exo, "empty": empty, "codes": codes, "voided_trial": opened["trial"]["id"]}


def core_result(client: TestClient, auth: Auth, study_id: int, name: str, exo: int | None = None) -> Any:
    """The analysis computed here from the study's REST exports: what the endpoint must return."""

    def records(sid: int) -> StudyRecords:
        study = client.get(f"{API}/studies/{sid}", headers=auth).json()
        snapshot = study["protocol_snapshot"]
        info = {
            "id": sid,
            "name": study["name"],
            "layer": study["layer"],
            "controllers": snapshot["controllers"],
            "tasks": [t["name"] for t in snapshot["tasks"]],
        }
        kinds = ("trials", "comparisons", "points", "normalized_scores")
        return StudyRecords.from_export({"study": info} | {k: export(client, auth, sid, k) for k in kinds})

    found = published_screening(client.app.state.settings.DATA_DIR)
    inputs = Inputs(records(study_id), records(exo) if exo else None, found[1] if found else None)
    return run(get(name, inputs), inputs)


@pytest.mark.parametrize("layer", ["vr", "exo"])
def test_every_analysis_answers_as_data_table_png_and_svg(client, auth, studies, layer) -> None:
    study_id = studies[layer]
    params = {"exo_study": studies["exo"]} if layer == "vr" else {}
    r = client.get(f"{API}/studies/{study_id}/analysis", params=params, headers=auth)
    assert r.status_code == 200, r.text
    index = r.json()
    assert index["study"] == {"id": study_id, "name": f"ana-{layer}", "layer": layer}
    names = [a["name"] for a in index["analyses"]]
    assert ("agreement" in names) == (layer == "vr") and ("exo_table" in names) == (layer == "exo")
    for entry in index["analyses"]:
        assert entry["available"] and entry["reason"] is None, entry
        urls = entry["urls"]
        data = client.get(urls["json"], headers=auth)
        assert data.status_code == 200 and data.headers["content-type"] == "application/json", data.text
        exo = params.get("exo_study")
        assert data.json() == core_result(client, auth, study_id, entry["name"], exo), entry["name"]
        png = client.get(urls["png"], headers=auth)
        assert png.headers["content-type"] == "image/png" and png.content.startswith(PNG)
        svg = client.get(urls["svg"], headers=auth)
        assert svg.headers["content-type"] == "image/svg+xml" and ET.fromstring(svg.content).tag.endswith(
            "svg"
        )
        table = client.get(urls["csv"], headers=auth)
        assert table.headers["content-type"].startswith("text/csv")
        assert list(csv.DictReader(io.StringIO(table.text))), entry["name"]
        assert f'filename="ana-{layer}_{entry["name"]}.csv"' in table.headers["content-disposition"]


def test_the_numbers_follow_the_runs(client, auth, studies) -> None:
    base = f"{API}/studies/{studies['vr']}/analysis"
    points = client.get(f"{base}/points", headers=auth).json()
    assert all(sum(per.values()) == pytest.approx(3.0) for per in points["points"].values())
    agreement = client.get(f"{base}/agreement", params={"exo_study": studies["exo"]}, headers=auth).json()
    assert [p["participant"] for p in agreement["participants"]] == studies["codes"][:2]
    assert all(counts["participants"] == 2 for counts in agreement["groups"].values())
    strengths = client.get(f"{base}/strengths", headers=auth).json()
    assert (
        strengths["scopes"]["vr"]["comparisons"] == 3 * 4 * 3
        and strengths["scopes"]["vr"]["participants"] == 3
    )
    order = client.get(f"{base}/order_effects", headers=auth).json()
    assert order["groups"]["vr"]["comparisons"] == 36

    table = client.get(f"{API}/studies/{studies['exo']}/analysis/exo_table", headers=auth).json()
    assert [len(row["cells"]) for row in table["rows"]] == [4, 4], "undone and aborted trials left out"
    trial_ids = {t["trial_id"]: t for t in export(client, auth, studies["exo"], "trials")}
    assert trial_ids[studies["voided_trial"]]["voided"], "the run did void a scored trial"
    for row in table["rows"]:
        assert all(c["normalized"] is not None for c in row["cells"])
        assert sum(c["preferred"] for c in row["cells"]) <= 2


def test_errors_say_what_is_wrong(client, auth, studies) -> None:
    vr, exo, empty = studies["vr"], studies["exo"], studies["empty"]
    client.cookies.clear()  # signing in also set the dashboard's cookie
    for path in (f"{API}/studies/{vr}/analysis", f"{API}/studies/{vr}/analysis/points.png"):
        assert client.get(path).status_code == 401
    cases = [
        (f"{API}/studies/{vr}/analysis/nonsense", {}, 404, "no analysis 'nonsense' for a vr study"),
        (f"{API}/studies/{vr}/analysis/exo_table.png", {}, 404, "no analysis 'exo_table'"),
        (f"{API}/studies/999999/analysis/points", {}, 404, "no study 999999"),
        (f"{API}/studies/{vr}/analysis/agreement", {"exo_study": 999999}, 404, "no study 999999"),
        (f"{API}/studies/{vr}/analysis/agreement", {}, 422, "needs an exo study to compare with"),
        (f"{API}/studies/{vr}/analysis/agreement", {"exo_study": empty}, 422, "is vr, expected exo"),
        (f"{API}/studies/{exo}/analysis/points", {"exo_study": exo}, 422, "'ana-exo' is exo, expected vr"),
        (f"{API}/studies/{empty}/analysis/points.svg", {}, 422, "'ana-empty' has no finished task yet"),
    ]
    for path, params, code, message in cases:
        r = client.get(path, params=params, headers=auth)
        assert r.status_code == code and message in r.json()["detail"], (path, r.text)
    assert client.get(f"{API}/studies/{vr}/analysis/points.gif", headers=auth).status_code == 422
    index = client.get(f"{API}/studies/{empty}/analysis", headers=auth).json()
    waiting = {a["name"]: a["reason"] for a in index["analyses"] if not a["available"]}
    assert set(waiting) == {
        "points",
        "preferences",
        "agreement",
        "normalized_scores",
        "strengths",
        "order_effects",
    }
    assert waiting["strengths"] == "study 'ana-empty' has no answered comparison yet"
