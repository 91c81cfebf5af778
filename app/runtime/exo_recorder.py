"""Exo trial recordings: one CSV row per brace-loop tick (gaze used, head, brace pose, commands, task).

The Unity raw layout of the VR recordings has no place for the brace or the symbol wall, so an exo
trial writes `Brace/Brace{participant}_SymbolWall_{index}.csv` under the session's recording folder:
a header line naming the columns, then one row per tick (angles in radians, rates in rad/s, times
in seconds). Rows are preallocated; whatever was recorded is written even on abort.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# Column groups in file order: (name, width). Vector groups are suffixed _0.._{w-1} in the header.
COLUMNS: tuple[tuple[str, int], ...] = (
    ("t", 1),  # task time
    ("sample_t", 1),  # the gaze sample's local-clock time (NaN before the first sample)
    ("eye_left", 3),  # the sample's raw eye-in-head directions
    ("eye_right", 3),
    ("valid", 2),  # left, right open (1) or closed (0)
    ("head", 3),  # head forward in world after the tick
    ("pose", 3),  # measured head angles (flexion, rotation, roll) after the tick
    ("actuators", 3),  # measured actuator angles after the tick
    ("desired", 3),  # head angle rates the controller asked for (before the envelope)
    ("command", 3),  # safe head angle rates sent (after the envelope; zero while stopped)
    ("qdot", 3),  # actuator velocities sent to the device
    ("stopped", 1),  # 1 while the watchdog or the e-stop holds the brace
    ("request", 1),  # requested symbol index (-1: none left)
    ("looked_at", 1),  # symbol under the gaze (-1: none)
    ("found", 1),  # symbols found so far
)
_SLICES: dict[str, slice] = {}
_start = 0
for _name, _width in COLUMNS:
    _SLICES[_name] = slice(_start, _start + _width)
    _start += _width
WIDTH = _start
HEADER = ",".join(name if w == 1 else ",".join(f"{name}_{i}" for i in range(w)) for name, w in COLUMNS)


def exo_recording_path(root: Path, participant: str, index: int) -> Path:
    return root / "Brace" / f"Brace{participant}_SymbolWall_{index}.csv"


@dataclass(frozen=True)
class ExoRecording:
    """A recording read back: each column group as an array of shape (n,) or (n, width)."""

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self.columns["t"])


class ExoRecorder:
    """Preallocated rows; `add` one per tick, `write` at the end (also after an abort)."""

    def __init__(self, *, participant: str, index: int, capacity: int) -> None:
        self.participant, self.index = participant, index
        self.rows = np.zeros((capacity, WIDTH))
        self.n = 0

    def add(self, **values: object) -> None:
        """One tick; keyword per column group (see COLUMNS), arrays or scalars."""
        if self.n == self.rows.shape[0]:
            return  # a late tick past the planned length: keep the planned rows
        row = self.rows[self.n]
        for name, value in values.items():
            row[_SLICES[name]] = value  # type: ignore[assignment]
        self.n += 1

    def write(self, root: Path) -> Path | None:
        """The CSV under `root` (atomically replaced); None if nothing was recorded."""
        if self.n == 0:
            return None
        path = exo_recording_path(root, self.participant, self.index)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".csv.tmp")
        np.savetxt(tmp, self.rows[: self.n], delimiter=",", header=HEADER, comments="", fmt="%.9g")
        os.replace(tmp, path)
        return path


def read_exo_recording(path: Path) -> ExoRecording:
    """Read a recording written by `ExoRecorder` (its header must match this version's columns)."""
    with path.open() as f:
        header = f.readline().strip()
    if header != HEADER:
        raise ValueError(f"{path}: not an exo recording of this layout (header {header[:60]!r}...)")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    columns = {}
    for name, width in COLUMNS:
        block = data[:, _SLICES[name]]
        columns[name] = block[:, 0] if width == 1 else block
    return ExoRecording(columns)
