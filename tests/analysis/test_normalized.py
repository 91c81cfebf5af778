"""Normalized scores per controller: mean and population SD, overall and per task."""

from __future__ import annotations

import math

import pytest

from app.analysis.normalized import normalized_rows, normalized_scores
from tests.analysis.data import exo_records


def test_mean_and_population_sd_over_participants() -> None:
    data = normalized_scores(exo_records())
    assert data["methods"] == ["l2"] and data["controllers"] == ["quadrant", "vector", "mlp"]
    overall = data["overall"]
    # quadrant: 1/3, 2/7, 4/9 = 21/63, 18/63, 28/63
    assert overall["quadrant"]["n"] == 3
    assert overall["quadrant"]["mean"] == pytest.approx(67 / 189)
    deviations = [21 - 67 / 3, 18 - 67 / 3, 28 - 67 / 3]
    assert overall["quadrant"]["sd"] == pytest.approx(math.sqrt(sum(d * d for d in deviations) / 3) / 63)
    assert overall["vector"]["mean"] == pytest.approx(97 / 189)  # 2/3, 3/7, 4/9
    assert overall["mlp"]["mean"] == pytest.approx(145 / 189)  # 2/3, 6/7, 7/9
    assert data["per_task"] == {"symbol_wall": overall}
    assert len(normalized_rows(data)) == 2 * 3
