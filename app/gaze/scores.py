"""Score records of completed sessions: DC's `ScoreRecord.txt` and the published `ScoreRecord.csv`.

Both become one type: per session (row) and participant, (task, trial index) -> (score, total).
Trial indices are 0-based everywhere inside; the published file's k = 1..3 maps to k - 1.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from app.gaze.raw import RecordingError
from app.gaze.trial import TASKS

# DC header (spec B.3): time(100ns), User_ID, then {task}_score_{t}, {task}_total_score_{t}, t = 0..2.
RAW_SCORE_TASK = {
    "linear": "linear_pursuit",
    "arc": "arc_pursuit",
    "rapid": "rapid_search",
    "avoid": "rapid_search_avoidance",
}
# Published header (spec B.7): User_ID, then {name}_{k}, {name}_{k}_max_points, k = 1..3.
PUBLISHED_SCORE_TASK = {
    "linear_smooth_pursuit": "linear_pursuit",
    "arc_smooth_pursuit": "arc_pursuit",
    "rapid_visual_search": "rapid_search",
    "rapid_visual_search_avoidance": "rapid_search_avoidance",
}
_RAW_COLUMN = re.compile(r"^(?P<task>linear|arc|rapid|avoid)_(?P<kind>score|total_score)_(?P<index>\d+)$")
_PUBLISHED_COLUMN = re.compile(
    r"^(?P<task>linear_smooth_pursuit|arc_smooth_pursuit|rapid_visual_search_avoidance|rapid_visual_search)"
    r"_(?P<index>\d+)(?P<kind>_max_points)?$"
)


@dataclass(frozen=True)
class TrialScore:
    """Points scored and points possible in one trial (pursuit: frames on target / frames)."""

    score: int
    total: int

    @property
    def fraction(self) -> float:
        return self.score / self.total if self.total else float("nan")


@dataclass(frozen=True)
class SessionScores:
    """One row of a score file: one completed session of one participant."""

    participant: str
    trials: Mapping[tuple[str, int], TrialScore]  # (canonical task, 0-based trial index)
    ticks: int | None = None  # .NET ticks when DC wrote the row (not in the published file)


@dataclass(frozen=True)
class ScoreBook:
    """All sessions of a score file, in file order."""

    sessions: tuple[SessionScores, ...]
    source: Path | None = None

    @property
    def participants(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s.participant for s in self.sessions))

    def get(self, participant: str, task: str, index: int) -> TrialScore | None:
        """The participant's score for a trial from their latest session (DC appends rows)."""
        for session in reversed(self.sessions):
            if session.participant == participant:
                return session.trials.get((task, index))
        return None

    def as_dict(self) -> dict[tuple[str, str, int], TrialScore]:
        """(participant, task, trial index) -> score; later sessions of a participant win."""
        return {(s.participant, t, i): v for s in self.sessions for (t, i), v in s.trials.items()}


def _int_cell(path: Path, lineno: int, column: str, cell: str) -> int:
    if re.fullmatch(r"[-+]?\d+", cell):
        return int(cell)  # exact, also for 18-digit .NET ticks
    try:
        value = float(cell)
    except ValueError:
        raise RecordingError(f"{path}: line {lineno}: {column} is not a number: {cell[:40]!r}") from None
    if not value.is_integer():
        raise RecordingError(f"{path}: line {lineno}: {column} is not a whole number: {cell!r}")
    return int(value)


def _published_id(cell: str) -> str:
    """Match the published trial files' IDs (folder `User{N}` -> "N"), whether written N, N.0 or UserN."""
    cell = cell.removeprefix("User")
    return cell[:-2] if re.fullmatch(r"\d+\.0", cell) else cell


def _columns(path: Path, header: list[str]) -> tuple[bool, dict[tuple[str, int], tuple[int, int]]]:
    """Detect the layout; map (task, index) -> (score column, total column)."""
    raw = header[:2] == ["time(100ns)", "User_ID"]
    if not raw and header[:1] != ["User_ID"]:
        raise RecordingError(f"{path}: line 1: not a score record header (expected User_ID first)")
    found: dict[tuple[str, int], dict[str, int]] = {}
    for col, name in enumerate(header):
        m = (_RAW_COLUMN if raw else _PUBLISHED_COLUMN).match(name)
        if m is None:
            continue
        if raw:
            key = (RAW_SCORE_TASK[m["task"]], int(m["index"]))
            kind = "total" if m["kind"] == "total_score" else "score"
        else:
            key = (PUBLISHED_SCORE_TASK[m["task"]], int(m["index"]) - 1)
            kind = "total" if m["kind"] else "score"
        found.setdefault(key, {})[kind] = col
    pairs = {}
    for key, cols in found.items():
        if set(cols) != {"score", "total"}:
            raise RecordingError(f"{path}: line 1: {key[0]} trial {key[1]} lacks its score or total column")
        pairs[key] = (cols["score"], cols["total"])
    if not pairs:
        raise RecordingError(f"{path}: line 1: no score columns found")
    return raw, dict(sorted(pairs.items(), key=lambda kv: (TASKS.index(kv[0][0]), kv[0][1])))


def load_scores(path: Path) -> ScoreBook:
    """Read `ScoreRecord.txt` / `ScoreRecordWithModel.txt` (DC) or `ScoreRecord.csv` (published).

    Empty cells (a trial the published file does not cover) are left out of that session.

    Raises:
        RecordingError: naming the file and the line of the first bad row.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8-sig")
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise RecordingError(f"{path}: empty score file")
    header = [h.strip() for h in rows[0]]
    while header and header[-1] == "":
        header.pop()
    raw, pairs = _columns(path, header)
    id_col = header.index("User_ID")
    sessions = []
    for lineno, row in enumerate(rows[1:], start=2):
        cells = [c.strip() for c in row]
        while len(cells) > len(header) and cells[-1] == "":
            cells.pop()
        if not any(cells):
            continue
        if len(cells) != len(header):
            raise RecordingError(f"{path}: line {lineno}: expected {len(header)} columns, found {len(cells)}")
        trials = {
            key: TrialScore(
                _int_cell(path, lineno, header[s], cells[s]), _int_cell(path, lineno, header[t], cells[t])
            )
            for key, (s, t) in pairs.items()
            if cells[s] != "" and cells[t] != ""
        }
        ticks = _int_cell(path, lineno, header[0], cells[0]) if raw else None
        participant = cells[id_col] if raw else _published_id(cells[id_col])
        sessions.append(SessionScores(participant=participant, trials=trials, ticks=ticks))
    return ScoreBook(sessions=tuple(sessions), source=path)
