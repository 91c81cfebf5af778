"""Agreement of VR and exo favourites: matched by code, ties as sets, groups a participant lacks."""

from __future__ import annotations

from dataclasses import replace

import pytest

from app.analysis.agreement import agreement
from app.analysis.preferences import favourites
from tests.analysis.data import exo_records, vr_records


def test_favourites_keep_ties_and_nothing_is_no_favourite() -> None:
    assert favourites({"a": 1.0, "b": 0.0}) == ["a"]
    assert favourites({"a": 1 / 3 + 1.0, "b": 4 / 3, "c": 1.0}) == ["a", "b"]
    assert favourites({"a": 0.0, "b": 0.0}) == []


def test_counts_overall_for_pursuit_and_for_search() -> None:
    data = agreement(vr_records(), exo_records())
    # P1 (exo: mlp), P2 (exo: vector) and P3 (exo: a three-way tie) took part in both; P5 only on the brace.
    assert [p["participant"] for p in data["participants"]] == ["P1", "P2", "P3"]
    assert data["groups"] == {
        "vr": {"participants": 3, "agree": 3, "unique": 1},
        "pursuit": {"participants": 3, "agree": 2, "unique": 0},
        "search": {"participants": 2, "agree": 2, "unique": 2},  # P3 did no search task
    }
    p1, p2, p3 = data["participants"]
    assert p1["vr"] == {"vr": ["mlp"], "pursuit": ["vector", "mlp"], "search": ["mlp"]}
    assert p1["unique"] == {"vr": True, "pursuit": False, "search": True}
    assert p2["exo"] == ["vector"] and p2["vr"]["pursuit"] == ["mlp"] and p2["agree"]["pursuit"] is False
    assert p2["vr"]["vr"] == ["vector", "mlp"] and p2["agree"]["vr"] is True and p2["unique"]["vr"] is False
    assert p3["vr"]["search"] is None and p3["agree"]["search"] is None
    assert "share a controller" in data["definition"]


def test_the_studies_must_be_a_vr_and_an_exo_study() -> None:
    with pytest.raises(ValueError, match="agreement compares a vr study with an exo study"):
        agreement(exo_records(), vr_records())


def test_favourites_do_not_depend_on_the_order_of_the_rows() -> None:
    vr, exo = vr_records(), exo_records()
    shuffled = replace(vr, points=vr.points[::-1]), replace(exo, points=exo.points[::-1])
    by_code = {p["participant"]: p for p in agreement(vr, exo)["participants"]}
    assert {p["participant"]: p for p in agreement(*shuffled)["participants"]} == by_code, (
        "ties in pool order"
    )
