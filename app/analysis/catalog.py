"""The analyses by name: what each needs, its data (JSON-safe dict), its table rows and its figure.

One catalog serves the REST endpoints, `neckstudy report` and notebooks:

    inputs = Inputs(StudyRecords.from_export(payload))
    data = run(get("points", inputs), inputs)
    png = figure(get("points", inputs), data, "png")
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from matplotlib.figure import Figure

from app.analysis import agreement, exo_table, normalized, order_effects, points, preferences, screening
from app.analysis import strengths as bt
from app.analysis.figures import render
from app.analysis.records import StudyRecords

Data = dict[str, Any]


class AnalysisError(ValueError):
    """An analysis that cannot be run on these inputs; the message says why."""


class UnknownAnalysis(AnalysisError):
    """No analysis of that name for this study's layer."""


class NotAvailable(AnalysisError):
    """The analysis exists but has nothing to show yet (or needs a second study)."""


@dataclass(frozen=True)
class Inputs:
    """A study's records, optionally an exo study's (for a VR study) and the sim layer's result."""

    records: StudyRecords
    exo: StudyRecords | None = None
    screening: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.exo is None:
            return
        for records, layer in ((self.records, "vr"), (self.exo, "exo")):
            if records.study.layer != layer:
                raise AnalysisError(
                    f"a second study pairs a vr study with an exo study; study {records.study.name!r} is"
                    f" {records.study.layer}, expected {layer}"
                )


def _name(records: StudyRecords) -> str:
    return f"study {records.study.name!r}"


def _unless(present: bool, reason: str) -> str | None:
    return None if present else reason


def _needs_exo(i: Inputs) -> str | None:
    if i.exo is None:
        return "needs an exo study to compare with (exo_study)"
    return _unless(bool(i.exo.points), f"{_name(i.exo)} has no finished task yet")


# What an analysis needs -> why it cannot run without it (None when present).
_NEEDS: dict[str, Callable[[Inputs], str | None]] = {
    "points": lambda i: _unless(bool(i.records.points), f"{_name(i.records)} has no finished task yet"),
    "scored_trials": lambda i: _unless(
        bool(i.records.scored_trials()), f"{_name(i.records)} has no scored trial yet"
    ),
    "comparisons": lambda i: _unless(
        bool(i.records.shown_comparisons()), f"{_name(i.records)} has no answered comparison yet"
    ),
    "normalized": lambda i: _unless(
        bool(i.records.normalized),
        f"{_name(i.records)} has no finished session yet (normalized scores come at a session's end)",
    ),
    "exo": _needs_exo,
    "screening": lambda i: _unless(bool(i.screening), "no screening result (run `neckstudy screen`)"),
}


def _agreement(i: Inputs) -> Data:
    assert i.exo is not None  # the "exo" need is checked first
    return agreement.agreement(i.records, i.exo)


@dataclass(frozen=True)
class Analysis:
    """One analysis: its name in URLs and file names, the layers it applies to and its three views."""

    name: str
    title: str
    layers: tuple[str, ...]
    needs: tuple[str, ...]
    compute: Callable[[Inputs], Data]
    table: Callable[[Data], list[dict[str, Any]]]
    plot: Callable[[Data], Figure]

    def missing(self, inputs: Inputs) -> str | None:
        """Why the analysis cannot run on `inputs` yet, or None."""
        return next((reason for need in self.needs if (reason := _NEEDS[need](inputs))), None)


ANALYSES: dict[str, Analysis] = {
    a.name: a
    for a in (
        Analysis(
            "points",
            "Points per controller per task",
            ("vr", "exo"),
            ("points",),
            lambda i: points.points_table(i.records),
            points.points_rows,
            points.plot_points,
        ),
        Analysis(
            "exo_table",
            "Exo table: trials in presentation order, shaded by normalized score",
            ("exo",),
            ("scored_trials",),
            lambda i: exo_table.exo_table(i.records),
            exo_table.exo_table_rows,
            exo_table.plot_exo_table,
        ),
        Analysis(
            "preferences",
            "Preference distribution per participant and on average",
            ("vr", "exo"),
            ("points",),
            lambda i: preferences.preference_distribution(i.records, i.exo),
            preferences.preference_rows,
            preferences.plot_preferences,
        ),
        Analysis(
            "agreement",
            "Participants whose VR and exo preferences agree",
            ("vr",),
            ("points", "exo"),
            _agreement,
            agreement.agreement_rows,
            agreement.plot_agreement,
        ),
        Analysis(
            "normalized_scores",
            "Normalized scores per controller (mean, population SD)",
            ("vr", "exo"),
            ("normalized",),
            lambda i: normalized.normalized_scores(i.records),
            normalized.normalized_rows,
            normalized.plot_normalized,
        ),
        Analysis(
            "strengths",
            "Bradley-Terry preference strengths with bootstrap intervals",
            ("vr", "exo"),
            ("comparisons",),
            lambda i: bt.strengths(i.records),
            bt.strength_rows,
            bt.plot_strengths,
        ),
        Analysis(
            "order_effects",
            "Order effects: first vs second presentation",
            ("vr", "exo"),
            ("comparisons",),
            lambda i: order_effects.order_effects(i.records),
            order_effects.order_rows,
            order_effects.plot_order_effects,
        ),
        Analysis(
            "screening",
            "Sim layer: screening result",
            ("vr", "exo"),
            ("screening",),
            lambda i: screening.screening_table(i.screening or {}),
            screening.screening_rows,
            screening.plot_screening,
        ),
    )
}


def analyses_for(layer: str) -> list[Analysis]:
    """The analyses that apply to a study of `layer`, in catalog order."""
    return [a for a in ANALYSES.values() if layer in a.layers]


def get(name: str, inputs: Inputs) -> Analysis:
    """The analysis called `name` for the inputs' study.

    Raises:
        UnknownAnalysis: naming the analyses there are for that layer.
    """
    layer = inputs.records.study.layer
    analysis = ANALYSES.get(name)
    if analysis is None or layer not in analysis.layers:
        known = [a.name for a in analyses_for(layer)]
        raise UnknownAnalysis(f"no analysis {name!r} for a {layer} study; analyses: {known}")
    return analysis


def run(analysis: Analysis, inputs: Inputs) -> Data:
    """The analysis' data.

    Raises:
        NotAvailable: with the reason, when the inputs do not have what it needs yet.
    """
    reason = analysis.missing(inputs)
    if reason is not None:
        raise NotAvailable(f"{analysis.name}: {reason}")
    return analysis.compute(inputs)


def figure(analysis: Analysis, data: Data, fmt: str) -> bytes:
    """The analysis' figure of `data` as PNG or SVG bytes."""
    return render(analysis.plot(data), fmt)
