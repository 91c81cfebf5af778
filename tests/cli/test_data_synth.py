"""`neckstudy data synth`: files in the raw layout that the loader and `data inspect` read back."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from app.cli import cli
from app.gaze.discover import load_all
from app.gaze.scores import load_scores

runner = CliRunner()


def test_synth_writes_a_loadable_dataset(tmp_path: Path) -> None:
    out = tmp_path / "synthetic"
    args = ["data", "synth", "--participants", "2", "--out", str(out), "--seed", "7", "--trials", "2"]
    result = runner.invoke(
        cli, [*args, "--duration", "3", "--tasks", "linear_pursuit", "--tasks", "RapidAvoid"]
    )
    assert result.exit_code == 0, result.output
    assert "wrote 2 participant(s) x 4 trial(s)" in result.stdout
    users = sorted(p.name for p in (out / "Users").iterdir())
    assert users == [
        f"User{pid}_{task}_{t}.txt"
        for pid in ("synth000", "synth001")
        for task in ("RapidAvoid", "SmoothLinear")
        for t in (0, 1)
    ]
    objects = sorted(p.name for p in (out / "Objects").iterdir())
    assert "Objectsynth001_AvoidMovement_1.txt" in objects and "Objectsynth000_LinearPursuit_0.txt" in objects
    trials = load_all(out)
    assert len(trials) == 8 and all(len(t) == 361 and t.targets is not None for t in trials)
    scores = load_scores(out / "ScoreRecord.txt")
    assert scores.participants == ("synth000", "synth001")
    linear = scores.get("synth001", "linear_pursuit", 1)
    assert linear is not None and linear.total == 270 and 0 <= linear.score <= 270
    manifest = json.loads((out / "synthetic.json").read_text())
    assert manifest["seed"] == 7 and manifest["tasks"] == ["linear_pursuit", "rapid_search_avoidance"]
    assert set(manifest["participants"]) == {"synth000", "synth001"}
    inspect = runner.invoke(cli, ["data", "inspect", str(out)])
    assert inspect.exit_code == 0 and "8 trials, 2 participants" in inspect.stdout


def test_synth_is_reproducible(tmp_path: Path) -> None:
    def run(name: str) -> dict[str, bytes]:
        out = tmp_path / name
        result = runner.invoke(
            cli,
            ["data", "synth", "--participants", "1", "--out", str(out), "--trials", "1", "--duration", "2"],
        )
        assert result.exit_code == 0, result.output
        return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*.txt"))}

    first = run("a")
    assert len(first) == 9  # 4 User + 4 Object files + ScoreRecord.txt
    assert first == run("b")


def test_synth_rejects_bad_options(tmp_path: Path) -> None:
    base = ["data", "synth", "--out", str(tmp_path / "x")]
    bad_task = runner.invoke(cli, [*base, "--participants", "1", "--tasks", "juggling"])
    assert bad_task.exit_code == 2 and "unknown task 'juggling'" in bad_task.output
    bad_duration = runner.invoke(cli, [*base, "--participants", "1", "--duration", "0"])
    assert bad_duration.exit_code == 2 and "--duration" in bad_duration.output
    none = runner.invoke(cli, [*base, "--participants", "0"])
    assert none.exit_code == 2
    missing = runner.invoke(cli, ["data", "synth", "--participants", "1"])
    assert missing.exit_code == 2 and "--out" in missing.output
    (tmp_path / "file").write_text("")
    not_dir = runner.invoke(cli, ["data", "synth", "--participants", "1", "--out", str(tmp_path / "file")])
    assert not_dir.exit_code == 2 and "not a folder" in not_dir.output
    assert not (tmp_path / "x").exists()
