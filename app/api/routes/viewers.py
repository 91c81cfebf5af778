"""The live 3D views over the server's own port, signed in: viser's client connects here, never to
a scene's raw (loopback-only) port. Open one as `/viewer/?websocket=<this route's ws URL>`."""

from __future__ import annotations

from fastapi import APIRouter, WebSocket

from app.api import viewer_proxy
from app.api.deps import DbId

router = APIRouter(tags=["viewers"])


@router.websocket("/sessions/{session_id}/viewer")
async def experimenter_viewer(websocket: WebSocket, session_id: DbId) -> None:
    """The session's experimenter view (an exo session's: the brace view), with its Start / Stop.

    `?token=` an experimenter's token. Refused with close code 4401 (no or bad token), 4403 (a
    participant's token) or 4404 (no live viewer), each with its reason.
    """
    await viewer_proxy.experimenter_viewer(websocket, session_id)


@router.websocket("/participant/viewer")
async def participant_viewer(websocket: WebSocket) -> None:
    """The participant view of the token's own session (blinded by construction), as the
    participant's page embeds it.

    `?token=` the session's participant token. Refused with 4401 (no or unknown token) or 4404 (no
    live viewer).
    """
    await viewer_proxy.participant_viewer(websocket)
