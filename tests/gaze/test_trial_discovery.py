"""Discovery of trials under a folder in the DC layout (the real recordings)."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.gaze.discover import find_score_files, find_trials, load_all, load_trial


def test_find_trials_in_the_recordings(recordings_dir: Path) -> None:
    refs = find_trials(recordings_dir)
    assert len(refs) == 12 + 12 + 10 + 1 + 4  # Narayani, 31, 116, 115, Preprocessed User2
    assert all(r.layout == "raw" and "_None_" not in r.path.name for r in refs)
    assert [r.participant for r in refs[:: len(refs) - 1]] == ["2", "Narayani"]  # numeric IDs first
    with_targets = {r.participant for r in refs if r.objects_path is not None}
    assert with_targets == {"Narayani", "116", "115"}
    narayani = [r for r in refs if r.participant == "Narayani"]
    assert [(r.task, r.index) for r in narayani[:4]] == [
        ("linear_pursuit", 0),
        ("linear_pursuit", 1),
        ("linear_pursuit", 2),
        ("arc_pursuit", 0),
    ]
    assert find_score_files(recordings_dir) == [
        recordings_dir / "ScoreRecord.txt",
        recordings_dir / "ScoreRecordWithModel.txt",
    ]


def test_other_roots(recordings_dir: Path, tmp_path: Path) -> None:
    assert len(find_trials(recordings_dir / "Users")) == 35
    one = recordings_dir / "Users" / "User115_SmoothLinear_0.txt"
    [ref] = find_trials(one)
    trial = load_trial(ref)
    assert trial.targets is not None and load_trial(ref, targets=False).targets is None
    assert find_trials(recordings_dir / "Users" / "User31_None_1.txt") == []
    assert find_trials(tmp_path) == []
    with pytest.raises(FileNotFoundError):
        find_trials(tmp_path / "missing")


def test_load_all_options(recordings_dir: Path) -> None:
    head = load_all(recordings_dir / "Preprocessed", rows="head", downsample=2, targets=False)
    assert len(head) == 4 and all(4040 <= len(t) <= 4051 for t in head)
