"""The live side of the app's state: runtimes, how sources are built, and how viewers attach."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi import FastAPI

from app.api.routes.pages import set_viewer_lookup
from app.db.models import StudySession
from app.gaze.sources.base import GazeSource
from app.runtime.fanout import LatestWorker
from app.runtime.frames import LiveFrame
from app.runtime.manager import RuntimeManager, SessionRuntime
from app.runtime.sources import make_source
from app.viewer.experimenter import ExperimenterScene
from app.viewer.participant import ParticipantScene


def attach_scenes(
    runtime: SessionRuntime, host: str, *, after_show: Callable[[str, LiveFrame], None] | None = None
) -> dict[str, int]:
    """Start the session's participant and experimenter scenes and feed them every frame.

    Each scene draws on its own thread from the newest frame, so the 90 Hz loop never waits on a
    viewer. `after_show(role, frame)` runs after a scene drew a frame (the bench times it).
    """
    scenes = {
        "participant": ParticipantScene.create(host),
        "experimenter": ExperimenterScene.create(host, on_stop=lambda: runtime.stop()),
    }
    for role, scene in scenes.items():

        def show(frame: LiveFrame, scene: Any = scene, role: str = role) -> None:
            scene.show(frame)
            if after_show is not None:
                after_show(role, frame)

        worker: LatestWorker[LiveFrame] = LatestWorker(show, name=f"viewer-{runtime.session_id}-{role}")
        runtime.frame_sinks.append(worker.submit)
        runtime.idle_sinks.append(scene.idle)
        runtime.on_close.extend([worker.close, scene.close])
    return {role: scene.port for role, scene in scenes.items()}


def install_live(app: FastAPI, *, viewers: bool = True) -> None:
    """Give the app a runtime manager, a source factory and, per live session, its two viewers."""
    settings = app.state.settings
    app.state.runtimes = RuntimeManager()
    app.state.viewer_ports = {}

    def source_factory(kind: str, options: dict[str, Any], ss: StudySession) -> GazeSource:
        return make_source(kind, options, recordings_dir=settings.RECORDINGS_DIR)

    def attach_viewers(runtime: SessionRuntime, ss: StudySession) -> None:
        if not viewers:
            return
        app.state.viewer_ports[ss.id] = attach_scenes(runtime, settings.HOST)
        runtime.on_close.append(lambda: app.state.viewer_ports.pop(ss.id, None))

    app.state.source_factory = source_factory
    app.state.attach_viewers = attach_viewers
    set_viewer_lookup(app, lambda session_id: app.state.viewer_ports.get(session_id, {}).get("participant"))
