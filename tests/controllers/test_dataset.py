"""Sequences from trials (targets, shifts, padding) and the participant-level split."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.controllers.dataset import make_sequences, split_participants, split_sizes, step_targets
from app.gaze.trial import Trial
from app.geometry import direction_from_pitch_yaw


def make_trial(n: int, participant: str = "p", task: str = "linear_pursuit") -> Trial:
    """A trial whose head turns 0.01 rad in pitch and -0.02 rad in yaw per row; eye 1 blinks on row 2."""
    head = direction_from_pitch_yaw(np.stack([0.01 * np.arange(n), -0.02 * np.arange(n)], axis=1))
    eye = np.tile(direction_from_pitch_yaw(np.array([0.1, 0.0])), (n, 1))
    left = eye.copy()
    valid = np.ones(n, dtype=bool)
    if n > 3:
        left[2] = 0.0
        valid[2] = False
    return Trial(participant, task, 0, np.arange(n) * 11.0, left, eye, head, valid, np.ones(n, dtype=bool))


def test_step_targets_are_wrapped_pitch_yaw_differences() -> None:
    head = direction_from_pitch_yaw(np.array([[0.0, 0.0], [0.1, -0.2]]))
    assert_allclose(step_targets(head), [[0.1, -0.2]], atol=1e-12)
    behind = np.array([[0.01, 0.0, -1.0], [-0.01, 0.0, -1.0]])  # yaw crosses +pi -> -pi
    assert abs(step_targets(behind)[0, 1]) < 0.03


def test_sequences_at_45_hz_hold_both_shifts_padded_and_masked() -> None:
    seqs = make_sequences([make_trial(11), make_trial(6, "q")], rate_divisor=2)
    assert len(seqs) == 4
    assert seqs.shifts == (0, 1, 0, 1)
    assert seqs.lengths.tolist() == [5, 4, 2, 2]  # rows 0,2,..,10 -> 6 rows -> 5 steps; ...
    assert seqs.obs.shape == (4, 5, 9)
    assert_allclose(seqs.targets[0, :5], [[0.02, -0.04]] * 5, atol=1e-6)
    assert not seqs.mask[2, 2:].any() and not seqs.obs[2, 2:].any()
    # The blink on row 2 (shift 0, step 1) is repaired: the left eye is a unit vector again.
    assert math.isclose(float(np.linalg.norm(seqs.obs[0, 1, :3])), 1.0, rel_tol=1e-6)


def test_paper_split_of_25_is_18_train_7_test() -> None:
    ids = [str(i) for i in range(1, 26)]
    split = split_participants(ids, seed=0)
    assert (len(split.train), len(split.val), len(split.test)) == (15, 3, 7)
    assert len(split.train) + len(split.val) == 18
    assert sorted(split.train + split.val + split.test) == sorted(ids)
    assert split_participants(ids, seed=0) == split
    assert split_participants(ids, seed=1) != split


@pytest.mark.parametrize("n", [3, 4, 5, 8, 12])
def test_small_groups_keep_one_participant_in_validation_and_test(n: int) -> None:
    n_val, n_test = split_sizes(n)
    assert n_val >= 1 and n_test >= 1 and n - n_val - n_test >= 1


def test_split_per_group_and_pins() -> None:
    real = ["2", "31", "115", "116", "Narayani"]
    synth = [f"synth{i:03d}" for i in range(6)]
    groups = {p: "real" for p in real} | {p: "synthetic" for p in synth}
    split = split_participants(real + synth, seed=0, groups=groups, val=["2"], test=["Narayani"])
    assert split.val[0] == "2" and "Narayani" in split.test
    assert [p for p in split.test if p in real] == ["Narayani"]  # the pinned group draws no more
    assert any(p.startswith("synth") for p in split.test)
    assert any(p.startswith("synth") for p in split.val)
    assert "31" in split.train
    with pytest.raises(ValueError, match="not in the data"):
        split_participants(real, seed=0, test=["nobody"])
    with pytest.raises(ValueError, match="no participant for training"):
        split_participants(["a", "b"], seed=0, val=["a"], test=["b"])
