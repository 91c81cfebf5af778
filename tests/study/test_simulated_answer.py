"""The simulated participant's answer policy: the better score wins, a small difference is no
preference, and the seeded noise makes near-ties vary between participants but not between runs."""

from __future__ import annotations

from collections import Counter

import pytest

from app.study.knockout import Answer
from app.study.simulated_answer import simulated_answer


@pytest.mark.parametrize(
    ("first", "second", "margin", "expected"),
    [
        (0.8, 0.5, 0.03, Answer.FIRST),
        (0.5, 0.8, 0.03, Answer.SECOND),
        (0.50, 0.52, 0.03, Answer.NONE),  # within the margin
        (0.50, 0.50, 0.0, Answer.NONE),  # a true tie is no preference even without a margin
        (12 / 48, 10 / 48, 0.03, Answer.FIRST),  # exo: 12 vs 10 symbols found of 48
        (0.5, 0.75, 0.25, Answer.NONE),  # the margin is inclusive (exact in binary)
        (0.0, 0.0, 0.03, Answer.NONE),  # nobody scored: nothing to prefer
    ],
)
def test_without_noise_the_scores_decide(
    first: float, second: float, margin: float, expected: Answer
) -> None:
    assert simulated_answer(first, second, seed=1, margin=margin, noise=0.0) == expected


def test_a_clear_difference_wins_whatever_the_noise_draw() -> None:
    # 0.9 vs 0.1 is ~19 SDs of the perceived difference at the default noise
    assert {simulated_answer(0.9, 0.1, seed=s) for s in range(300)} == {Answer.FIRST}
    assert {simulated_answer(0.1, 0.9, seed=s) for s in range(300)} == {Answer.SECOND}


def test_near_ties_give_every_answer_across_participants_but_the_same_one_per_seed() -> None:
    answers = [simulated_answer(0.6, 0.6, seed=s) for s in range(600)]
    counts = Counter(answers)
    assert set(counts) == set(Answer)
    # Symmetric: neither presentation is favoured (each about 0.24 at margin = noise; 5 SDs of slack)
    assert abs(counts[Answer.FIRST] - counts[Answer.SECOND]) < 5 * (600 * 0.5) ** 0.5
    assert answers == [simulated_answer(0.6, 0.6, seed=s) for s in range(600)]


def test_the_better_score_is_preferred_more_often_the_larger_the_difference() -> None:
    def first_share(first: float) -> float:
        return sum(simulated_answer(first, 0.5, seed=s) == Answer.FIRST for s in range(400)) / 400

    shares = [first_share(f) for f in (0.5, 0.53, 0.56, 0.62)]
    assert shares == sorted(shares) and shares[-1] > 0.9 > shares[0]


@pytest.mark.parametrize(
    "bad", [{"first": -0.1}, {"second": float("nan")}, {"margin": -1.0}, {"noise": float("inf")}]
)
def test_bad_inputs_are_refused(bad: dict[str, float]) -> None:
    args = {"first": 0.5, "second": 0.5, "margin": 0.03, "noise": 0.03} | bad
    with pytest.raises(ValueError, match=next(iter(bad))):
        simulated_answer(args["first"], args["second"], seed=0, margin=args["margin"], noise=args["noise"])
