"""The records an analysis reads: one study's exported rows, validated and typed.

The rows are the ones `GET /studies/{id}/export/{kind}` returns (and `app.db.export` builds), so the
same functions serve the server, the CLI and a notebook that pulled the exports over REST:

    records = StudyRecords.from_export({"trials": [...], "comparisons": [...], "points": [...],
                                        "normalized_scores": [...], "study": {...}})  # study optional

Rows stay plain dicts (typed as TypedDicts) so the summary functions of `app.analysis.summary` take them
as they are; keys an analysis does not read (timestamps, labels, paths) are dropped on loading.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import TypeAdapter, ValidationError
from typing_extensions import TypedDict  # pydantic validates typing.TypedDict only from Python 3.12

from app.study.protocol import EXO_TASKS

# Task groups of the VR layer (the paper reports preferences per group and over all VR tasks).
PURSUIT_TASKS: tuple[str, ...] = ("linear_pursuit", "arc_pursuit")
SEARCH_TASKS: tuple[str, ...] = ("rapid_search", "rapid_search_avoidance")


class TrialRow(TypedDict):
    participant: str
    task: str
    sequence: int
    kind: str  # familiarization | comparison
    comparison_index: int | None
    presentation: int | None  # 1 = first, 2 = second
    controller: str | None
    status: str  # pending | running | finished | aborted
    score: float | None
    max_score: float | None
    fraction: float | None
    voided: bool  # withdrawn by an undo


class ComparisonRow(TypedDict):
    participant: str
    task: str
    comparison_index: int
    first: str
    second: str
    answer: str | None  # first | second | none; None while open
    preferred: str | None
    winner: str | None
    drawn: bool
    voided: bool


class PointRow(TypedDict):
    participant: str
    task: str
    controller: str
    points: float


class NormalizedRow(TypedDict):
    participant: str
    task: str
    controller: str
    trials: int
    mean_score: float
    normalized: float
    method: str


_ROWS: dict[str, TypeAdapter[Any]] = {
    "trials": TypeAdapter(list[TrialRow]),
    "comparisons": TypeAdapter(list[ComparisonRow]),
    "points": TypeAdapter(list[PointRow]),
    "normalized_scores": TypeAdapter(list[NormalizedRow]),
}


@dataclass(frozen=True)
class StudyInfo:
    """What the analysis needs to know of the study itself (its protocol's pool and tasks)."""

    name: str
    layer: str  # vr | exo
    controllers: tuple[str, ...]
    tasks: tuple[str, ...]
    id: int | None = None


@dataclass(frozen=True)
class StudyRecords:
    """One study's exported rows, in export order (by session, then block)."""

    study: StudyInfo
    trials: tuple[TrialRow, ...] = ()
    comparisons: tuple[ComparisonRow, ...] = ()
    points: tuple[PointRow, ...] = ()
    normalized: tuple[NormalizedRow, ...] = ()

    @classmethod
    def from_export(cls, payload: Mapping[str, Any]) -> StudyRecords:
        """Validate an export payload: `trials`, `comparisons`, `points`, `normalized_scores` (each the
        JSON list of that export; missing ones are empty) and optionally `study` (`id`, `name`,
        `layer`, `controllers`, `tasks`; what is missing is read off the rows).

        Raises:
            ValueError: naming the export and the field of a malformed row.
        """
        rows: dict[str, tuple[Any, ...]] = {}
        for kind, adapter in _ROWS.items():
            try:
                rows[kind] = tuple(adapter.validate_python(payload.get(kind) or []))
            except ValidationError as exc:
                problems = "; ".join(
                    f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors(include_url=False)
                )
                raise ValueError(f"export {kind!r}: {problems}") from None
        info = dict(payload.get("study") or {})
        tasks = tuple(info.get("tasks") or _in_order(r["task"] for k in _ROWS for r in rows[k]))
        controllers = info.get("controllers") or _in_order(
            [*(c for r in rows["comparisons"] for c in (r["first"], r["second"]))]
            + [r["controller"] for r in rows["points"]]
        )
        layer = info.get("layer") or ("exo" if tasks and set(tasks) <= set(EXO_TASKS) else "vr")
        study = StudyInfo(
            name=str(info.get("name") or "study"),
            layer=str(layer),
            controllers=tuple(controllers),
            tasks=tasks,
            id=info.get("id"),
        )
        return cls(
            study=study,
            trials=rows["trials"],
            comparisons=rows["comparisons"],
            points=rows["points"],
            normalized=rows["normalized_scores"],
        )

    # Views.

    def participants(self) -> list[str]:
        """Participant codes in the order their sessions were created."""
        return _in_order(
            r["participant"] for rows in (self.trials, self.comparisons, self.points) for r in rows
        )

    def shown_comparisons(self, tasks: Iterable[str] | None = None) -> list[ComparisonRow]:
        """Answered comparisons that stand: open ones and those withdrawn by an undo are left out."""
        keep = None if tasks is None else set(tasks)
        return [
            c
            for c in self.comparisons
            if c["answer"] is not None and not c["voided"] and (keep is None or c["task"] in keep)
        ]

    def scored_trials(self) -> list[TrialRow]:
        """Finished comparison trials that stand (an aborted trial's replacement counts instead)."""
        return [
            t
            for t in self.trials
            if t["kind"] == "comparison" and t["status"] == "finished" and not t["voided"]
        ]

    def task_groups(self) -> dict[str, tuple[str, ...]]:
        """The groups results are reported in: pursuit, search and all VR tasks; or the exo task(s).

        Groups with none of the study's tasks are left out.
        """
        if self.study.layer == "exo":
            return {"exo": self.study.tasks} if self.study.tasks else {}
        groups = {
            "pursuit": tuple(t for t in self.study.tasks if t in PURSUIT_TASKS),
            "search": tuple(t for t in self.study.tasks if t in SEARCH_TASKS),
            "vr": self.study.tasks,
        }
        return {name: tasks for name, tasks in groups.items() if tasks}


def _in_order(items: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(items))
