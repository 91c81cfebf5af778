"""`neckstudy data score` on the real recordings, a bad path, a folder without targets and bad options."""

from __future__ import annotations

import shutil
from pathlib import Path

from typer.testing import CliRunner

from app.cli import cli

runner = CliRunner()


def _row(output: str, *cells: str) -> list[str]:
    return next(line.split() for line in output.splitlines() if line.split()[: len(cells)] == list(cells))


def test_score_real_recordings_against_score_record(recordings_dir: Path) -> None:
    result = runner.invoke(cli, ["data", "score", str(recordings_dir)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["participant", "task", "trial", "reproduced", "recorded", "diff", "how"]
    assert _row(result.stdout, "Narayani", "rapid_search", "0")[3:6] == ["26/30", "26/30", "+0/+0"]
    linear = _row(result.stdout, "Narayani", "linear_pursuit", "0")
    assert linear[3:9] == ["852/4052", "(21.0%)", "1688/4052", "(41.7%)", "-20.6", "pp"]
    arc = _row(result.stdout, "Narayani", "arc_pursuit", "1")
    assert arc[3:7] == ["-/4052", "619/4052", "(15.3%)", "-"] and "not logged" in " ".join(arc)
    assert _row(result.stdout, "Narayani", "rapid_search_avoidance", "2")[3:6] == ["-/>=29", "23/30", "?/-1"]
    row_116 = _row(result.stdout, "116", "rapid_search", "1")  # no score record: recorded and diff empty
    assert row_116[3] == "7/7" and row_116[4:6] == ["7", "respawns"]
    assert not any(line.startswith("31 ") for line in lines)  # participant 31 has no Object files
    assert "23 trials; head (0.00, 1.35, 0.00) m" in result.stdout


def test_score_one_users_folder_finds_the_score_record_above(recordings_dir: Path, tmp_path: Path) -> None:
    for sub in ("Users", "Objects"):
        (tmp_path / sub).mkdir()
    for name in ("Users/UserNarayani_RapidMovement_1.txt", "Objects/ObjectNarayani_RapidMovement_1.txt"):
        shutil.copy(recordings_dir / name, tmp_path / name)
    shutil.copy(recordings_dir / "ScoreRecord.txt", tmp_path / "ScoreRecord.txt")
    result = runner.invoke(cli, ["data", "score", str(tmp_path / "Users"), "--head-origin", "0,1.3,0"])
    assert result.exit_code == 0, result.output
    assert _row(result.stdout, "Narayani", "rapid_search", "1")[3:6] == ["36/39", "36/39", "+0/+0"]
    assert "1 trials; head (0.00, 1.30, 0.00) m" in result.stdout


def test_fit_head_reports_the_estimated_origin(recordings_dir: Path) -> None:
    result = runner.invoke(cli, ["data", "score", str(recordings_dir), "--fit-head"])
    assert result.exit_code == 0, result.output
    assert "Narayani: head origin estimated at (-0.18, 1.29, -1.19) m" in result.stdout
    assert "head fitted per participant" in result.stdout


def test_bad_path_exits_2_with_a_message(tmp_path: Path) -> None:
    result = runner.invoke(cli, ["data", "score", str(tmp_path / "nope")])
    assert result.exit_code == 2
    assert "error: no such file or folder" in result.stderr


def test_folder_without_target_files_exits_2(recordings_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "Users").mkdir()
    shutil.copy(recordings_dir / "Users/User31_SmoothLinear_0.txt", tmp_path / "Users")
    result = runner.invoke(cli, ["data", "score", str(tmp_path)])
    assert result.exit_code == 2
    assert "no trials with target (Object) files" in result.stderr


def test_malformed_object_file_exits_2_naming_it(recordings_dir: Path, tmp_path: Path) -> None:
    for sub in ("Users", "Objects"):
        (tmp_path / sub).mkdir()
    shutil.copy(recordings_dir / "Users/User115_SmoothLinear_0.txt", tmp_path / "Users")
    bad = tmp_path / "Objects/Object115_LinearPursuit_0.txt"
    bad.write_text("time(100ns),time_stamp(ms),object1.x,object1.y,object1.z,\n1,2,oops,4,5,\n")
    result = runner.invoke(cli, ["data", "score", str(tmp_path)])
    assert result.exit_code == 2
    assert "Object115_LinearPursuit_0.txt" in result.stderr


def test_bad_options_exit_2(recordings_dir: Path) -> None:
    for option in (["--head-origin", "1,2"], ["--eye-offset", "a,b,c"], ["--eye", "middle"]):
        result = runner.invoke(cli, ["data", "score", str(recordings_dir), *option])
        assert result.exit_code == 2, option
