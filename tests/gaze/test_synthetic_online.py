"""The online participant: the batch model one sample at a time, with a controller moving the head."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.gaze.synthetic.generate import draw_participant
from app.gaze.synthetic.online import OnlineParticipant
from app.gaze.synthetic.participant import Participant, perceive
from app.geometry import angle_between, direction_from_pitch_yaw, head_rotation

DEG = np.pi / 180.0


def _run(who: OnlineParticipant, targets: np.ndarray, heads: np.ndarray, hz: float = 120.0, **kw) -> tuple:
    """Sample at `hz` for len(heads) steps with fixed targets (K, 3); returns eyes (n, 2, 3)."""
    out = []
    for i, head in enumerate(heads):
        out.append(who.sample((i + 1) / hz, targets, head, **kw))
    return np.array(out)


def _sweeping_head(n: int) -> np.ndarray:
    """A controller turning the head 0 -> 30 deg right and 10 deg up over the run."""
    a = np.linspace(0, 1, n)[:, None]
    return direction_from_pitch_yaw(np.hstack([10 * DEG * a, 30 * DEG * a]))


def test_gaze_lands_on_the_target_whatever_the_controller_does_with_the_head() -> None:
    params = replace(draw_participant(0, 1).noiseless(), eye_range_yaw=60 * DEG, eye_range_up=50 * DEG)
    who = OnlineParticipant(params, seed=3)
    target = params.head_origin + 8.0 * direction_from_pitch_yaw(np.radians([5.0, 20.0]))
    heads = _sweeping_head(360)
    eyes = _run(who, target[None], heads)
    world = np.einsum("nij,nej->nei", head_rotation(heads), eyes)
    late = slice(120, None)  # after the reaction time and the saccade
    eye_pos = params.head_origin + np.einsum("nij,ej->nei", head_rotation(heads), params.eye_offsets)
    err = np.degrees(angle_between(world[late], target - eye_pos[late]))
    assert err.max() < 0.1  # the eyes counter-rotate against the controller's head motion
    early = np.degrees(angle_between(world[5], target - eye_pos[5]))
    assert early.min() > 10.0  # before the latency has passed the eyes had not moved yet


def test_blinks_come_as_exact_zeros() -> None:
    params = replace(draw_participant(0, 2), blink_rate=1.5)
    who = OnlineParticipant(params, seed=1)
    eyes = _run(who, np.array([[0.0, 1.35, 10.0]]), np.tile([0.0, 0.0, 1.0], (600, 1)))
    closed = np.all(eyes == 0.0, axis=2)
    assert closed.any(axis=0).all()
    norms = np.linalg.norm(eyes[~closed], axis=-1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-12)


def test_reset_replays_and_other_seeds_differ() -> None:
    who = OnlineParticipant(seed=4)
    targets = np.array([[2.0, 1.0, 12.0], [-6.0, 4.0, 15.0]])
    heads = np.tile([0.0, 0.0, 1.0], (240, 1))
    first = _run(who, targets, heads)
    who.reset(4)
    again = _run(who, targets, heads)
    who.reset(5)
    other = _run(who, targets, heads)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def test_distractors_are_not_looked_at() -> None:
    params = draw_participant(0, 3).noiseless()
    who = OnlineParticipant(params, seed=0)
    targets = params.head_origin + np.array([[-4.0, 0.0, 10.0], [4.0, 0.0, 10.0]])
    heads = np.tile([0.0, 0.0, 1.0], (360, 1))
    _run(who, targets, heads, eligible=np.array([False, True]))
    assert who.last is not None and who.last.attended[0] == 1


def test_bad_input_is_refused() -> None:
    who = OnlineParticipant(seed=0)
    who.sample(0.1, np.zeros((1, 3)) + [0, 1, 10], np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="increase"):
        who.sample(0.1, np.zeros((1, 3)) + [0, 1, 10], np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="number of targets"):
        who.sample(0.2, np.zeros((2, 3)), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match=r"\(K, 3\)"):
        who.sample(0.3, np.zeros(3), np.array([0.0, 0.0, 1.0]))


def test_one_sample_at_a_time_equals_the_batch_model_in_one_pass() -> None:
    """The online form's per-sample paths (perceive, plan and render of one sample, the history
    buffer) compute what the batch model computes for the same scene in one call."""
    params = draw_participant(1, 2)
    n = 900  # 10 s at 90 Hz, slightly irregular like a live loop's clock
    t = np.cumsum(np.random.default_rng(1).uniform(0.9, 1.1, n) / 90.0)
    phase = t[:, None] + np.array([0.0, 1.3, 2.6])
    targets = params.head_origin + np.stack(
        [6.0 * np.sin(phase), 3.0 * np.cos(0.7 * phase), 12.0 + 0.0 * phase], axis=-1
    )  # (n, 3, 3): three targets moving in view
    targets[450:, 1] += 5.0  # one of them jumps (a respawn)
    eligible = np.array([True, True, False])
    heads = _sweeping_head(n)
    who = OnlineParticipant(params, seed=9)
    eyes = np.array(
        [np.concatenate(who.sample(t[i], targets[i], heads[i], eligible=eligible)) for i in range(n)]
    )
    batch = Participant(params, 9, own_head=False).advance(
        t, perceive(t, t, targets, params.perception_delay), eligible, heads
    )
    np.testing.assert_allclose(eyes, np.hstack([batch.eye_left, batch.eye_right]), rtol=0, atol=1e-12)
    assert (eyes[:, :3] == 0).all(axis=1).any() or params.blink_rate == 0  # blinks came through
    assert len(set(batch.attended.tolist())) > 2  # it looked around, the decisions were exercised


def test_perceiving_one_time_equals_perceiving_many() -> None:
    rng = np.random.default_rng(2)
    hist_t = np.cumsum(rng.uniform(0.005, 0.015, 200))
    hist_pos = np.cumsum(rng.normal(scale=0.05, size=(200, 4, 3)), axis=0)
    hist_pos[120:, 2] += 3.0  # a jump: its apparent speed is no velocity to extrapolate
    queries = np.concatenate([[hist_t[0] - 0.5, hist_t[0]], rng.uniform(hist_t[0], hist_t[-1] + 0.2, 300)])
    many = perceive(queries, hist_t, hist_pos, 0.1)
    one = np.concatenate([perceive(q[None], hist_t, hist_pos, 0.1) for q in queries])
    np.testing.assert_array_equal(one, many)
