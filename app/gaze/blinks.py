"""Blink repair: fill the tracker's (0, 0, 0) eye rows, and linear gap filling for any per-row points."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from app.gaze.trial import Trial
from app.geometry import normalize


def is_open(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (...,) bool: the tracker reports a closed or lost eye as exactly (0, 0, 0) (spec B.5)."""
    v = np.asarray(v)
    return np.any(v != 0, axis=-1) & np.all(np.isfinite(v), axis=-1)


def _interpolate(values: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Linear interpolation between kept neighbour rows, holding the first/last kept row at the ends.

    For the i-th missing row (i = 1..L) of a gap between rows s and e: s + i·(e − s)/(L + 1).
    """
    n = values.shape[0]
    idx = np.arange(n)
    prev = np.maximum.accumulate(np.where(keep, idx, -1))  # last kept row <= i, or -1
    nxt = np.minimum.accumulate(np.where(keep, idx, n)[::-1])[::-1]  # first kept row >= i, or n
    lo = np.where(prev < 0, nxt, prev)
    hi = np.where(nxt >= n, prev, nxt)
    span = hi - lo
    w = np.where(span > 0, (idx - lo) / np.where(span > 0, span, 1), 0.0)[:, None]
    return values[lo] + w * (values[hi] - values[lo])


def fill_gaps_linear(points: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Refill the rows not in `keep` linearly from kept neighbours; hold the end values (spec D.2 steps 3-4).

    Args:
        points: (N, D) values (e.g. focal points, D = 3); rows not kept may hold anything (NaN).
        keep: (N,) bool, the rows to trust.

    Returns:
        (N, D) float64 copy; kept rows unchanged. If no row is kept the input is returned unchanged
        (there is nothing to fill from).
    """
    points = np.asarray(points, dtype=np.float64)
    keep = np.asarray(keep, dtype=bool)
    assert points.ndim == 2 and keep.shape == (points.shape[0],), f"{points.shape} vs {keep.shape}"
    if not keep.any():
        return points.copy()
    return _interpolate(points, keep)


def repair_vectors(v: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fill invalid rows of unit vectors by normalized linear interpolation (nlerp), holding at the ends.

    The same rule as the PY loader (spec B.7 step 4) so that models see the data they were trained on.

    Args:
        v: (N, 3) direction vectors.
        valid: (N,) bool, rows the tracker reported.

    Returns:
        repaired (N, 3) and mask (N,) bool of repaired rows. Valid rows are returned untouched. If no
        row is valid nothing can be repaired: the vectors stay as they are (zeros for a closed eye)
        and the mask is all False. A gap between exactly opposite vectors would interpolate through
        zero and stays zero there (never seen in eye data).
    """
    v = np.asarray(v, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool)
    assert v.ndim == 2 and v.shape[1] == 3 and valid.shape == (v.shape[0],), f"{v.shape} vs {valid.shape}"
    if valid.all() or not valid.any():
        return v.copy(), np.zeros(v.shape[0], dtype=bool)
    filled = normalize(_interpolate(v, valid))
    mask = ~valid
    return np.where(mask[:, None], filled, v), mask


def repair_blinks(trial: Trial) -> tuple[Trial, np.ndarray]:
    """Repair each eye's blink rows of a trial independently (eyes blink independently, spec B.5).

    Returns:
        the repaired trial (validity masks unchanged: they keep saying what the tracker reported)
        and an (N, 2) bool mask [left, right] of the rows that were filled. An eye that is never
        valid in the trial stays zero and its mask column is all False.
    """
    left, mask_l = repair_vectors(trial.eye_left, trial.valid_left)
    right, mask_r = repair_vectors(trial.eye_right, trial.valid_right)
    return replace(trial, eye_left=left, eye_right=right), np.stack([mask_l, mask_r], axis=1)
