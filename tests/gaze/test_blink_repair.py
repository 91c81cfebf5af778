"""Blink repair and linear gap filling against hand-computed gaps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.gaze.blinks import fill_gaps_linear, is_open, repair_blinks, repair_vectors
from app.gaze.raw import load_raw_trial
from app.gaze.trial import Trial

A = np.array([1.0, 0.0, 0.0])
B = np.array([0.0, 1.0, 0.0])
C = np.array([0.0, 0.0, 1.0])
Z = np.zeros(3)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def test_is_open() -> None:
    v = np.array([A, Z, [0.0, 0.0, -0.0], [np.nan, 0, 1]])
    assert is_open(v).tolist() == [True, False, False, False]


def test_middle_gap_is_nlerp() -> None:
    # Rows: A, gap of 3, B. The i-th missing row is A + i (B - A) / 4, normalized.
    v = np.array([A, Z, Z, Z, B])
    valid = is_open(v)
    out, mask = repair_vectors(v, valid)
    assert mask.tolist() == [False, True, True, True, False]
    for i in (1, 2, 3):
        assert_allclose(out[i], _unit(A + i * (B - A) / 4))
    assert_allclose(out[2], [np.sqrt(0.5), np.sqrt(0.5), 0.0])
    assert out[0] is not v[0] and np.array_equal(out[[0, 4]], v[[0, 4]])


def test_start_and_end_gaps_hold_the_nearest_valid_vector() -> None:
    v = np.array([Z, Z, A, Z, C, Z, Z])
    out, mask = repair_vectors(v, is_open(v))
    assert mask.tolist() == [True, True, False, True, False, True, True]
    assert_allclose(out[:2], [A, A])
    assert_allclose(out[3], _unit(A + (C - A) / 2))
    assert_allclose(out[5:], [C, C])


def test_all_invalid_and_all_valid() -> None:
    v = np.zeros((4, 3))
    out, mask = repair_vectors(v, np.zeros(4, dtype=bool))
    assert np.all(out == 0) and not mask.any()
    w = np.array([A, B, C])
    out, mask = repair_vectors(w, np.ones(3, dtype=bool))
    assert np.array_equal(out, w) and not mask.any()
    with pytest.raises(AssertionError):
        repair_vectors(w, np.ones(2, dtype=bool))


def test_fill_gaps_linear_is_not_normalized() -> None:
    p = np.array([[0.0, 0, 0], [np.nan] * 3, [np.nan] * 3, [3.0, 6, 9], [5.0, 5, 5], [np.nan] * 3])
    keep = ~np.isnan(p[:, 0])
    out = fill_gaps_linear(p, keep)
    assert_allclose(out, [[0, 0, 0], [1, 2, 3], [2, 4, 6], [3, 6, 9], [5, 5, 5], [5, 5, 5]])
    assert np.isnan(fill_gaps_linear(p, np.zeros(6, dtype=bool))[1]).all()  # nothing to fill from
    two_d = fill_gaps_linear(np.array([[1.0], [0.0], [3.0]]), np.array([True, False, True]))
    assert_allclose(two_d, [[1.0], [2.0], [3.0]])


def test_repair_blinks_per_eye() -> None:
    left = np.array([A, Z, B, B])
    right = np.array([Z, C, C, Z])
    trial = Trial(
        "p", "arc_pursuit", 1, np.arange(4.0), left, right, np.tile(C, (4, 1)), is_open(left), is_open(right)
    )
    repaired, mask = repair_blinks(trial)
    assert mask.tolist() == [[False, True], [True, False], [False, False], [False, True]]
    assert_allclose(repaired.eye_left[1], _unit(A + B))
    assert_allclose(repaired.eye_right, [C, C, C, C])
    assert np.array_equal(repaired.valid_left, trial.valid_left)  # masks still say what was measured
    never = Trial(
        "p",
        "arc_pursuit",
        1,
        np.arange(4.0),
        left,
        np.zeros((4, 3)),
        trial.head,
        trial.valid_left,
        np.zeros(4, bool),
    )
    repaired, mask = repair_blinks(never)
    assert np.all(repaired.eye_right == 0) and not mask[:, 1].any()


def test_repair_on_real_trial(recordings_dir: Path) -> None:
    trial = load_raw_trial(recordings_dir / "Users" / "UserNarayani_SmoothArc_1.txt")
    repaired, mask = repair_blinks(trial)
    assert mask[:, 0].sum() == (~trial.valid_left).sum() == 783
    for v in (repaired.eye_left, repaired.eye_right):
        assert_allclose(np.linalg.norm(v, axis=1), 1.0)
    assert np.array_equal(repaired.eye_left[trial.valid_left], trial.eye_left[trial.valid_left])
