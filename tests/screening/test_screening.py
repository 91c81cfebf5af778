"""The screening protocol, the rejection rule, and the report on the real recordings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from app.cli.screen import screen as screen_command
from app.config import get_settings
from app.controllers.registry import SHIPPED_DIR
from app.screening.metrics import TaskStats, judge
from app.screening.protocol import ScreeningProtocol, load_screening_protocol
from app.screening.report import RESULT_FILE, write_report
from app.screening.screen import screen
from app.study.protocol import ProtocolError

BUNDLED = get_settings().PROTOCOLS_DIR / "screening.yaml"


def stats(median: float, iqr: float = 1.0, diverged: float = 0.0) -> TaskStats:
    return TaskStats(3, median, iqr, median, median + 1, 0.01, diverged)


@pytest.fixture()
def protocol() -> ScreeningProtocol:
    return load_screening_protocol(BUNDLED)


def test_bundled_protocol_validates(protocol: ScreeningProtocol) -> None:
    assert protocol.layer == "sim" and len(protocol.controllers) == 8
    assert protocol.thresholds_for("rapid_search") == protocol.thresholds
    assert len(protocol.digest()) == 64


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("controllers: [quadrant,", "controllers: [gru-h2, quadrant,"), "unknown controller variant"),
        (
            ("task_thresholds: {}", "task_thresholds: {juggling: {max_median_deg: 1, max_iqr_deg: 1}}"),
            "juggling",
        ),
        (("noise_deg: 0.5", "noise_deg: -1"), "rollout.noise_deg"),
        (("seed: 0", "seed: 0\n  colour: red"), "colour"),
        (("version: 1", "version: 1\nversion: 2"), "duplicate key"),
    ],
)
def test_bad_protocols_are_rejected_with_the_field(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    text = BUNDLED.read_text()
    assert edit[0] in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ProtocolError, match=message):
        load_screening_protocol(path)


def test_judge_names_every_failed_threshold(protocol: ScreeningProtocol) -> None:
    t = protocol.thresholds
    status, reason = judge({"linear_pursuit": stats(t.max_median_deg - 1)}, protocol)
    assert status == "passed" and "linear_pursuit" in reason
    status, reason = judge(
        {
            "linear_pursuit": stats(t.max_median_deg + 1),
            "arc_pursuit": stats(1.0, iqr=t.max_iqr_deg + 1),
            "rapid_search": stats(1.0, diverged=0.5),
        },
        protocol,
    )
    assert status == "rejected"
    assert (
        "linear_pursuit: median" in reason and "arc_pursuit: IQR" in reason and "rapid_search: 50%" in reason
    )
    assert judge({}, protocol)[0] == "rejected"


def test_screening_report_on_the_real_recordings(
    protocol: ScreeningProtocol, recordings_dir: Path, tmp_path: Path
) -> None:
    small = protocol.model_copy(update={"held_out": ["116", "115"]})
    result = screen(small, checkpoints=SHIPPED_DIR, recordings_dir=recordings_dir, progress=False)
    assert [c.name for c in result.controllers] == protocol.controllers
    write_report(result, tmp_path)
    data = json.loads((tmp_path / RESULT_FILE).read_text())
    assert data["layer"] == "sim" and data["held_out_participants"] == ["116", "115"]
    for name, entry in data["controllers"].items():
        assert entry["status"] in ("passed", "rejected") and entry["reason"], name
        assert set(entry["metrics"]["per_task"]) == {
            "linear_pursuit",
            "arc_pursuit",
            "rapid_search",
            "rapid_search_avoidance",
        }
        assert entry["metrics"]["autoregressive_mse"] >= 0
    report = (tmp_path / "report.md").read_text()
    assert "Training MSE vs autoregressive MSE" in report and "boxplots.png" in report
    for png in ("boxplots.png", "trajectory_linear_pursuit.png", "trajectory_rapid_search_avoidance.png"):
        assert (tmp_path / png).stat().st_size > 10_000


def test_screen_command_reports_errors_cleanly(tmp_path: Path) -> None:
    app = typer.Typer()
    app.command()(screen_command)
    result = CliRunner().invoke(app, ["--out", str(tmp_path), "--checkpoints", str(tmp_path)])
    assert result.exit_code == 2 and "no checkpoints" in result.output


def test_bench_sections_run_quick() -> None:
    from app.bench import live_step, rollout

    live = live_step.run(quick=True)
    assert {f.name for f in live} >= {"lstm-h2 p99", "quadrant p50"} and all(f.value > 0 for f in live)
    figures = rollout.run(quick=True)
    assert figures[-1].name.startswith("screen all 8 variants") and figures[-1].unit == "s"
    assert all(f.baseline and f.baseline > 0 for f in figures[:-1])
