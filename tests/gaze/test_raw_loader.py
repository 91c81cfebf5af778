"""The DC loader on the real recordings: every file loads, counts match spec section E, frames are right."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from app.gaze.raw import (
    RecordingError,
    find_objects_file,
    load_raw_trial,
    load_targets,
    parse_trial_name,
    read_table,
    read_user_table,
)
from app.gaze.resample import targets_at
from app.gaze.trial import TASKS
from app.geometry import normalize, pitch_yaw

# Spec section E, rows per trial (header excluded).
ROWS = {
    ("Narayani", "SmoothLinear"): (5399, 5399, 5400),
    ("Narayani", "SmoothArc"): (5400, 5399, 5399),
    ("Narayani", "RapidMovement"): (5400, 5400, 5399),
    ("Narayani", "RapidAvoid"): (5400, 5399, 5400),
    ("31", "SmoothLinear"): (10801, 10801, 10801),
    ("31", "SmoothArc"): (10801, 10801, 10801),
    ("31", "RapidMovement"): (10801, 10801, 10800),
    ("31", "RapidAvoid"): (10801, 10800, 10801),
}


def _user(recordings_dir: Path, name: str) -> Path:
    return recordings_dir / "Users" / name


def _naive_rows(path: Path) -> list[list[str]]:
    """An independent reading of a file: csv module, header lines and trailing empty cells dropped."""
    with open(path, newline="") as f:
        return [[c for c in row if c != ""] for row in csv.reader(f) if row and not row[0][:1].isalpha()]


@pytest.mark.parametrize(("participant", "task"), sorted(ROWS))
def test_row_counts_match_spec_table(recordings_dir: Path, participant: str, task: str) -> None:
    for index, expected in enumerate(ROWS[participant, task]):
        trial = load_raw_trial(_user(recordings_dir, f"User{participant}_{task}_{index}.txt"))
        assert len(trial) == expected
        assert trial.participant == participant and trial.index == index


def test_every_file_loads(recordings_dir: Path) -> None:
    users = sorted((recordings_dir / "Users").glob("*.txt")) + sorted(
        (recordings_dir / "Preprocessed").glob("*.txt")
    )
    objects = sorted((recordings_dir / "Objects").glob("*.txt"))
    assert len(users) == 47 and len(objects) == 59
    for path in users:
        table = read_user_table(path)
        assert table.shape == (len(_naive_rows(path)), 12)
        if "_None_" in path.name:
            assert 1 <= len(table) <= 4  # headerless stray rows (spec B.1)
            with pytest.raises(RecordingError, match="None"):
                load_raw_trial(path)
            continue
        trial = load_raw_trial(path)
        assert trial.task in TASKS and trial.source == path
        for v, ok in ((trial.eye_left, trial.valid_left), (trial.eye_right, trial.valid_right)):
            assert np.allclose(np.linalg.norm(v[ok], axis=1), 1.0)
            assert np.all(v[~ok] == 0)
        assert np.allclose(np.linalg.norm(trial.head, axis=1), 1.0)
        assert np.all(np.diff(trial.t_ms) >= 0)
    for path in objects:
        targets = load_targets(path, parse_trial_name(path)[1])
        assert len(targets.t_ms) == len(_naive_rows(path))


def test_preprocessed_files_have_no_trailing_comma_and_load(recordings_dir: Path) -> None:
    for path in sorted((recordings_dir / "Preprocessed").glob("User2_*_1.txt")):
        assert not path.read_text().splitlines()[1].endswith(",")
        trial = load_raw_trial(path)
        assert len(trial) == 10801 and trial.participant == "2" and trial.targets is None


def test_small_sessions(recordings_dir: Path) -> None:
    counts = [len(load_raw_trial(p)) for p in sorted((recordings_dir / "Users").glob("User116_[SR]*.txt"))]
    assert len(counts) == 10 and min(counts) >= 838 and max(counts) <= 840
    assert len(load_raw_trial(_user(recordings_dir, "User115_SmoothLinear_0.txt"))) == 839


def test_blink_counts_per_eye_match_an_independent_count(recordings_dir: Path) -> None:
    for path in sorted((recordings_dir / "Users").glob("UserNarayani_[SR]*.txt")):
        rows = _naive_rows(path)
        zero_l = sum(all(float(c) == 0 for c in r[3:6]) for r in rows)
        zero_r = sum(all(float(c) == 0 for c in r[6:9]) for r in rows)
        trial = load_raw_trial(path)
        assert (~trial.valid_left).sum() == zero_l and (~trial.valid_right).sum() == zero_r
        assert 145 <= zero_l <= 783 and 145 <= zero_r <= 783  # spec E
    # Eyes blink independently (spec B.5).
    trial = load_raw_trial(_user(recordings_dir, "UserNarayani_RapidMovement_2.txt"))
    assert (trial.valid_left != trial.valid_right).any()


def test_head_changes_on_about_three_quarters_of_rows(recordings_dir: Path) -> None:
    for name in ("User31_SmoothLinear_0.txt", "User31_RapidAvoid_1.txt", "UserNarayani_SmoothArc_0.txt"):
        tracker = load_raw_trial(_user(recordings_dir, name))
        head = load_raw_trial(_user(recordings_dir, name), rows="head")
        assert 0.73 < len(head) / len(tracker) < 0.77
        assert 89.5 < (len(head) - 1) / (head.t_ms[-1] - head.t_ms[0]) * 1000 < 90.5
        if name.startswith("User31"):
            assert 8087 <= len(head) <= 8101  # spec B.4 / B.7
        assert np.all(np.any(np.diff(head.head, axis=0) != 0, axis=1))
    path = _user(recordings_dir, "User31_SmoothLinear_0.txt")
    head = load_raw_trial(path, rows="head")
    every3 = load_raw_trial(path, rows="head", downsample=3)
    assert np.array_equal(every3.t_ms, head.t_ms[::3]) and np.array_equal(every3.head, head.head[::3])


def test_x_is_unmirrored(recordings_dir: Path) -> None:
    """Spec 0: after negating x, yaw_head + yaw_eye follows atan(object_x / 10) (mean error ~1.6 deg)."""
    trial = load_raw_trial(_user(recordings_dir, "UserNarayani_SmoothLinear_0.txt"))
    assert trial.targets is not None
    both = trial.valid_left & trial.valid_right
    obj = targets_at(trial.targets, trial.t_ms)[:, 0]
    want = np.arctan2(obj[:, 0], obj[:, 2])
    yaw_eye = pitch_yaw(normalize(trial.eye_left + trial.eye_right))[:, 1]
    yaw_head = pitch_yaw(trial.head)[:, 1]
    err = np.degrees(yaw_head + yaw_eye - want)[both]
    assert abs(np.mean(err)) < 3.0 and np.median(np.abs(err)) < 4.0
    wrong = np.degrees(-yaw_head - yaw_eye - want)[both]  # still mirrored: far off
    assert np.median(np.abs(wrong)) > 15.0
    assert np.corrcoef(obj[:, 0], trial.head[:, 0])[0, 1] > 0.7  # negative before un-mirroring


def test_targets_align_by_stopwatch(recordings_dir: Path) -> None:
    user = _user(recordings_dir, "UserNarayani_RapidAvoid_0.txt")
    trial = load_raw_trial(user)
    assert trial.targets is not None and find_objects_file(user) is not None
    t = trial.targets
    assert t.names == ("object1", "object2", "object3", "AvoidObject1", "AvoidObject2", "AvoidObject3")
    assert t.positions.shape == (4052, 6, 3)
    assert abs(t.t_ms[0] - trial.t_ms[0]) < 20 and abs(t.t_ms[-1] - trial.t_ms[-1]) < 20
    assert 89.5 < (len(t.t_ms) - 1) / (t.t_ms[-1] - t.t_ms[0]) * 1000 < 90.5
    # Spec B.2 defects: object1-3 are stale constants, the yellow cubes move (at z = 20 on spawn).
    assert np.ptp(t.positions[:, :3], axis=0).max() == 0 and np.ptp(t.positions[:, 3:, 2]) > 10
    arc = load_raw_trial(_user(recordings_dir, "UserNarayani_SmoothArc_0.txt")).targets
    assert arc is not None and np.ptp(arc.positions, axis=0).max() == 0
    rapid = load_raw_trial(_user(recordings_dir, "User116_RapidMovement_0.txt")).targets
    assert rapid is not None and rapid.names == ("object1", "object2", "object3") and len(rapid.t_ms) == 630


def test_objects_options(recordings_dir: Path) -> None:
    user = _user(recordings_dir, "UserNarayani_SmoothLinear_1.txt")
    assert load_raw_trial(user, objects_path=None).targets is None
    other = recordings_dir / "Objects" / "Object112_LinearPursuit_0.txt"
    targets = load_raw_trial(user, objects_path=other).targets
    assert targets is not None and len(targets.t_ms) == 631
    assert load_raw_trial(_user(recordings_dir, "User31_SmoothLinear_0.txt")).targets is None  # none shipped
    assert read_table(other).segments == 1
