"""Holding a viser client's camera at a pose from Python, for about the cost of the message.

The participant's camera turns with the virtual head at every controller step. viser 1.1.1's
`CameraHandle.look_at` setter recomputes the camera's orientation with its SO3 helpers before it
queues the one message the browser gets (`SetCameraLookAtMessage`): ~0.8 ms of numpy on 3-vectors
per call on a 2-core machine, the most expensive part of a participant frame. `aim_camera` keeps
the handle's state exactly as that setter does (look-at point, update time, and the orientation
from the same formulas, here in plain floats) and queues the same message.

This reaches into the handle's state (`CameraHandle._state`) and the client's connection, so it is
used only with the viser version it was written against (pinned in pyproject.toml); any other
version, and every case that setter handles specially (a moving eye, a degenerate pose, non-finite
input), goes through the public setters. tests/viewer/test_camera.py holds the two paths equal.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
import viser
from viser import _messages

from app.viewer.conversions import wxyz_from_columns

WRITTEN_FOR = "1.1.1"
_FAST = viser.__version__ == WRITTEN_FOR


def aim_camera(client: viser.ClientHandle, position: np.ndarray, look_at: np.ndarray) -> None:
    """Put `client`'s camera at `position` looking at `look_at` (viser frame) and flush.

    Same effect as setting `client.camera.position` then `.look_at` in one `client.atomic()`
    and flushing, where viser's setters send nothing for a camera already at that pose.
    """
    camera = client.camera
    pos = [float(x) for x in position]
    target = [float(x) for x in look_at]
    state = camera._state if _FAST else None
    if state is not None and _close(pos, state.position.tolist()):
        sent = _set_look_at(client, target)
        if sent is not None:
            if sent:
                client.flush()
            return
    # Position first: assigning it shifts look_at along; look_at then fixes the direction.
    with client.atomic():
        camera.position = position
        camera.look_at = look_at
    client.flush()


def _close(a: Sequence[float], b: Sequence[float]) -> bool:
    """np.allclose(a, b) for 3-vectors (rtol 1e-5 of b, atol 1e-8), as viser's setters compare."""
    return all(abs(x - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a, b, strict=True))


def _set_look_at(client: viser.ClientHandle, look_at: list[float]) -> bool | None:
    """viser's `CameraHandle.look_at` setter for an unmoved eye: whether it sent a message, or
    None where the setter would do more than this (then nothing was changed)."""
    state = client.camera._state
    if _close(state.look_at.tolist(), look_at):
        return False  # the setter's own no-op
    position, up = state.position.tolist(), state.up_direction.tolist()
    if not all(math.isfinite(v) for v in (*position, *look_at, *up)):
        return None  # the setter raises: let it
    wxyz = _orientation(position, look_at, up)
    if wxyz is None:
        return None  # degenerate pose: the setter's fallbacks (or its error)
    state.look_at = np.array(look_at)
    state.update_timestamp = time.time()
    state.wxyz = np.array(wxyz)
    client._websock_connection.queue_message(_messages.SetCameraLookAtMessage(tuple(look_at)))
    return True


def _orientation(
    position: list[float], look_at: list[float], up: list[float]
) -> tuple[float, float, float, float] | None:
    """viser's `CameraHandle._update_wxyz` (OpenCV axes: look along +z, up along -y) in floats;
    None where it raises or falls back (zero look distance, up parallel to the view)."""
    zx, zy, zz = look_at[0] - position[0], look_at[1] - position[1], look_at[2] - position[2]
    zn = math.sqrt(zx * zx + zy * zy + zz * zz)
    if zn == 0.0:
        return None
    zx, zy, zz = zx / zn, zy / zn, zz / zn
    # SO3.exp(z * pi) @ up, as viser evaluates it: the quaternion (cos(θ/2), sin(θ/2)/θ · z·π)
    # applied as q (0, v) q*.
    tx, ty, tz = zx * math.pi, zy * math.pi, zz * math.pi
    theta = math.sqrt(tx * tx + ty * ty + tz * tz)
    w = math.cos(0.5 * theta)
    s = math.sin(0.5 * theta) / theta
    qx, qy, qz = s * tx, s * ty, s * tz
    vx, vy, vz = up
    # q (0, v)
    aw = -qx * vx - qy * vy - qz * vz
    ax = qy * vz - qz * vy + w * vx
    ay = -qx * vz + qz * vx + w * vy
    az = qx * vy - qy * vx + w * vz
    # (q v) q*, with q* = (w, -qx, -qy, -qz)
    bx, by, bz = -qx, -qy, -qz
    yx = ax * w + ay * bz - az * by + aw * bx
    yy = -ax * bz + ay * w + az * bx + aw * by
    yz = ax * by - ay * bx + az * w + aw * bz
    d = zx * yx + zy * yy + zz * yz
    yx, yy, yz = yx - d * zx, yy - d * zy, yz - d * zz
    yn = math.sqrt(yx * yx + yy * yy + yz * yz)
    if yn == 0.0 or not math.isfinite(yn):
        return None
    yx, yy, yz = yx / yn, yy / yn, yz / yn
    xx, xy, xz = yy * zz - yz * zy, yz * zx - yx * zz, yx * zy - yy * zx  # y x z
    return wxyz_from_columns((xx, xy, xz), (yx, yy, yz), (zx, zy, zz))
