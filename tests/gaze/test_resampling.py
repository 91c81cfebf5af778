"""Row selection and fixed-rate resampling on hand-made trials."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.gaze.resample import (
    downsample,
    head_change_mask,
    head_rows,
    previous_index,
    resample_fixed_rate,
    take_rows,
    targets_at,
)
from app.gaze.trial import Targets, Trial


def _trial(t_ms: list[float], heads: list[int]) -> Trial:
    n = len(t_ms)
    eye = np.tile([0.0, 0.0, 1.0], (n, 1))
    eye[:, 0] = np.arange(n) / 100  # a row id readable from the data
    head = np.array([[h / 10, 0.0, 1.0] for h in heads])
    valid = np.arange(n) % 2 == 0
    return Trial("p", "linear_pursuit", 0, np.array(t_ms, dtype=float), eye, eye.copy(), head, valid, ~valid)


def test_head_change_mask_and_rows() -> None:
    trial = _trial([0, 8, 17, 25, 33, 42], [0, 0, 1, 1, 2, 3])
    assert head_change_mask(trial.head).tolist() == [False, False, True, False, True, True]
    assert head_rows(trial).t_ms.tolist() == [17, 33, 42]
    assert head_rows(trial).valid_left.tolist() == [True, True, False]


def test_downsample_and_take_rows() -> None:
    trial = _trial([0, 8, 17, 25, 33, 42, 50], [0] * 7)
    assert downsample(trial, 3).t_ms.tolist() == [0, 25, 50]
    assert downsample(trial, 3, offset=1).t_ms.tolist() == [8, 33]
    assert downsample(trial, 1) is trial
    with pytest.raises(ValueError):
        downsample(trial, 2, offset=2)
    picked = take_rows(trial, np.array([1, 4]))
    assert picked.t_ms.tolist() == [8, 33] and picked.eye_left[:, 0].tolist() == [0.01, 0.04]


def test_resample_fixed_rate_is_nearest_previous() -> None:
    trial = _trial([0, 8, 17, 25, 33, 42], [0, 1, 2, 3, 4, 5])
    out = resample_fixed_rate(trial, hz=100.0)  # clock 0, 10, 20, 30, 40
    assert_allclose(out.t_ms, [0, 10, 20, 30, 40])
    assert_allclose(out.eye_left[:, 0], [0.0, 0.01, 0.02, 0.03, 0.04])
    assert out.valid_left.tolist() == [True, False, True, False, True]
    late = resample_fixed_rate(trial, hz=50.0, start_ms=-15.0, end_ms=45.0)  # before the start: row 0
    assert_allclose(late.t_ms, [-15, 5, 25, 45])
    assert_allclose(late.eye_left[:, 0], [0.0, 0.0, 0.03, 0.05])
    n90 = len(resample_fixed_rate(_trial(list(np.arange(0, 1001, 8.0)), [0] * 126), hz=90.0))
    assert n90 == 91  # 0, 11.1, ..., 1000 ms: both ends of the data's span are on the clock
    with pytest.raises(ValueError):
        resample_fixed_rate(trial, hz=0)


def test_targets_at_and_previous_index() -> None:
    targets = Targets(
        t_ms=np.array([0.0, 11.0, 22.0]), positions=np.arange(9.0).reshape(3, 1, 3), names=("object1",)
    )
    pos = targets_at(targets, np.array([-5.0, 0.0, 10.9, 11.0, 30.0]))
    assert pos[:, 0, 0].tolist() == [0.0, 0.0, 0.0, 3.0, 6.0]
    assert previous_index(targets.t_ms, np.array([22.0, 21.9])).tolist() == [2, 1]
