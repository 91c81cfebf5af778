"""Small fixed studies, written out row by row as the exports give them, for hand-computed results.

VR study `vr-small` (quadrant, vector, mlp; the four VR tasks), points only:
    P1  linear: mlp 1 · arc: vector 1 · rapid_search: mlp 1 · avoidance: mlp ½, quadrant ½ (a tie)
    P2  linear: ⅓ each (two no-preference answers) · arc: mlp 1 · rapid_search: vector 1 ·
        avoidance: not finished (a missing task)
    P3  linear: vector 1 · arc: vector 1 · the search tasks never started
Exo study `exo-small` (quadrant, vector, mlp; the symbol wall, scores out of 24):
    P1  c0 quadrant(3) vs vector(4): second; c1 vector(8; its first try was aborted) vs mlp(6):
        second -> mlp wins. Averaged (q, v, m) = (3, 6, 6), L2-normalized (1/3, 2/3, 2/3).
    P2  c0 mlp(4) vs quadrant(2): none (mlp drawn); an answered c1 mlp(5) vs vector(9) withdrawn by
        an undo (voided, with its trials); the live c1 vector(3) vs mlp(8): first -> vector wins.
        Averaged (2, 3, 6), normalized (2/7, 3/7, 6/7).
    P3  c0 quadrant(4) vs mlp(6): none; c1 mlp(8) vs vector(4): none -> all three tied, ⅓ each.
        Averaged (4, 4, 7), normalized (4/9, 4/9, 7/9).
    P5  c0 quadrant(7) vs mlp(3): first; c1 vector(11) vs quadrant (aborted, never rerun): unfinished.
P1, P2 and P3 took part in both studies (matched by code); P5 only in the exo study.
"""

from __future__ import annotations

from typing import Any

from app.analysis.records import StudyRecords

CONTROLLERS = ["quadrant", "vector", "mlp"]
VR_TASKS = ["linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance"]
WALL = "symbol_wall"
Row = dict[str, Any]


def point(participant: str, task: str, **points: float) -> list[Row]:
    """A finished task's rows: every controller, zeros included (as the knockout stores them)."""
    return [
        {
            "participant": participant,
            "session_id": 1,
            "task": task,
            "controller": c,
            "points": points.get(c, 0.0),
        }
        for c in CONTROLLERS
    ]


def comparison(
    participant: str, index: int, first: str, second: str, answer: str | None, **extra: Any
) -> Row:
    preferred = {"first": first, "second": second}.get(answer or "")
    winner = extra.pop("winner", preferred)
    return {
        "participant": participant,
        "session_id": 1,
        "task": extra.pop("task", WALL),
        "comparison_index": index,
        "incumbent": first,
        "challenger": second,
        "first": first,
        "second": second,
        "first_label": "A",
        "second_label": "B",
        "answer": answer,
        "preferred": preferred,
        "winner": winner,
        "drawn": answer == "none",
        "answered_at": "2026-01-01T10:00:00+00:00" if answer else None,
        "voided": extra.pop("voided", False),
    }


def trial(
    participant: str,
    sequence: int,
    index: int,
    presentation: int,
    controller: str,
    score: float | None,
    **extra: Any,
) -> Row:
    status = extra.pop("status", "finished" if score is not None else "pending")
    return {
        "participant": participant,
        "session_id": 1,
        "task": WALL,
        "block": 0,
        "trial_id": 100 * sequence + presentation,
        "sequence": sequence,
        "kind": "comparison",
        "comparison_index": index,
        "presentation": presentation,
        "repeat": 0,
        "controller": controller,
        "label": "A",
        "duration_s": 90.0,
        "status": status,
        "score": score,
        "max_score": 24.0 if score is not None else None,
        "fraction": score / 24.0 if score is not None else None,
        "started_at": None,
        "finished_at": None,
        "abort_reason": "brace slipped" if status == "aborted" else None,
        "voided": extra.pop("voided", False),
        "recording_path": None,
    }


def familiarization(participant: str) -> Row:
    return trial(participant, 0, 0, 0, "quadrant", None, status="finished") | {
        "kind": "familiarization",
        "comparison_index": None,
        "presentation": None,
        "controller": None,
    }


def normalized(participant: str, mean: dict[str, float], trials: dict[str, int], scale: float) -> list[Row]:
    return [
        {
            "participant": participant,
            "session_id": 1,
            "task": WALL,
            "controller": c,
            "trials": trials[c],
            "mean_score": mean[c] / 24.0,
            "normalized": mean[c] / scale,
            "method": "l2",
        }
        for c in CONTROLLERS
    ]


def vr_payload() -> dict[str, Any]:
    lp, ap, rs, rsa = VR_TASKS
    third = 1 / 3
    points = [
        *point("P1", lp, mlp=1.0),
        *point("P1", ap, vector=1.0),
        *point("P1", rs, mlp=1.0),
        *point("P1", rsa, mlp=0.5, quadrant=0.5),
        *point("P2", lp, quadrant=third, vector=third, mlp=third),
        *point("P2", ap, mlp=1.0),
        *point("P2", rs, vector=1.0),
        *point("P3", lp, vector=1.0),
        *point("P3", ap, vector=1.0),
    ]
    study = {"id": 1, "name": "vr-small", "layer": "vr", "controllers": CONTROLLERS, "tasks": VR_TASKS}
    return {"study": study, "points": points}


def exo_payload() -> dict[str, Any]:
    trials = [
        familiarization("P1"),
        trial("P1", 1, 0, 1, "quadrant", 3),
        trial("P1", 2, 0, 2, "vector", 4),
        trial("P1", 3, 1, 1, "vector", None, status="aborted"),
        trial("P1", 3, 1, 1, "vector", 8),  # the aborted trial's replacement
        trial("P1", 4, 1, 2, "mlp", 6),
        familiarization("P2"),
        trial("P2", 1, 0, 1, "mlp", 4),
        trial("P2", 2, 0, 2, "quadrant", 2),
        trial("P2", 3, 1, 1, "mlp", 5, voided=True),
        trial("P2", 4, 1, 2, "vector", 9, voided=True),
        trial("P2", 5, 1, 1, "vector", 3),
        trial("P2", 6, 1, 2, "mlp", 8),
        trial("P3", 1, 0, 1, "quadrant", 4),
        trial("P3", 2, 0, 2, "mlp", 6),
        trial("P3", 3, 1, 1, "mlp", 8),
        trial("P3", 4, 1, 2, "vector", 4),
        trial("P5", 1, 0, 1, "quadrant", 7),
        trial("P5", 2, 0, 2, "mlp", 3),
        trial("P5", 3, 1, 1, "vector", 11),
        trial("P5", 4, 1, 2, "quadrant", None, status="aborted"),
    ]
    comparisons = [
        comparison("P1", 0, "quadrant", "vector", "second"),
        comparison("P1", 1, "vector", "mlp", "second"),
        comparison("P2", 0, "mlp", "quadrant", "none", winner="mlp"),
        comparison("P2", 1, "mlp", "vector", "first", voided=True),
        comparison("P2", 1, "vector", "mlp", "first"),
        comparison("P3", 0, "quadrant", "mlp", "none", winner="mlp"),
        comparison("P3", 1, "mlp", "vector", "none", winner="vector"),
        comparison("P5", 0, "quadrant", "mlp", "first"),
        comparison("P5", 1, "vector", "quadrant", None),
    ]
    third = 1 / 3
    points = [
        *point("P1", WALL, mlp=1.0),
        *point("P2", WALL, vector=1.0),
        *point("P3", WALL, quadrant=third, vector=third, mlp=third),
    ]
    norms = [
        *normalized("P1", {"quadrant": 3, "vector": 6, "mlp": 6}, {"quadrant": 1, "vector": 2, "mlp": 1}, 9),
        *normalized("P2", {"quadrant": 2, "vector": 3, "mlp": 6}, {"quadrant": 1, "vector": 1, "mlp": 2}, 7),
        *normalized("P3", {"quadrant": 4, "vector": 4, "mlp": 7}, {"quadrant": 1, "vector": 1, "mlp": 2}, 9),
    ]
    study = {"id": 2, "name": "exo-small", "layer": "exo", "controllers": CONTROLLERS, "tasks": [WALL]}
    return {
        "study": study,
        "trials": trials,
        "comparisons": comparisons,
        "points": points,
        "normalized_scores": norms,
    }


def vr_records() -> StudyRecords:
    return StudyRecords.from_export(vr_payload())


def exo_records() -> StudyRecords:
    return StudyRecords.from_export(exo_payload())
