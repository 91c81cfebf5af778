"""The funnel's layers from a screening result and study records."""

from __future__ import annotations

from app.analysis.funnel import sim_layer, study_layer


def test_sim_layer_maps_study_names_to_screened_variants() -> None:
    screening = {
        "controllers": {
            "mlp-h16_16": {"status": "passed", "reason": "ok"},
            "mlp": {"status": "rejected", "reason": "median 15.1° > 15°"},
            "quadrant": {"status": "rejected", "reason": "median 21.7° > 15°"},
        }
    }
    layer = sim_layer(screening, {"mlp": "mlp-h16_16", "quadrant": "quadrant", "lstm": "lstm-h2"})
    assert layer["mlp"] == {"status": "passed", "reason": "ok", "variant": "mlp-h16_16"}
    assert layer["quadrant"]["status"] == "rejected"
    assert layer["lstm"] == {"status": "candidate", "reason": "not screened", "variant": "lstm-h2"}
    assert sim_layer(None, {"vector": "vector"})["vector"]["status"] == "candidate"


def test_study_layer_sums_points_and_counts_preferences() -> None:
    points = [
        {"task": "a", "controller": "x", "points": 0.5},
        {"task": "a", "controller": "y", "points": 0.5},
        {"task": "b", "controller": "x", "points": 1.0},
        {"task": "b", "controller": "y", "points": 0.0},
    ]
    comparisons = [
        {"first": "x", "second": "y", "answer": "first", "preferred": "x", "voided": False},
        {"first": "y", "second": "x", "answer": "none", "preferred": None, "voided": False},
        {"first": "y", "second": "x", "answer": "second", "preferred": "x", "voided": True},
    ]
    layer = study_layer(points, comparisons)
    assert layer["x"]["points"] == 1.5 and layer["y"]["points"] == 0.5
    assert layer["x"]["preferences"] == {"shown": 2, "preferred": 1, "not_preferred": 0, "no_preference": 1}
    assert layer["x"]["reason"] == "1.5 points over 2 comparisons"
