"""The sample every live source produces, and the interface the session runtime reads."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True, slots=True)
class GazeSample:
    """One eye-tracker sample in the internal frame (x right, y up, z forward), eye-in-head unit vectors.

    `t` is in seconds of the local monotonic clock (`pylsl.local_clock()`, equal to `time.monotonic()`
    on Linux), already corrected for the sender's clock where the transport allows it.
    """

    t: float
    eye_left: np.ndarray  # (3,)
    eye_right: np.ndarray  # (3,)
    valid_left: bool = True
    valid_right: bool = True
    head: np.ndarray | None = None  # (3,) head forward in world, when the source tracks the head


class GazeSource(Protocol):
    """Newest-sample access: the runtime never waits on a source, it asks for what has arrived."""

    def latest(self) -> GazeSample | None:
        """The newest sample received so far, or None before the first."""
        ...

    def close(self) -> None:
        """Release the transport (idempotent)."""
        ...


def sample_from_row(t: float, row: np.ndarray, *, mirrored_x: bool) -> GazeSample:
    """A sample from 6 numbers (left eye, right eye) or 9 (then the head forward); a zero eye is closed."""
    v = np.asarray(row, dtype=np.float64).reshape(-1, 3).copy()
    if mirrored_x:
        v[:, 0] = -v[:, 0]
    norms = np.linalg.norm(v, axis=1)
    valid = norms > 1e-9
    v[valid] /= norms[valid, None]
    head = v[2] if v.shape[0] == 3 and valid[2] else None
    return GazeSample(t, v[0], v[1], bool(valid[0]), bool(valid[1]), head)
