"""`neckstudy brace train-fk`: a (coarse, quick) run writes a checkpoint and a card that load back."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from app.brace.fk_net import FkNet
from app.cli import cli

runner = CliRunner()


def test_train_fk_writes_a_scored_checkpoint(tmp_path: Path) -> None:
    args = ["brace", "train-fk", "--out", str(tmp_path), "--step-deg", "2", "--test-step-deg", "5"]
    result = runner.invoke(cli, [*args, "--epochs", "2", "--batch", "64", "--seed", "3", "--quiet"])
    assert result.exit_code == 0, result.output
    card = json.loads((tmp_path / "fk_net.json").read_text())
    assert card["seed"] == 3 and card["training"]["epochs"] == 2 and card["data"]["step_deg"] == 2.0
    acc = card["accuracy"]
    assert (
        acc["test_grid"]["step_deg"] == 5.0 and acc["points"] == 6 * 12 * 12
    )  # cell centres: -0.5..24.5, -27.5..27.5, -2.75..2.75
    assert f"RMS {acc['rms_deg']:.4f}°" in result.stdout
    assert FkNet.load(tmp_path / "fk_net.pt").card == card


def test_train_fk_reports_a_bad_geometry_file(tmp_path: Path) -> None:
    bad = tmp_path / "brace.yaml"
    bad.write_text("shoulder_radius: 0.2\n")
    result = runner.invoke(cli, ["brace", "train-fk", "--out", str(tmp_path), "--geometry", str(bad)])
    assert result.exit_code == 2
    assert "missing fields" in result.output
