"""Each controller family against hand-computed outputs, and batched == per-sample stepping."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from numpy.testing import assert_allclose

from app.controllers.lstm import LSTMConfig, LSTMController, LSTMModel
from app.controllers.mlp import MLPConfig, MLPController, MLPModel
from app.controllers.quadrant import QuadrantConfig, QuadrantController
from app.controllers.registry import PAPER_VARIANTS, build_controller, build_model, make_config
from app.controllers.vector import VectorConfig, VectorController, VectorModel
from app.geometry import direction_from_pitch_yaw

STEP_90 = math.radians(20.0) / 90.0


def gaze_obs(
    pitch_deg: float, yaw_deg: float, head: tuple[float, float, float] = (0.0, 0.0, 1.0)
) -> np.ndarray:
    """(1, 9): both eyes along the eye-in-head direction (pitch, yaw), head as given."""
    eye = direction_from_pitch_yaw(np.radians([pitch_deg, yaw_deg]))
    return np.concatenate([eye, eye, head])[None]


def randomize(model: torch.nn.Module | None) -> torch.nn.Module | None:
    """Random weights everywhere (the families start their output layer at zero)."""
    if model is not None:
        with torch.no_grad():
            for p in model.parameters():
                p.normal_(0.0, 0.3)
    return model


def random_obs(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Plausible observations: eyes within ~25° of forward, head within ~40°."""
    eyes = direction_from_pitch_yaw(rng.uniform(-0.45, 0.45, (*shape, 2, 2)))  # (..., 2, 3)
    head = direction_from_pitch_yaw(rng.uniform(-0.7, 0.7, (*shape, 2)))  # (..., 3)
    return np.concatenate([eyes.reshape(*shape, 6), head], axis=-1)


# ---- quadrant


def test_quadrant_dead_zone_is_a_10_degree_diameter() -> None:
    q = QuadrantController(QuadrantConfig())
    assert_allclose(q.step(gaze_obs(4.9, 0.0)), [[0.0, 0.0]])
    assert_allclose(q.step(gaze_obs(5.1, 0.0)), [[STEP_90, 0.0]])
    assert_allclose(q.step(gaze_obs(0.0, -4.9)), [[0.0, 0.0]])
    assert_allclose(q.step(gaze_obs(0.0, -5.1)), [[0.0, -STEP_90]])


@pytest.mark.parametrize("hz", [45.0, 90.0])
def test_quadrant_turns_at_20_degrees_per_second_at_its_rate(hz: float) -> None:
    q = QuadrantController(QuadrantConfig(hz=hz))
    out = q.step(np.concatenate([gaze_obs(-12.0, 3.0), gaze_obs(2.0, 30.0)]))
    assert_allclose(out * hz, [[-math.radians(20.0), 0.0], [0.0, math.radians(20.0)]])
    assert q.hz == hz


def test_quadrant_zig_zags_on_a_diagonal() -> None:
    # Fixed target at 10° up and 10° right; the eye-in-head angle is target minus head angle, so
    # each step moves one axis and the other axis becomes dominant: yaw (tie), pitch, yaw, ...
    q = QuadrantController(QuadrantConfig())
    head = np.zeros(2)  # pitch, yaw in degrees
    axes = []
    for _ in range(8):
        out = q.step(gaze_obs(10.0 - head[0], 10.0 - head[1]))[0]
        assert np.count_nonzero(out) == 1
        axes.append(int(np.flatnonzero(out)[0]))
        head += np.degrees(out)
    assert axes == [1, 0] * 4
    assert_allclose(head, [4 * math.degrees(STEP_90)] * 2)


# ---- vector


def test_vector_law_at_chosen_angles() -> None:
    model = VectorModel(VectorConfig())
    with torch.no_grad():
        model.v.copy_(torch.tensor([0.5, 0.25]))
        model.a.copy_(torch.tensor([30.0, 40.0]))
        model.b.copy_(torch.tensor([0.05, 0.1]))
        model.c.copy_(torch.tensor([-0.02, 0.01]))
    ctrl = VectorController(model)
    eye = np.array([math.tan(-0.3), math.tan(0.2), 1.0])  # pitch 0.2 rad, yaw -0.3 rad
    eye /= np.linalg.norm(eye)
    obs = np.concatenate([eye, eye, [0.0, 0.0, 1.0]])[None]
    p, w = 0.2 + 0.02, -0.3 - 0.01
    expected = [
        0.5 * p / (1 + math.exp(30 * (0.05 - abs(p)))),
        -0.25 * abs(w) / (1 + math.exp(40 * (0.1 - abs(w)))),
    ]
    assert_allclose(ctrl.step(obs), [expected], rtol=1e-6)
    out, _, _ = model(torch.tensor(obs[None], dtype=torch.float32))
    assert_allclose(out[0].detach().numpy(), [expected], rtol=1e-5)
    # Odd symmetry around c.
    mirrored = np.concatenate([eye * [-1, -1, 1], eye * [-1, -1, 1], [0.0, 0.0, 1.0]])[None]
    q, u = -0.2 + 0.02, 0.3 - 0.01
    assert_allclose(
        ctrl.step(mirrored)[0],
        [0.5 * q / (1 + math.exp(30 * (0.05 - abs(q)))), 0.25 * u / (1 + math.exp(40 * (0.1 - abs(u))))],
        rtol=1e-6,
    )


# ---- mlp


def test_mlp_without_hidden_layers_is_its_linear_map() -> None:
    torch.manual_seed(0)
    model = randomize(MLPModel(MLPConfig(hidden=())))
    ctrl = MLPController(model)
    obs = random_obs(np.random.default_rng(1), (4,))
    w = model.net[0].weight.detach().numpy().astype(np.float64)  # (2, 9)
    b = model.net[0].bias.detach().numpy().astype(np.float64)
    assert_allclose(ctrl.step(obs), obs @ w.T + b, rtol=1e-5, atol=1e-6)


# ---- lstm


@pytest.mark.parametrize("hidden", [(), (2,), (16,), (128,)])
def test_lstm_numpy_cell_matches_torch_over_a_sequence(hidden: tuple[int, ...]) -> None:
    torch.manual_seed(0)
    model = randomize(LSTMModel(LSTMConfig(hidden=hidden)))
    ctrl = LSTMController(model)
    obs = random_obs(np.random.default_rng(2), (3, 20))  # (B, T, 9)
    with torch.no_grad():
        expected, _, _ = model(torch.tensor(obs, dtype=torch.float32))  # (B, T, 2)
    ctrl.reset(3)
    got = np.stack([ctrl.step(obs[:, t]) for t in range(20)], axis=1)
    assert_allclose(got, expected.numpy(), rtol=1e-4, atol=1e-5)


def test_lstm_carries_state_and_reset_clears_it() -> None:
    torch.manual_seed(0)
    ctrl = LSTMController(randomize(LSTMModel(LSTMConfig(hidden=(16,)))))
    obs = gaze_obs(8.0, -6.0)
    ctrl.reset(1)
    first = ctrl.step(obs)
    second = ctrl.step(obs)
    assert not np.allclose(first, second)
    ctrl.reset(1)
    assert_allclose(ctrl.step(obs), first)


# ---- all variants


@pytest.mark.parametrize("variant", PAPER_VARIANTS)
def test_batched_step_equals_per_sample_steps(variant: str) -> None:
    torch.manual_seed(3)
    config = make_config(variant)
    ctrl = build_controller(config, randomize(build_model(config)), variant)
    single = build_controller(config, None, variant) if variant == "quadrant" else ctrl
    obs = random_obs(np.random.default_rng(4), (5, 12))  # (B, T, 9)
    ctrl.reset(5)
    batched = np.stack([ctrl.step(obs[:, t]) for t in range(12)], axis=1)
    for i in range(5):
        single.reset(1)
        alone = np.stack([single.step(obs[i : i + 1, t]) for t in range(12)], axis=1)
        assert_allclose(batched[i : i + 1], alone, rtol=1e-5, atol=1e-7)
    assert ctrl.stateful == variant.startswith("lstm")


def test_narrow_keeps_the_leading_sequences() -> None:
    torch.manual_seed(0)
    ctrl = LSTMController(randomize(LSTMModel(LSTMConfig(hidden=(16,)))))
    obs = random_obs(np.random.default_rng(5), (3, 6))
    ctrl.reset(3)
    for t in range(3):
        ctrl.step(obs[:, t])
    ref = [ctrl.step(obs[:, 3])]
    ctrl.reset(3)
    for t in range(3):
        ctrl.step(obs[:, t])
    ctrl.narrow(2)
    assert_allclose(ctrl.step(obs[:2, 3]), ref[0][:2], rtol=1e-6)


def test_bad_observation_shapes_are_rejected() -> None:
    q = QuadrantController(QuadrantConfig())
    with pytest.raises(ValueError, match=r"\(B, 9\)"):
        q.step(np.zeros((2, 8)))
