"""Live sessions: configure the gaze source, run trials on the runtime, stream predictions, ingest
gaze from a VR app, download recordings."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field

from app.api.deps import CurrentExperimenter, DbId, SessionDep, actor_of, websocket_credential
from app.api.live import recording_root, start_live_trial
from app.api.live_exo import session_brace
from app.api.schemas import Strict, TrialOut
from app.api.views import experimenter_blinded, trial_out
from app.db.accounts import experimenter_for_token
from app.db.errors import Conflict, Invalid, NotFound
from app.db.session_flow import get_session, get_trial, session_for_participant_token
from app.gaze.sources.push import PushedGazeSource
from app.runtime.manager import RuntimeBusy, SessionRuntime
from app.runtime.recorder import recording_paths
from app.runtime.sources import SourceConfigError

router = APIRouter(tags=["live"])


class Intrinsics(Strict):
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float


class LiveConfig(Strict):
    """The session's gaze source; see docs for each kind's options."""

    source: Literal["replay", "lsl", "neon", "websocket", "simulated", "simulated_wall"]
    path: Annotated[str, Field(max_length=500)] | None = Field(
        default=None, description="replay: file under the recordings folder"
    )
    name: Annotated[str, Field(max_length=200)] | None = Field(
        default=None, description="lsl/neon: stream name"
    )
    stream_type: Annotated[str, Field(max_length=100)] | None = Field(
        default=None, description="lsl/neon: stream type"
    )
    mirrored_x: bool = False
    intrinsics: Intrinsics | None = None
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    speed: Annotated[float, Field(ge=1, le=100, description="simulated: run faster than real time")] = 1.0
    device: Literal["simulated"] | None = Field(
        default=None, description="exo sessions: the brace device (default: simulated)"
    )


class LiveStatus(BaseModel):
    session_id: int
    source: str
    running_trial: int | None
    participant_viewer_port: int | None = None
    experimenter_viewer_port: int | None = None
    device: str | None = None  # exo sessions: the brace device
    found: int | None = None  # exo: symbols found in the running trial, else the last (a real trial's score)
    request_text: str | None = None  # exo: the running trial's request, for the experimenter to read aloud


def _status(runtime: SessionRuntime, request: Request) -> LiveStatus:
    ports = request.app.state.viewer_ports.get(runtime.session_id, {})
    return LiveStatus(
        session_id=runtime.session_id,
        source=type(runtime.source).__name__,
        running_trial=runtime.running_trial,
        participant_viewer_port=ports.get("participant"),
        experimenter_viewer_port=ports.get("experimenter"),
        device=None if runtime.brace is None else type(runtime.brace.device).__name__,
        found=runtime.found_count,
        request_text=runtime.request_text,
    )


@router.post("/sessions/{session_id}/live", response_model=LiveStatus, responses={404: {}, 409: {}, 422: {}})
def configure_live(
    session_id: DbId, body: LiveConfig, request: Request, db: SessionDep, _user: CurrentExperimenter
) -> LiveStatus:
    """Attach a gaze source and the viewers (an exo session also its brace), replacing an idle one."""
    ss = get_session(db, session_id)
    if ss.status != "active":
        raise Conflict(f"session {ss.id} is {ss.status}")
    state = request.app.state
    if body.speed != 1.0 and body.source not in ("simulated", "simulated_wall"):
        raise Invalid("only a simulated participant can run faster than real time")
    brace = session_brace(ss, body.device, body.source)
    try:
        source = state.source_factory(body.source, body.model_dump(exclude={"source", "speed", "device"}), ss)
    except (SourceConfigError, KeyError) as exc:
        if brace is not None:
            brace.close()
        raise Invalid(str(exc)) from None
    except Exception as exc:  # a transport that cannot start (no LSL stream, ...) is the caller's problem
        if brace is not None:
            brace.close()
        raise Conflict(f"gaze source {body.source!r} could not start: {exc}") from None
    runtime = SessionRuntime(
        session_id=ss.id,
        source=source,
        recording_root=recording_root(state.settings.DATA_DIR, ss),
        speed=body.speed,
        brace=brace,
    )
    state.attach_viewers(runtime, ss)
    try:
        state.runtimes.add(runtime)
    except RuntimeBusy as exc:
        runtime.close()
        raise Conflict(str(exc)) from None
    return _status(runtime, request)


@router.get("/sessions/{session_id}/live", response_model=LiveStatus, responses={404: {}})
def read_live(session_id: DbId, request: Request, _user: CurrentExperimenter) -> LiveStatus:
    """The session's live state."""
    runtime = request.app.state.runtimes.get(session_id)
    if runtime is None:
        raise NotFound(f"session {session_id} has no live runtime; POST a source first")
    return _status(runtime, request)


@router.delete("/sessions/{session_id}/live", status_code=204, responses={404: {}})
def close_live(session_id: DbId, request: Request, _user: CurrentExperimenter) -> None:
    """Stop the running trial (aborted, recording kept) and release the source and viewers."""
    if request.app.state.runtimes.get(session_id) is None:
        raise NotFound(f"session {session_id} has no live runtime")
    request.app.state.runtimes.remove(session_id)


@router.post("/trials/{trial_id}/run", status_code=202, response_model=TrialOut, responses={404: {}, 409: {}})
def run_live_trial(trial_id: DbId, request: Request, db: SessionDep, user: CurrentExperimenter) -> TrialOut:
    """Start the next trial on the session's runtime; its score is stored when it ends."""
    trial = get_trial(db, trial_id)
    ss = trial.block.session
    runtime = request.app.state.runtimes.get(ss.id)
    if runtime is None:
        raise Conflict(f"session {ss.id} has no live runtime; POST /sessions/{ss.id}/live first")
    if runtime.busy:
        raise Conflict(f"session {ss.id} is running trial {runtime.running_trial}")
    start_live_trial(
        db,
        runtime=runtime,
        trial=trial,
        actor=actor_of(user),
        factory=request.app.state.write_session_factory,
    )
    return trial_out(trial, blinded=experimenter_blinded(ss))


@router.post("/sessions/{session_id}/live/stop", response_model=LiveStatus, responses={404: {}})
def stop_live_trial(session_id: DbId, request: Request, _user: CurrentExperimenter) -> LiveStatus:
    """Stop the running trial: it is marked aborted with its recording kept, and a replacement queued."""
    runtime = request.app.state.runtimes.get(session_id)
    if runtime is None:
        raise NotFound(f"session {session_id} has no live runtime")
    runtime.stop("stopped by the experimenter")
    return _status(runtime, request)


@router.get("/trials/{trial_id}/recording", responses={404: {}, 200: {"content": {"text/plain": {}}}})
def download_recording(
    trial_id: DbId,
    db: SessionDep,
    _user: CurrentExperimenter,
    part: Annotated[Literal["user", "objects"], Query()] = "user",
) -> FileResponse:
    """The trial's recording in the Unity raw layout (User file, or its Object file)."""
    trial = get_trial(db, trial_id)
    if not trial.recording_path:
        raise NotFound(f"trial {trial_id} has no recording")
    user = Path(trial.recording_path)
    ss = trial.block.session
    objects = recording_paths(user.parent.parent, ss.participant.code, trial.block.task, trial.id)[1]
    path = user if part == "user" else objects
    if not path.is_file():
        raise NotFound(f"recording file of trial {trial_id} is missing")
    return FileResponse(path, media_type="text/plain", filename=path.name)


def _ws_role(websocket: WebSocket, session_id: int) -> str | None:
    """'experimenter', 'participant' (only for its own session) or None."""
    token = websocket_credential(websocket)
    if not token:
        return None
    with websocket.app.state.session_factory() as db:
        if experimenter_for_token(db, token) is not None:
            return "experimenter"
        ss = session_for_participant_token(db, token)
        return "participant" if ss is not None and ss.id == session_id else None


@router.websocket("/sessions/{session_id}/stream")
async def stream_predictions(websocket: WebSocket, session_id: int) -> None:
    """Each controller step as JSON: t, gaze, delta (Δpitch, Δyaw), angular_velocity, head.

    Authenticate with `?token=`; a participant token gets only `t` and `head`.
    """
    role = _ws_role(websocket, session_id)
    if role is None:
        await websocket.close(code=4401, reason="unauthorized")
        return
    runtime = websocket.app.state.runtimes.get(session_id)
    if runtime is None:
        await websocket.close(code=4404, reason="no live runtime for this session")
        return
    await websocket.accept()
    loop = asyncio.get_running_loop()
    queue: asyncio.Queue[dict[str, Any]] = asyncio.Queue(maxsize=1024)
    blinded = role == "participant"

    def push(prediction: Any) -> None:
        message = prediction.as_dict(blinded=blinded)

        def put() -> None:
            if queue.full():
                queue.get_nowait()  # a slow reader loses the oldest, never stalls the loop
            queue.put_nowait(message)

        loop.call_soon_threadsafe(put)

    key = runtime.subscribe(push)
    try:
        while True:
            await websocket.send_text(json.dumps(await queue.get()))
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        runtime.unsubscribe(key)


@router.websocket("/sessions/{session_id}/ingest")
async def ingest_gaze(websocket: WebSocket, session_id: int) -> None:
    """A VR app pushes gaze samples: JSON `{"gaze": [6 or 9 numbers], "t": optional seconds}`."""
    role = _ws_role(websocket, session_id)
    runtime = websocket.app.state.runtimes.get(session_id)
    if role is None:
        await websocket.close(code=4401, reason="unauthorized")
        return
    if runtime is None or not isinstance(runtime.source, PushedGazeSource):
        await websocket.close(code=4409, reason="the session's source is not 'websocket'")
        return
    await websocket.accept()
    try:
        while True:
            text = await websocket.receive_text()
            try:
                message = json.loads(text)
                runtime.source.push(message["gaze"], message.get("t"))
            except (ValueError, KeyError, TypeError) as exc:
                await websocket.send_text(json.dumps({"error": str(exc)}))
    except WebSocketDisconnect:
        pass
