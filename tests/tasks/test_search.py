"""Rapid search and avoidance (spec A.5, A.6): spawns, motion, dwell, timeouts, focus, colours, blocking."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.tasks.base import BLUE, DISTRACTOR, GREEN, RED, TARGET, YELLOW
from app.tasks.search import RapidSearch, RapidSearchAvoidance

S = 20.0 * math.sqrt(3.0)
DT = 0.01
EYE0 = np.zeros(3)
AHEAD = np.array([0.0, 0.0, 1.0])
FAR = [30.0, 30.0, -30.0, 30.0]  # two spawns well off the forward axis


def run(task: RapidSearch, seconds: float, origin: np.ndarray = EYE0, gaze: np.ndarray | None = None) -> None:
    for _ in range(round(seconds / DT)):
        task.step(DT, origin, gaze)


def test_spawns_in_20_sqrt3_at_z_20_facing_the_origin_and_uncounted(scripted) -> None:
    rng = scripted([10.0, -20.0, 30.0, 5.0, -34.0, 0.0])
    task = RapidSearch(rng)
    assert rng.calls == [(-S, S)] * 6  # x then y for each target in order
    np.testing.assert_array_equal(
        task.positions, [[10.0, -20.0, 20.0], [30.0, 5.0, 20.0], [-34.0, 0.0, 20.0]]
    )
    state = task.state()
    forward = Rotation.from_quat(state.rotations, scalar_first=True).apply([0.0, 0.0, 1.0])
    toward_origin = -task.positions / np.linalg.norm(task.positions, axis=1, keepdims=True)
    np.testing.assert_allclose(forward, toward_origin, atol=1e-12)
    up = Rotation.from_quat(state.rotations, scalar_first=True).apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(up[:, 1], 0.0, atol=1e-12)  # LookRotation keeps no roll
    assert (task.score, task.total) == (0, 0)  # the initial spawns are not counted
    assert state.kinds == (TARGET,) * 3
    np.testing.assert_array_equal(state.colours, np.tile(BLUE, (3, 1)))


def test_cubes_fly_at_minus_0_15_spawn_per_second_and_reach_the_origin_in_6_67_s(scripted) -> None:
    task = RapidSearch(scripted([10.0, -20.0, 30.0, 5.0, -34.0, 0.0]))
    spawn = task.positions.copy()
    run(task, 1.0)
    np.testing.assert_allclose(task.positions, 0.85 * spawn, atol=1e-9)
    for _ in range(round((1 / 0.15 - 1.0) * 90)):
        task.step(1 / 90, EYE0, None)
    np.testing.assert_allclose(task.positions, 0.0, atol=1e-9)


def test_dwell_respawn_after_more_than_0_3_s_not_at_0_29(scripted) -> None:
    rng = scripted([0.0, 0.0, *FAR], fill=30.0)
    task = RapidSearch(rng)
    run(task, 0.30, gaze=AHEAD)  # focused from t = 0.01: 0.29 s of dwell
    assert task.focused[0] and len(rng.calls) == 6 and (task.score, task.total) == (0, 0)
    run(task, 0.02, gaze=AHEAD)  # 0.31 s
    assert len(rng.calls) == 8 and (task.score, task.total) == (1, 1)
    assert not task.focused[0] and task.positions[0, 2] > 19.9  # respawned unfocused at z = 20


def test_timeout_after_more_than_7_s_counts_but_does_not_score(scripted) -> None:
    rng = scripted([0.0, 0.0, *FAR], fill=30.0)
    task = RapidSearch(rng)
    run(task, 6.99)
    assert len(rng.calls) == 6 and task.total == 0
    run(task, 0.02)
    assert len(rng.calls) == 12 and (task.score, task.total) == (0, 3)


def test_a_cube_focused_when_it_times_out_scores(scripted) -> None:
    task = RapidSearch(scripted([0.0, 0.0, 34.0, 0.0, -34.0, 0.0], fill=30.0))
    run(task, 6.85)
    # Near the end of its life cube 0 is just behind the origin; look straight down through it.
    down, above = np.array([0.0, -1.0, 0.0]), np.array([0.0, 10.0, task.positions[0, 2]])
    run(task, 0.16, origin=above, gaze=down)  # 0.15 s of dwell: the timeout comes first
    assert (task.score, task.total) == (1, 3)


def test_a_miss_keeps_focus_and_the_dwell_clock_keeps_running(scripted) -> None:
    rng = scripted([0.0, 0.0, 30.0, 0.0, -30.0, 30.0], fill=30.0)
    task = RapidSearch(rng)
    run(task, 0.1, gaze=AHEAD)
    run(task, 0.05, gaze=None)  # eyes closed
    run(task, 0.05, gaze=np.array([0.0, -1.0, 0.0]))  # a ray that hits nothing
    assert task.focused.tolist() == [True, False, False]
    run(task, 0.15, gaze=None)  # 0.34 s since focus began: found although the eyes are closed
    assert (task.score, task.total) == (1, 1)


def test_hitting_another_cube_moves_focus(scripted) -> None:
    task = RapidSearch(scripted([0.0, 0.0, 30.0, 0.0, -30.0, 30.0], fill=30.0))
    task.step(DT, EYE0, AHEAD)
    task.step(DT, EYE0, task.positions[1])
    assert task.focused.tolist() == [False, True, False]


def test_colour_fades_with_lerp_factor_dt_over_0_1(scripted) -> None:
    task = RapidSearch(scripted([0.0, 0.0, 30.0, 0.0, -30.0, 30.0], fill=30.0))
    task.step(DT, EYE0, AHEAD)
    np.testing.assert_allclose(task.state().colours[0], BLUE + 0.1 * (GREEN - BLUE))
    task.step(0.02, EYE0, AHEAD)
    np.testing.assert_allclose(task.state().colours[0], BLUE + (1 - 0.9 * 0.8) * (GREEN - BLUE))
    task.step(0.15, EYE0, AHEAD)  # factor clamps at 1
    np.testing.assert_allclose(task.state().colours[0], GREEN)
    np.testing.assert_array_equal(task.state().colours[1:], np.tile(BLUE, (2, 1)))
    task.step(DT, EYE0, task.positions[1])  # focus moves away: cube 0 fades back toward blue
    np.testing.assert_allclose(task.state().colours[0], GREEN + 0.1 * (BLUE - GREEN))


def avoid_scripted(scripted, distractor: tuple[float, float]):  # noqa: ANN201
    return scripted([30.0, 30.0, -30.0, 30.0, 30.0, -30.0, *distractor, -30.0, -30.0, 20.0, -20.0], fill=30.0)


def test_distractor_turns_red_while_hit_and_never_scores(scripted) -> None:
    task = RapidSearchAvoidance(avoid_scripted(scripted, (0.0, 0.0)))
    state = task.state()
    assert state.kinds == (TARGET,) * 3 + (DISTRACTOR,) * 3
    np.testing.assert_array_equal(state.colours[3:], np.tile(YELLOW, (3, 1)))
    run(task, 1.0, gaze=AHEAD)  # one second on the yellow cube: no dwell respawn, no points
    assert task.focused[3] and (task.score, task.total) == (0, 0)
    np.testing.assert_allclose(task.state().colours[3], RED, atol=1e-4)


def test_distractor_respawns_within_3_m_of_the_origin(scripted) -> None:
    rng = avoid_scripted(scripted, (0.0, 0.0))  # |p| = 20 (1 - 0.15 t) < 3 after 5.667 s
    task = RapidSearchAvoidance(rng)
    run(task, 5.6)
    assert len(rng.calls) == 12
    run(task, 0.1)
    assert len(rng.calls) == 14 and task.positions[3, 2] > 19.5  # back at z = 20
    assert (task.score, task.total) == (0, 0)


def test_distractor_respawns_after_7_s(scripted) -> None:
    class FarOnly(RapidSearchAvoidance):  # isolate the 7 s rule from the 3 m rule
        DISTRACTOR_MIN_DISTANCE = 0.0

    rng = avoid_scripted(scripted, (0.0, 0.0))
    task = FarOnly(rng)
    run(task, 6.99)
    assert len(rng.calls) == 12
    run(task, 0.02)
    assert len(rng.calls) == 24 and task.total == 3  # three targets and three distractors; targets count


@pytest.mark.parametrize("blocked", [True, False])
def test_a_distractor_in_front_blocks_a_target(scripted, blocked: bool) -> None:
    # Target 0 at (20, 0, 20), distractor 3 at (10, 0, 20): a ray along +x meets the distractor first.
    rng = scripted([20.0, 0.0, -30.0, 30.0, -30.0, -30.0, 10.0, 0.0, 30.0, 30.0, -30.0, -30.0], fill=30.0)
    task = RapidSearchAvoidance(rng)
    for _ in range(50):
        scale = task.positions[0, 2] / 20.0
        start_x = -10.0 if blocked else 15.0 * scale  # behind the distractor, or between the two
        task.step(DT, np.array([start_x, 0.0, task.positions[0, 2]]), np.array([1.0, 0.0, 0.0]))
    if blocked:
        assert task.focused[3] and not task.focused[0] and task.total == 0
    else:
        assert (task.score, task.total) == (1, 1)


def test_state_is_a_frozen_snapshot(scripted) -> None:
    task = RapidSearch(scripted([0.0, 0.0, *FAR], fill=30.0))
    state = task.state()
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.time = 1.0  # type: ignore[misc]
    state.positions[:] = 0.0
    assert task.positions[0, 2] == 20.0
    task.step(DT, EYE0, AHEAD)
    assert (
        state.time == 0.0 and task.state().time == pytest.approx(DT) and task.state().task == "rapid_search"
    )
