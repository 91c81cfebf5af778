"""The live side of the app's state: runtimes, how sources are built, and how viewers attach."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from fastapi import FastAPI

from app.api.live import VIEWER_ACTOR, start_next_trial
from app.api.routes.pages import set_viewer_lookup
from app.db.models import StudySession
from app.gaze.sources.base import GazeSource
from app.runtime.fanout import LatestWorker
from app.runtime.frames import ExoFrame, LiveFrame
from app.runtime.manager import RuntimeManager, SessionRuntime
from app.runtime.sources import make_source
from app.tasks.symbol_wall import wall_layout
from app.viewer.brace_scene import BraceScene
from app.viewer.controls import StartCallback
from app.viewer.experimenter import ExperimenterScene
from app.viewer.participant import ParticipantScene


def attach_scenes(
    runtime: SessionRuntime,
    *,
    on_start: StartCallback | None = None,
    after_show: Callable[[str, LiveFrame], None] | None = None,
) -> dict[str, int]:
    """Start the session's participant and experimenter scenes and feed them every frame.

    Both listen on loopback ports only (app.viewer.server); browsers reach them through the
    signed-in proxy routes (app.api.routes.viewers).
    Each scene draws on its own thread from the newest frame, so the 90 Hz loop never waits on a
    viewer; the idle screen goes through the same thread, so it is never overdrawn by a trial's
    last frame. `on_start` is the experimenter view's Start (None: disabled); `after_show(role,
    frame)` runs after a scene drew a frame (the bench times it).
    """
    scenes = {
        "participant": ParticipantScene.create(),
        "experimenter": ExperimenterScene.create(on_start=on_start, on_stop=lambda: runtime.stop()),
    }
    for role, scene in scenes.items():
        _feed(runtime, role, scene, after_show)
    return {role: scene.port for role, scene in scenes.items()}


def attach_brace_scene(runtime: SessionRuntime, *, on_start: StartCallback | None = None) -> dict[str, int]:
    """Start an exo session's experimenter scene (the brace at its measured pose, its limits, the
    gaze on the wall; Found and EMERGENCY STOP) and feed it every frame, as `attach_scenes` does.
    The participant wears the brace: there is no participant scene."""
    brace = runtime.brace
    assert brace is not None, "an exo session's runtime has its brace"
    scene = BraceScene.create(
        brace.geometry,
        wall_layout(0),  # every trial's wall has the same grid; the panel names the request
        on_estop=lambda: runtime.estop(VIEWER_ACTOR),
        on_found=runtime.found,
        on_start=on_start,
        on_stop=lambda: runtime.stop(),
        limits=brace.limits,
    )
    _feed(runtime, "experimenter", scene, None)
    return {"experimenter": scene.port}


# Scene updates per second at most: every frame of the 90 Hz VR loop passes; a sped-up simulated
# session's are coalesced to the newest instead of competing with its loop for the interpreter.
MAX_VIEW_HZ = 120.0


def _feed(
    runtime: SessionRuntime, role: str, scene: Any, after_show: Callable[[str, Any], None] | None
) -> None:
    """Hand the runtime's frames and idle messages to `scene` on a thread of its own (newest first)."""

    def show(item: LiveFrame | ExoFrame | str) -> None:
        if isinstance(item, str):
            scene.idle(item)
            return
        scene.show(item)
        if after_show is not None:
            after_show(role, item)

    worker: LatestWorker[LiveFrame | ExoFrame | str] = LatestWorker(
        show, name=f"viewer-{runtime.session_id}-{role}", min_interval=1.0 / MAX_VIEW_HZ
    )
    runtime.frame_sinks.append(worker.submit)
    runtime.idle_sinks.append(worker.submit)
    runtime.on_close.extend([worker.close, scene.close])


def install_live(app: FastAPI, *, viewers: bool = True) -> None:
    """Give the app a runtime manager, a source factory and, per live session, its viewers (VR: the
    participant's and the experimenter's; exo: the experimenter's brace view)."""
    settings = app.state.settings  # NECKSTUDY_HOST is the HTTP server's alone: scenes bind loopback
    app.state.runtimes = RuntimeManager()
    app.state.viewer_ports = {}

    def source_factory(kind: str, options: dict[str, Any], ss: StudySession) -> GazeSource:
        return make_source(kind, options, recordings_dir=settings.RECORDINGS_DIR)

    def attach_viewers(runtime: SessionRuntime, ss: StudySession) -> None:
        if not viewers:
            return

        starting = threading.Lock()  # a double click starts one trial and explains the second

        def start() -> str | None:
            if not starting.acquire(blocking=False):
                return "A trial is being started."
            try:
                return start_next_trial(app.state.write_session_factory, runtime=runtime, actor=VIEWER_ACTOR)
            finally:
                starting.release()

        attach = attach_brace_scene if runtime.brace is not None else attach_scenes
        ports = attach(runtime, on_start=start)
        app.state.viewer_ports[ss.id] = ports

        def forget_ports() -> None:
            # A replaced runtime closes after its successor attached: leave the successor's ports.
            if app.state.viewer_ports.get(ss.id) is ports:
                del app.state.viewer_ports[ss.id]

        runtime.on_close.append(forget_ports)

    app.state.source_factory = source_factory
    app.state.attach_viewers = attach_viewers
    set_viewer_lookup(app, lambda session_id: app.state.viewer_ports.get(session_id, {}).get("participant"))
