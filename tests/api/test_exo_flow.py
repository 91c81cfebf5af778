"""The exo protocol over HTTP: symbol-wall trials, the winner tried twice, L2-normalized scores."""

from __future__ import annotations

import math
import random

import pytest
import yaml

from app.config import PROJECT_ROOT
from tests.utils.study import (
    API,
    EXO_CONTROLLERS,
    answer,
    create_study,
    export,
    finish_trial,
    next_step,
    register,
    run_session,
    start_session,
    start_trial,
)

SYMBOLS = 24.0  # symbols on the wall: the maximum score of one trial


def exo_protocol(average_repeats: bool) -> str:
    """The bundled exo protocol, with its repeats averaged or counted by the latest trial."""
    protocol = yaml.safe_load((PROJECT_ROOT / "study_protocols" / "exo_symbol_wall.yaml").read_text())
    protocol["scoring"]["average_repeats"] = average_repeats
    return yaml.safe_dump(protocol)


@pytest.mark.parametrize("average_repeats", [True, False])
def test_exo_session_repeats_the_winner_and_normalizes_to_unit_length(client, auth, average_repeats) -> None:
    body = {"name": "exo", "protocol_yaml": exo_protocol(average_repeats)}
    r = client.post(f"{API}/studies", json=body, headers=auth)
    assert r.status_code == 201, r.text
    study_id = r.json()["id"]
    session = start_session(client, auth, study_id, register(client, auth))
    sid = session["id"]
    step = session["next"]
    assert step["task"] == "symbol_wall"
    assert step["trial"]["kind"] == "familiarization" and step["trial"]["duration_s"] == 300
    start_trial(client, auth, step["trial"]["id"])
    finish_trial(client, auth, step["trial"]["id"], {})

    found = iter([10, 14, 20, 9])  # symbols found, entered by the experimenter, trial by trial
    winners = []
    for index in range(2):
        for _presentation in (1, 2):
            step = next_step(client, auth, sid)
            assert step["trial"]["duration_s"] == 90 and step["comparison"]["index"] == index
            start_trial(client, auth, step["trial"]["id"])
            finish_trial(client, auth, step["trial"]["id"], {"score": next(found), "max_score": SYMBOLS})
        step = next_step(client, auth, sid)
        assert step["kind"] == "answer"
        winners.append(answer(client, auth, step["comparison"]["id"], "first")["winner"])
    assert next_step(client, auth, sid)["kind"] == "finished"

    comparisons = export(client, auth, study_id, "comparisons")
    assert len(comparisons) == 2
    assert comparisons[1]["incumbent"] == winners[0], "the first comparison's winner meets the third"
    trials = [t for t in export(client, auth, study_id, "trials") if t["kind"] == "comparison"]
    per_controller: dict[str, list[float]] = {}
    for t in trials:
        per_controller.setdefault(t["controller"], []).append(t["score"] / t["max_score"])
    assert sorted(per_controller) == sorted(EXO_CONTROLLERS)
    assert len(per_controller[winners[0]]) == 2, "the survivor of comparison 0 was tried twice"

    if not average_repeats:  # the survivor counts by its second trial
        per_controller = {c: v[-1:] for c, v in per_controller.items()}
    means = {c: sum(v) / len(v) for c, v in per_controller.items()}
    length = math.sqrt(sum(m * m for m in means.values()))
    normalized = export(client, auth, study_id, "normalized_scores")
    assert {n["controller"] for n in normalized} == set(EXO_CONTROLLERS)
    for n in normalized:
        assert n["method"] == "l2" and n["task"] == "symbol_wall"
        assert n["trials"] == len(per_controller[n["controller"]])
        assert math.isclose(n["mean_score"], means[n["controller"]], rel_tol=1e-12)
        assert math.isclose(n["normalized"], means[n["controller"]] / length, rel_tol=1e-12)
    assert math.isclose(sum(n["normalized"] ** 2 for n in normalized), 1.0, rel_tol=1e-12)
    points = export(client, auth, study_id, "points")
    assert {r["controller"]: r["points"] for r in points if r["points"]} == {winners[1]: 1.0}


def test_exo_summary_reports_mean_and_population_sd_of_normalized_scores(client, auth) -> None:
    study = create_study(client, auth, "exo_symbol_wall")["id"]
    for seed in range(3):
        session = start_session(client, auth, study, register(client, auth))
        run_session(
            client, auth, session["id"], random.Random(seed), answers=("first", "second"), max_score=24
        )
    summary = export(client, auth, study, "summary")
    normalized = export(client, auth, study, "normalized_scores")
    for controller in EXO_CONTROLLERS:
        values = [n["normalized"] for n in normalized if n["controller"] == controller]
        mean = sum(values) / len(values)
        sd = math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))  # population SD
        stats = summary["normalized_scores"][controller]
        assert stats["n"] == 3
        assert math.isclose(stats["mean"], mean, rel_tol=1e-12)
        assert math.isclose(stats["sd"], sd, rel_tol=1e-9, abs_tol=1e-15)
    assert sum(summary["points_per_task"]["symbol_wall"].values()) == 3.0
