"""`neckstudy data inspect` on the real recordings, a published tree, a bad path and a malformed file."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from app.cli import cli
from app.gaze.published import PUBLISHED_COLUMNS

runner = CliRunner()


def test_inspect_real_recordings(recordings_dir: Path) -> None:
    result = runner.invoke(cli, ["data", "inspect", str(recordings_dir)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split() == [
        "participant",
        "layout",
        "task",
        "trial",
        "rows",
        "Hz",
        "seconds",
        "blink",
        "L",
        "blink",
        "R",
        "targets",
    ]
    row = next(
        line.split() for line in lines if line.startswith("Narayani") and "rapid_search_avoidance  2" in line
    )
    assert row[:5] == ["Narayani", "raw", "rapid_search_avoidance", "2", "5400"]
    assert row[5] == "120.0" and row[6] == "45.0" and row[-2:] == ["yes", "(4052)"]
    assert any(line.startswith("31 ") and line.endswith("-") for line in lines)  # no Object files for 31
    assert "39 trials, 5 participants, 246838 rows" in result.stdout
    assert "scores: ScoreRecord.txt: 4 sessions (110, 112, 111111, Narayani)" in result.stdout


def test_inspect_head_rows_of_one_file(recordings_dir: Path) -> None:
    path = recordings_dir / "Users" / "User31_SmoothLinear_0.txt"
    result = runner.invoke(cli, ["data", "inspect", str(path), "--head-rows"])
    assert result.exit_code == 0, result.output
    row = result.stdout.splitlines()[2].split()
    assert (
        row[:4] == ["31", "raw", "linear_pursuit", "0"]
        and 8087 <= int(row[4]) <= 8101
        and 89.5 <= float(row[5]) <= 90.5
    )


def test_inspect_published_tree(tmp_path: Path) -> None:
    folder = tmp_path / "Users" / "User4"
    folder.mkdir(parents=True)
    rows = [f"{8 * i},0.1,0,0.99,0,0,0,0.2,0.1,0.97" for i in range(121)]
    (folder / "User4_RapidVisualSearch_1.csv").write_text(
        "\n".join([",".join(PUBLISHED_COLUMNS), *rows]) + "\n"
    )
    result = runner.invoke(cli, ["data", "inspect", str(tmp_path)])
    assert result.exit_code == 0, result.output
    row = result.stdout.splitlines()[2].split()
    assert row == ["4", "published", "rapid_search", "1", "121", "125.0", "1.0", "0.0%", "100.0%", "-"]


def test_inspect_bad_path(tmp_path: Path) -> None:
    result = runner.invoke(cli, ["data", "inspect", str(tmp_path / "nope")])
    assert result.exit_code == 2
    assert "no such file or folder" in result.output and "Traceback" not in result.output
    empty = runner.invoke(cli, ["data", "inspect", str(tmp_path)])
    assert empty.exit_code == 2 and "no trial recordings found" in empty.output


def test_inspect_malformed_file(recordings_dir: Path, tmp_path: Path) -> None:
    users = tmp_path / "Users"
    users.mkdir()
    lines = (recordings_dir / "Users" / "User115_SmoothLinear_0.txt").read_text().splitlines()
    lines[7] = lines[7].replace(",", ";", 2)
    bad = users / "User115_SmoothLinear_0.txt"
    bad.write_text("\n".join(lines) + "\n")
    result = runner.invoke(cli, ["data", "inspect", str(tmp_path)])
    assert result.exit_code == 2
    assert f"{bad}: line 8: expected 12 columns, found 10" in result.output
