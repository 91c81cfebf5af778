"""The exo table: presentation order, repeated controllers, aborted and withdrawn trials, bold, shade."""

from __future__ import annotations

import pytest

from app.analysis.exo_table import exo_table, exo_table_rows
from tests.analysis.data import exo_records


def cells(data: dict, code: str) -> list[tuple]:  # type: ignore[type-arg]
    row = next(r for r in data["rows"] if r["participant"] == code)
    return [
        (c["controller"], c["comparison"], c["presentation"], c["score"], c["preferred"])
        for c in row["cells"]
    ]


def test_one_row_per_participant_with_the_trials_in_presentation_order() -> None:
    data = exo_table(exo_records())
    assert data["task"] == "symbol_wall" and data["columns"] == 4
    assert [r["participant"] for r in data["rows"]] == ["P1", "P2", "P3", "P5"]
    # vector survived comparison 0 and is tried twice: bold where it was preferred (c0), not in c1.
    assert cells(data, "P1") == [
        ("quadrant", 0, 1, 3, False),
        ("vector", 0, 2, 4, True),
        ("vector", 1, 1, 8, False),  # the aborted first try is not a cell; its replacement is
        ("mlp", 1, 2, 6, True),
    ]
    # The comparison withdrawn by an undo and its two trials are gone; no preference is never bold.
    assert cells(data, "P2") == [
        ("mlp", 0, 1, 4, False),
        ("quadrant", 0, 2, 2, False),
        ("vector", 1, 1, 3, True),
        ("mlp", 1, 2, 8, False),
    ]
    # Unfinished: the aborted last trial is missing, the open comparison has no bold cell.
    assert cells(data, "P5") == [
        ("quadrant", 0, 1, 7, True),
        ("mlp", 0, 2, 3, False),
        ("vector", 1, 1, 11, False),
    ]


def test_cells_are_shaded_by_the_participants_normalized_score() -> None:
    data = exo_table(exo_records())
    shades = {r["participant"]: [c["normalized"] for c in r["cells"]] for r in data["rows"]}
    assert shades["P1"] == pytest.approx([1 / 3, 2 / 3, 2 / 3, 2 / 3])
    assert shades["P2"] == pytest.approx([6 / 7, 2 / 7, 3 / 7, 6 / 7])
    assert shades["P3"] == pytest.approx([4 / 9, 7 / 9, 7 / 9, 4 / 9])
    assert shades["P5"] == [None, None, None], "normalized only once the session has finished"
    winners = {r["participant"]: r["winners"] for r in data["rows"]}
    assert winners == {"P1": ["mlp"], "P2": ["vector"], "P3": ["quadrant", "vector", "mlp"], "P5": []}
    assert len(exo_table_rows(data)) == 4 + 4 + 4 + 3
