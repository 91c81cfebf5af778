"""Training on a small real + synthetic set, checkpoints, the registry and `neckstudy train`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import typer
from numpy.testing import assert_allclose
from typer.testing import CliRunner

from app.cli.train import train as train_command
from app.controllers.checkpoint import load_controller, read_card
from app.controllers.dataset import Split, TrainingData, load_training_data, make_sequences
from app.controllers.registry import (
    PAPER_VARIANTS,
    STUDY_CONTROLLERS,
    build_model,
    load,
    load_variant,
    make_config,
    parse_variant,
    study_variants,
    variant_name,
)
from app.controllers.training import TrainConfig, run, seed_everything, train
from app.geometry import direction_from_pitch_yaw


@pytest.fixture(scope="module")
def small_data(recordings_dir: Path) -> TrainingData:
    """Participant 116 and 115 (7 s trials) plus two synthetic participants with 6 s trials."""
    data = load_training_data(recordings_dir, synthetic=2, synthetic_seed=5, synthetic_duration=6.0)
    keep = ("115", "116", "synth000", "synth001")
    return TrainingData(tuple(data.of(keep)), {p: data.groups[p] for p in keep}, data.info)


SMALL_SPLIT = Split(train=("116", "synth000"), val=("115", "synth001"), test=("115",))


def test_synthetic_participants_join_the_real_ones(small_data: TrainingData) -> None:
    assert small_data.groups["synth000"] == "synthetic" and small_data.groups["116"] == "real"
    assert {t.task for t in small_data.of(["synth000"])} == {
        "linear_pursuit",
        "arc_pursuit",
        "rapid_search",
        "rapid_search_avoidance",
    }


@pytest.mark.parametrize(("variant", "hz"), [("vector", 90.0), ("lstm", 45.0)])
def test_training_reduces_validation_loss(small_data: TrainingData, variant: str, hz: float) -> None:
    k = 1 if hz == 90.0 else 2
    train_seqs = make_sequences(small_data.of(SMALL_SPLIT.train), k)
    val_seqs = make_sequences(small_data.of(SMALL_SPLIT.val), k)
    model = build_model(make_config(variant, hz=hz))
    config = TrainConfig(max_epochs=4, bptt=32, batch=8, seed=0)
    result = train(model, train_seqs, val_seqs, config, progress=False)
    assert result.best_epoch >= 1
    assert min(result.val_loss) < 0.8 * _initial_val(variant, hz, val_seqs)


def _initial_val(variant: str, hz: float, seqs: object) -> float:
    from app.controllers.training import predict, sequence_errors

    torch.manual_seed(0)
    model = build_model(make_config(variant, hz=hz))
    sums, counts = sequence_errors(predict(model, seqs), seqs)  # type: ignore[arg-type]
    return float(sums.sum() / counts.sum())


def test_training_is_deterministic_given_a_seed(small_data: TrainingData) -> None:
    seqs = make_sequences(small_data.of(SMALL_SPLIT.train), 1)
    val = make_sequences(small_data.of(SMALL_SPLIT.val), 1)
    states = []
    for _ in range(2):
        seed_everything(7, threads=1)
        model = build_model(make_config("mlp-h16_16"))
        result = train(model, seqs, val, TrainConfig(max_epochs=2, seed=7), progress=False)
        states.append(result.model.state_dict())
    for key in states[0]:
        assert torch.equal(states[0][key], states[1][key])


def test_run_writes_a_checkpoint_that_reloads_to_identical_outputs(
    small_data: TrainingData, tmp_path: Path
) -> None:
    card = run(
        "lstm-h2",
        make_config("lstm-h2", hz=45.0),
        small_data,
        SMALL_SPLIT,
        tmp_path,
        TrainConfig(max_epochs=2, bptt=16),
        progress=False,
    )
    for suffix in (".pt", ".json", "_loss.png"):
        assert (tmp_path / f"lstm-h2{suffix}").is_file()
    assert card.split == SMALL_SPLIT.as_dict()
    assert set(card.metrics) == {"train", "val", "test"} and "mean" in card.metrics["val"]
    assert card.hz == 45.0 and card.data["rate_divisor"] == 2 and card.versions["torch"] == torch.__version__
    assert read_card(tmp_path / "lstm-h2.pt").to_json() == card.to_json()
    a, b = load_controller(tmp_path / "lstm-h2.pt"), load_controller(tmp_path / "lstm-h2.pt")
    obs = np.concatenate([direction_from_pitch_yaw(np.full((4, 2), 0.2))] * 3, axis=1)
    a.reset(4)
    b.reset(4)
    for _ in range(5):
        assert_allclose(a.step(obs), b.step(obs), rtol=0, atol=0)


def test_variant_names_round_trip() -> None:
    for name in PAPER_VARIANTS:
        assert variant_name(*parse_variant(name)) == name
    assert parse_variant("mlp-h16_16") == ("mlp", (16, 16))
    with pytest.raises(ValueError, match="unknown controller variant"):
        parse_variant("gru-h8")


def test_registry_loads_the_shipped_controllers_by_name() -> None:
    mapping = study_variants()
    assert set(mapping) == set(STUDY_CONTROLLERS)
    obs = np.concatenate(
        [direction_from_pitch_yaw(np.array([[0.15, -0.2]]))] * 2 + [[[0.0, 0.0, 1.0]]], axis=1
    )
    for name in STUDY_CONTROLLERS:
        controller = load(name)
        assert controller.name == mapping[name]
        controller.reset(1)
        out = controller.step(obs)
        assert out.shape == (1, 2) and np.isfinite(out).all()
    for name in PAPER_VARIANTS:
        assert load_variant(name).name == name
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        load_variant("mlp-h3")


def test_train_command_on_synthetic_participants(tmp_path: Path) -> None:
    app = typer.Typer()
    app.command()(train_command)
    args = [
        "--family",
        "mlp",
        "--variant",
        "h4",
        "--out",
        str(tmp_path),
        "--no-recordings",
        "--synthetic",
        "3",
    ]
    args += ["--synthetic-duration", "4", "--synthetic-split", "--epochs", "1", "--quiet"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    card = json.loads((tmp_path / "mlp-h4.json").read_text())
    assert card["architecture"]["config"]["hidden"] == [4]
    assert len(card["split"]["test"]) == 1 and len(card["split"]["val"]) == 1
    bad = CliRunner().invoke(app, ["--family", "gru", "--out", str(tmp_path)])
    assert bad.exit_code != 0 and "unknown family" in bad.output
