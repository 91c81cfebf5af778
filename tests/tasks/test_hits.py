"""The DC gaze hit test: first hit along the ray, oriented search cubes, and the cheap broad phase."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.tasks.hits import first_hit, first_hits, hit_distances

EYE0 = np.zeros(3)
Z = np.array([0.0, 0.0, 1.0])


def test_first_hit_is_the_nearest_cube_along_the_ray_not_the_first_listed() -> None:
    centres = np.array([[0.0, 0.0, 20.0], [0.0, 0.0, 10.0], [5.0, 0.0, 10.0]])
    assert first_hit(EYE0, Z, centres) == 1
    assert first_hit(EYE0, Z, centres[[0, 2]]) == 0
    d = hit_distances(EYE0, Z, centres)
    np.testing.assert_allclose(d[:2], [19.5, 9.5])  # entry faces of the 1 m cubes
    assert np.isinf(d[2])


def test_misses_closed_eyes_and_cubes_behind_hit_nothing() -> None:
    ahead = np.array([[0.0, 0.0, 10.0]])
    assert first_hit(EYE0, -Z, ahead) == -1  # behind the eye
    assert first_hit(EYE0, np.zeros(3), ahead) == -1  # eyes closed
    assert first_hit(EYE0, np.array([np.nan, 0.0, 1.0]), ahead) == -1
    assert first_hit(EYE0, np.array([0.06, 0.0, 1.0]), ahead) == -1  # passes 0.6 m beside the cube at 10 m
    assert first_hit(EYE0, np.array([0.04, 0.0, 1.0]), ahead) == 0
    assert first_hit(EYE0, Z, np.array([[0.0, 0.0, 1000.5]])) == -1  # beyond DC's 999 m raycast


def test_rotated_cube_collider_rotates_with_it() -> None:
    # Turned 45 degrees about y, the cube's corner reaches 0.707 m sideways: a ray 0.6 m off-centre
    # hits it, but misses the same cube axis-aligned.
    centre = np.array([[0.0, 0.0, 10.0]])
    turned = Rotation.from_euler("y", 45, degrees=True).as_matrix()[None]
    origin = np.array([0.6, 0.0, 0.0])
    assert first_hit(origin, Z, centre, turned) == 0
    assert first_hit(origin, Z, centre) == -1
    assert first_hit(np.array([0.75, 0.0, 0.0]), Z, centre, turned) == -1


def test_batched_first_hits_over_frames() -> None:
    centres = np.array([[[0.0, 0.0, 10.0], [0.0, 0.0, 5.0]], [[0.0, 0.0, 10.0], [3.0, 0.0, 5.0]]])
    dirs = np.array([Z, Z])
    np.testing.assert_array_equal(first_hits(hit_distances(np.zeros((2, 3)), dirs, centres)), [1, 0])


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), oriented=st.booleans())
def test_single_frame_test_with_broad_phase_matches_the_exact_batched_test(seed: int, oriented: bool) -> None:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-3, 3, (6, 3)) + [0.0, 0.0, 6.0]
    rotations = Rotation.random(6, random_state=seed).as_matrix() if oriented else None
    origin = rng.normal(0, 0.5, 3)
    target = centres[rng.integers(6)] + rng.normal(0, 0.6, 3)
    direction = (target - origin) * rng.uniform(0.2, 3.0)  # any length
    exact = int(first_hits(hit_distances(origin, direction, centres, rotations)))
    assert first_hit(origin, direction, centres, rotations) == exact
