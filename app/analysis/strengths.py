"""Preference strengths: a Bradley–Terry model of every comparison shown, with bootstrap intervals.

P(i preferred to j) = 1 / (1 + exp(θj − θi)), fitted by maximum likelihood (choix's iterative Luce
spectral ranking on the win matrix) with a small regularisation so that a controller preferred every
time still gets a finite strength. A "no preference" answer is half a win each way. Strengths are on
the log scale, centred to mean 0 over the pool. The intervals resample participants (not comparisons:
one participant's answers are not independent), from a fixed seed, so they are reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import choix
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from app.analysis.figures import controller_color, new_figure
from app.analysis.preferences import GROUP_TITLES
from app.analysis.records import ComparisonRow, StudyRecords

ALPHA = 0.01  # regularisation: pseudo-comparisons between every pair, against infinite strengths
RESAMPLES = 1000
SEED = 0
LEVEL = 0.95
_MAX_ITER = 10_000  # near-separable data converge slowly under a small alpha


def win_matrix(comparisons: Sequence[ComparisonRow], controllers: Sequence[str]) -> np.ndarray:
    """W[i, j] = times controller i was preferred to j; a no-preference answer adds 0.5 both ways."""
    index = {c: i for i, c in enumerate(controllers)}
    wins = np.zeros((len(controllers), len(controllers)))
    for c in comparisons:
        first, second = index[c["first"]], index[c["second"]]
        if c["answer"] == "none":
            wins[first, second] += 0.5
            wins[second, first] += 0.5
        elif c["answer"] == "first":
            wins[first, second] += 1.0
        elif c["answer"] == "second":
            wins[second, first] += 1.0
    return wins


def bradley_terry(wins: np.ndarray, alpha: float = ALPHA) -> np.ndarray:
    """Centred log-strengths θ from a win matrix, by choix's iterative Luce spectral ranking."""
    assert wins.ndim == 2 and wins.shape[0] == wins.shape[1], wins.shape
    return np.asarray(choix.ilsr_pairwise_dense(wins, alpha=alpha, max_iter=_MAX_ITER))


def bradley_terry_batch(wins: np.ndarray, alpha: float, start: np.ndarray, tol: float = 1e-8) -> np.ndarray:
    """`bradley_terry` of many win matrices at once (B, n, n) -> (B, n), from `start` (n,).

    The same fixed-point iteration as choix's `ilsr_pairwise_dense` (I-LSR, Maystre & Grossglauser,
    NeurIPS 2015: θ = log of the stationary distribution of a Markov chain whose rate i -> j is
    alpha + W[j, i] / (w_i + w_j), weights w summing to n), vectorised over the bootstrap's resamples:
    one choix fit costs a millisecond or more of Python overhead, so a thousand resamples per task group
    took seconds per request (measured 3-5 s for a 6-participant VR study); this takes about 0.1 s.
    """
    assert wins.ndim == 3 and wins.shape[1] == wins.shape[2] == start.shape[0], (wins.shape, start.shape)
    count, n = wins.shape[0], wins.shape[1]
    theta = np.tile(start, (count, 1))
    rows = np.arange(n)
    for _ in range(_MAX_ITER):
        w = np.exp(theta)
        w *= n / w.sum(axis=1, keepdims=True)  # (B, n), summing to n as choix scales them against alpha
        rates = alpha + np.transpose(wins, (0, 2, 1)) / (w[:, :, None] + w[:, None, :])  # (B, n, n)
        rates[:, rows, rows] = 0.0
        rates[:, rows, rows] = -rates.sum(axis=2)  # the chain's generator Q: rows sum to 0
        # Stationary distribution: pi Q = 0 with one equation swapped for sum(pi) = 1.
        system = np.transpose(rates, (0, 2, 1)).copy()
        system[:, -1, :] = 1.0
        rhs = np.zeros((count, n))
        rhs[:, -1] = 1.0
        pi = np.linalg.solve(system, rhs[:, :, None])[:, :, 0]
        new = np.log(pi)
        new -= new.mean(axis=1, keepdims=True)
        done = np.abs(new - theta).sum(axis=1).max() < tol
        theta = new
        if done:
            return theta
    raise RuntimeError(f"Bradley-Terry bootstrap did not converge in {_MAX_ITER} iterations")


def _scope(
    records: StudyRecords, tasks: Sequence[str], resamples: int, seed: int, level: float, alpha: float
) -> dict[str, Any] | None:
    shown = records.shown_comparisons(tasks)
    if not shown:
        return None
    controllers = list(records.study.controllers)
    people = list(dict.fromkeys(c["participant"] for c in shown))
    per_person = np.stack(
        [win_matrix([c for c in shown if c["participant"] == p], controllers) for p in people]
    )
    wins = per_person.sum(axis=0)
    theta = bradley_terry(wins, alpha)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(people), (resamples, len(people)))
    counts = np.stack([np.bincount(row, minlength=len(people)) for row in picks])  # (B, participants)
    draws = bradley_terry_batch(np.tensordot(counts, per_person, axes=1), alpha, start=theta)
    low, high = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2], axis=0)
    appeared = {c: 0 for c in controllers}
    for c in shown:
        appeared[c["first"]] += 1
        appeared[c["second"]] += 1
    return {
        "tasks": list(tasks),
        "comparisons": len(shown),
        "participants": len(people),
        "controllers": {
            c: {
                "strength": float(theta[i]),
                "ci_low": float(low[i]),
                "ci_high": float(high[i]),
                "wins": float(wins[i].sum()),
                "shown": appeared[c],
            }
            for i, c in enumerate(controllers)
        },
    }


def strengths(
    records: StudyRecords,
    *,
    resamples: int = RESAMPLES,
    seed: int = SEED,
    level: float = LEVEL,
    alpha: float = ALPHA,
) -> dict[str, Any]:
    """Bradley–Terry strengths per task group (pursuit, search, all VR tasks; or the exo task).

    Args:
        records: the study.
        resamples: bootstrap resamples of participants.
        seed: the bootstrap's seed.
        level: the intervals' coverage (percentile intervals).
        alpha: choix's regularisation.

    Returns:
        {"model", "alpha", "bootstrap": {"resamples", "seed", "level"}, "scopes": {group: {"tasks",
        "comparisons", "participants", "controllers": {controller: {"strength", "ci_low", "ci_high",
        "wins" (halves for no preference), "shown"}}}}} (groups without answers left out).
    """
    scopes = {}
    for name, tasks in records.task_groups().items():
        scope = _scope(records, tasks, resamples, seed, level, alpha)
        if scope is not None:
            scopes[name] = scope
    return {
        "model": "Bradley-Terry, log-strengths centred to mean 0; no preference = half a win each way",
        "alpha": alpha,
        "bootstrap": {
            "resamples": resamples,
            "seed": seed,
            "level": level,
            "unit": "participant",
            "interval": "percentile",  # with few participants it need not contain the estimate
        },
        "scopes": scopes,
    }


def strength_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        {"group": name, "controller": c, **values}
        for name, scope in data["scopes"].items()
        for c, values in scope["controllers"].items()
    ]


def plot_strengths(data: dict[str, Any]) -> Figure:
    """Strength (marker) and interval (line) per controller, one marker per task group."""
    scopes = data["scopes"]
    controllers = list(next(iter(scopes.values()))["controllers"]) if scopes else []
    fig = new_figure(1.2 * max(len(controllers), 1) + 3.4, 4.0)
    ax = fig.add_subplot()
    markers = "os^Dv"
    step = 0.7 / max(len(scopes), 1)
    handles = []
    for k, (name, scope) in enumerate(scopes.items()):
        offset = (k - (len(scopes) - 1) / 2) * step
        for i, c in enumerate(controllers):
            v = scope["controllers"][c]
            # The interval as a line of its own: with few participants a percentile interval need
            # not contain the estimate, which error bars (offsets from it) cannot draw.
            ax.vlines(i + offset, v["ci_low"], v["ci_high"], color=controller_color(c), lw=1.5)
            ax.plot(i + offset, v["strength"], markers[k % len(markers)], color=controller_color(c))
        label = f"{GROUP_TITLES.get(name, name)} (n={scope['participants']})"
        handles.append(Line2D([], [], color="grey", marker=markers[k % len(markers)], ls="none", label=label))
    ax.axhline(0.0, color="grey", lw=0.8, ls="--")
    ax.set_xticks(range(len(controllers)), controllers)
    ax.set_ylabel("Bradley–Terry log-strength")
    level = round(100 * data["bootstrap"]["level"])
    ax.set_title(
        f"Preference strengths, {level}% bootstrap intervals ({data['bootstrap']['resamples']} resamples)"
    )
    if scopes:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    return fig
