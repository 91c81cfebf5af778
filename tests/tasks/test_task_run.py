"""Task construction by canonical name, seeding, open-loop runs, and the Unity RNG the app used."""

from __future__ import annotations

import numpy as np
import pytest

from app.gaze.trial import TASKS
from app.tasks import make_task, run_task
from app.tasks.pursuit import LinearPursuit
from app.tasks.unity_random import UnityRandom

EYE = np.array([0.0, 1.35, 0.0])


@pytest.mark.parametrize("name", TASKS)
def test_every_canonical_task_builds_and_steps(name: str) -> None:
    task = make_task(name)
    assert task.name == name
    task.step(1 / 90, EYE, np.array([0.0, 0.0, 1.0]))
    state = task.state()
    k = len(state.kinds)
    assert state.positions.shape == (k, 3) and state.rotations.shape == (k, 4)
    assert state.colours.shape == (k, 3) and state.focused.shape == (k,)
    np.testing.assert_allclose(np.linalg.norm(state.rotations, axis=1), 1.0)


def test_unknown_task_name_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown task 'tetris'"):
        make_task("tetris")


@pytest.mark.parametrize("name", TASKS)
def test_seeded_runs_reproduce_and_differ_across_seeds(name: str) -> None:
    rng = np.random.default_rng(0)
    dirs = rng.normal(0, 0.3, (900, 3)) + [0.0, 0.0, 1.0]
    a = run_task(name, EYE, dirs, seed=43)
    b = run_task(name, EYE, dirs, seed=np.random.default_rng(43))
    c = run_task(name, EYE, dirs, seed=44)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.focused, b.focused)
    assert (a.score, a.total) == (b.score, b.total)
    assert not np.array_equal(a.positions, c.positions)


def test_open_loop_run_equals_stepping_by_hand_with_per_frame_dt() -> None:
    rng = np.random.default_rng(1)
    n = 600
    dirs = rng.normal(0, 0.2, (n, 3)) + [0.0, 0.0, 1.0]
    dirs[::7] = 0.0  # closed eyes
    dt = rng.uniform(0.008, 0.014, n)
    run = run_task("rapid_search_avoidance", EYE, dirs, dt=dt, seed=5)
    task = make_task("rapid_search_avoidance", 5)
    for i in range(n):
        task.step(float(dt[i]), EYE, dirs[i])
        np.testing.assert_array_equal(run.positions[i], task.positions)
        assert run.scores[i] == task.score
    assert (run.score, run.total) == (task.score, task.total)
    assert task.time == pytest.approx(dt.sum())


def test_run_task_rejects_bad_gaze_shapes() -> None:
    with pytest.raises(ValueError, match=r"gaze_dirs must be \(N, 3\)"):
        run_task("linear_pursuit", EYE, np.zeros(3))


def test_unity_random_seed_43_reproduces_the_recorded_first_linear_waypoints() -> None:
    # Spec A.8: every session's Linear trial 0 starts with these waypoints.
    rng = UnityRandom(43)
    task = LinearPursuit(rng)
    waypoints = [task.waypoint]
    while len(waypoints) < 4:
        task.step(1 / 90, EYE, None)
        if task.waypoint != waypoints[-1]:
            waypoints.append(task.waypoint)
    expected = [(2.054, -9.668), (3.998, 14.359), (3.046, 2.452), (-10.516, -14.932)]
    np.testing.assert_allclose(waypoints, expected, atol=1e-3)
    assert rng.draws == 8


def test_unity_random_value_and_range_bounds() -> None:
    rng = UnityRandom(1)
    values = np.array([rng.value() for _ in range(20000)])
    assert values.min() >= 0.0 and values.max() <= 1.0 and abs(values.mean() - 0.5) < 0.01
    ranged = np.array([rng.uniform(-2.0, 3.0) for _ in range(2000)])
    assert ranged.min() >= -2.0 and ranged.max() <= 3.0
    a, b = UnityRandom(7), UnityRandom(7)
    a.skip(5)
    assert [a.next_uint() for _ in range(3)] == [b.next_uint() for _ in range(8)][5:]


@pytest.mark.parametrize("dt", [-0.01, float("nan")])
def test_a_negative_or_nan_frame_time_is_rejected(dt: float) -> None:
    task = make_task("rapid_search")
    with pytest.raises(ValueError, match="dt must be"):
        task.step(dt, EYE, None)
    assert task.time == 0.0
