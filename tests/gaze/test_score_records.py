"""DC score records against spec section E, and bad score files."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.gaze.raw import RecordingError
from app.gaze.scores import TrialScore, load_scores


def test_dc_score_record_matches_spec_table(recordings_dir: Path) -> None:
    book = load_scores(recordings_dir / "ScoreRecord.txt")
    assert book.participants == ("110", "112", "111111", "Narayani")
    expected = {
        ("Narayani", "linear_pursuit"): [(1688, 4052), (1549, 4052), (1720, 4052)],
        ("Narayani", "arc_pursuit"): [(1333, 4052), (619, 4052), (1003, 4052)],
        ("Narayani", "rapid_search"): [(26, 30), (36, 39), (33, 36)],
        ("Narayani", "rapid_search_avoidance"): [(40, 42), (29, 34), (23, 30)],
        ("110", "arc_pursuit"): [(0, 631)] * 3,
        ("112", "rapid_search_avoidance"): [(5, 5), (6, 6), (3, 4)],
    }
    for (participant, task), scores in expected.items():
        for index, (score, total) in enumerate(scores):
            assert book.get(participant, task, index) == TrialScore(score, total)
    assert book.get("Narayani", "linear_pursuit", 3) is None and book.get("nobody", "arc_pursuit", 0) is None
    assert book.sessions[-1].ticks == 638549106385201420  # exact, not via float
    assert len(book.as_dict()) == 4 * 12
    assert TrialScore(1688, 4052).fraction == pytest.approx(0.4166, abs=1e-4)
    model = load_scores(recordings_dir / "ScoreRecordWithModel.txt")
    assert model.participants == ("E1",) and model.get("E1", "rapid_search", 0) == TrialScore(0, 0)


def test_later_sessions_of_a_participant_win(recordings_dir: Path, tmp_path: Path) -> None:
    lines = (recordings_dir / "ScoreRecord.txt").read_text().splitlines()
    again = lines[-1].replace(",1688,", ",1700,")
    path = tmp_path / "ScoreRecord.txt"
    path.write_text("\n".join([*lines, again]) + "\n")
    book = load_scores(path)
    assert len(book.sessions) == 5 and book.get("Narayani", "linear_pursuit", 0) == TrialScore(1700, 4052)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("nothing,here\n1,2\n", "line 1: not a score record header"),
        ("time(100ns),User_ID,linear_score_0\n1,a,2\n", "lacks its score or total column"),
        (
            "time(100ns),User_ID,linear_score_0,linear_total_score_0\n1,a,2\n",
            "line 2: expected 4 columns, found 3",
        ),
        (
            "time(100ns),User_ID,linear_score_0,linear_total_score_0\n1,a,2,x\n",
            "line 2: linear_total_score_0 is not a number",
        ),
        ("time(100ns),User_ID,linear_score_0,linear_total_score_0\n1,a,2,3.5\n", "not a whole number"),
        ("User_ID,other\n1,2\n", "no score columns"),
    ],
)
def test_bad_score_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "ScoreRecord.txt"
    path.write_text(text)
    with pytest.raises(RecordingError, match=message) as err:
        load_scores(path)
    assert str(path) in str(err.value)
