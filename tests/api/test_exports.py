"""Exports per study: JSON and CSV, the right content types, filters by participant and task."""

from __future__ import annotations

import csv
import io
import random
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.config import Settings
from tests.utils.study import (
    API,
    VR_TASKS,
    Auth,
    create_study,
    export,
    login,
    make_experimenter,
    register,
    run_session,
    start_session,
)

KINDS = ["trials", "comparisons", "points", "normalized_scores", "summary"]


@pytest.fixture(scope="module")
def client(module_db_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """One app for the module: its tests only read what `two_sessions` stored once."""
    settings = Settings(DATABASE_URL=module_db_url, DATA_DIR=tmp_path_factory.mktemp("data"))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def auth(client: TestClient, module_db_url: str) -> Auth:
    make_experimenter(module_db_url, "exporter")
    return login(client, "exporter")


@pytest.fixture(scope="module")
def two_sessions(client: TestClient, auth: Auth) -> dict:  # type: ignore[type-arg]
    """A finished VR study with two participants, and another study with one (never exported here)."""
    study = create_study(client, auth, "vr_four_tasks", name="exports")
    codes = [register(client, auth, age=20 + i) for i in range(2)]
    for i, code in enumerate(codes):
        run_session(client, auth, start_session(client, auth, study["id"], code)["id"], random.Random(i))
    other = create_study(client, auth, "exo_symbol_wall", name="other")
    start_session(client, auth, other["id"], register(client, auth))
    return {"study": study["id"], "codes": codes, "other": other["id"]}


@pytest.mark.parametrize("kind", KINDS)
def test_json_and_csv_carry_the_same_records(client, auth, two_sessions, kind) -> None:
    path = f"{API}/studies/{two_sessions['study']}/export/{kind}"
    as_json = client.get(path, headers=auth)
    as_csv = client.get(path, params={"format": "csv"}, headers=auth)
    assert as_json.status_code == as_csv.status_code == 200
    assert as_json.headers["content-type"] == "application/json"
    assert as_csv.headers["content-type"].startswith("text/csv")
    assert f'filename="exports_{kind}.csv"' in as_csv.headers["content-disposition"]
    table = list(csv.DictReader(io.StringIO(as_csv.text)))
    if kind == "summary":
        points = [r for r in table if r["section"] == "points"]
        assert {r["task"] for r in points} == set(VR_TASKS)
        assert sum(float(r["value"]) for r in points) == pytest.approx(2 * len(VR_TASKS))
        return
    rows = as_json.json()
    assert rows and len(table) == len(rows) and list(table[0]) == list(rows[0])
    for row, line in zip(rows, table, strict=True):
        assert {k: "" if v is None else str(v) for k, v in row.items()} == line
    assert {r["participant"] for r in rows} == set(two_sessions["codes"]), "only this study's sessions"
    assert "age" not in rows[0], "de-identified"


@pytest.mark.parametrize("kind", KINDS[:4])
def test_filters_by_participant_and_task(client, auth, two_sessions, kind) -> None:
    study, (first, second) = two_sessions["study"], two_sessions["codes"]
    everything = export(client, auth, study, kind)
    mine = export(client, auth, study, kind, participant=first)
    arc = export(client, auth, study, kind, task="arc_pursuit")
    both = export(client, auth, study, kind, participant=second, task="arc_pursuit")
    assert mine == [r for r in everything if r["participant"] == first]
    assert arc == [r for r in everything if r["task"] == "arc_pursuit"]
    assert both == [r for r in everything if r["participant"] == second and r["task"] == "arc_pursuit"] != []


def test_the_summary_follows_the_filters(client, auth, two_sessions) -> None:
    summary = export(client, auth, two_sessions["study"], "summary", task="rapid_search")
    assert list(summary["points_per_task"]) == ["rapid_search"]
    assert sum(summary["points_per_task"]["rapid_search"].values()) == pytest.approx(2.0)
    one = export(client, auth, two_sessions["study"], "summary", participant=two_sessions["codes"][0])
    assert sum(sum(per.values()) for per in one["points_per_task"].values()) == pytest.approx(len(VR_TASKS))
    assert sum(c["shown"] for c in one["preference_counts"].values()) == 2 * 3 * len(VR_TASKS)


def test_unknown_studies_participants_and_tasks_are_404(client, auth, two_sessions) -> None:
    study = two_sessions["study"]
    cases = [
        (f"{API}/studies/999999/export/trials", {}, "no study"),
        (f"{API}/studies/{study}/export/trials", {"participant": "PNOONE2"}, "no participant"),
        (f"{API}/studies/{study}/export/points", {"task": "symbol_wall"}, "has no task"),
    ]
    for path, params, message in cases:
        r = client.get(path, params=params, headers=auth)
        assert r.status_code == 404 and message in r.json()["detail"], r.text
    # A participant of another study exists, and simply has no rows here.
    outsider = export(client, auth, two_sessions["other"], "trials")[0]["participant"]
    assert export(client, auth, study, "trials", participant=outsider) == []
    for params in ({"format": "xml"}, {"participant": "lower-case"}, {"task": "x" * 65}):
        assert (
            client.get(f"{API}/studies/{study}/export/trials", params=params, headers=auth).status_code == 422
        )
    assert client.get(f"{API}/studies/{study}/export/everything", headers=auth).status_code == 422
