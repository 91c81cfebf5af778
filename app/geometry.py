"""Frames, pitch/yaw, rotations, the focal point of two gaze rays and ray-box hits.

One frame everywhere (DESIGN.md "Frames and units"): Unity's world/head frame with x un-mirrored,
x right, y up, z forward, metres, radians. Every function is vectorized over leading axes (..., 3).
"""

from __future__ import annotations

import math

import numpy as np

from app.gaze.trial import Trial

# Spec D.1: typical eye offsets in the head frame (left, right), metres: ±IPD/2 in x, behind the
# head origin in z. The raw recordings have no per-user offsets, so these are the defaults.
DEFAULT_EYE_OFFSETS = np.array([[-0.032, 0.0, -0.025], [0.032, 0.0, -0.025]], dtype=np.float64)
# Spec D.1 / A.2: the head sits about 1.32-1.38 m above the Player rig at the world origin.
DEFAULT_HEAD_ORIGIN = np.array([0.0, 1.35, 0.0], dtype=np.float64)
WORLD_UP = np.array([0.0, 1.0, 0.0], dtype=np.float64)

# Rays whose |g_l x g_r| (unit inputs) falls below this are treated as parallel: the focal point is
# then undefined (or arbitrarily far) and is marked invalid rather than extrapolated.
PARALLEL_EPS = 1e-9
_ZERO_EPS = 1e-12


def normalize(v: np.ndarray) -> np.ndarray:
    """Unit vectors along the last axis; zero (or near-zero) vectors stay exactly zero.

    Zero is the recordings' "closed eye" value, so it must survive normalization instead of
    becoming NaN.
    """
    v = np.asarray(v, dtype=np.float64)
    if v.shape == (3,):  # the live loops' single vectors: plain floats, same numbers
        return np.array(unit_one(*v.tolist()))
    # sqrt(add.reduce(v * v)) is what np.linalg.norm computes here, without its dispatch.
    n = np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))
    safe = n > _ZERO_EPS
    return np.where(safe, v / np.where(safe, n, 1.0), 0.0)


def pitch_yaw(v: np.ndarray) -> np.ndarray:
    """(..., 3) directions -> (..., 2) [pitch, yaw]; pitch = atan2(y, z) up +, yaw = atan2(x, z) right +."""
    v = np.asarray(v, dtype=np.float64)
    assert v.shape[-1] == 3, f"expected (..., 3), got {v.shape}"
    if v.ndim == 1:  # math.atan2 and np.arctan2 agree to the bit
        x, y, z = v.tolist()
        return np.array([math.atan2(y, z), math.atan2(x, z)])
    out = np.empty(v.shape[:-1] + (2,))
    np.arctan2(v[..., 1], v[..., 2], out=out[..., 0])
    np.arctan2(v[..., 0], v[..., 2], out=out[..., 1])
    return out


def direction_from_pitch_yaw(angles: np.ndarray) -> np.ndarray:
    """(..., 2) [pitch, yaw] -> (..., 3) unit direction; inverse of `pitch_yaw` for |pitch|, |yaw| < pi/2.

    Uses (sin yaw cos pitch, sin pitch cos yaw, cos pitch cos yaw), i.e. (tan yaw, tan pitch, 1)
    scaled, without the tan singularity.
    """
    a = np.asarray(angles, dtype=np.float64)
    assert a.shape[-1] == 2, f"expected (..., 2), got {a.shape}"
    if a.ndim == 1:  # math's sin/cos agree with numpy's to the bit
        return np.array(direction_one(*a.tolist()))
    p, y = a[..., 0], a[..., 1]
    cp, cy = np.cos(p), np.cos(y)
    v = np.empty(a.shape[:-1] + (3,))
    np.multiply(np.sin(y), cp, out=v[..., 0])
    np.multiply(np.sin(p), cy, out=v[..., 1])
    np.multiply(cp, cy, out=v[..., 2])
    return normalize(v)


Vec3 = tuple[float, float, float]


# Plain-float forms of the functions here, for code that runs once per live sample: numpy costs
# ~1-5 µs a call on a single vector, these a fraction of that. Same operations, same order.


def unit_one(x: float, y: float, z: float) -> Vec3:
    """`normalize` of one vector (zero, or near-zero, stays exactly zero)."""
    n = math.sqrt(x * x + y * y + z * z)
    return (x / n, y / n, z / n) if n > _ZERO_EPS else (0.0, 0.0, 0.0)


def direction_one(pitch: float, yaw: float) -> Vec3:
    """`direction_from_pitch_yaw` of one [pitch, yaw]."""
    cp, cy = math.cos(pitch), math.cos(yaw)
    return unit_one(math.sin(yaw) * cp, math.sin(pitch) * cy, cp * cy)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (radians) between vectors along the last axis; atan2 form, accurate near 0 and pi."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def rotation_matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors (axis * angle) -> (..., 3, 3) matrices (Rodrigues' formula).

    Same numbers as scipy's `Rotation.from_rotvec(...).as_matrix()`; the spec's rollout (D.3) builds
    head rotations this way.
    """
    r = np.asarray(rotvec, dtype=np.float64)
    assert r.shape[-1] == 3, f"expected (..., 3), got {r.shape}"
    theta = np.linalg.norm(r, axis=-1)[..., None, None]  # (..., 1, 1)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    zero = np.zeros_like(x)
    k = np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2
    )  # (..., 3, 3) cross-product matrix of r (not of the unit axis)
    small = theta < 1e-6
    t = np.where(small, 1.0, theta)
    # sin(t)/t and (1 - cos t)/t^2, with their Taylor limits near zero.
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(t)) / t**2)
    return np.eye(3) + a * k + b * (k @ k)


def rotate_rotvec(v: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by rotation vectors (..., 3) (broadcast), as in the spec's rollout step."""
    m = rotation_matrix_from_rotvec(rotvec)
    return np.einsum("...ij,...j->...i", m, np.asarray(v, dtype=np.float64))


def head_rotation(forward: np.ndarray) -> np.ndarray:
    """Head-to-world rotation (..., 3, 3) for head forward vectors (..., 3), no roll.

    Unity's `LookRotation(forward, up=world y)`: columns are right = normalize(up x f),
    up' = f x right, f. So R @ (0, 0, 1) = forward and R's x axis stays horizontal. When forward is
    (anti)parallel to world up the right axis falls back to world x; a zero forward gives identity.
    """
    if np.ndim(forward) == 1:
        return _head_rotation_one(np.asarray(forward, dtype=np.float64))
    f = normalize(forward)
    right = np.cross(WORLD_UP, f)
    rn = np.linalg.norm(right, axis=-1, keepdims=True)
    degenerate = rn < 1e-9
    right = np.where(degenerate, np.array([1.0, 0.0, 0.0]), right / np.where(degenerate, 1.0, rn))
    # A zero forward has a degenerate right axis too (world x), so this yields the identity.
    f = np.where(np.linalg.norm(f, axis=-1, keepdims=True) < 0.5, np.array([0.0, 0.0, 1.0]), f)
    up = np.cross(f, right)
    return np.stack([right, up, f], axis=-1)


def _head_rotation_one(forward: np.ndarray) -> np.ndarray:
    """`head_rotation` for one (3,) vector in plain floats: the live loops call it every tick, and
    numpy's vectorized path costs ~20x more for a single vector. Same numbers, same fallbacks."""
    axes = head_axes(*(float(c) for c in forward))
    if axes is None:  # zero forward: identity, as the vectorized path gives
        return np.eye(3)
    (rx, ry, rz), (ux, uy, uz), (fx, fy, fz) = axes
    return np.array([[rx, ux, fx], [ry, uy, fy], [rz, uz, fz]])


def head_axes(fx: float, fy: float, fz: float) -> tuple[Vec3, Vec3, Vec3] | None:
    """The columns (right, up, forward) of `head_rotation` for one forward, in plain floats; None
    for a zero forward (whose rotation is the identity). For per-sample code that goes on to use
    the axes in float arithmetic."""
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if n <= _ZERO_EPS:
        return None
    fx, fy, fz = fx / n, fy / n, fz / n
    rn = math.sqrt(fz * fz + fx * fx)  # |world_up x f|, with world_up x f = (fz, 0, -fx)
    if rn < 1e-9:
        rx, ry, rz = 1.0, 0.0, 0.0
    else:
        rx, ry, rz = fz / rn, 0.0, -fx / rn
    up = (fy * rz - fz * ry, fz * rx - fx * rz, fx * ry - fy * rx)  # f x right
    return (rx, ry, rz), up, (fx, fy, fz)


def focal_point(
    p_l: np.ndarray, g_l: np.ndarray, p_r: np.ndarray, g_r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint of the shortest segment between the two gaze rays (the paper's focal point, spec D.2).

    g_f = normalize(g_l x g_r); solve c_l g_l - c_r g_r + c_f g_f = p_r - p_l (batched 3x3);
    point = p_l + c_l g_l + (c_f / 2) g_f.

    Args:
        p_l, p_r: (..., 3) eye positions (broadcast against each other and the directions).
        g_l, g_r: (..., 3) gaze directions (any length; zero = closed eye).

    Returns:
        points (..., 3) and valid (...,) bool. Rows with a closed eye (zero direction) or parallel
        rays (|g_l x g_r| < PARALLEL_EPS after normalizing, where the "closest point" runs off to
        infinity) are invalid and hold NaN. Valid points may lie behind the eyes when the rays
        diverge; callers filter by depth (as `focal_points_for_trial` does).
    """
    args = [np.asarray(a, dtype=np.float64) for a in (p_l, g_l, p_r, g_r)]
    if all(a.shape == (3,) for a in args):  # the live loop's one pair of rays, in plain floats
        return _focal_point_one(*(a.tolist() for a in args))
    p_l, g_l, p_r, g_r = np.broadcast_arrays(*args)
    gl = normalize(g_l)
    gr = normalize(g_r)
    cross = np.cross(gl, gr)
    cn = np.linalg.norm(cross, axis=-1)
    open_ = (np.linalg.norm(gl, axis=-1) > 0.5) & (np.linalg.norm(gr, axis=-1) > 0.5)
    valid = open_ & (cn >= PARALLEL_EPS)
    gf = cross / np.where(valid, cn, 1.0)[..., None]
    a = np.stack([gl, -gr, gf], axis=-1)  # (..., 3, 3), columns are the unknowns' directions
    # Singular rows would make the whole batched solve fail, so give them an identity system.
    a = np.where(valid[..., None, None], a, np.eye(3))
    c = np.linalg.solve(a, (p_r - p_l)[..., None])[..., 0]  # (..., 3) = c_l, c_r, c_f
    points = p_l + c[..., :1] * gl + 0.5 * c[..., 2:3] * gf
    return np.where(valid[..., None], points, np.nan), valid


def _focal_point_one(
    p_l: list[float], g_l: list[float], p_r: list[float], g_r: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    """`focal_point` for one pair of (3,) rays: the batched solve is ~100x this for a single row.

    Same system, solved in closed form: g_f is a unit vector orthogonal to g_l and g_r, so dotting
    the system with g_f gives c_f = g_f . b, and with g_l and g_r a 2x2 system whose determinant
    is -|g_l x g_r|^2 (b = p_r - p_l). Agrees with the solve to rounding.
    """
    lx, ly, lz = g_l
    rx, ry, rz = g_r
    nl = math.sqrt(lx * lx + ly * ly + lz * lz)
    nr = math.sqrt(rx * rx + ry * ry + rz * rz)
    if not (nl > _ZERO_EPS and nr > _ZERO_EPS):  # a closed eye (normalize keeps it zero)
        return np.full(3, np.nan), np.array(False)
    lx, ly, lz = lx / nl, ly / nl, lz / nl
    rx, ry, rz = rx / nr, ry / nr, rz / nr
    cx, cy, cz = ly * rz - lz * ry, lz * rx - lx * rz, lx * ry - ly * rx
    cn2 = cx * cx + cy * cy + cz * cz
    cn = math.sqrt(cn2)
    if not cn >= PARALLEL_EPS:
        return np.full(3, np.nan), np.array(False)
    fx, fy, fz = cx / cn, cy / cn, cz / cn
    bx, by, bz = p_r[0] - p_l[0], p_r[1] - p_l[1], p_r[2] - p_l[2]
    k = lx * rx + ly * ry + lz * rz
    u = lx * bx + ly * by + lz * bz  # c_l - k c_r = g_l . b
    w = rx * bx + ry * by + rz * bz  # k c_l - c_r = g_r . b
    c_l = (u - k * w) / cn2  # 1 - k^2 = |g_l x g_r|^2 for unit rays
    half_f = 0.5 * (fx * bx + fy * by + fz * bz)
    point = [
        p_l[0] + c_l * lx + half_f * fx,
        p_l[1] + c_l * ly + half_f * fy,
        p_l[2] + c_l * lz + half_f * fz,
    ]
    return np.array(point), np.array(True)


def focal_points_for_trial(
    trial: Trial,
    eye_offsets: np.ndarray = DEFAULT_EYE_OFFSETS,
    head_origin: np.ndarray = DEFAULT_HEAD_ORIGIN,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-row gaze target point of a trial, following spec D.2 (default mode).

    The raw recordings carry no head position or rotation, so the head frame is
    `head_rotation(trial.head)` (no roll) at `head_origin`.

    Steps: open = both eyes valid (tracker masks, so blink-repaired trials behave the same);
    eye positions R·offset + origin, directions R·eye_in_head; focal point on open rows; keep
    only points with z > origin z; fill every other row linearly from the kept ones (hold at the
    ends). D.2 fills blink rows first and drops behind-the-head points after, in two passes; one
    pass over the rows that are both open and in front gives the same points except next to a
    behind-the-head point, which D.2 would let leak into the neighbouring blink fill.

    Args:
        trial: the trial (its validity masks decide which rows are measured).
        eye_offsets: (2, 3) left and right eye positions in the head frame.
        head_origin: (3,) or (N, 3) head position in the world.

    Returns:
        points (N, 3), filled on every row (NaN everywhere if no row qualifies), and measured (N,)
        bool: rows whose point was computed from open eyes and lies in front of the head.
    """
    # Local import: app.gaze.blinks imports this module.
    from app.gaze.blinks import fill_gaps_linear

    offsets = np.asarray(eye_offsets, dtype=np.float64)
    assert offsets.shape == (2, 3), f"eye_offsets must be (2, 3), got {offsets.shape}"
    n = len(trial)
    origin = np.broadcast_to(np.asarray(head_origin, dtype=np.float64), (n, 3))
    r = head_rotation(trial.head)  # (N, 3, 3)
    p_l = r @ offsets[0] + origin
    p_r = r @ offsets[1] + origin
    g_l = np.einsum("nij,nj->ni", r, trial.eye_left)
    g_r = np.einsum("nij,nj->ni", r, trial.eye_right)
    points, ok = focal_point(p_l, g_l, p_r, g_r)
    with np.errstate(invalid="ignore"):  # NaN rows compare False
        measured = ok & trial.valid_left & trial.valid_right & (points[:, 2] > origin[:, 2])
    return fill_gaps_linear(points, measured), measured


def ray_box_distance(
    origins: np.ndarray,
    dirs: np.ndarray,
    centers: np.ndarray,
    half_size: float | np.ndarray,
    max_distance: float = np.inf,
) -> np.ndarray:
    """Distance along each ray to each axis-aligned box (slab method); inf where the ray misses.

    Only forward hits count (t >= 0). A ray starting inside a box hits it at distance 0 (Unity's
    raycast would ignore a collider it starts in; in the tasks the eye is never inside a cube).
    The distance is in units of |dir|, so pass unit directions to get metres. Zero or non-finite
    directions hit nothing.

    Args:
        origins: (..., 3) ray origins.
        dirs: (..., 3) ray directions.
        centers: (..., K, 3) box centres.
        half_size: scalar, per box (..., K), or per box and axis with centers' ndim (..., K, 3);
            0.5 for the tasks' 1 m cubes.
        max_distance: hits farther than this are misses (DC raycasts to 999 m).

    Returns:
        (..., K) float64 entry distances.
    """
    o = np.asarray(origins, dtype=np.float64)[..., None, :]  # (..., 1, 3)
    d = np.asarray(dirs, dtype=np.float64)[..., None, :]
    c = np.asarray(centers, dtype=np.float64)
    h = np.asarray(half_size, dtype=np.float64)
    if h.ndim < c.ndim:
        h = h[..., None]  # scalar or per-box (..., K) half size -> the same on every axis
    lo = c - h - o  # (..., K, 3) slab bounds relative to the origin
    hi = c + h - o
    moving = d != 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = lo / d
        t2 = hi / d
    inside = (lo <= 0) & (hi >= 0)
    # Axes the ray does not move along: the slab is either always (inside) or never crossed.
    t_near = np.where(moving, np.minimum(t1, t2), np.where(inside, -np.inf, np.inf))
    t_far = np.where(moving, np.maximum(t1, t2), np.where(inside, np.inf, -np.inf))
    enter = t_near.max(axis=-1)
    leave = t_far.min(axis=-1)
    usable = np.all(np.isfinite(d), axis=-1) & np.any(moving, axis=-1)
    hit = usable & (leave >= np.maximum(enter, 0.0)) & (np.maximum(enter, 0.0) <= max_distance)
    return np.where(hit, np.maximum(enter, 0.0), np.inf)


def ray_hits_box(
    origins: np.ndarray,
    dirs: np.ndarray,
    centers: np.ndarray,
    half_size: float | np.ndarray,
    max_distance: float = np.inf,
) -> np.ndarray:
    """(..., K) bool: does each ray hit each axis-aligned box ahead of it (see `ray_box_distance`)."""
    return np.isfinite(ray_box_distance(origins, dirs, centers, half_size, max_distance))
