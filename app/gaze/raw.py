"""The Unity data-collection app's own files: `User{ID}_{Task}_{t}.txt` and `Object{ID}_{Task}_{t}.txt`.

Reading is vectorized (numpy's C text parser on the whole file); only when that fails is the file
walked line by line, to name the bad line. Writing produces files the app itself could have written,
so study recordings can feed the same tools as the original data (spec B.1, B.2).
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Collection
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Literal

import numpy as np

from app.gaze.blinks import is_open
from app.gaze.resample import head_change_mask
from app.gaze.trial import TASKS, Targets, Trial
from app.geometry import normalize

RowMode = Literal["tracker", "head"]


class RecordingError(ValueError):
    """A recording file that cannot be read; the message names the file and, if known, the line."""


# File-name task -> canonical task. User files, Preprocessed files and Object files name tasks
# differently (spec B.1, B.2, E); the published dataset's names live in app.gaze.published.
TASK_ALIASES: dict[str, str] = {
    "SmoothLinear": "linear_pursuit",
    "LinearPursuit": "linear_pursuit",
    "SmoothArc": "arc_pursuit",
    "ArcPursuit": "arc_pursuit",
    "RapidMovement": "rapid_search",
    "RapidAvoid": "rapid_search_avoidance",
    "AvoidMovement": "rapid_search_avoidance",
} | {t: t for t in TASKS}
USER_FILE_TASK = dict(zip(TASKS, ("SmoothLinear", "SmoothArc", "RapidMovement", "RapidAvoid"), strict=True))
OBJECT_FILE_TASK = dict(
    zip(TASKS, ("LinearPursuit", "ArcPursuit", "RapidMovement", "AvoidMovement"), strict=True)
)
# The task type written while no task runs (1-4 stray rows between trials, no header).
NON_TASK = "None"

# Object column groups per task (spec B.2). Avoid files log the stale rapid cubes (object1-3) and the
# yellow distractors (AvoidObject1-3); the blue avoid targets were never logged (spec F.1).
TARGET_GROUPS: dict[str, tuple[str, ...]] = {
    "linear_pursuit": ("object1",),
    "arc_pursuit": ("object1",),
    "rapid_search": ("object1", "object2", "object3"),
    "rapid_search_avoidance": (
        "object1",
        "object2",
        "object3",
        "AvoidObject1",
        "AvoidObject2",
        "AvoidObject3",
    ),
}

USER_COLUMNS = (
    "time(100ns)",
    "time_stamp(ms)",
    "frame",
    "gaze_direct_L.x",
    "gaze_direct_L.y",
    "gaze_direct_L.z",
    "gaze_direct_R.x",
    "gaze_direct_R.y",
    "gaze_direct_R.z",
    "forward.x",
    "forward.y",
    "forward.z",
)
# The DC code at HEAD appends the camera quaternion (w, x, y, z, raw Unity); no shipped file has it.
# Such files load; the quaternion is not part of a Trial.
USER_COLUMN_COUNTS = frozenset({12, 16})
# Raw files mirror x in all nine direction numbers (spec 0); multiply to convert either way.
MIRROR_X = np.array([-1.0, 1.0, 1.0])

_NAME = re.compile(r"^(?P<kind>User|Object)(?P<id>.+)_(?P<task>[A-Za-z]+)_(?P<index>\d+)\.(?:txt|csv)$")
_NUMBER = re.compile(r"^[ \t]*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?[ \t]*$")
_TICKS_EPOCH = datetime(1, 1, 1)


@dataclass(frozen=True)
class Table:
    """A parsed numeric text table: header names (if any) and rows of the *last* recording.

    DC appends to an existing file and writes the header again, so a repeated header starts a new
    recording of the same trial. The last one with rows is kept: it is the one a completed session
    (and its ScoreRecord row, written after all 12 trials) refers to. `segments` counts the
    recordings with rows.
    """

    names: tuple[str, ...] | None
    data: np.ndarray  # (R, C) float64
    segments: int


def canonical_task(name: str) -> str:
    """Any file-name task (User, Object or Preprocessed spelling, or canonical) -> canonical task."""
    try:
        return TASK_ALIASES[name]
    except KeyError:
        raise ValueError(f"unknown task name {name!r}; known: {sorted(TASK_ALIASES)}") from None


def parse_trial_name(path: Path) -> tuple[str, str, int]:
    """`User{ID}_{Task}_{t}.txt` (or Object..., or .csv) -> (participant ID, file task name, t)."""
    m = _NAME.match(Path(path).name)
    if m is None:
        raise RecordingError(f"{path}: file name is not User|Object{{ID}}_{{Task}}_{{trial}}.txt|csv")
    return m["id"], m["task"], int(m["index"])


def _read_text(path: Path) -> str:
    data = Path(path).read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise RecordingError(f"{path}: line {line}: not UTF-8 text") from None
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def _is_header(line: str) -> bool:
    return line[:1].isalpha()


def _split_names(line: str) -> tuple[str, ...]:
    names = [n.strip() for n in line.split(",")]
    if names and names[-1] == "":
        names.pop()  # DC's trailing comma
    return tuple(names)


def _parse_block(body: str) -> np.ndarray:
    """All-numeric CSV text -> (R, C) float64, in C (numpy's loadtxt parser)."""
    body = body.replace(",\n", "\n")
    if body.endswith(","):
        body = body[:-1]
    if not body.strip():
        return np.zeros((0, 0))
    return np.loadtxt(io.StringIO(body), delimiter=",", dtype=np.float64, ndmin=2, comments=None)


def _locate_error(path: Path, text: str, header: str | None, expected: Collection[int] | None) -> str:
    """Walk the lines (slow path, only after the fast parse failed) to name the first bad one."""
    for lineno, raw in enumerate(text.split("\n"), start=1):
        line = raw.rstrip(" \t")
        if not line.strip() or (header is not None and line == header):
            continue
        cells = line.split(",")
        if cells[-1] == "":
            cells.pop()
        if expected is None:
            expected = {len(cells)}
        if len(cells) not in expected:
            want = " or ".join(str(c) for c in sorted(expected))
            return f"{path}: line {lineno}: expected {want} columns, found {len(cells)}"
        for col, cell in enumerate(cells, start=1):
            if not _NUMBER.match(cell):
                return f"{path}: line {lineno}: column {col} is not a number: {cell.strip()[:40]!r}"
    return f"{path}: unreadable numeric table"


def read_table(path: Path, *, columns: Collection[int] | None = None) -> Table:
    """Parse a DC-style numeric CSV: optional header (repeated when appended), optional trailing commas.

    Args:
        path: the file.
        columns: allowed column counts; default: the header's count, or the first row's.

    Raises:
        RecordingError: naming the file and the 1-based line of the first malformed row.
    """
    path = Path(path)
    text = _read_text(path)
    nl = text.find("\n")
    first = text if nl < 0 else text[:nl]
    header: str | None = None
    names: tuple[str, ...] | None = None
    body = text
    expected = None if columns is None else set(columns)
    if _is_header(first):
        header = first.rstrip(" \t")
        names = _split_names(header)
        if expected is not None and len(names) not in expected:
            want = " or ".join(str(c) for c in sorted(expected))
            raise RecordingError(f"{path}: line 1: header has {len(names)} columns, expected {want}")
        expected = {len(names)}
        body = "" if nl < 0 else text[nl + 1 :]
    blocks = [body]
    if header is not None and header in body:
        blocks = re.split("^" + re.escape(header) + r"[ \t]*(?:\n|$)", body, flags=re.M)
    try:
        parsed = [_parse_block(b) for b in blocks]
    except ValueError:
        raise RecordingError(_locate_error(path, text, header, expected)) from None
    parsed = [p for p in parsed if p.size]
    bad_width = any(expected is not None and p.shape[1] not in expected for p in parsed)
    if bad_width or any(not np.isfinite(p).all() for p in parsed):
        raise RecordingError(_locate_error(path, text, header, expected))
    data = parsed[-1] if parsed else np.zeros((0, len(names) if names else 0))
    return Table(names=names, data=data, segments=len(parsed))


def check_header(path: Path, names: tuple[str, ...] | None, expected: tuple[str, ...]) -> None:
    """Raise unless a header (if the file has one) starts with the expected column names."""
    if names is not None and names[: len(expected)] != expected:
        raise RecordingError(f"{path}: line 1: header {','.join(names[:4])},... is not {expected[0]},...")


def check_time_order(path: Path, t_ms: np.ndarray, column: str) -> None:
    """Raise if time stamps go backwards: everything downstream searches them as a sorted clock."""
    back = np.flatnonzero(np.diff(t_ms) < 0)
    if back.size:
        raise RecordingError(f"{path}: {column} goes backwards after data row {int(back[0]) + 1}")


def read_user_table(path: Path) -> np.ndarray:
    """(N, 12) float64 columns of a User file exactly as stored (mirrored x, .NET ticks as float).

    Loads task files, Preprocessed files (no trailing comma) and headerless `None` files alike.
    """
    table = read_table(path, columns=USER_COLUMN_COUNTS)
    check_header(path, table.names, USER_COLUMNS)
    return table.data[:, :12] if table.data.size else np.zeros((0, 12))


def trial_from_columns(
    participant: str,
    task: str,
    index: int,
    t_ms: np.ndarray,
    directions: np.ndarray,
    *,
    rows: RowMode = "tracker",
    downsample: int = 1,
    targets: Targets | None = None,
    source: Path | None = None,
) -> Trial:
    """Build a Trial from file columns: stopwatch ms and the 9 mirrored direction numbers (eyeL, eyeR, head).

    Un-mirrors x (spec 0), marks exact-zero eyes invalid (spec B.5), renormalizes every vector (the
    head's norm drifts to 0.99-1.006 from unsynchronised reads, spec B.4), then keeps the requested
    rows: `rows="head"` keeps rows whose head changed (row 0 dropped, spec B.7), then every
    `downsample`-th row.
    """
    if rows not in ("tracker", "head"):
        raise ValueError(f"rows must be 'tracker' or 'head', got {rows!r}")
    if downsample < 1:
        raise ValueError(f"downsample must be >= 1, got {downsample}")
    keep = np.arange(len(t_ms))
    if rows == "head":
        keep = keep[head_change_mask(directions[:, 6:9])]  # on the stored values, as PY does
    keep = keep[::downsample]
    d = directions[keep].reshape(-1, 3, 3) * MIRROR_X  # (N, 3 vectors, xyz)
    valid = is_open(d)
    d = normalize(d)
    return Trial(
        participant=participant,
        task=task,
        index=index,
        t_ms=np.asarray(t_ms, dtype=np.float64)[keep],
        eye_left=d[:, 0],
        eye_right=d[:, 1],
        head=d[:, 2],
        valid_left=valid[:, 0],
        valid_right=valid[:, 1],
        targets=targets,
        source=source,
    )


def find_objects_file(user_path: Path) -> Path | None:
    """The Object file matching a User file: `../Objects/Object{ID}_{ObjTask}_{t}.txt`, if it exists."""
    user_path = Path(user_path)
    participant, file_task, index = parse_trial_name(user_path)
    if file_task not in TASK_ALIASES:  # `None` files and unknown tasks have no targets
        return None
    task = TASK_ALIASES[file_task]
    path = user_path.parent.parent / "Objects" / f"Object{participant}_{OBJECT_FILE_TASK[task]}_{index}.txt"
    return path if path.is_file() else None


def load_targets(path: Path, task: str) -> Targets:
    """Read an Object file (world positions, not mirrored: Unity logs them as they are).

    Args:
        path: `Object{ID}_{Task}_{t}.txt`.
        task: canonical or file task name; decides how many column groups the file must have.
    """
    path = Path(path)
    groups = TARGET_GROUPS[canonical_task(task)]
    table = read_table(path, columns={2 + 3 * len(groups)})
    names = groups
    if table.names is not None:
        check_header(path, table.names, ("time(100ns)", "time_stamp(ms)"))
        stems = [n.rsplit(".", 1) for n in table.names[2:]]
        names = tuple(s[0] for s in stems[::3])
        axes = [s[1] if len(s) == 2 else "" for s in stems]
        if axes != ["x", "y", "z"] * len(names) or any(
            {s[0] for s in stems[3 * k : 3 * k + 3]} != {n} for k, n in enumerate(names)
        ):
            raise RecordingError(f"{path}: line 1: object columns are not name.x,name.y,name.z groups")
    data = table.data if table.data.size else np.zeros((0, 2 + 3 * len(groups)))
    check_time_order(path, data[:, 1], "time_stamp(ms)")
    return Targets(t_ms=data[:, 1].copy(), positions=data[:, 2:].reshape(-1, len(names), 3), names=names)


def load_raw_trial(
    user_path: Path,
    *,
    objects_path: Path | None | Literal["auto"] = "auto",
    rows: RowMode = "tracker",
    downsample: int = 1,
) -> Trial:
    """Load one DC User file (Users/ or Preprocessed/) as a Trial in the internal frame.

    Args:
        user_path: `User{ID}_{Task}_{t}.txt`.
        objects_path: the Object file; "auto" looks for `../Objects/Object{ID}_{ObjTask}_{t}.txt`
            next to the file's folder (none found: no targets); None: no targets.
        rows: "tracker" keeps every ~120 Hz row; "head" keeps the ~90 Hz head-change rows.
        downsample: keep every k-th row (after the row selection).

    Raises:
        RecordingError: malformed file (file and line named), a `None` file, or no data rows.
    """
    user_path = Path(user_path)
    participant, file_task, index = parse_trial_name(user_path)
    if file_task == NON_TASK:
        raise RecordingError(f"{user_path}: a 'None' file holds stray rows between trials, not a trial")
    try:
        task = canonical_task(file_task)
    except ValueError as e:
        raise RecordingError(f"{user_path}: {e}") from None
    table = read_user_table(user_path)
    if table.shape[0] == 0:
        raise RecordingError(f"{user_path}: no data rows")
    check_time_order(user_path, table[:, 1], "time_stamp(ms)")
    if objects_path == "auto":
        objects_path = find_objects_file(user_path)
    targets = None if objects_path is None else load_targets(Path(objects_path), task)
    return trial_from_columns(
        participant,
        task,
        index,
        table[:, 1],
        table[:, 3:12],
        rows=rows,
        downsample=downsample,
        targets=targets,
        source=user_path,
    )


def datetime_to_ticks(moment: datetime) -> int:
    """.NET ticks (100 ns since 0001-01-01) of a naive local time, as DC's `DateTime.Now.Ticks`."""
    delta = moment - _TICKS_EPOCH
    return (delta.days * 86_400 + delta.seconds) * 10_000_000 + delta.microseconds * 10


def ticks_to_datetime(ticks: int) -> datetime:
    """Inverse of `datetime_to_ticks` (to the microsecond)."""
    return _TICKS_EPOCH + timedelta(microseconds=int(ticks) // 10)


def _format_rows(ints: list[np.ndarray], floats: np.ndarray) -> str:
    """Rows of DC text: integer columns, then floats as C# prints them (~7 significant digits)."""
    floats = np.asarray(floats, dtype=np.float64) + 0.0  # + 0.0 turns -0.0 into 0 (C# prints "0")
    fmt = "%d," * len(ints) + "%.7G," * floats.shape[1]
    columns = [c.tolist() for c in ints] + [floats[:, j].tolist() for j in range(floats.shape[1])]
    return "".join(fmt % row + "\n" for row in zip(*columns, strict=True))


def _write_atomic(path: Path, text: str) -> None:
    """Write via a temporary file and rename, so a crash never leaves half a recording behind."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8", newline="\n")
    os.replace(tmp, path)


def _ticks_column(t_ms: np.ndarray, start_ticks: int | None) -> tuple[np.ndarray, np.ndarray]:
    ms = np.rint(np.asarray(t_ms, dtype=np.float64)).astype(np.int64)
    start = datetime_to_ticks(datetime.now()) if start_ticks is None else int(start_ticks)
    return start + (ms - (ms[0] if ms.size else 0)) * 10_000, ms


def write_user_file(
    path: Path, trial: Trial, *, frames: np.ndarray | None = None, start_ticks: int | None = None
) -> None:
    """Write a trial as a DC User file: 12 columns, header, trailing commas, x mirrored back.

    Args:
        path: destination (overwritten), e.g. `Users/User{ID}_{USER_FILE_TASK[task]}_{t}.txt`.
        trial: the trial; rows where an eye is invalid are written as (0, 0, 0) whatever the
            vectors hold (so a blink-repaired trial writes its blinks back as the tracker did).
        frames: (N,) Unity frame counter per row; default floor(t_ms * 90 / 1000) (90 Hz Update).
        start_ticks: .NET ticks of the first row (local wall clock); default now. Later rows add
            the stopwatch difference.

    `time_stamp(ms)` is stored as whole milliseconds, like DC's stopwatch, so non-integer t_ms
    round to the nearest ms on the way out.
    """
    n = len(trial)
    frames = np.floor(trial.t_ms * 0.09) if frames is None else np.asarray(frames)
    if frames.shape != (n,):
        raise ValueError(f"frames must be ({n},), got {frames.shape}")
    ticks, ms = _ticks_column(trial.t_ms, start_ticks)
    left = np.where(trial.valid_left[:, None], trial.eye_left * MIRROR_X, 0.0)
    right = np.where(trial.valid_right[:, None], trial.eye_right * MIRROR_X, 0.0)
    values = np.concatenate([left, right, trial.head * MIRROR_X], axis=1)
    body = _format_rows([ticks, ms, np.rint(frames).astype(np.int64)], values)
    _write_atomic(path, ",".join(USER_COLUMNS) + ",\n" + body)


def write_object_file(path: Path, targets: Targets, task: str, *, start_ticks: int | None = None) -> None:
    """Write targets as a DC Object file (header, trailing commas, world positions as they are).

    Args:
        path: destination (overwritten), e.g. `Objects/Object{ID}_{OBJECT_FILE_TASK[task]}_{t}.txt`.
        targets: positions; their group count must match the task (1, 1, 3 or 6 groups).
        task: canonical or file task name.
        start_ticks: .NET ticks of the first row; default now.
    """
    groups = TARGET_GROUPS[canonical_task(task)]
    k = targets.positions.shape[1]
    if k != len(groups):
        raise ValueError(f"{task} Object files hold {len(groups)} target groups, got {k}")
    ticks, ms = _ticks_column(targets.t_ms, start_ticks)
    header = "time(100ns),time_stamp(ms)," + "".join(f"{n}.x,{n}.y,{n}.z," for n in targets.names)
    body = _format_rows([ticks, ms], targets.positions.reshape(-1, 3 * k))
    _write_atomic(path, header + "\n" + body)
