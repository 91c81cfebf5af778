"""The viewer boundary's frame change: (x, y, z) -> (x, z, y) for points, M R M for rotations."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation
from viser import transforms as tf

from app.geometry import head_rotation
from app.viewer.conversions import (
    SWAP_YZ,
    to_viser_matrices,
    to_viser_points,
    to_viser_wxyz,
    wxyz_from_matrix,
)

RNG_SEED = 42
CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


def _random_rotations(n: int) -> Rotation:
    return Rotation.random(n, random_state=RNG_SEED)


def _same_rotation(q1: np.ndarray, q2: np.ndarray) -> None:
    """Quaternions equal up to sign (q and -q are one rotation)."""
    assert_allclose(np.abs(np.sum(q1 * q2, axis=-1)), 1.0, atol=1e-12)


def test_points_map_basis_vectors() -> None:
    # Internal right, up, forward are viser's x, z, y.
    assert_allclose(to_viser_points(np.eye(3)), [[1, 0, 0], [0, 0, 1], [0, 1, 0]])
    assert_allclose(to_viser_points(np.array([1.0, 2.0, 3.0])), [1.0, 3.0, 2.0])


@pytest.mark.parametrize(
    "convert, sample",
    [
        (to_viser_points, lambda rng: rng.normal(size=(4, 5, 3))),
        (to_viser_matrices, lambda rng: _random_rotations(7).as_matrix()),
        (to_viser_wxyz, lambda rng: _random_rotations(7).as_quat(scalar_first=True)),
    ],
    ids=["points", "matrices", "wxyz"],
)
def test_each_map_is_its_own_inverse(convert, sample) -> None:  # type: ignore[no-untyped-def]
    x = sample(np.random.default_rng(RNG_SEED))
    assert_allclose(convert(convert(x)), x, atol=1e-15)
    assert convert(x).shape == x.shape


def test_matrices_are_m_r_m_and_stay_proper() -> None:
    r = _random_rotations(20).as_matrix()
    m = to_viser_matrices(r)
    assert_allclose(m, SWAP_YZ @ r @ SWAP_YZ, atol=1e-15)
    assert_allclose(np.linalg.det(m), 1.0, atol=1e-12)
    assert_allclose(m @ np.swapaxes(m, -1, -2), np.broadcast_to(np.eye(3), m.shape), atol=1e-12)


def test_quaternion_map_agrees_with_matrix_map() -> None:
    rotations = _random_rotations(50)
    q = rotations.as_quat(scalar_first=True)
    _same_rotation(to_viser_wxyz(q), wxyz_from_matrix(to_viser_matrices(rotations.as_matrix())))


def test_wxyz_from_matrix_round_trips_through_viser() -> None:
    # viser reads wxyz scalar first; its own SO3 must rebuild the matrix we started from.
    r = _random_rotations(10).as_matrix()
    q = wxyz_from_matrix(r)
    assert q.shape == (10, 4)
    for qi, ri in zip(q, r, strict=True):
        assert_allclose(tf.SO3(qi).as_matrix(), ri, atol=1e-12)


@pytest.mark.parametrize("position", [(12.0, -7.0, 20.0), (-30.0, 25.0, 20.0), (0.0, 5.0, 10.0)])
def test_cube_facing_the_origin_still_faces_it_in_viser(position: tuple[float, float, float]) -> None:
    """A search cube posed as the task poses it (LookRotation toward the origin), moved to viser.

    Transform the cube's corners and its local forward axis both ways: in the internal frame, then
    mapped to viser, and in viser from the converted pose (with viser's own SO3 reading the
    quaternion). Both must agree, and the forward axis must point at the origin in viser too.
    """
    p = np.array(position)
    r = head_rotation(-p)  # the task's orientation: local +z toward the origin
    q = Rotation.from_matrix(r).as_quat(scalar_first=True)
    assert_allclose(r @ [0, 0, 1], -p / np.linalg.norm(p), atol=1e-12)

    r_viser = tf.SO3(to_viser_wxyz(q)).as_matrix()
    p_viser = to_viser_points(p)
    world_then_mapped = to_viser_points(CORNERS @ r.T + p)
    mapped_then_posed = to_viser_points(CORNERS) @ r_viser.T + p_viser
    assert_allclose(mapped_then_posed, world_then_mapped, atol=1e-12)

    forward_viser = r_viser @ to_viser_points(np.array([0.0, 0.0, 1.0]))
    assert_allclose(forward_viser, -p_viser / np.linalg.norm(p_viser), atol=1e-12)


def test_points_accept_any_leading_shape_and_reject_wrong_width() -> None:
    assert to_viser_points(np.zeros((2, 3, 4, 3))).shape == (2, 3, 4, 3)
    with pytest.raises(AssertionError):
        to_viser_points(np.zeros((4, 2)))
