"""Blinded views never name a controller; label choices map back to answers."""

from __future__ import annotations

import json

import pytest

from app.study.blinding import answer_for_label, blind_comparison, blind_view, find_leaks
from app.study.knockout import Answer, KnockoutError, new_knockout

POOL = ["quadrant", "vector", "mlp", "lstm"]


@pytest.mark.parametrize("seed", range(20))
def test_blind_view_has_no_controller_names(seed: int) -> None:
    k = new_knockout(POOL, seed)
    while True:
        view = blind_view(k)
        assert find_leaks(view, POOL) == []
        assert find_leaks(json.dumps(view), POOL) == []
        if k.finished:
            assert view["current"] is None and view["finished"]
            break
        assert view["current"]["index"] == len(k.answers)
        assert view["comparisons_total"] == 3
        k = k.answer(Answer.NONE)


def test_answer_for_label_round_trips() -> None:
    k = new_knockout(POOL, 3)
    c = k.current
    assert c is not None
    assert answer_for_label(c, c.first_label) is Answer.FIRST
    assert answer_for_label(c, c.second_label) is Answer.SECOND
    assert answer_for_label(c, None) is Answer.NONE
    assert k.answer(answer_for_label(c, "B")).comparisons[0].winner == c.controller_of("B")
    with pytest.raises(KnockoutError, match="label 'C'"):
        answer_for_label(c, "C")


def test_blind_comparison_of_answered() -> None:
    k = new_knockout(POOL, 3).answer("second")
    view = blind_comparison(k, k.comparisons[0])
    assert view is not None and view.answer is Answer.SECOND
    assert view.as_dict()["answer"] == "second"


def test_find_leaks_matches_whole_words_anywhere() -> None:
    payload = {"trial": [{"note": "now running MLP"}], "lstm": 1, "ok": "mlpx vectorial"}
    assert find_leaks(payload, POOL) == ["mlp", "lstm"]
    assert find_leaks({"labels": ["A", "B"]}, POOL) == []
