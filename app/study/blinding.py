"""Blinded views of a knockout: what a participant's (or a blinded experimenter's) client may receive.

The knockout draws the labels; this module only decides what leaves the server. A participant never
receives a controller name, so views are built from labels and counts alone, and `find_leaks` lets
an interface check any outgoing payload against the controller pool before it is sent.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

from app.study.knockout import Answer, Comparison, Knockout, KnockoutError


@dataclass(frozen=True)
class BlindComparison:
    """One comparison as the participant sees it: two labelled trials, in presentation order."""

    index: int  # 0-based
    total: int  # comparisons in this knockout (n - 1)
    first_label: str
    second_label: str
    answer: Answer | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (the answer as its string value)."""
        data = asdict(self)
        data["answer"] = None if self.answer is None else self.answer.value
        return data


def blind_comparison(knockout: Knockout, comparison: Comparison | None = None) -> BlindComparison | None:
    """The blinded view of `comparison` (default: the open one; None when the knockout is finished)."""
    comparison = knockout.current if comparison is None else comparison
    if comparison is None:
        return None
    return BlindComparison(
        index=comparison.index,
        total=len(knockout.order) - 1,
        first_label=comparison.first_label,
        second_label=comparison.second_label,
        answer=comparison.answer,
    )


def blind_view(knockout: Knockout) -> dict[str, Any]:
    """Everything a blinded client needs: progress and the open comparison's labels, nothing more."""
    current = blind_comparison(knockout)
    return {
        "comparisons_total": len(knockout.order) - 1,
        "comparisons_done": len(knockout.answers),
        "finished": knockout.finished,
        "allow_no_preference": knockout.allow_no_preference,
        "current": None if current is None else current.as_dict(),
    }


def answer_for_label(comparison: Comparison, label: str | None) -> Answer:
    """Translate a participant's choice of a label (None = no preference) into an Answer."""
    if label is None:
        return Answer.NONE
    if label == comparison.first_label:
        return Answer.FIRST
    if label == comparison.second_label:
        return Answer.SECOND
    raise KnockoutError(
        f"label {label!r} is not shown in comparison {comparison.index}; "
        f"expected {comparison.first_label!r} or {comparison.second_label!r}"
    )


def _strings(payload: Any) -> Iterable[str]:
    if isinstance(payload, str):
        yield payload
    elif isinstance(payload, Mapping):
        for key, value in payload.items():
            yield from _strings(key)
            yield from _strings(value)
    elif isinstance(payload, list | tuple | set | frozenset):
        for item in payload:
            yield from _strings(item)


def find_leaks(payload: Any, controllers: Iterable[str]) -> list[str]:
    """Controller names that occur as whole words in any string (key or value) of a JSON-like payload.

    Args:
        payload: nested dicts / lists / strings about to be sent to a blinded client.
        controllers: the study's controller pool.

    Returns:
        The leaked names, in the order given (empty when the payload is safe).
    """
    texts = list(_strings(payload))
    leaks = []
    for name in controllers:
        pattern = re.compile(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", re.IGNORECASE)
        if any(pattern.search(text) for text in texts):
            leaks.append(name)
    return leaks
