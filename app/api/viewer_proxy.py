"""The signed-in way to a session's 3D scenes: authorize a browser's WebSocket, then relay it to the
scene's viser server on loopback.

viser's ports take no sign-in, and the experimenter's scenes start trials and stop the brace, so they
bind 127.0.0.1 only (app.viewer.server). The viser client at `/viewer/` connects here instead, on the
server's own port, with a token in `?token=`: an experimenter's for a session's experimenter scene, a
participant's for its own session's participant scene only. The relay is frame for frame, both ways,
and offers viser the browser's subprotocols, so viser's own version check still decides.

A refusal is sent after the handshake, as a close code (4401 no or bad token, 4403 the wrong kind of
token, 4404 no live viewer) and reason that the viser client can read: a refused handshake reaches a
browser as a bare failure. Nothing is relayed before it.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from contextlib import AbstractContextManager, suppress
from dataclasses import dataclass
from typing import Literal

from fastapi import HTTPException, WebSocket
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake
from websockets.typing import Subprotocol

from app.api.deps import (
    NO_VIEWER,
    PARTICIPANT_SIGN_IN,
    UNKNOWN_PARTICIPANT_TOKEN,
    VIEWER_CLOSED,
    WS_SIGN_IN,
    experimenter_of,
    websocket_credential,
)
from app.api.routes.pages import participant_viewer_port
from app.db.session_flow import session_for_participant_token
from app.viewer.server import VIEWER_HOST

log = logging.getLogger(__name__)

Scene = Literal["experimenter", "participant"]

# Close codes of a refused connection (4000-4999 are the application's; HTTP's numbers, read as such).
UNAUTHORIZED, NOT_FOUND = 4401, 4404  # and 4403: a participant's token on an experimenter's route
GOING_AWAY = 1001  # the viewer closed without a close code a browser may be sent
OPEN_TIMEOUT_S = 5.0  # loopback: a viewer that does not answer in this long is gone
CLOSE_TIMEOUT_S = 2.0
SENDABLE = frozenset({1000, 1001, 1002, 1003, 1007, 1008, 1009, 1010, 1011})  # and 3000-4999


@dataclass(frozen=True)
class Refusal:
    code: int
    reason: str


SessionFactory = Callable[[], AbstractContextManager[Session]]


def experimenter_refusal(factory: SessionFactory, token: str | None) -> Refusal | None:
    """None when `token` is an experimenter's, unexpired and not revoked (it may watch any session, as
    the REST API lets it run any), else why not: a participant's token is told it cannot use
    experimenter endpoints."""
    if not token:
        return Refusal(UNAUTHORIZED, WS_SIGN_IN)
    with factory() as db:
        try:
            experimenter_of(db, token)
        except HTTPException as exc:  # 401 or 403: the close code is 4000 + the HTTP status
            return Refusal(4000 + exc.status_code, exc.detail)
    return None


def participant_session(factory: SessionFactory, token: str | None) -> int | Refusal:
    """The id of the session whose participant token `token` is (the only session it may watch)."""
    if not token:
        return Refusal(UNAUTHORIZED, PARTICIPANT_SIGN_IN)
    with factory() as db:
        ss = session_for_participant_token(db, token)
        return Refusal(UNAUTHORIZED, UNKNOWN_PARTICIPANT_TOKEN) if ss is None else ss.id


async def experimenter_viewer(websocket: WebSocket, session_id: int) -> None:
    """Relay an experimenter's browser to session `session_id`'s experimenter scene."""
    token = websocket_credential(websocket)
    refusal = await run_in_threadpool(experimenter_refusal, websocket.app.state.session_factory, token)
    if refusal is not None:
        await _refuse(websocket, refusal)
        return
    port = websocket.app.state.viewer_ports.get(session_id, {}).get("experimenter")
    await _proxy(websocket, session_id, "experimenter", port)


async def participant_viewer(websocket: WebSocket) -> None:
    """Relay a participant's browser to its own session's participant scene."""
    token = websocket_credential(websocket)
    found = await run_in_threadpool(participant_session, websocket.app.state.session_factory, token)
    if isinstance(found, Refusal):
        await _refuse(websocket, found)
        return
    # The port the participant's page is told (routes.pages), so the page and its relay agree.
    await _proxy(websocket, found, "participant", participant_viewer_port(websocket.app, found))


async def _proxy(websocket: WebSocket, session_id: int, scene: Scene, port: int | None) -> None:
    """Open the scene's viser server on `port` (None: none runs) with the browser's subprotocols,
    accept the browser with the one viser chose, and relay until either side closes."""
    no_viewer = Refusal(NOT_FOUND, f"{NO_VIEWER} {session_id}")
    if port is None:
        await _refuse(websocket, no_viewer)
        return
    offered = [Subprotocol(p) for p in websocket.scope.get("subprotocols", [])]
    try:
        upstream = await connect(
            f"ws://{VIEWER_HOST}:{port}",
            subprotocols=offered,
            compression=None,
            max_size=None,  # viser sends meshes of many MB in one message
            proxy=None,  # loopback, never through an HTTP(S)_PROXY of the environment
            open_timeout=OPEN_TIMEOUT_S,
            close_timeout=CLOSE_TIMEOUT_S,
        )
    except (OSError, InvalidHandshake, TimeoutError) as exc:  # the runtime closed meanwhile
        log.debug("session %s's %s viewer on port %s did not open: %s", session_id, scene, port, exc)
        await _refuse(websocket, no_viewer)
        return
    try:
        await websocket.accept(subprotocol=upstream.subprotocol)
    except (OSError, WebSocketDisconnect):  # the browser left during the viewer's handshake
        await upstream.close()
        return
    await _relay(websocket, upstream)
    log.debug(
        "session %s's %s viewer relay ended (viewer %s %r)",
        session_id,
        scene,
        upstream.close_code,
        upstream.close_reason,
    )


async def _refuse(websocket: WebSocket, refusal: Refusal) -> None:
    # Chrome fails a handshake that selects none of the subprotocols it offered: echo viser's.
    offered = websocket.scope.get("subprotocols", [])
    with suppress(OSError, WebSocketDisconnect):  # the browser left before it could be told
        await websocket.accept(subprotocol=next((p for p in offered if p.startswith("viser-v")), None))
        await websocket.close(refusal.code, refusal.reason)


async def _relay(websocket: WebSocket, upstream: ClientConnection) -> None:
    """Pipe binary and text frames both ways until either side closes, then close the other."""
    tasks = [
        asyncio.create_task(_browser_to_viewer(websocket, upstream)),
        asyncio.create_task(_viewer_to_browser(upstream, websocket)),
    ]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        results = await asyncio.gather(*tasks, return_exceptions=True)
        await upstream.close()
    connected = WebSocketState.CONNECTED
    if websocket.client_state is connected and websocket.application_state is connected:
        code, reason = upstream.close_code, upstream.close_reason
        if not _sendable(code):
            code, reason = GOING_AWAY, ""
        with suppress(WebSocketDisconnect, RuntimeError):  # the browser left at the same moment
            await websocket.close(code, reason or VIEWER_CLOSED)
    for result in results:
        if isinstance(result, Exception):  # not a close of either side: a fault worth its traceback
            raise result


async def _browser_to_viewer(websocket: WebSocket, upstream: ClientConnection) -> None:
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return
        data = message.get("bytes")
        if data is None:
            data = message.get("text")
        if data is not None:
            try:
                await upstream.send(data)
            except ConnectionClosed:
                return


async def _viewer_to_browser(upstream: ClientConnection, websocket: WebSocket) -> None:
    with suppress(ConnectionClosed, WebSocketDisconnect):
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)


def _sendable(code: int | None) -> bool:
    """A close code an endpoint may send (RFC 6455 7.4: not 1005, 1006, 1015, nor unassigned ones)."""
    return code is not None and (code in SENDABLE or 3000 <= code <= 4999)
