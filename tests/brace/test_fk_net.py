"""The learned FK network: shipped accuracy on a grid it never saw, the numpy path, latency, training."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from numpy.testing import assert_allclose

from app.brace.fk_net import (
    SHIPPED,
    FkNet,
    TrainConfig,
    Workspace,
    accuracy,
    evaluation_grid,
    labelled,
    pose_grid,
    score,
    train_fk,
)
from app.brace.kinematics import forward, load_geometry

G = load_geometry()
# What the shipped net reached on its card's test grid is RMS ~0.03°, max ~0.2°; the aims are these.
AIM_RMS_DEG, AIM_MAX_DEG = 0.1, 0.5


@pytest.fixture(scope="module")
def net() -> FkNet:
    return FkNet.load()


def test_the_grids_cover_the_workspace_and_never_meet() -> None:
    box = Workspace()
    train = np.degrees(pose_grid(box.grown(1.0), 1.0))
    assert len(train) == 31 * 63 * 9  # every step from corner to corner
    assert_allclose(train.min(0), [-4.0, -31.0, -4.0]) and assert_allclose(train.max(0), [26.0, 31.0, 4.0])
    test = np.degrees(evaluation_grid(box, step=0.5, roll_step=0.5)) * 10  # in tenths of a degree
    assert np.all(np.abs(test - np.round(test)) > 0.4)  # every coordinate midway between 0.1° lattice lines
    assert_allclose(test.min(0), [-27.5, -297.5, -27.5]) and assert_allclose(
        test.max(0), [247.5, 297.5, 27.5]
    )


def test_shipped_net_is_accurate_on_a_grid_it_was_not_trained_on(net: FkNet) -> None:
    # Cells' centres of a 0.5° lattice (0.25° off the nearest training lattice line in flexion and
    # rotation), truth from the exact numerical forward kinematics.
    acc = score(net, G, step=0.5, roll_step=0.5)
    assert acc["points"] > 50_000
    assert acc["forward_vs_grid_deg"] < 1e-6
    assert acc["rms_deg"] <= AIM_RMS_DEG and acc["max_deg"] <= AIM_MAX_DEG, acc


def test_shipped_net_is_accurate_at_random_poses_near_the_limits(net: FkNet) -> None:
    rng = np.random.default_rng(11)
    box = np.radians([[-3.0, 25.0], [-30.0, 30.0], [-3.0, 3.0]])
    a = rng.uniform(box[:, 0], box[:, 1], size=(3000, 3))
    a[:1000, 0] = rng.choice(box[0], 1000)  # on the flexion / extension limits
    a[1000:2000, 1] = rng.choice(box[1], 1000)  # on the rotation limits
    q = labelled(G, a)
    acc = accuracy(net, q, forward(G, q))
    assert acc["rms_deg"] <= AIM_RMS_DEG and acc["max_deg"] <= AIM_MAX_DEG, acc


def test_the_card_describes_the_shipped_net(net: FkNet) -> None:
    card = net.card
    assert card["architecture"]["hidden"] == [200, 200, 200, 200]
    assert card["data"]["step_deg"] == 0.1 and card["data"]["poses"] > 10_000_000
    assert card["accuracy"]["rms_deg"] <= AIM_RMS_DEG and card["accuracy"]["max_deg"] <= AIM_MAX_DEG
    assert card["accuracy"]["points"] > 1_000_000
    assert SHIPPED.with_suffix(".json").exists()


def test_numpy_paths_agree_with_the_torch_model(net: FkNet) -> None:
    rng = np.random.default_rng(12)
    q = labelled(G, rng.uniform(-0.3, 0.3, size=(64, 3)))
    batched = net.predict(q)
    one_by_one = np.stack([net.predict(row) for row in q])
    with torch.no_grad():
        torch_out, _ = net.model(torch.as_tensor(q, dtype=torch.float32))
    assert batched.dtype == np.float64 and one_by_one.shape == (64, 3)
    assert_allclose(one_by_one, batched, atol=1e-6)
    assert_allclose(batched, torch_out.double().numpy(), atol=1e-5)  # float32 rounding, ~1e-4 deg


def test_batch_one_prediction_is_under_50_us(net: FkNet) -> None:
    rng = np.random.default_rng(13)
    q = labelled(G, rng.uniform(-0.3, 0.3, size=(200, 3)))
    for row in q:
        net.predict(row)
    bursts = []
    for _ in range(5):  # best burst: other tenants of the 2 cores preempt whole bursts
        times = []
        for row in q:
            t0 = time.perf_counter_ns()
            net.predict(row)
            times.append(time.perf_counter_ns() - t0)
        bursts.append(np.median(times) / 1000)
    assert min(bursts) < 50.0, bursts


def test_training_saves_a_net_that_loads_back(tmp_path: Path) -> None:
    config = TrainConfig(step_deg=2.0, margin_deg=0.0, epochs=3, batch=64, lr=3e-3, lr_final=1e-4)
    trained = train_fk(config, G)
    card = trained.card
    assert card["data"]["poses"] == 15 * 31 * 4 and card["training"]["steps"] == 3 * (1860 // 64)
    losses = card["training"]["epoch_loss"]
    assert losses[-1] < losses[0]
    path = tmp_path / "fk_net.pt"
    trained.save(path)
    loaded = FkNet.load(path)
    q = labelled(G, evaluation_grid(Workspace(), step=5.0, roll_step=3.0))
    assert_allclose(loaded.predict(q), trained.predict(q), atol=0)
    assert loaded.card == card


def test_a_foreign_checkpoint_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.pt"
    torch.save({"format": 99}, path)
    with pytest.raises(ValueError, match="unsupported FK checkpoint format"):
        FkNet.load(path)


def test_the_net_knows_the_geometry_it_was_trained_for(net: FkNet) -> None:
    assert net.trained_for(G)
    assert not net.trained_for(replace(G, head_radius=0.12))
