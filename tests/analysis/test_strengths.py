"""Bradley–Terry strengths: cases to reason about, ties as half a win, a seeded bootstrap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.analysis.records import StudyRecords
from app.analysis.strengths import bradley_terry, bradley_terry_batch, strengths, win_matrix
from tests.analysis.data import comparison, exo_payload, exo_records

AB = ["A", "B"]


def test_a_no_preference_answer_is_half_a_win_each_way() -> None:
    rows = [comparison("P1", 0, "A", "B", "first"), comparison("P1", 1, "B", "A", "none")]
    assert win_matrix(rows, AB).tolist() == [[0.0, 1.5], [0.5, 0.0]]
    # Unregularised maximum likelihood: P(A over B) = 1.5 / 2 = 3/4, so θA - θB = log(3).
    theta = bradley_terry(win_matrix(rows, AB), alpha=0.0)
    assert theta[0] - theta[1] == pytest.approx(math.log(3), abs=1e-6)
    assert theta.sum() == pytest.approx(0.0, abs=1e-12), "centred"


def test_always_preferred_is_stronger_and_finite() -> None:
    rows = [comparison("P1", i, "A", "B", "first" if i % 2 else "second") for i in range(4)]
    rows = [r | {"first": "A", "second": "B", "answer": "first"} for r in rows]
    theta = bradley_terry(win_matrix(rows, AB))
    assert theta[0] > theta[1] and np.isfinite(theta).all()
    assert bradley_terry(win_matrix(rows[:1], AB))[0] < theta[0], "more wins, more strength"


def test_symmetric_data_give_equal_strengths() -> None:
    names = ["A", "B", "C"]
    rows = [
        comparison("P1", 0, a, b, answer)
        for a, b in (("A", "B"), ("B", "C"), ("C", "A"))
        for answer in ("first", "second")
    ]
    assert bradley_terry(win_matrix(rows, names)) == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    ties = [comparison("P1", 0, "A", "B", "none"), comparison("P1", 1, "B", "C", "none")]
    assert bradley_terry(win_matrix(ties, names)) == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def test_the_batched_fit_is_choix_fit() -> None:
    rng = np.random.default_rng(3)
    wins = rng.integers(0, 4, (20, 4, 4)).astype(float) / 2
    for w in wins:
        np.fill_diagonal(w, 0.0)
    start = bradley_terry(wins.sum(axis=0))
    batch = bradley_terry_batch(wins, 0.01, start)
    for w, theta in zip(wins, batch, strict=True):
        assert theta == pytest.approx(bradley_terry(w), abs=1e-6)


def test_strengths_count_what_was_shown_and_the_bootstrap_is_seeded() -> None:
    data = strengths(exo_records(), resamples=400)
    scope = data["scopes"]["exo"]
    assert scope["comparisons"] == 7 and scope["participants"] == 4
    # Wins (no preference halved): quadrant 0.5 + 0.5 + 1 over mlp, vector 1 + 0.5, mlp 1 + 1 + 0.5.
    assert {c: v["wins"] for c, v in scope["controllers"].items()} == {
        "quadrant": 2.0,
        "vector": 2.5,
        "mlp": 2.5,
    }
    assert {c: v["shown"] for c, v in scope["controllers"].items()} == {"quadrant": 4, "vector": 4, "mlp": 6}
    for values in scope["controllers"].values():
        assert values["ci_low"] <= values["strength"] <= values["ci_high"]
        assert values["ci_low"] < values["ci_high"], "four participants vary"
    assert strengths(exo_records(), resamples=400) == data, "same seed, same intervals"
    other = strengths(exo_records(), resamples=400, seed=1)["scopes"]["exo"]["controllers"]
    assert other != scope["controllers"]
    assert {c: v["strength"] for c, v in other.items()} == {
        c: v["strength"] for c, v in scope["controllers"].items()
    }


def test_a_participant_preferring_one_controller_throughout_moves_its_interval() -> None:
    payload = exo_payload()
    fan = [comparison(f"F{i}", 0, "quadrant", "mlp", "first") for i in range(6)]
    records = StudyRecords.from_export(payload | {"comparisons": payload["comparisons"] + fan})
    before = strengths(exo_records(), resamples=200)["scopes"]["exo"]["controllers"]["quadrant"]
    after = strengths(records, resamples=200)["scopes"]["exo"]["controllers"]["quadrant"]
    assert after["strength"] > before["strength"] and after["ci_low"] > before["ci_low"]
