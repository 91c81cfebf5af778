"""The DC gaze hit test (spec A.2): the first 1 m cube collider a gaze ray meets, up to 999 m.

Unity's raycast returns the nearest collider along the ray, so a distractor in front blocks a target.
Search cubes are rotated to face the origin and their box colliders rotate with them, so those rays
are tested in each cube's own frame; pursuit cubes are axis-aligned.
"""

from __future__ import annotations

import math

import numpy as np

from app.geometry import ray_box_distance

HALF_SIZE = 0.5  # every DataCollection cube is a unit box
RAY_LENGTH = 999.0  # DC's Physics.Raycast maximum distance
_SPHERE = math.sqrt(3.0) * HALF_SIZE  # radius of a cube's bounding sphere
_SPHERE2 = _SPHERE * _SPHERE


def hit_distances(
    origins: np.ndarray, dirs: np.ndarray, centers: np.ndarray, rotations: np.ndarray | None = None
) -> np.ndarray:
    """Entry distance along each gaze ray to each cube; inf where it misses.

    Args:
        origins: (..., 3) ray origins, world.
        dirs: (..., 3) ray directions (unit for metres; zero = eyes closed, hits nothing).
        centers: (..., K, 3) cube centres.
        rotations: (..., K, 3, 3) cube-to-world rotations, or None for axis-aligned cubes.

    Returns:
        (..., K) float64 distances.
    """
    if rotations is None:
        return ray_box_distance(origins, dirs, centers, HALF_SIZE, RAY_LENGTH)
    rel = np.asarray(origins, dtype=np.float64)[..., None, :] - centers  # (..., K, 3)
    o_local = np.einsum("...kji,...kj->...ki", rotations, rel)  # R^T (o - c)
    d_local = np.einsum("...kji,...j->...ki", rotations, np.asarray(dirs, dtype=np.float64))
    zero = np.zeros(o_local.shape[:-1] + (1, 3))  # each cube at its own frame's origin
    return ray_box_distance(o_local, d_local, zero, HALF_SIZE, RAY_LENGTH)[..., 0]


def first_hits(distances: np.ndarray) -> np.ndarray:
    """(..., K) entry distances -> (...,) index of the nearest cube hit, -1 where none is hit."""
    return np.where(np.isfinite(distances.min(axis=-1)), np.argmin(distances, axis=-1), -1)


def first_hit(
    origin: np.ndarray, direction: np.ndarray, centers: np.ndarray, rotations: np.ndarray | None = None
) -> int:
    """One frame's hit test: index of the first cube the ray (3,) meets among centers (K, 3), or -1.

    A cheap broad phase keeps the 90 Hz live loop light: a cube can only be hit if the ray passes
    within its bounding sphere, ahead of the eye; a lone candidate whose inscribed sphere the ray
    crosses is surely hit. Only the other frames run the exact box test.
    """
    # The broad phase in plain floats: for a handful of cubes numpy's per-call overhead is most of
    # the cost (six cubes: ~35 µs vectorized, a few µs this way).
    dx, dy, dz = np.asarray(direction, dtype=np.float64).tolist()
    dd = dx * dx + dy * dy + dz * dz
    if not dd > 0.0 or not math.isfinite(dd):
        return -1
    ox, oy, oz = np.asarray(origin, dtype=np.float64).tolist()
    norm = math.sqrt(dd)
    near: list[int] = []
    lone = False
    for i, (cx, cy, cz) in enumerate(np.asarray(centers, dtype=np.float64).tolist()):
        rx, ry, rz = cx - ox, cy - oy, cz - oz
        along = (rx * dx + ry * dy + rz * dz) / norm  # distance of the centre along the ray
        off2 = (rx * rx + ry * ry + rz * rz) - along * along  # squared distance off the ray
        if off2 < _SPHERE2 and along > -_SPHERE:
            near.append(i)
            lone = off2 < HALF_SIZE * HALF_SIZE and 0.0 < along < RAY_LENGTH
    if not near:
        return -1
    if len(near) == 1 and lone:
        return near[0]
    idx = np.array(near)
    dist = hit_distances(origin, direction, centers[idx], None if rotations is None else rotations[idx])
    j = int(dist.argmin())
    return int(idx[j]) if math.isfinite(dist[j]) else -1
