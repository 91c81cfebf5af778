"""The published (figshare) layout on a small tree written from real DC files, plus its ScoreRecord.csv."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.gaze.discover import find_score_files, find_trials, load_all
from app.gaze.published import PUBLISHED_COLUMNS, PUBLISHED_TASK, load_published_trial
from app.gaze.raw import USER_FILE_TASK, RecordingError, load_raw_trial, read_user_table
from app.gaze.resample import downsample, head_rows, take_rows
from app.gaze.scores import PUBLISHED_SCORE_TASK, load_scores
from app.gaze.trial import TASKS

ROWS = 400
# published user -> (DC folder, DC participant); the DC files are cut to their first ROWS rows
SOURCES = {"1": ("Users", "Narayani"), "10": ("Users", "31"), "2": ("Users", "Narayani")}


def _dc_path(recordings_dir: Path, number: str, task: str, index: int) -> Path:
    folder, participant = SOURCES[number]
    return recordings_dir / folder / f"User{participant}_{USER_FILE_TASK[task]}_{index}.txt"


@pytest.fixture()
def published_tree(recordings_dir: Path, tmp_path: Path) -> Path:
    """Users/User{N}/User{N}_{Task}_{t}.csv for N in 1, 2, 10 (2 gets two tasks only) and ScoreRecord.csv."""
    for number in SOURCES:
        folder = tmp_path / "Users" / f"User{number}"
        folder.mkdir(parents=True)
        for task in TASKS if number != "2" else TASKS[:2]:
            for index in range(3):
                table = read_user_table(_dc_path(recordings_dir, number, task, index))[:ROWS]
                lines = [",".join(PUBLISHED_COLUMNS)]
                lines += [",".join([str(int(r[1]))] + [repr(float(x)) for x in r[3:12]]) for r in table]
                (folder / f"User{number}_{PUBLISHED_TASK[task]}_{index}.csv").write_text(
                    "\n".join(lines) + "\n"
                )
    header = ["User_ID"] + [
        col
        for name in PUBLISHED_SCORE_TASK
        for k in (1, 2, 3)
        for col in (f"{name}_{k}", f"{name}_{k}_max_points")
    ]
    rows = [header]
    for uid, base in (("1", 100), ("10", 200), ("2", 300)):
        rows.append([uid] + [str(base + i) for i in range(len(header) - 1)])
    (tmp_path / "ScoreRecord.csv").write_text("\n".join(",".join(r) for r in rows) + "\n")
    return tmp_path


def test_published_trials_equal_their_dc_source(recordings_dir: Path, published_tree: Path) -> None:
    refs = find_trials(published_tree)
    assert len(refs) == 12 + 12 + 6 and {r.layout for r in refs} == {"published"}
    assert [r.participant for r in refs][::6] == ["1", "1", "2", "10", "10"]  # numeric order, as PY sorts
    for ref in refs[::5]:
        trial = load_published_trial(ref.path)
        dc = load_raw_trial(_dc_path(recordings_dir, ref.participant, ref.task, ref.index), objects_path=None)
        assert (trial.task, trial.index) == (ref.task, ref.index) and trial.targets is None
        assert_allclose(trial.observations, dc.observations[:ROWS], atol=1e-12)
        assert np.array_equal(trial.valid_left, dc.valid_left[:ROWS])
        assert np.array_equal(trial.t_ms, dc.t_ms[:ROWS])
    head = load_published_trial(refs[0].path, rows="head", downsample=2)
    dc = load_raw_trial(_dc_path(recordings_dir, "1", "linear_pursuit", 0), objects_path=None)
    expected = downsample(head_rows(take_rows(dc, np.arange(ROWS))), 2)
    assert np.array_equal(head.t_ms, expected.t_ms) and np.array_equal(head.head, expected.head)
    assert len(load_all(published_tree)) == 30


def test_published_score_record(published_tree: Path) -> None:
    assert find_score_files(published_tree) == [published_tree / "ScoreRecord.csv"]
    book = load_scores(published_tree / "ScoreRecord.csv")
    assert book.participants == ("1", "10", "2")
    first = book.get("1", "linear_pursuit", 0)  # published k = 1 -> trial index 0
    assert first is not None and (first.score, first.total) == (100, 101)
    last = book.get("10", "rapid_search_avoidance", 2)
    assert last is not None and (last.score, last.total) == (222, 223)
    assert len(book.as_dict()) == 3 * 12 and book.sessions[0].ticks is None


def test_published_bad_files(tmp_path: Path) -> None:
    folder = tmp_path / "Users" / "User3"
    folder.mkdir(parents=True)
    path = folder / "User3_ArcSmoothPursuit_0.csv"
    path.write_text(",".join(PUBLISHED_COLUMNS) + "\n1,0,0,1,0,0,1,0,0,1\n2,0,0,1,0,0,1,0,0\n")
    with pytest.raises(
        RecordingError, match=r"User3_ArcSmoothPursuit_0.csv: line 3: expected 10 columns, found 9"
    ):
        load_published_trial(path)
    path.write_text(",".join(PUBLISHED_COLUMNS).replace("head_x", "head_q") + "\n1,0,0,1,0,0,1,0,0,1\n")
    with pytest.raises(RecordingError, match="line 1: header"):
        load_published_trial(path)
    bad = folder / "User3_Juggling_0.csv"
    bad.write_text("x")
    with pytest.raises(RecordingError, match="unknown task"):
        load_published_trial(bad)
    assert find_trials(tmp_path) == [find_trials(path)[0]]  # the unknown task file is skipped
