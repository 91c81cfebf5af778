"""Knockout tournaments of controllers: seeded order, blinded pairwise comparisons, points per task.

n controllers in a per-participant random order give n-1 comparisons: the survivor so far meets the
next controller. Each comparison is two timed trials in a seeded presentation order, each shown under
one of two seeded labels, and one answer: first, second or no preference. No preference advances one
of the two by a seeded draw, which is recorded. The task's point goes to the final winner, split
evenly among the controllers equally preferred with it (the trailing chain of no-preference answers).

Every draw is a SHA-256 function of (seed, purpose, comparison index), never of history or of a
global RNG, so `replay` of stored answers and `undo` + re-answer rebuild exactly the same state.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from fractions import Fraction


class KnockoutError(ValueError):
    """An operation the tournament's state does not allow (answer when finished, bad answer, ...)."""


class Answer(StrEnum):
    """The participant's answer to one comparison, relative to presentation order."""

    FIRST = "first"
    SECOND = "second"
    NONE = "none"  # no preference


def _digest(seed: int, *parts: str | int) -> int:
    """A 256-bit integer that depends only on (seed, parts); stable across processes and versions."""
    for part in (seed, *parts):
        # bool is an int subclass, and json would encode it as true/false: refuse the ambiguity.
        if isinstance(part, bool) or not isinstance(part, str | int):
            raise TypeError(f"seed parts must be str or int, got {part!r}")
    text = json.dumps([seed, *parts], separators=(",", ":"), ensure_ascii=False)
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest(), "big")


def derive_seed(study_seed: int, *parts: str | int) -> int:
    """A stable child seed, e.g. `derive_seed(study_seed, participant_code, task_name)`.

    SHA-256 of the canonical JSON `[study_seed, *parts]`, top 63 bits, so it fits a signed 64-bit
    database column. `"1"` and `1` are different parts. Never uses Python's salted `hash()`.

    Args:
        study_seed: the protocol's randomization seed.
        *parts: strings or ints identifying the child (participant code, task name, ...).

    Returns:
        An int in [0, 2**63).
    """
    return _digest(study_seed, *parts) >> (256 - 63)


@dataclass(frozen=True)
class Comparison:
    """One pairwise comparison: two trials (first, then second) and, once answered, its winner."""

    index: int  # 0-based
    incumbent: str  # survivor of earlier comparisons (order[0] for index 0)
    challenger: str  # order[index + 1]
    first: str  # controller presented first (seeded draw between incumbent/challenger)
    second: str
    first_label: str  # blinded label shown with the first trial (seeded draw from the two labels)
    second_label: str
    answer: Answer | None = None
    winner: str | None = None
    drawn: bool = False  # True when answer was NONE and the winner was drawn at random

    @property
    def loser(self) -> str | None:
        """The controller that did not advance (None while open)."""
        if self.winner is None:
            return None
        return self.second if self.winner == self.first else self.first

    def label_of(self, controller: str) -> str:
        """The blinded label under which `controller` runs in this comparison."""
        if controller == self.first:
            return self.first_label
        if controller == self.second:
            return self.second_label
        raise KnockoutError(f"{controller!r} is not in comparison {self.index}")

    def controller_of(self, label: str) -> str:
        """The controller behind a blinded label in this comparison."""
        if label == self.first_label:
            return self.first
        if label == self.second_label:
            return self.second
        raise KnockoutError(f"label {label!r} is not used in comparison {self.index}")


def _open(
    order: tuple[str, ...], seed: int, labels: tuple[str, str], index: int, incumbent: str
) -> Comparison:
    """The unanswered comparison `index`; its draws depend on (seed, index) only."""
    challenger = order[index + 1]
    swap = _digest(seed, "presentation", index) % 2 == 1
    first, second = (challenger, incumbent) if swap else (incumbent, challenger)
    flip = _digest(seed, "label", index) % 2
    return Comparison(
        index=index,
        incumbent=incumbent,
        challenger=challenger,
        first=first,
        second=second,
        first_label=labels[flip],
        second_label=labels[1 - flip],
    )


def _parse_answer(answer: Answer | str) -> Answer:
    if isinstance(answer, Answer):
        return answer
    if isinstance(answer, str):
        try:
            return Answer(answer.strip().lower())
        except ValueError:
            pass
    raise KnockoutError(f"answer must be one of {[a.value for a in Answer]}, got {answer!r}")


@dataclass(frozen=True)
class Knockout:
    """The immutable state of one participant's knockout in one task; methods return new states."""

    order: tuple[str, ...]  # per-participant random controller order
    seed: int
    labels: tuple[str, str]
    comparisons: tuple[Comparison, ...]  # answered ones, then the open one (if not finished)
    allow_no_preference: bool = True

    def __post_init__(self) -> None:
        if len(self.order) < 2 or len(set(self.order)) != len(self.order):
            raise KnockoutError(f"order must hold at least two distinct controllers, got {self.order}")
        if len(self.labels) != 2 or self.labels[0] == self.labels[1]:
            raise KnockoutError(f"labels must be two distinct strings, got {self.labels}")
        if not 1 <= len(self.comparisons) <= len(self.order) - 1:
            raise KnockoutError(f"{len(self.comparisons)} comparisons for {len(self.order)} controllers")

    # Accessors.

    @property
    def finished(self) -> bool:
        """True once all n-1 comparisons are answered."""
        return len(self.comparisons) == len(self.order) - 1 and self.comparisons[-1].answer is not None

    @property
    def current(self) -> Comparison | None:
        """The open comparison, or None when finished."""
        last = self.comparisons[-1]
        return last if last.answer is None else None

    @property
    def answers(self) -> tuple[Answer, ...]:
        """The answers given so far: what to store so that `replay` rebuilds this state."""
        return tuple(c.answer for c in self.comparisons if c.answer is not None)

    @property
    def winner(self) -> str | None:
        """The final survivor (None until finished)."""
        return self.comparisons[-1].winner if self.finished else None

    # Operations.

    def answer(self, answer: Answer | str) -> Knockout:
        """Answer the open comparison.

        Args:
            answer: FIRST / SECOND (relative to presentation order) or NONE (no preference).

        Returns:
            The new state, with the next comparison open unless this was the last.

        Raises:
            KnockoutError: if finished, the answer is not valid, or NONE is not allowed.
        """
        current = self.current
        if current is None:
            raise KnockoutError("the knockout is finished; nothing to answer")
        parsed = _parse_answer(answer)
        if parsed is Answer.NONE and not self.allow_no_preference:
            raise KnockoutError("this protocol does not allow 'no preference'")
        if parsed is Answer.FIRST:
            winner, drawn = current.first, False
        elif parsed is Answer.SECOND:
            winner, drawn = current.second, False
        else:
            pick = _digest(self.seed, "tie", current.index) % 2
            winner, drawn = (current.first, current.second)[pick], True
        answered = replace(current, answer=parsed, winner=winner, drawn=drawn)
        comparisons = (*self.comparisons[:-1], answered)
        if current.index + 1 < len(self.order) - 1:
            comparisons = (*comparisons, _open(self.order, self.seed, self.labels, current.index + 1, winner))
        return replace(self, comparisons=comparisons)

    def undo(self) -> Knockout:
        """Revert the last answer (its comparison becomes the open one again).

        Raises:
            KnockoutError: if nothing has been answered.
        """
        answered = [c for c in self.comparisons if c.answer is not None]
        if not answered:
            raise KnockoutError("nothing to undo")
        reopened = replace(answered[-1], answer=None, winner=None, drawn=False)
        return replace(self, comparisons=(*answered[:-1], reopened))

    def tied_with_winner(self) -> tuple[str, ...]:
        """The final winner, then the controllers equally preferred with it (in knockout order).

        Walks back from the last comparison while the answers are NONE: both controllers of each
        such comparison are tied with the winner; the first definite answer ends the chain.

        Raises:
            KnockoutError: if the knockout is not finished.
        """
        if not self.finished:
            raise KnockoutError("the knockout is not finished")
        winner = self.comparisons[-1].winner
        assert winner is not None
        tied = {winner}
        for comparison in reversed(self.comparisons):
            if comparison.answer is not Answer.NONE:
                break
            tied.update((comparison.first, comparison.second))
        return (winner, *(c for c in self.order if c in tied and c != winner))

    def exact_points(self) -> dict[str, Fraction]:
        """The task's single point as exact fractions, for every controller in `order`."""
        tied = set(self.tied_with_winner())
        share = Fraction(1, len(tied))
        return {c: share if c in tied else Fraction(0) for c in self.order}

    def points(self) -> dict[str, float]:
        """The task's single point per controller in `order` (zeros included).

        The tied shares are equal floats; if their plain left-to-right sum is not exactly 1.0
        (1/6, 1/7), the last tied share absorbs the last-ulp residual so that it is.

        Raises:
            KnockoutError: if the knockout is not finished.
        """
        exact = self.exact_points()
        points = {c: float(p) for c, p in exact.items()}
        total = 0.0
        for value in points.values():
            total += value
        if total != 1.0:
            last = [c for c, p in exact.items() if p][-1]
            others = 0.0
            for c, value in points.items():
                if c != last:
                    others += value
            points[last] = 1.0 - others
        return points


def _check_setup(controllers: Sequence[str], seed: int, labels: tuple[str, str]) -> None:
    if isinstance(controllers, str):
        raise KnockoutError("controllers must be a sequence of names, not one string")
    if len(controllers) < 2:
        raise KnockoutError(f"a knockout needs at least two controllers, got {list(controllers)}")
    if any(not isinstance(c, str) or not c for c in controllers):
        raise KnockoutError(f"controller names must be non-empty strings, got {list(controllers)}")
    if len(set(controllers)) != len(controllers):
        raise KnockoutError(f"controllers must be distinct, got {list(controllers)}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise KnockoutError(f"seed must be an int, got {seed!r}")
    if len(labels) != 2 or any(not isinstance(x, str) or not x for x in labels) or labels[0] == labels[1]:
        raise KnockoutError(f"labels must be two distinct non-empty strings, got {labels!r}")


def new_knockout(
    controllers: Sequence[str],
    seed: int,
    labels: tuple[str, str] = ("A", "B"),
    allow_no_preference: bool = True,
) -> Knockout:
    """Start a knockout: a seeded random order and the first comparison open.

    The order sorts the controllers by a SHA-256 key of (seed, name): a uniform permutation that
    depends on the set of controllers and the seed, not on the order they are listed in.

    Args:
        controllers: at least two distinct registry names.
        seed: the participant's (and task's) seed, e.g. from `derive_seed`.
        labels: the two blinded labels.
        allow_no_preference: whether Answer.NONE is accepted.

    Returns:
        The initial state.
    """
    _check_setup(controllers, seed, labels)
    labels = (labels[0], labels[1])
    order = tuple(sorted(controllers, key=lambda c: (_digest(seed, "order", c), c)))
    first = _open(order, seed, labels, 0, order[0])
    return Knockout(
        order=order, seed=seed, labels=labels, comparisons=(first,), allow_no_preference=allow_no_preference
    )


def replay(
    controllers: Sequence[str],
    seed: int,
    answers: Sequence[Answer | str],
    labels: tuple[str, str] = ("A", "B"),
    allow_no_preference: bool = True,
) -> Knockout:
    """Rebuild a knockout from its stored answers (the same state the live answers produced).

    Raises:
        KnockoutError: if there are more answers than comparisons or one is invalid.
    """
    knockout = new_knockout(controllers, seed, labels, allow_no_preference)
    for answer in answers:
        knockout = knockout.answer(answer)
    return knockout
