"""The live loop's per-tick paths in plain floats compute what their numpy forms compute."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from app.gaze.filters import EmaFilter
from app.gaze.sources.base import GazeSample
from app.geometry import DEFAULT_EYE_OFFSETS, DEFAULT_HEAD_ORIGIN, head_rotation, normalize
from app.runtime.trial_loop import gaze_in_world
from app.screening.rollout import advance
from app.tasks.hits import first_hit, first_hits, hit_distances
from app.tasks.run import make_task


def _unit(rng: np.random.Generator, *shape: int) -> np.ndarray:
    return normalize(rng.normal(size=(*shape, 3)))


def test_advancing_one_head_equals_the_batched_step() -> None:
    rng = np.random.default_rng(0)
    heads = _unit(rng, 300)
    outs = rng.normal(scale=0.05, size=(300, 2))
    single = np.concatenate([advance(heads[i : i + 1], outs[i : i + 1]) for i in range(300)])
    # Equal up to rounding: numpy's vectorised (SIMD) trig may differ from its scalar path in the last bit.
    assert_allclose(single, advance(heads, outs), rtol=0, atol=1e-14)


def _ema_reference(alpha: float, samples: list[GazeSample]) -> list[np.ndarray]:
    """The filter as numpy arrays (its earlier implementation)."""
    state, out = None, []
    for s in samples:
        new = np.stack([s.eye_left, s.eye_right])
        valid = np.array([s.valid_left, s.valid_right])
        if state is None:
            if not valid.any():
                out.append(np.tile([0.0, 0.0, 1.0], (2, 1)))
                continue
            state = np.where(valid[:, None], new, new[valid][0])
        else:
            blended = (1.0 - alpha) * state + alpha * new
            blended /= np.linalg.norm(blended, axis=1, keepdims=True)
            state = np.where(valid[:, None], blended, state)
        out.append(state.copy())
    return out


def test_ema_filter_equals_its_array_form() -> None:
    rng = np.random.default_rng(1)
    eyes = _unit(rng, 400, 2)
    valid = rng.random((400, 2)) > 0.15
    valid[:3] = False  # nothing seen yet
    samples = [
        GazeSample(i / 90, *(np.where(valid[i, e], eyes[i, e], 0.0) for e in (0, 1)), *valid[i].tolist())
        for i in range(400)
    ]
    f = EmaFilter(0.3)
    for got, want in zip((f(s) for s in samples), _ema_reference(0.3, samples), strict=True):
        assert_array_equal(got, want)


def test_gaze_in_world_equals_the_matrix_form() -> None:
    rng = np.random.default_rng(2)
    for _ in range(300):
        head, filtered = _unit(rng), _unit(rng, 2)
        valid = tuple(bool(v) for v in rng.random(2) > 0.3)
        eye_pos, world, origin, direction = gaze_in_world(head, filtered, valid)
        rotation = head_rotation(head)
        want_pos = DEFAULT_EYE_OFFSETS @ rotation.T + DEFAULT_HEAD_ORIGIN
        want_world = filtered @ rotation.T
        assert_allclose(eye_pos, want_pos, rtol=0, atol=1e-15)
        assert_allclose(world, want_world, rtol=0, atol=1e-15)
        assert_allclose(origin, want_pos.mean(axis=0), rtol=0, atol=1e-15)
        open_eyes = [want_world[e] for e in (0, 1) if valid[e]]
        if open_eyes:
            assert direction is not None
            assert_allclose(direction, normalize(np.sum(open_eyes, axis=0)), rtol=0, atol=1e-15)
        else:
            assert direction is None


def test_first_hit_broad_phase_agrees_with_the_exact_test() -> None:
    rng = np.random.default_rng(3)
    task = make_task("rapid_search_avoidance", 4)
    hits = 0
    for _ in range(3000):
        task.step(1 / 90, DEFAULT_HEAD_ORIGIN, None)
        origin = DEFAULT_HEAD_ORIGIN + rng.normal(scale=0.03, size=3)
        aim = task.positions[rng.integers(len(task.kinds))] + rng.normal(scale=0.7, size=3)
        direction = normalize(aim - origin)
        exact = int(first_hits(hit_distances(origin, direction, task.positions, task._oriented())))
        assert first_hit(origin, direction, task.positions, task._oriented()) == exact
        hits += exact >= 0
    assert 500 < hits < 2900  # both hits and misses were tested
