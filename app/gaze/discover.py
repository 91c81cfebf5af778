"""Find every trial under a folder, in either layout (DC's own files or the published dataset)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from app.gaze.published import TASK_FROM_PUBLISHED, load_published_trial
from app.gaze.raw import (
    NON_TASK,
    TASK_ALIASES,
    RecordingError,
    RowMode,
    find_objects_file,
    load_raw_trial,
    parse_trial_name,
)
from app.gaze.trial import TASKS, Trial

Layout = Literal["raw", "published"]
SCORE_FILE_NAMES = ("ScoreRecord.txt", "ScoreRecordWithModel.txt", "ScoreRecord.csv")


@dataclass(frozen=True)
class TrialRef:
    """Where one trial lives, parsed from its file name (nothing read yet)."""

    path: Path
    layout: Layout
    participant: str
    task: str  # canonical
    index: int
    objects_path: Path | None = None  # the matching Object file (raw layout only)


def _ref(path: Path) -> TrialRef | None:
    """A TrialRef for a trial file name, or None for anything else (e.g. `None` files)."""
    if path.suffix == ".csv":
        m = re.fullmatch(r"User(?P<id>[^_]+)_(?P<task>[A-Za-z]+)_(?P<index>\d+)\.csv", path.name)
        if m is None or m["task"] not in TASK_FROM_PUBLISHED:
            return None
        return TrialRef(path, "published", m["id"], TASK_FROM_PUBLISHED[m["task"]], int(m["index"]))
    if path.suffix != ".txt" or not path.name.startswith("User"):
        return None
    try:
        participant, file_task, index = parse_trial_name(path)
    except RecordingError:
        return None
    if file_task == NON_TASK or file_task not in TASK_ALIASES:
        return None
    task = TASK_ALIASES[file_task]
    return TrialRef(path, "raw", participant, task, index, find_objects_file(path))


def _participant_key(participant: str) -> tuple[int, int, str]:
    """Numeric IDs first, in numeric order (the published loader sorts folders by integer ID)."""
    return (0, int(participant), "") if participant.isdigit() else (1, 0, participant)


def find_trials(root: Path) -> list[TrialRef]:
    """Every task trial under `root`, sorted by participant, task (TASKS order) and trial index.

    `root` may be a dataset folder (DC: `Users/*.txt` and `Preprocessed/*.txt`; published:
    `Users/User{N}/*.csv`), a folder of trial files, or one trial file. `None` files and other
    names are skipped.

    Raises:
        FileNotFoundError: `root` does not exist.
    """
    root = Path(root)
    if not root.exists():
        raise FileNotFoundError(f"no such file or folder: {root}")
    if root.is_file():
        candidates = [root]
    else:
        patterns = (
            "Users/*.txt",
            "Preprocessed/*.txt",
            "Users/User*/*.csv",
            "User*/*.csv",
            "User*.txt",
            "User*.csv",
        )
        candidates = sorted({p for pattern in patterns for p in root.glob(pattern) if p.is_file()})
    refs = [r for r in map(_ref, candidates) if r is not None]
    return sorted(
        refs,
        key=lambda r: (_participant_key(r.participant), r.layout, TASKS.index(r.task), r.index, str(r.path)),
    )


def find_score_files(root: Path) -> list[Path]:
    """Score record files directly in `root` (DC's `ScoreRecord*.txt`, the published `ScoreRecord.csv`)."""
    root = Path(root)
    return [root / n for n in SCORE_FILE_NAMES if (root / n).is_file()] if root.is_dir() else []


def load_trial(
    ref: TrialRef, *, rows: RowMode = "tracker", downsample: int = 1, targets: bool = True
) -> Trial:
    """Load one found trial; `targets=False` skips its Object file."""
    if ref.layout == "published":
        return load_published_trial(ref.path, rows=rows, downsample=downsample)
    objects = ref.objects_path if targets else None
    return load_raw_trial(ref.path, objects_path=objects, rows=rows, downsample=downsample)


def load_all(
    root: Path, *, rows: RowMode = "tracker", downsample: int = 1, targets: bool = True
) -> list[Trial]:
    """Load every trial under `root` (see `find_trials`), in the same order."""
    return [load_trial(r, rows=rows, downsample=downsample, targets=targets) for r in find_trials(root)]
