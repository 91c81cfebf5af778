"""Geometry: angles, rotations, focal points and ray-box hits against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from app.gaze.trial import Trial
from app.geometry import (
    DEFAULT_EYE_OFFSETS,
    DEFAULT_HEAD_ORIGIN,
    angle_between,
    direction_from_pitch_yaw,
    focal_point,
    focal_points_for_trial,
    head_rotation,
    normalize,
    pitch_yaw,
    ray_box_distance,
    ray_hits_box,
    rotate_rotvec,
    rotation_matrix_from_rotvec,
)


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    return normalize(rng.normal(size=(n, 3)))


# ---- normalize, angles ---------------------------------------------------------------------------


def test_normalize_keeps_zero_vectors_zero() -> None:
    v = np.array([[3.0, 0.0, 4.0], [0.0, 0.0, 0.0], [1e-300, 0.0, 0.0]])
    out = normalize(v)
    assert_allclose(out[0], [0.6, 0.0, 0.8])
    assert np.all(out[1:] == 0) and np.all(np.isfinite(out))


@pytest.mark.parametrize(
    ("v", "expected_deg"),
    [
        ((0, 0, 1), (0, 0)),
        ((0, 1, 1), (45, 0)),  # up is positive pitch
        ((1, 0, 1), (0, 45)),  # right is positive yaw
        ((-1, -1, 1), (-45, -45)),
        ((0, 0, -1), (180, 180)),  # atan2, not arctan: behind is +-180
    ],
)
def test_pitch_yaw_known_values(v: tuple[float, ...], expected_deg: tuple[float, float]) -> None:
    assert_allclose(np.degrees(pitch_yaw(np.array(v, dtype=float))), expected_deg, atol=1e-12)


def test_pitch_yaw_round_trip() -> None:
    rng = np.random.default_rng(42)
    angles = rng.uniform(-1.5, 1.5, size=(1000, 2))
    assert_allclose(pitch_yaw(direction_from_pitch_yaw(angles)), angles, atol=1e-12)
    v = normalize(rng.normal(size=(1000, 3)) + [0, 0, 3.0])
    v = v[v[:, 2] > 0]
    assert_allclose(direction_from_pitch_yaw(pitch_yaw(v)), v, atol=1e-12)
    # batched leading axes
    assert pitch_yaw(np.ones((4, 5, 3))).shape == (4, 5, 2)


def test_angle_between_matches_arccos_and_is_accurate_at_zero() -> None:
    rng = np.random.default_rng(1)
    a, b = _unit(rng, 500), _unit(rng, 500)
    assert_allclose(angle_between(a, b), np.arccos(np.clip(np.sum(a * b, 1), -1, 1)), atol=1e-7)
    tiny = np.array([1.0, 1e-9, 0.0])
    assert_allclose(angle_between(np.array([1.0, 0, 0]), tiny), 1e-9, rtol=1e-6)


# ---- rotations -----------------------------------------------------------------------------------


def test_rotvec_matrix_matches_scipy_including_tiny_angles() -> None:
    rng = np.random.default_rng(2)
    rv = np.concatenate(
        [rng.normal(size=(200, 3)), rng.normal(size=(20, 3)) * 1e-8, np.zeros((1, 3)), [[np.pi, 0, 0]]]
    )
    m = rotation_matrix_from_rotvec(rv)
    assert_allclose(m, Rotation.from_rotvec(rv).as_matrix(), atol=1e-12)
    assert_allclose(m @ np.swapaxes(m, -1, -2), np.broadcast_to(np.eye(3), m.shape), atol=1e-12)
    assert_allclose(np.linalg.det(m), 1.0, atol=1e-12)


def test_rotate_rotvec_matches_scipy_and_broadcasts() -> None:
    rng = np.random.default_rng(3)
    v, rv = rng.normal(size=(100, 3)), rng.normal(size=(100, 3))
    assert_allclose(rotate_rotvec(v, rv), Rotation.from_rotvec(rv).apply(v), atol=1e-12)
    one = np.array([0.1, -0.2, 0.3])
    assert_allclose(rotate_rotvec(v, one), Rotation.from_rotvec(one).apply(v), atol=1e-12)


def test_head_rotation_is_unity_look_rotation() -> None:
    rng = np.random.default_rng(4)
    f = _unit(rng, 500)
    r = head_rotation(f)
    assert r.shape == (500, 3, 3)
    assert_allclose(r @ [0.0, 0.0, 1.0], f, atol=1e-12)  # forward
    assert_allclose(r[:, 1, 0], 0.0, atol=1e-12)  # the head's x axis stays horizontal (no roll)
    assert np.all(r[:, 1, 1] >= -1e-12)  # head up never points below the horizon for |pitch| < 90
    assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    # Independent: yaw about world y after pitch about the head's x (elevation e up -> angle -e).
    yaw = np.arctan2(f[:, 0], f[:, 2])
    elev = np.arcsin(f[:, 1])
    expected = (
        Rotation.from_euler("y", yaw[:, None]).as_matrix()
        @ Rotation.from_euler("x", -elev[:, None]).as_matrix()
    )
    assert_allclose(r, expected, atol=1e-10)


def test_head_rotation_degenerate_forwards() -> None:
    r = head_rotation(np.array([[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 5.0]]))
    assert_allclose(r[0], np.eye(3))
    assert_allclose(r[3], np.eye(3))
    for m, f in ((r[1], [0, 1, 0]), (r[2], [0, -1, 0])):
        assert_allclose(m[:, 2], f, atol=1e-12)
        assert_allclose(m[:, 0], [1, 0, 0], atol=1e-12)
        assert_allclose(np.linalg.det(m), 1.0)


# ---- focal point ---------------------------------------------------------------------------------


def _closest_midpoint_bruteforce(
    p_l: np.ndarray, g_l: np.ndarray, p_r: np.ndarray, g_r: np.ndarray
) -> np.ndarray:
    def cost(st: np.ndarray) -> float:
        d = p_l + st[0] * g_l - (p_r + st[1] * g_r)
        return float(d @ d)

    res = minimize(cost, x0=np.zeros(2), method="BFGS", options={"gtol": 1e-12})
    return 0.5 * (p_l + res.x[0] * g_l + p_r + res.x[1] * g_r)


def test_focal_point_matches_numerical_closest_points() -> None:
    rng = np.random.default_rng(5)
    n = 40
    p_l, p_r = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    g_l, g_r = _unit(rng, n), _unit(rng, n)
    points, valid = focal_point(p_l, g_l * 3.0, p_r, g_r)  # direction length must not matter
    assert valid.all()
    expected = np.array([_closest_midpoint_bruteforce(*a) for a in zip(p_l, g_l, p_r, g_r, strict=True)])
    assert_allclose(points, expected, atol=1e-5)


def test_focal_point_known_intersection_and_batching() -> None:
    target = np.array([0.3, 1.5, 2.0])
    p_l, p_r = np.array([-0.032, 1.35, 0.0]), np.array([0.032, 1.35, 0.0])
    points, valid = focal_point(p_l, target - p_l, p_r, target - p_r)
    assert valid and points.shape == (3,)
    assert_allclose(points, target, atol=1e-12)
    batch = np.broadcast_to(target - p_l, (2, 5, 3))
    pts, ok = focal_point(p_l, batch, p_r, np.broadcast_to(target - p_r, (2, 5, 3)))
    assert pts.shape == (2, 5, 3) and ok.shape == (2, 5) and ok.all()


def test_focal_point_parallel_and_closed_eyes_are_invalid() -> None:
    p_l = np.array([[-0.03, 0, 0], [-0.03, 0, 0], [-0.03, 0, 0], [-0.03, 0, 0]])
    p_r = p_l * [-1, 1, 1]
    g_l = np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, 0.0], [0.01, 0, 1.0]])
    g_r = np.array([[0, 0, 2.0], [0, 0, -1.0], [0, 0, 1.0], [-0.01, 0, 1.0]])
    points, valid = focal_point(p_l, g_l, p_r, g_r)
    assert valid.tolist() == [False, False, False, True]
    assert np.isnan(points[:3]).all()
    assert_allclose(points[3], [0, 0, 3.0], atol=1e-9)  # slightly converging: 3 m ahead


def _trial_looking_at(target: np.ndarray, forward: np.ndarray) -> Trial:
    n = len(target)
    r = head_rotation(forward)
    eyes = []
    for offset in DEFAULT_EYE_OFFSETS:
        pos = r @ offset + DEFAULT_HEAD_ORIGIN
        eyes.append(np.einsum("nji,nj->ni", r, normalize(target - pos)))  # R^T (world -> head)
    ones = np.ones(n, dtype=bool)
    return Trial(
        "t", "linear_pursuit", 0, np.arange(n) * 8.0, eyes[0], eyes[1], normalize(forward), ones, ones
    )


def test_focal_points_for_trial_recovers_the_fixated_point() -> None:
    rng = np.random.default_rng(6)
    n = 50
    forward = normalize(rng.normal(size=(n, 3)) * [0.3, 0.3, 0.1] + [0, 0, 1])
    target = (
        DEFAULT_HEAD_ORIGIN + forward * rng.uniform(0.5, 3.0, size=(n, 1)) + rng.normal(size=(n, 3)) * 0.1
    )
    points, measured = focal_points_for_trial(_trial_looking_at(target, forward))
    assert measured.all()
    assert_allclose(points, target, atol=1e-8)


def test_focal_points_for_trial_fills_blinks_and_drops_points_behind_the_head() -> None:
    n = 6
    forward = np.tile([0.0, 0.0, 1.0], (n, 1))
    target = np.array([[0, 1.35, float(z)] for z in (1, 2, 3, 4, 5, 6)])
    trial = _trial_looking_at(target, forward)
    valid_l = np.array([True, True, False, False, True, True])
    trial = Trial(
        "t",
        "linear_pursuit",
        0,
        trial.t_ms,
        np.where(valid_l[:, None], trial.eye_left, 0.0),
        trial.eye_right,
        trial.head,
        valid_l,
        trial.valid_right,
    )
    points, measured = focal_points_for_trial(trial)
    assert measured.tolist() == valid_l.tolist()
    assert_allclose(points[:, 2], [1, 2, 3, 4, 5, 6], atol=1e-9)  # linear refill 2 -> 5
    # Diverging rays meet behind the head: that row is refilled from its neighbours.
    eye_l = trial.eye_left.copy()
    eye_l[4] = normalize(np.array([-0.3, 0.0, 1.0]))
    trial = Trial("t", "linear_pursuit", 0, trial.t_ms, eye_l, trial.eye_right, trial.head, valid_l, valid_l)
    points, measured = focal_points_for_trial(trial)
    assert not measured[4] and measured[5]
    assert_allclose(points[2:5, 2], [2 + 4 / 4, 2 + 8 / 4, 2 + 12 / 4], atol=1e-9)


# ---- ray vs box ----------------------------------------------------------------------------------


def _sampled_hits(o: np.ndarray, d: np.ndarray, c: np.ndarray, h: float, t_max: float) -> np.ndarray:
    """Brute force: does any of the points o + t d, t in [0, t_max] every 5 mm, lie in each box?"""
    t = np.linspace(0.0, t_max, int(t_max / 0.005) + 1)
    pts = o[:, None, :] + t[None, :, None] * d[:, None, :]  # (N, T, 3)
    return np.stack([np.all(np.abs(pts - ck) <= h, axis=-1).any(axis=1) for ck in c], axis=1)


def test_ray_hits_box_matches_sampling_along_the_ray() -> None:
    rng = np.random.default_rng(7)
    n, k, h = 300, 4, 0.5
    o = rng.uniform(-3, 3, size=(n, 3))
    c = rng.uniform(-3, 3, size=(k, 3))
    # Aim each ray roughly at a random box (or away from it) so hits, misses and grazes all occur.
    aim = c[rng.integers(0, k, n)] - o + rng.normal(size=(n, 3)) * 0.6
    d = normalize(aim * rng.choice([1.0, 1.0, -1.0], size=(n, 1)))
    hits = ray_hits_box(o, d, c, h)
    assert hits.shape == (n, k)
    must = _sampled_hits(o, d, c, h - 0.01, 20.0)  # a sampled point is inside: a certain hit
    may = _sampled_hits(o, d, c, h + 0.01, 20.0)  # within 1 cm of the box: either answer is fine
    assert np.all(hits[must]) and not np.any(hits[~may])
    assert must.sum() > 50 and (~may).sum() > 200  # the sample has both cases
    # The distance is where the ray enters the box.
    dist = ray_box_distance(o, d, c, h)
    idx = np.argwhere(hits)
    entry = o[idx[:, 0]] + dist[hits][:, None] * d[idx[:, 0]]
    assert np.all(np.abs(entry - c[idx[:, 1]]).max(axis=1) <= h + 1e-9)


def test_ray_hits_box_edge_cases() -> None:
    c = np.array([[0.0, 0.0, 5.0]])
    o = np.zeros((6, 3))
    d = np.array(
        [
            [0, 0, 1.0],  # straight at it (axis-parallel: two zero components)
            [0, 0, -1.0],  # away from it: a box behind is not hit
            [0, 0.5 / 5, 1.0],  # grazes the top edge
            [0, 0.6 / 5, 1.0],  # passes above
            [0, 0, 0.0],  # no direction
            [np.nan, 0, 1.0],
        ]
    )
    assert ray_hits_box(o, d, c, 0.5)[:, 0].tolist() == [True, False, True, False, False, False]
    assert_allclose(ray_box_distance(o[:1], d[:1], c, 0.5), [[4.5]])
    # Origin inside the box: a hit at distance 0; max_distance cuts far boxes.
    assert_allclose(ray_box_distance(np.array([0, 0, 5.2]), np.array([1.0, 0, 0]), c, 0.5), [0.0])
    assert not ray_hits_box(np.zeros(3), np.array([0, 0, 1.0]), c, 0.5, max_distance=4.0)[0]
    # Per-box and per-axis half sizes, batched leading axes.
    centers = np.array([[0, 0.8, 5.0], [0, 0.8, 5.0]])
    assert ray_hits_box(np.zeros(3), np.array([0, 0, 1.0]), centers, np.array([0.5, 1.0])).tolist() == [
        False,
        True,
    ]
    assert ray_hits_box(
        np.zeros(3), np.array([0, 0, 1.0]), centers, np.array([[1, 0.5, 1], [1, 1, 1]])
    ).tolist() == [
        False,
        True,
    ]
    batch = ray_hits_box(
        np.zeros((2, 3, 3)), np.tile([0, 0, 1.0], (2, 3, 1)), np.zeros((2, 3, 5, 3)) + c, 0.5
    )
    assert batch.shape == (2, 3, 5) and batch.all()


def test_head_rotation_of_one_vector_equals_the_batched_path() -> None:
    rng = np.random.default_rng(7)
    v = rng.normal(size=(500, 3))
    v[0], v[1], v[2], v[3] = 0.0, [0, 1, 0], [0, -2, 0], [1e-14, 0, 0]
    batched = head_rotation(v)
    single = np.stack([head_rotation(x) for x in v])
    np.testing.assert_allclose(single, batched, atol=1e-15)


def test_single_vector_paths_equal_the_batched_ones() -> None:
    """normalize, pitch_yaw and direction_from_pitch_yaw on one vector take plain floats: the same values."""
    rng = np.random.default_rng(8)
    v = rng.normal(size=(500, 3))
    v[0], v[1], v[2] = 0.0, [1e-13, 0, 0], [0, 0, -1.0]
    angles = rng.uniform(-1.5, 1.5, size=(500, 2))
    for name, fn, data in (
        ("normalize", normalize, v),
        ("pitch_yaw", pitch_yaw, v),
        ("direction_from_pitch_yaw", direction_from_pitch_yaw, angles),
    ):
        single = np.stack([fn(x) for x in data])
        # Equal up to the last bit's rounding: numpy's SIMD trig can differ from its scalar path.
        np.testing.assert_allclose(single, fn(data), rtol=0, atol=1e-14, err_msg=name)


def test_focal_point_of_one_pair_equals_the_batched_solve() -> None:
    rng = np.random.default_rng(9)
    n = 500
    p_l, p_r = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    g_l, g_r = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    g_l[0] = 0.0  # a closed eye
    g_r[1] = 2.0 * g_l[1]  # parallel rays
    g_r[2] = g_l[2] + 1e-7  # nearly parallel: ill-conditioned, still valid
    batched, ok = focal_point(p_l, g_l, p_r, g_r)
    for i in range(n):
        point, valid = focal_point(p_l[i], g_l[i], p_r[i], g_r[i])
        assert point.shape == (3,) and valid.shape == () and bool(valid) == bool(ok[i])
        if ok[i]:
            scale = 1.0 + np.abs(batched[i]).max()
            tol = 1e-6 if i == 2 else 1e-12
            assert_allclose(point, batched[i], rtol=0, atol=tol * scale)
        else:
            assert np.isnan(point).all()
    assert not ok[0] and not ok[1] and ok[2]
