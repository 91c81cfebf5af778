"""Brace kinematics: the head-angle convention, IK/FK round trips, rigid links, the geometry file."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.brace.kinematics import (
    BraceGeometry,
    angles_from_forward,
    forward,
    head_centre,
    head_forward,
    head_matrix,
    inverse,
    joint_points,
    load_geometry,
)
from app.geometry import head_rotation, pitch_yaw

DEG = np.pi / 180
G = load_geometry()
# The allowed workspace (flexion -3..25°, rotation ±30°, roll ±3°) and a box 5° beyond it.
WORKSPACE = np.array([[-3.0, 25.0], [-30.0, 30.0], [-3.0, 3.0]]) * DEG
BEYOND = WORKSPACE + np.array([-5.0, 5.0]) * DEG


def _uniform(rng: np.random.Generator, box: np.ndarray, n: int) -> np.ndarray:
    return rng.uniform(box[:, 0], box[:, 1], size=(n, 3))


def _corners(box: np.ndarray) -> np.ndarray:
    return np.array(np.meshgrid(*box, indexing="ij")).reshape(3, -1).T  # (8, 3)


def _grid(box: np.ndarray, n: int) -> np.ndarray:
    axes = [np.linspace(lo, hi, n) for lo, hi in box]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


# ---- the head-angle convention -------------------------------------------------------------------


def test_head_forward_signs_follow_the_convention() -> None:
    down, right = head_forward(np.array([[0.3, 0.0, 0.0], [0.0, 0.4, 0.0]]))
    assert down[1] < 0 and abs(down[0]) < 1e-15  # flexion > 0: chin to chest
    assert right[0] > 0 and abs(right[1]) < 1e-15  # rotation > 0: face turns right (+x)
    assert_allclose(head_forward(np.zeros(3)), [0.0, 0.0, 1.0])
    ear = head_matrix(np.array([0.0, 0.0, 0.2]))[:, 0]  # head right axis under roll > 0
    assert ear[1] < 0  # right ear drops towards the right shoulder


def test_head_angles_match_geometry_pitch_and_yaw() -> None:
    rng = np.random.default_rng(1)
    a = _uniform(rng, BEYOND, 500)
    pitch, yaw = pitch_yaw(head_forward(a)).T
    assert_allclose(yaw, a[:, 1], atol=1e-12)  # yaw = rotation exactly
    assert_allclose(np.tan(pitch), -np.tan(a[:, 0]) / np.cos(a[:, 1]), atol=1e-12)
    straight = a * [1, 0, 0]
    assert_allclose(pitch_yaw(head_forward(straight))[:, 0], -straight[:, 0], atol=1e-12)  # pitch = -flexion


def test_head_matrix_is_the_rotation_its_forward_gives_without_roll() -> None:
    rng = np.random.default_rng(2)
    a = _uniform(rng, BEYOND, 300)
    r = head_matrix(a)
    assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    assert_allclose(np.linalg.det(r), 1.0)
    assert_allclose(r[..., 2], head_forward(a), atol=1e-12)  # R @ (0, 0, 1) = forward
    no_roll = a * [1, 1, 0]
    assert_allclose(head_matrix(no_roll), head_rotation(head_forward(no_roll)), atol=1e-12)


def test_head_matrix_is_rotation_then_flexion_then_roll() -> None:
    """Ry(rotation) @ Rx(flexion) @ Rz(roll), each factor written out here."""
    rng = np.random.default_rng(5)
    for f, r, roll in _uniform(rng, BEYOND, 50):
        rx = np.array([[1, 0, 0], [0, np.cos(f), -np.sin(f)], [0, np.sin(f), np.cos(f)]])
        ry = np.array([[np.cos(r), 0, np.sin(r)], [0, 1, 0], [-np.sin(r), 0, np.cos(r)]])
        rz = np.array([[np.cos(roll), np.sin(roll), 0], [-np.sin(roll), np.cos(roll), 0], [0, 0, 1]])
        assert_allclose(head_matrix(np.array([f, r, roll])), ry @ rx @ rz, atol=1e-15)
    assert head_matrix(np.zeros((4, 5, 3))).shape == (4, 5, 3, 3)


def test_angles_from_forward_inverts_head_forward() -> None:
    rng = np.random.default_rng(3)
    a = _uniform(rng, BEYOND, 300) * [1, 1, 0]
    assert_allclose(angles_from_forward(head_forward(a)), a, atol=1e-12)
    assert_allclose(angles_from_forward(5.0 * head_forward(a[0])), a[0], atol=1e-12)  # any length
    assert_allclose(angles_from_forward(np.zeros(3)), np.zeros(3))


# ---- inverse and forward kinematics --------------------------------------------------------------


def test_zero_pose_is_zero_actuator_angles() -> None:
    assert_allclose(inverse(G, np.zeros(3)), np.zeros(3), atol=1e-12)
    assert_allclose(forward(G, np.zeros(3)), np.zeros(3), atol=1e-12)


@pytest.mark.parametrize("box", [WORKSPACE, BEYOND], ids=["workspace", "5deg-beyond"])
def test_forward_inverts_inverse_over_the_workspace(box: np.ndarray) -> None:
    rng = np.random.default_rng(4)
    a = np.concatenate([_uniform(rng, box, 2000), _grid(box, 9), _corners(box)])
    q = inverse(G, a)
    assert np.all(np.isfinite(q))
    assert_allclose(forward(G, q), a, atol=1e-9)


def test_inverse_inverts_forward() -> None:
    rng = np.random.default_rng(5)
    q = inverse(G, _uniform(rng, BEYOND, 1000)) + rng.normal(scale=0.01, size=(1000, 3))
    a = forward(G, q)
    assert np.all(np.isfinite(a))
    assert_allclose(inverse(G, a), q, atol=1e-10)


def test_forward_from_a_guess_and_batched_shapes() -> None:
    rng = np.random.default_rng(6)
    a = _uniform(rng, WORKSPACE, 24).reshape(2, 4, 3, 3)
    q = inverse(G, a)
    assert q.shape == a.shape
    assert_allclose(forward(G, q), a, atol=1e-9)
    assert_allclose(forward(G, q[0, 0, 0], guess=a[0, 0, 0] + 0.05), a[0, 0, 0], atol=1e-9)


def test_unreachable_poses_and_actuator_angles_are_nan() -> None:
    # 50° arcs reach joint directions within 100° of the actuated axis: 0.4 rad of rotation is beyond.
    short = replace(G, link1_arc=50 * DEG, link2_arc=50 * DEG)
    out = inverse(short, np.array([[0.2, 0.0, 0.0], [0.0, 0.4, 0.0]]))
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1]))
    out = forward(G, np.array([[3.0, 3.0, 3.0], [np.nan, 0.0, 0.0], [0.1, 0.0, 0.0]]))
    assert np.all(np.isnan(out[:2])) and np.all(np.isfinite(out[2]))


def test_actuators_need_bounded_speed_for_the_head_speed_limit() -> None:
    # The simulated brace's 3 rad/s actuator limit must cover 1 rad/s of head motion everywhere.
    rng = np.random.default_rng(7)
    a = _uniform(rng, BEYOND, 400)
    h = 1e-6
    jac = np.stack([(inverse(G, a + h * e) - inverse(G, a - h * e)) / (2 * h) for e in np.eye(3)], -1)
    assert np.linalg.norm(jac, ord=2, axis=(-2, -1)).max() < 3.0


# ---- the chain: rigid links, coupled translation --------------------------------------------------


def test_joint_points_keep_every_link_rigid() -> None:
    rng = np.random.default_rng(8)
    lengths = G.link_lengths
    zero = joint_points(G, np.zeros(3), np.zeros(3))
    for a in _uniform(rng, BEYOND, 50):
        p = joint_points(G, inverse(G, a), a)
        assert_allclose(p["shoulder"], zero["shoulder"])  # actuators are fixed to the shoulder ring
        assert_allclose(np.linalg.norm(p["elbow"] - p["shoulder"], axis=-1), lengths[:, 0], atol=1e-12)
        assert_allclose(np.linalg.norm(p["head"] - p["elbow"], axis=-1), lengths[:, 1], atol=1e-12)
        ring = p["head"] - p["head_centre"]  # the head ring moves rigidly with the head
        assert_allclose(ring, (head_matrix(a) @ (zero["head"] - zero["head_centre"]).T).T, atol=1e-12)
    assert_allclose(zero["shoulder_centre"], G.origin)
    assert_allclose(zero["head_centre"], np.add(G.origin, [0.0, G.head_height, 0.0]), atol=1e-12)


def test_head_ring_turns_about_the_pivot_with_small_coupled_translations() -> None:
    rng = np.random.default_rng(9)
    a = _uniform(rng, WORKSPACE, 2000)
    pivot = np.array([0.0, G.pivot_height, 0.0])
    centre0 = np.array([0.0, G.head_height, 0.0])
    about_pivot = pivot + head_matrix(a) @ (centre0 - pivot)
    spherical = replace(G, axis_offset=0.0)  # every leg's axes meet at the pivot: pure rotation
    assert_allclose(head_centre(spherical, a), about_pivot, atol=1e-12)
    shift = np.linalg.norm(head_centre(G, a) - about_pivot, axis=-1)
    assert 0.002 < shift.max() < 0.02  # metres: millimetres, not centimetres
    assert_allclose(head_centre(G, np.zeros(3)), centre0, atol=1e-12)


# ---- the geometry file ---------------------------------------------------------------------------


def test_shipped_yaml_holds_the_documented_defaults() -> None:
    assert load_geometry() == BraceGeometry()


def test_geometry_file_errors_are_clear(tmp_path: Path) -> None:
    path = tmp_path / "brace.yaml"
    text = Path("app/brace/brace.yaml").read_text()
    path.write_text(text + "extra_field: 1\n")
    with pytest.raises(ValueError, match="unknown fields \\['extra_field'\\]"):
        load_geometry(path)
    path.write_text(text.replace("head_angles: [120.0, 240.0, 0.0]", "head_angles: [120.0, 240.0]"))
    with pytest.raises(ValueError, match="head_angles needs 3 values"):
        load_geometry(path)
    path.write_text(text.replace("shoulder_radius: 0.16", "shoulder_radius: wide"))
    with pytest.raises(ValueError, match="must be a number"):
        load_geometry(path)


def test_legs_that_cannot_join_are_refused() -> None:
    # The joint directions lie ~90° from the actuated axes; two 20° arcs span at most 40°.
    with pytest.raises(ValueError, match="link arcs cannot join"):
        _ = replace(G, link1_arc=20 * DEG, link2_arc=20 * DEG).legs


def test_forward_and_inverse_jacobians_are_inverse_matrices() -> None:
    # Finite differences of each map on its own: d(forward)/dq @ d(inverse)/da = I at matching points.
    rng = np.random.default_rng(10)
    h = 1e-5
    for a in _uniform(rng, BEYOND, 20):
        q = inverse(G, a)
        j_inv = np.stack([(inverse(G, a + h * e) - inverse(G, a - h * e)) / (2 * h) for e in np.eye(3)], -1)
        j_fwd = np.stack([(forward(G, q + h * e) - forward(G, q - h * e)) / (2 * h) for e in np.eye(3)], -1)
        assert_allclose(j_fwd @ j_inv, np.eye(3), atol=1e-6)
