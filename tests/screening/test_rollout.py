"""The rollout's fused kernels against the geometry functions, and batched == one trial at a time."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from numpy.testing import assert_allclose

from app.controllers.lstm import LSTMConfig, LSTMController, LSTMModel
from app.controllers.quadrant import QuadrantConfig, QuadrantController
from app.gaze.discover import load_all
from app.gaze.resample import take_rows
from app.gaze.trial import Trial
from app.geometry import direction_from_pitch_yaw, head_rotation, normalize, pitch_yaw, rotate_rotvec
from app.screening.rollout import RolloutConfig, advance, clamp_eye, make_cases, observe, rollout


@pytest.fixture(scope="module")
def short_trials(recordings_dir: Path) -> list[Trial]:
    """Participant 116's 7 s trials, cut to unequal lengths so finished trials drop out mid-batch."""
    trials = [t for t in load_all(recordings_dir, rows="head", targets=False) if t.participant == "116"]
    return [take_rows(t, np.arange(min(len(t), 120 + 60 * i))) for i, t in enumerate(trials[:5])]


def test_observe_matches_the_geometry_functions() -> None:
    rng = np.random.default_rng(0)
    head = direction_from_pitch_yaw(rng.uniform(-0.8, 0.8, (7, 2)))
    targets = rng.normal(0, 3, (7, 3)) + [0, 1.4, 10]
    offsets = np.array([[-0.031, 0.002, -0.024], [0.033, -0.001, -0.026]])
    origin = np.array([0.1, 1.3, -0.2])
    no_clamp = RolloutConfig(clamp_radius=10.0, clamp_min_z=-1.0)
    obs = observe(head, targets, np.zeros((7, 2, 2)), offsets, origin, no_clamp)
    r = head_rotation(head)  # (7, 3, 3)
    for e in range(2):
        eye = np.einsum("bij,j->bi", r, offsets[e]) + origin
        expected = np.einsum("bji,bj->bi", r, normalize(targets - eye))
        assert_allclose(obs[:, 3 * e : 3 * e + 3], expected, atol=1e-12)
    assert_allclose(obs[:, 6:], head)


def test_advance_adds_the_output_to_pitch_and_yaw() -> None:
    rng = np.random.default_rng(1)
    angles = rng.uniform(-0.8, 0.8, (9, 2))
    out = rng.normal(0, 0.05, (9, 2))
    head = direction_from_pitch_yaw(angles)
    assert_allclose(advance(head, out), direction_from_pitch_yaw(pitch_yaw(head) + out), atol=1e-14)
    assert_allclose(pitch_yaw(advance(head, out)), angles + out, atol=1e-12)
    # Near straight ahead it is D.3's rotation by the rotation vector (-Δpitch, Δyaw, 0).
    forward = np.tile([0.0, 0.0, 1.0], (9, 1))
    small = out * 1e-2
    d3 = rotate_rotvec(forward, np.stack([-small[:, 0], small[:, 1], np.zeros(9)], axis=1))
    assert_allclose(advance(forward, small), d3, atol=1e-7)


def test_clamp_eye_by_hand() -> None:
    config = RolloutConfig()
    inside = normalize(np.array([[0.1, 0.0, 1.0]]))
    assert_allclose(clamp_eye(inside.copy(), config), inside)
    # a = 0.9, b = -0.1 + 0.1 = 0 -> scaled to radius 0.5; z raised to 0.825; then renormalized.
    far = np.array([[0.9, -0.1, 0.1]])
    assert_allclose(clamp_eye(far, config), normalize(np.array([[0.5, -0.1, 0.825]])))


def test_batched_rollout_equals_one_trial_at_a_time(short_trials: list[Trial]) -> None:
    torch.manual_seed(0)
    model = LSTMModel(LSTMConfig(hidden=(16,)))
    with torch.no_grad():
        for p in model.parameters():
            p.mul_(0.1)  # small outputs: a stable closed loop, so float noise does not amplify
    config = RolloutConfig(noise_deg=0.5, seed=3)
    for controller, k in ((LSTMController(model), 2), (QuadrantController(QuadrantConfig()), 1)):
        cases = make_cases(short_trials, k, config)
        assert len({len(c) for c in cases}) > 1  # unequal lengths exercise the narrowing
        together = rollout(controller, cases, config)
        for i, case in enumerate(cases):
            alone = rollout(controller, [case], config)
            assert_allclose(together.heads[i], alone.heads[0], atol=1e-6)
            assert_allclose(together.angles[i], alone.angles[0], atol=1e-6)
            assert together.heads[i].shape == (len(case), 3)


def test_aiming_noise_is_seeded(short_trials: list[Trial]) -> None:
    quadrant = QuadrantController(QuadrantConfig())
    config = RolloutConfig(noise_deg=2.0, seed=1)
    cases = make_cases(short_trials[:2], 1, config)
    a = rollout(quadrant, cases, config).angles
    b = rollout(quadrant, cases, config).angles
    c = rollout(quadrant, cases, replace(config, seed=2)).angles
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_a_perfect_follower_tracks_the_recorded_head(short_trials: list[Trial]) -> None:
    """Replaying the recorded per-step changes keeps the simulated head on the recorded one."""
    from app.controllers.dataset import step_targets

    config = RolloutConfig()
    case = make_cases(short_trials[:1], 1, config)[0]
    deltas = step_targets(case.head)

    class Replay(QuadrantController):
        def reset(self, batch: int) -> None:
            self.t = 0

        def step(self, obs: np.ndarray) -> np.ndarray:
            self.t += 1
            return deltas[self.t - 1 : self.t]

    result = rollout(Replay(QuadrantConfig()), [case], config)
    assert np.degrees(result.angles[0]).max() < 1e-6
