"""The published dataset's layout (figshare "EyeTrackingVRDataset", spec B.7).

`Users/User{N}/User{N}_{Task}_{t}.csv`, 10 columns, the same mirrored values as the DC files with
`time(100ns)` and `frame` dropped; scores in `ScoreRecord.csv` (see app.gaze.scores).
"""

from __future__ import annotations

from pathlib import Path

from app.gaze.raw import (
    RecordingError,
    RowMode,
    check_header,
    check_time_order,
    read_table,
    trial_from_columns,
)
from app.gaze.trial import TASKS, Trial

PUBLISHED_TASK = dict(
    zip(
        TASKS,
        ("LinearSmoothPursuit", "ArcSmoothPursuit", "RapidVisualSearch", "RapidVisualSearchAvoidance"),
        strict=True,
    )
)
TASK_FROM_PUBLISHED = {v: k for k, v in PUBLISHED_TASK.items()}
PUBLISHED_COLUMNS = (
    "time_stamp(ms)",
    "eye_in_head_left_x",
    "eye_in_head_left_y",
    "eye_in_head_left_z",
    "eye_in_head_right_x",
    "eye_in_head_right_y",
    "eye_in_head_right_z",
    "head_x",
    "head_y",
    "head_z",
)


def load_published_trial(path: Path, *, rows: RowMode = "tracker", downsample: int = 1) -> Trial:
    """Load one published-layout CSV as a Trial (x un-mirrored, blinks invalid, vectors renormalized).

    Args:
        path: `User{N}_{Task}_{t}.csv`.
        rows: "tracker" (~120 Hz, all rows) or "head" (head-change rows, row 0 dropped).
        downsample: keep every k-th row after the row selection.

    Raises:
        RecordingError: bad name, malformed file (file and line named) or no data rows.
    """
    path = Path(path)
    stem = path.stem.split("_")
    if len(stem) != 3 or not stem[0].startswith("User") or not stem[2].isdigit():
        raise RecordingError(f"{path}: file name is not User{{N}}_{{Task}}_{{t}}.csv")
    if stem[1] not in TASK_FROM_PUBLISHED:
        raise RecordingError(
            f"{path}: unknown task {stem[1]!r}; expected one of {sorted(TASK_FROM_PUBLISHED)}"
        )
    table = read_table(path, columns={len(PUBLISHED_COLUMNS)})
    check_header(path, table.names, PUBLISHED_COLUMNS)
    if table.data.shape[0] == 0:
        raise RecordingError(f"{path}: no data rows")
    check_time_order(path, table.data[:, 0], "time_stamp(ms)")
    return trial_from_columns(
        stem[0].removeprefix("User"),
        TASK_FROM_PUBLISHED[stem[1]],
        int(stem[2]),
        table.data[:, 0],
        table.data[:, 1:10],
        rows=rows,
        downsample=downsample,
        source=path,
    )
