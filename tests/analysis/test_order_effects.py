"""Order effects: the exact two-sided sign test on decided answers, by hand."""

from __future__ import annotations

import pytest

from app.analysis.order_effects import order_effects, order_test
from tests.analysis.data import comparison, exo_records


def answers(*values: str) -> list[dict]:  # type: ignore[type-arg]
    return [comparison("P1", i, "mlp", "vector", v) for i, v in enumerate(values)]


def test_the_sign_test_by_hand() -> None:
    result = order_test(answers(*["first"] * 8, "second", "second", "none"))
    assert (result["first"], result["second"], result["no_preference"], result["decided"]) == (8, 2, 1, 10)
    # P(X <= 2) + P(X >= 8) for X ~ Binomial(10, 1/2) = 2 * (1 + 10 + 45) / 1024
    assert result["p_value"] == pytest.approx(112 / 1024)
    assert result["first_share"] == pytest.approx(0.8)
    assert order_test(answers("first", "first", "first"))["p_value"] == pytest.approx(2 / 8)
    assert order_test(answers("first", "second"))["p_value"] == pytest.approx(1.0)
    nothing = order_test(answers("none", "none"))
    assert nothing["p_value"] is None and nothing["first_share"] is None and nothing["no_preference"] == 2


def test_only_standing_answers_are_tested() -> None:
    data = order_effects(exo_records())
    # first: P2 c1, P5 c0; second: P1 c0, P1 c1; none: P2 c0, P3 c0, P3 c1 (the undone and the open left out)
    expected = {"comparisons": 7, "first": 2, "second": 2, "no_preference": 3, "decided": 4}
    assert {k: data["groups"]["exo"][k] for k in expected} == expected
    assert data["groups"]["exo"]["p_value"] == pytest.approx(1.0)
    assert data["tasks"]["symbol_wall"] == data["groups"]["exo"]
