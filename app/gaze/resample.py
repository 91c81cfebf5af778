"""Row selection and resampling of trials: head-change rows, every k-th row, a fixed-rate clock."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from app.gaze.trial import Targets, Trial


def head_change_mask(head: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N,) bool: rows whose head differs from the previous row; row 0 is always False.

    This is the spec's 90 Hz conversion (B.7): the head updates at ~90 Hz while rows come at
    ~120 Hz, so repeated head values mark tracker rows between two Unity frames.
    """
    head = np.asarray(head)
    mask = np.zeros(head.shape[0], dtype=bool)
    mask[1:] = np.any(head[1:] != head[:-1], axis=1)
    return mask


def take_rows(trial: Trial, rows: np.ndarray) -> Trial:
    """The trial restricted to `rows` (bool mask or integer index); targets are time-based and kept."""
    return replace(
        trial,
        t_ms=trial.t_ms[rows],
        eye_left=trial.eye_left[rows],
        eye_right=trial.eye_right[rows],
        head=trial.head[rows],
        valid_left=trial.valid_left[rows],
        valid_right=trial.valid_right[rows],
    )


def head_rows(trial: Trial) -> Trial:
    """Only the rows where the head changed (~90 Hz), row 0 dropped, as the PY 90 Hz files are built."""
    return take_rows(trial, head_change_mask(trial.head))


def downsample(trial: Trial, k: int, offset: int = 0) -> Trial:
    """Every k-th row starting at `offset` (the PY loader's `rows[s::rate]`)."""
    if k < 1 or not 0 <= offset < k:
        raise ValueError(f"need k >= 1 and 0 <= offset < k, got k={k}, offset={offset}")
    return trial if k == 1 and offset == 0 else take_rows(trial, np.arange(offset, len(trial), k))


def previous_index(t_ms: np.ndarray, clock_ms: np.ndarray) -> np.ndarray:
    """Index of the latest sample at or before each clock time (the first sample before the start)."""
    i = np.searchsorted(np.asarray(t_ms), np.asarray(clock_ms), side="right") - 1
    return np.clip(i, 0, max(len(t_ms) - 1, 0))


def resample_fixed_rate(
    trial: Trial, hz: float = 90.0, *, start_ms: float | None = None, end_ms: float | None = None
) -> Trial:
    """The trial on a fixed clock start, start + 1000/hz, ... <= end, by nearest-previous sample.

    Zero-order hold is what a paced runtime sees when it reads the latest tracker sample, so scoring
    and controllers run on the same values offline and live. Validity follows the chosen rows.

    Args:
        trial: the source trial (t_ms increasing).
        hz: clock rate.
        start_ms, end_ms: clock range; default the trial's first and last time stamps.
    """
    if hz <= 0:
        raise ValueError(f"hz must be positive, got {hz}")
    if len(trial) == 0:
        return trial
    start = float(trial.t_ms[0]) if start_ms is None else float(start_ms)
    end = float(trial.t_ms[-1]) if end_ms is None else float(end_ms)
    step = 1000.0 / hz
    clock = start + step * np.arange(max(int(np.floor((end - start) / step + 1e-9)) + 1, 0))
    out = take_rows(trial, previous_index(trial.t_ms, clock))
    return replace(out, t_ms=clock)


def targets_at(targets: Targets, t_ms: np.ndarray) -> np.ndarray:
    """(N, K, 3) target positions at the given stopwatch times, by nearest-previous Object row.

    Object rows (~90 Hz, Update) and User rows (~120 Hz, tracker thread) share the stopwatch, so
    this aligns them (spec B.1/B.2).
    """
    return targets.positions[previous_index(targets.t_ms, t_ms)]
