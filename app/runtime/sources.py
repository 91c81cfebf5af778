"""Build a session's gaze source from its configuration (kind plus options)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.gaze.raw import load_raw_trial
from app.gaze.sources.base import GazeSource
from app.gaze.sources.lsl import LslGazeSource
from app.gaze.sources.neon import CameraIntrinsics, NeonGazeSource
from app.gaze.sources.push import PushedGazeSource
from app.gaze.sources.replay import ReplaySource
from app.gaze.sources.simulated import SimulatedParticipantSource
from app.gaze.sources.simulated_wall import SimulatedWallSearcher

SOURCE_KINDS = ("simulated", "simulated_wall", "replay", "lsl", "neon", "websocket")


class SourceConfigError(ValueError):
    """A gaze source that cannot be built from the given options."""


def make_source(kind: str, options: dict[str, Any], *, recordings_dir: Path) -> GazeSource:
    """A started gaze source. Replay paths are resolved inside `recordings_dir` only."""
    if kind == "simulated":
        return SimulatedParticipantSource(seed=int(options.get("seed") or 0))
    if kind == "simulated_wall":  # the exo layer's simulated participant, searching the symbol wall
        return SimulatedWallSearcher(seed=int(options.get("seed") or 0))
    if kind == "replay":
        root = recordings_dir.resolve()
        path = (root / str(options["path"])).resolve()
        if root not in path.parents or not path.is_file():
            raise SourceConfigError(f"no recording {options['path']!r} under the recordings folder")
        return ReplaySource(load_raw_trial(path, objects_path=None))
    if kind == "lsl":
        return LslGazeSource(
            name=options.get("name"),
            stream_type=options.get("stream_type") or "Gaze",
            mirrored_x=bool(options.get("mirrored_x", False)),
            timeout=float(options.get("timeout", 5.0)),
        )
    if kind == "neon":
        intrinsics = CameraIntrinsics(**options["intrinsics"]) if options.get("intrinsics") else None
        return NeonGazeSource(
            name=options.get("name"),
            stream_type=options.get("stream_type") or "Gaze",
            intrinsics=intrinsics,
            timeout=float(options.get("timeout", 5.0)),
        )
    if kind == "websocket":
        return PushedGazeSource(mirrored_x=bool(options.get("mirrored_x", False)))
    raise SourceConfigError(f"unknown gaze source {kind!r}; expected one of {SOURCE_KINDS}")
