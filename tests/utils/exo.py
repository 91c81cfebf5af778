"""How far exo recordings go beyond the brace's limits: not at all, the exo tests assert.

The loop limits the *measured* pose (the FK network's estimate) to the brace's limits inset by
`exo_loop.CONTROL_MARGIN_DEG`; the *true* pose (the exact FK of the recorded actuators) differs from
it by the network's error, and a pose sliding along one limit creeps a little past it (worst seen over
2000 adversarial sequences, 191 000 ticks: 0.08° measured, 0.12° true, true speed +0.1% of the
command), all inside the margin. Roll is held at 0 by control, not a limit: it strays while the
head turns (0.06° at the simulated brace's 30 ms lag, 0.16° at 80 ms).
"""

from __future__ import annotations

import numpy as np

from app.brace.limits import Limits

LIMITS = Limits()
ROLL_DEG = 0.3  # roll away from its hold (held by control: it is not a limit the head can be stopped at)


def beyond_deg(poses: np.ndarray, limits: Limits = LIMITS) -> np.ndarray:
    """(3,) the most that (N, 3) poses go beyond the limits, degrees: flexion, rotation, roll (0 inside)."""
    lower, upper = limits.as_bounds()
    over = np.maximum(np.maximum(lower - poses, 0.0), np.maximum(poses - upper, 0.0))
    return np.degrees(over.max(axis=0))


def assert_within_limits(measured: np.ndarray, true: np.ndarray) -> None:
    """Flexion and rotation inside the brace's limits, measured and true (the exact FK of the
    actuators), with no tolerance; roll within ROLL_DEG of its hold."""
    m, t = beyond_deg(measured), beyond_deg(true)
    assert m[0] == m[1] == 0.0 and m[2] <= ROLL_DEG, f"measured beyond by {m}°"
    assert t[0] == t[1] == 0.0 and t[2] <= ROLL_DEG, f"true beyond by {t}°"
