"""Knockout tournaments: orders, draws, tie splits, undo/replay and errors."""

from __future__ import annotations

import hashlib
import json
import math
from collections import Counter
from collections.abc import Callable
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.study.knockout import (
    Answer,
    Comparison,
    Knockout,
    KnockoutError,
    derive_seed,
    new_knockout,
    replay,
)

POOL = ("quadrant", "vector", "mlp", "lstm", "mlp_16_16", "lstm_2", "lstm_16", "lstm_128")
F, S, N = Answer.FIRST, Answer.SECOND, Answer.NONE

# Expected tied set as a function of the finished knockout's order and comparisons (c), worked out by
# hand: a NONE comparison ties its incumbent and its challenger; the trailing chain of NONE answers
# (walking back from the last comparison) is what is equally preferred with the final winner.
Expect = Callable[[tuple[str, ...], tuple[Comparison, ...]], set[str]]
CASES: list[tuple[int, list[Answer], Expect]] = [
    # n = 2
    (2, [F], lambda o, c: {c[0].first}),
    (2, [S], lambda o, c: {c[0].second}),
    (2, [N], lambda o, c: {o[0], o[1]}),
    # n = 3
    (3, [F, F], lambda o, c: {c[1].first}),
    (3, [S, S], lambda o, c: {c[1].second}),
    (3, [N, F], lambda o, c: {c[1].first}),  # an early tie is settled by the definite last answer
    (3, [F, N], lambda o, c: {c[0].first, o[2]}),  # the loser of comparison 0 gets nothing
    (3, [S, N], lambda o, c: {c[0].second, o[2]}),
    (3, [N, N], lambda o, c: {o[0], o[1], o[2]}),
    # n = 4
    (4, [F, F, F], lambda o, c: {c[2].first}),
    (4, [N, F, S], lambda o, c: {c[2].second}),
    (4, [F, N, F], lambda o, c: {c[2].first}),  # tie in the middle
    (4, [F, F, N], lambda o, c: {c[1].first, o[3]}),  # tie last
    (4, [F, N, N], lambda o, c: {c[0].first, o[2], o[3]}),  # survivor of 0 and the last two: 1/3 each
    (4, [S, N, N], lambda o, c: {c[0].second, o[2], o[3]}),
    (4, [N, N, F], lambda o, c: {c[2].first}),
    (4, [N, F, N], lambda o, c: {c[1].first, o[3]}),  # the definite middle answer cuts the chain
    (4, [N, N, N], lambda o, c: set(o)),
    # n = 5
    (5, [F, F, F, F], lambda o, c: {c[3].first}),
    (5, [N, F, F, F], lambda o, c: {c[3].first}),
    (5, [F, F, N, F], lambda o, c: {c[3].first}),
    (5, [F, N, N, S], lambda o, c: {c[3].second}),
    (5, [F, F, F, N], lambda o, c: {c[2].first, o[4]}),
    (5, [F, F, N, N], lambda o, c: {c[1].first, o[3], o[4]}),
    (5, [F, N, N, N], lambda o, c: {c[0].first, o[2], o[3], o[4]}),
    (5, [N, F, N, N], lambda o, c: {c[1].first, o[3], o[4]}),
    (5, [N, N, F, N], lambda o, c: {c[2].first, o[4]}),
    (5, [N, N, N, N], lambda o, c: set(o)),
]


def _run(n: int, answers: list[Answer], seed: int) -> Knockout:
    return replay(POOL[:n], seed, answers)


@pytest.mark.parametrize("seed", [0, 1, 7, 123456789])
@pytest.mark.parametrize(("n", "answers", "expect"), CASES)
def test_tie_patterns_split_the_point(n: int, answers: list[Answer], expect: Expect, seed: int) -> None:
    knockout = _run(n, answers, seed)
    assert knockout.finished and knockout.current is None
    tied = expect(knockout.order, knockout.comparisons)
    assert set(knockout.tied_with_winner()) == tied
    assert knockout.tied_with_winner()[0] == knockout.winner
    points = knockout.points()
    assert list(points) == list(knockout.order)
    assert {c for c, p in points.items() if p > 0} == tied
    assert knockout.exact_points() == {c: Fraction(1, len(tied)) if c in tied else 0 for c in knockout.order}
    for c in tied:
        assert points[c] == pytest.approx(1 / len(tied), abs=1e-15)
    assert sum(points.values()) == 1.0


def test_n4_first_none_none_by_hand() -> None:
    """Written out once without the table: order, who wins what, and the 1/3 split."""
    k = new_knockout(["quadrant", "vector", "mlp", "lstm"], seed=11)
    o = k.order
    c0 = k.current
    assert c0 is not None and {c0.first, c0.second} == {o[0], o[1]} and c0.incumbent == o[0]
    k = k.answer("first")
    survivor = c0.first
    c1 = k.current
    assert c1 is not None and c1.incumbent == survivor and c1.challenger == o[2]
    k = k.answer("none")
    c1_done = k.comparisons[1]
    assert c1_done.drawn and c1_done.answer is Answer.NONE and c1_done.winner in {survivor, o[2]}
    c2 = k.current
    assert c2 is not None and c2.incumbent == c1_done.winner and c2.challenger == o[3]
    k = k.answer("none")
    assert k.finished and k.comparisons[2].drawn
    assert k.points() == {c0.second: 0.0, survivor: 1 / 3, o[2]: 1 / 3, o[3]: 1 / 3}


def test_definite_answers_pick_presented_controller_and_are_not_drawn() -> None:
    k = new_knockout(POOL[:3], seed=5)
    c = k.current
    assert c is not None
    first = k.answer(Answer.FIRST).comparisons[0]
    second = k.answer("second").comparisons[0]
    assert (first.winner, first.loser, first.drawn) == (c.first, c.second, False)
    assert (second.winner, second.loser, second.drawn) == (c.second, c.first, False)


def test_comparison_structure() -> None:
    k = _run(6, [F, S, N, F, N], seed=3)
    assert len(k.comparisons) == 5
    for i, c in enumerate(k.comparisons):
        assert c.index == i
        assert c.challenger == k.order[i + 1]
        assert c.incumbent == (k.order[0] if i == 0 else k.comparisons[i - 1].winner)
        assert {c.first, c.second} == {c.incumbent, c.challenger}
        assert {c.first_label, c.second_label} == {"A", "B"}
        assert c.label_of(c.first) == c.first_label and c.controller_of(c.second_label) == c.second
    assert k.answers == (F, S, N, F, N)


def test_same_seed_reproduces_order_presentation_labels_and_draws() -> None:
    answers = [N, N, N, N, N, N, N]
    a = _run(8, answers, seed=42)
    b = replay(list(reversed(POOL)), 42, answers)  # listing order must not matter
    assert a == b
    assert a.order == new_knockout(POOL, 42).order


def test_draws_vary_across_comparisons_and_seeds() -> None:
    """Presentation, labels and tie draws are not constant (they are real draws)."""
    swaps, flips, ties = Counter(), Counter(), Counter()
    for seed in range(200):
        k = _run(4, [N, N, N], seed)
        for c in k.comparisons:
            swaps[c.first == c.incumbent] += 1
            flips[c.first_label] += 1
            ties[c.winner == c.incumbent] += 1
    for counter in (swaps, flips, ties):
        assert len(counter) == 2 and min(counter.values()) > 240  # 600 draws, ~300 each


def test_different_seeds_give_different_orders() -> None:
    orders = [new_knockout(POOL[:4], seed).order for seed in range(480)]
    counts = Counter(orders)
    assert len(counts) == 24  # every permutation of 4 occurs
    assert max(counts.values()) < 45  # ~20 each; a biased shuffle would show up
    firsts = Counter(order[0] for order in orders)
    assert all(80 < v < 160 for v in firsts.values())


def test_undo_then_same_answer_is_identical() -> None:
    k = new_knockout(POOL[:5], seed=9)
    states = [k]
    for answer in [N, F, N, S]:
        k = k.answer(answer)
        states.append(k)
    for i in range(4, 0, -1):
        k = k.undo()
        assert k == states[i - 1]
    for answer in [N, F, N, S]:
        k = k.answer(answer)
    assert k == states[-1]
    # undo + a different answer, then undo again, returns to the same open state
    changed = states[2].undo().answer(S)
    assert changed.undo() == states[1]


def test_answer_accepts_strings_case_insensitively() -> None:
    k = new_knockout(POOL[:2], seed=1)
    assert k.answer(" First ") == k.answer(Answer.FIRST)
    assert k.answer("none").comparisons[0].drawn


def test_errors() -> None:
    k = new_knockout(POOL[:2], seed=1)
    with pytest.raises(KnockoutError, match="nothing to undo"):
        k.undo()
    with pytest.raises(KnockoutError, match="not finished"):
        k.points()
    with pytest.raises(KnockoutError, match="not finished"):
        k.tied_with_winner()
    with pytest.raises(KnockoutError, match="answer must be one of"):
        k.answer("maybe")
    with pytest.raises(KnockoutError, match="answer must be one of"):
        k.answer(1)  # type: ignore[arg-type]
    done = k.answer(F)
    with pytest.raises(KnockoutError, match="finished"):
        done.answer(F)
    with pytest.raises(KnockoutError, match="finished"):
        replay(POOL[:2], 1, [F, F])
    strict = new_knockout(POOL[:3], seed=1, allow_no_preference=False)
    with pytest.raises(KnockoutError, match="no preference"):
        strict.answer(N)
    assert strict.answer(S).answer(F).finished


@pytest.mark.parametrize(
    ("controllers", "seed", "labels"),
    [
        (["quadrant"], 1, ("A", "B")),
        (["mlp", "mlp"], 1, ("A", "B")),
        ("mlp", 1, ("A", "B")),
        (["mlp", ""], 1, ("A", "B")),
        (["mlp", "lstm"], True, ("A", "B")),
        (["mlp", "lstm"], 1.5, ("A", "B")),
        (["mlp", "lstm"], 1, ("A", "A")),
        (["mlp", "lstm"], 1, ("A",)),
    ],
)
def test_bad_setup(controllers: object, seed: object, labels: object) -> None:
    with pytest.raises(KnockoutError):
        new_knockout(controllers, seed, labels)  # type: ignore[arg-type]


def test_custom_labels() -> None:
    k = _run(3, [N, N], seed=2)
    custom = replay(POOL[:3], 2, [N, N], labels=("X", "Y"))
    assert custom.order == k.order
    for a, b in zip(k.comparisons, custom.comparisons, strict=True):
        assert (a.first, a.winner) == (b.first, b.winner)
        assert {b.first_label, b.second_label} == {"X", "Y"}
        assert (a.first_label == "A") == (b.first_label == "X")


def test_points_sum_exactly_for_awkward_splits() -> None:
    """1/6 and 1/7 do not add up to 1.0 in floats; the last share absorbs the residual."""
    for n in (6, 7):
        points = _run(n, [N] * (n - 1), seed=0).points()
        assert sum(points.values()) == 1.0
        assert math.fsum(points.values()) == 1.0
        assert all(p == pytest.approx(1 / n, abs=1e-15) for p in points.values())


def test_derive_seed_is_pinned_sha256() -> None:
    text = json.dumps([20250403, "P07", "linear_pursuit"], separators=(",", ":"))
    expected = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") >> 1
    assert derive_seed(20250403, "P07", "linear_pursuit") == expected
    assert expected == 6230340321093515013  # pinned: a change here re-randomizes every stored study
    assert 0 <= derive_seed(-5) < 2**63
    assert derive_seed(1, "1") != derive_seed(1, 1)
    assert derive_seed(1, "P07", "arc_pursuit") != derive_seed(1, "P07", "linear_pursuit")
    with pytest.raises(TypeError):
        derive_seed(1, 2.5)  # type: ignore[arg-type]


@settings(max_examples=300, deadline=None)
@given(
    n=st.integers(min_value=2, max_value=8),
    seed=st.integers(min_value=-(2**70), max_value=2**70),
    data=st.data(),
)
def test_property_any_answers(n: int, seed: int, data: st.DataObject) -> None:
    answers = data.draw(st.lists(st.sampled_from(list(Answer)), min_size=n - 1, max_size=n - 1))
    k = replay(POOL[:n], seed, answers)
    assert k.finished and len(k.comparisons) == n - 1
    assert sorted(k.order) == sorted(POOL[:n])
    seen = {name for c in k.comparisons for name in (c.first, c.second)}
    assert seen == set(POOL[:n])
    points = k.points()
    assert sum(points.values()) == 1.0
    assert set(points) == set(POOL[:n])
    tied = k.tied_with_winner()
    assert k.winner == tied[0] and k.winner in tied and len(set(tied)) == len(tied)
    assert all(points[c] > 0 for c in tied) and all(points[c] == 0 for c in points if c not in tied)
    assert all(c.drawn == (c.answer is Answer.NONE) for c in k.comparisons)
    # undoing everything and replaying gives the same state
    undone = k
    for _ in range(n - 1):
        undone = undone.undo()
    assert undone == new_knockout(POOL[:n], seed)
    assert replay(POOL[:n], seed, k.answers) == k
