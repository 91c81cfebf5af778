"""The internal frame (x right, y up, z forward) to viser's right-handed z-up frame, and back.

DESIGN.md "Frames and units": the viewer boundary maps (x, y, z) -> (x, z, y) and nothing else does.
That map M swaps y and z; it is its own inverse and a reflection (det M = -1). A pose (R, t) acting
on local points p (world = R p + t) becomes (M R M, M t) acting on M p, and M R M is a proper
rotation again. Its quaternion follows from conjugating by a reflection: the rotation axis a becomes
-M a with the same angle, so (w, x, y, z) -> (w, -x, -z, -y). Every function here is its own
inverse and vectorized over leading axes.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

SWAP_YZ = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])  # M: (x, y, z) -> (x, z, y)


def to_viser_points(points: np.ndarray) -> np.ndarray:
    """(..., 3) positions or directions -> (..., 3) in viser's frame (float64 copies)."""
    p = np.asarray(points, dtype=np.float64)
    assert p.shape[-1] == 3, f"expected (..., 3), got {p.shape}"
    return p[..., [0, 2, 1]]


def to_viser_matrices(rotations: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> M R M, the same rotation seen in viser's frame."""
    r = np.asarray(rotations, dtype=np.float64)
    assert r.shape[-2:] == (3, 3), f"expected (..., 3, 3), got {r.shape}"
    return r[..., [0, 2, 1], :][..., :, [0, 2, 1]]


def to_viser_wxyz(wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions (scalar first) -> the quaternions of M R M: (w, -x, -z, -y)."""
    q = np.asarray(wxyz, dtype=np.float64)
    assert q.shape[-1] == 4, f"expected (..., 4), got {q.shape}"
    return q[..., [0, 1, 3, 2]] * np.array([1.0, -1.0, -1.0, -1.0])


def wxyz_from_matrix(rotations: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions, scalar first (viser's order)."""
    r = np.asarray(rotations, dtype=np.float64)
    assert r.shape[-2:] == (3, 3), f"expected (..., 3, 3), got {r.shape}"
    q = Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    return q.reshape(*r.shape[:-2], 4)


def wxyz_from_columns(
    x: tuple[float, float, float], y: tuple[float, float, float], z: tuple[float, float, float]
) -> tuple[float, float, float, float]:
    """The unit quaternion (scalar first) of the rotation matrix with columns x, y, z, in plain
    floats for one pose a tick. viser's `SO3.from_matrix` (Mike Day, "Converting a Rotation Matrix
    to a Quaternion"): the same four cases, choice and sign."""
    m00, m01, m02 = x[0], y[0], z[0]
    m10, m11, m12 = x[1], y[1], z[1]
    m20, m21, m22 = x[2], y[2], z[2]
    if m22 < 0:
        if m00 > m11:
            t = 1 + m00 - m11 - m22
            q = (m21 - m12, t, m10 + m01, m02 + m20)
        else:
            t = 1 - m00 + m11 - m22
            q = (m02 - m20, m10 + m01, t, m21 + m12)
    elif m00 < -m11:
        t = 1 - m00 - m11 + m22
        q = (m10 - m01, m02 + m20, m21 + m12, t)
    else:
        t = 1 + m00 + m11 + m22
        q = (t, m21 - m12, m02 - m20, m10 - m01)
    r = math.sqrt(t)
    return q[0] * 0.5 / r, q[1] * 0.5 / r, q[2] * 0.5 / r, q[3] * 0.5 / r
