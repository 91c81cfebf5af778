"""Bench section "loading": the vectorized recording parser against a naive per-row parser.

Both parse every DC text file in the recordings folder (Users, Preprocessed, Objects) into the same
numeric table, in this process; the figures are rows per second and the whole-dataset Trial load.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.bench.figures import Figure
from app.config import get_settings
from app.gaze.discover import load_all
from app.gaze.raw import read_table

SECTION = "loading"


def naive_table(path: Path) -> np.ndarray:
    """The obvious parser: csv module, skip header lines, float() per cell, one Python list per row."""
    rows: list[list[float]] = []
    with open(path, newline="") as f:
        for cells in csv.reader(f):
            if not cells or cells[0][:1].isalpha():
                continue
            if cells[-1] == "":
                cells = cells[:-1]
            rows.append([float(c) for c in cells])
    return np.array(rows, dtype=np.float64)


def _files(root: Path, quick: bool) -> list[Path]:
    files = sorted(
        p for folder in ("Users", "Preprocessed", "Objects") for p in (root / folder).glob("*.txt")
    )
    return files[::6] if quick else files


def _best_of(repeats: int, fn: Callable[[], object]) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def run(quick: bool) -> list[Figure]:
    """Time both parsers on the same files (best of several runs) and check they agree."""
    root = get_settings().RECORDINGS_DIR
    files = _files(root, quick)
    if not files:
        raise FileNotFoundError(f"no recordings under {root} (set NECKSTUDY_RECORDINGS_DIR)")
    fast = [read_table(p).data for p in files]
    slow = [naive_table(p) for p in files]
    for p, a, b in zip(files, fast, slow, strict=True):
        # Both keep the last recording only when a header repeats; the shipped files have one each.
        if a.size != b.size or not np.array_equal(a, b.reshape(a.shape)):
            raise AssertionError(f"parsers disagree on {p}")
    rows = sum(len(a) for a in fast)
    repeats = 1 if quick else 3
    t_fast = _best_of(repeats, lambda: [read_table(p) for p in files])
    t_slow = _best_of(repeats, lambda: [naive_table(p) for p in files])
    t_trials = _best_of(repeats, lambda: load_all(root))
    return [
        Figure(SECTION, "files parsed", float(len(files)), "files"),
        Figure(SECTION, "rows parsed", float(rows), "rows"),
        Figure(SECTION, "parse seconds (vectorized)", t_fast, "s"),
        Figure(SECTION, "parse seconds (naive)", t_slow, "s"),
        Figure(
            SECTION,
            "parse rate vs naive csv+float()",
            rows / t_fast,
            "rows/s",
            baseline=rows / t_slow,
            target=">= 2x",
            met=t_slow / t_fast >= 2.0,
        ),
        Figure(SECTION, "load_all trials + targets", t_trials, "s"),
    ]
